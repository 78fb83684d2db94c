"""`mcss`: the command line a lab person uses where the ROS 2 command line is absent (architecture §5).

Each command group lives in its own module of this package and registers its argparse sub-parsers
(``register(subparsers)``); errors are one readable line on stderr and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Callable, List, Optional

from mcss_core.errors import McssError

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

Handler = Callable[[argparse.Namespace], int]

#: Modules that each add sub-commands through a ``register(subparsers)`` function, in help order.
COMMAND_MODULES = ("mcss_control.cli.scenario", "mcss_control.cli.demo", "mcss_control.cli.plan",
                   "mcss_control.cli.replay", "mcss_control.cli.bench", "mcss_control.cli.graph",
                   "mcss_control.cli.dqn")


class _HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, measuring the command names where it prints them: it measures sub-commands at
    their parent's indent but prints them one level deeper, so the longest name got a line of its own."""

    def add_argument(self, action: argparse.Action) -> None:
        commands = isinstance(action.choices, dict)  # the sub-parsers action: name -> parser
        if commands:
            self._indent()
        super().add_argument(action)
        if commands:
            self._dedent()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mcss",
        description="MCSS: plan, run and inspect the multi-robot cable-suspension system.",
        epilog="`mcss COMMAND --help` gives the options of each command.",
        formatter_class=_HelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(sub)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:2] == ["scenario", "generate"]:
        # the generator has its own parser; argparse's REMAINDER cannot pass options that start with '-'
        from mcss_core import generator

        return generator.main(argv[2:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except McssError as exc:
        print(f"mcss {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        if os.environ.get("MCSS_DEBUG"):
            raise
        print(f"mcss {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mcss {args.command}: interrupted", file=sys.stderr)
        return 130
