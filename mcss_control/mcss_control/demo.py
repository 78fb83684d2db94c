"""`make demo`: the main job. Until offline planning exists this says so plainly and fails."""
from __future__ import annotations

import argparse
import sys


def run(args: argparse.Namespace) -> int:
    try:
        from mcss_control import cli_plan  # noqa: F401  (exists once global planning lands)
    except ModuleNotFoundError:
        print("mcss demo: offline planning of the reference scenario (scenario1) is not implemented "
              "yet; it arrives with the global-planning issue. Nothing was run.", file=sys.stderr)
        return 3
    return cli_plan.demo(args)
