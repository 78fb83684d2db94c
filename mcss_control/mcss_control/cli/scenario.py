"""`mcss scenario list | show | generate`: the shipped scenarios and the seeded obstacle generator
(spec §10.7)."""
from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    scen = sub.add_parser("scenario", help="list, show or generate scenarios (spec §10.7)")
    scen_sub = scen.add_subparsers(dest="scenario_cmd", metavar="ACTION")
    scen_sub.required = True
    scen_sub.add_parser("list", help="names of the shipped scenarios")
    show = scen_sub.add_parser("show", help="print a scenario as JSON")
    show.add_argument("scenario", help="shipped scenario name or file path")
    gen = scen_sub.add_parser("generate", help="run the seeded obstacle generator (see --help)",
                              add_help=False)
    gen.add_argument("generator_args", nargs=argparse.REMAINDER)
    scen.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mcss_core import config, generator

    if args.scenario_cmd == "list":
        for name in config.list_scenarios():
            print(name)
        return 0
    if args.scenario_cmd == "show":
        scenario = config.load_scenario(args.scenario)
        print(json.dumps(config.scenario_to_dict(scenario), indent=2))
        return 0
    return generator.main(args.generator_args)
