"""`mcss plan`: offline planning of a scenario, one JSON result out (README §Plan result)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mcss_core.errors import ErrorCode, McssError

EXIT_OK, EXIT_NOT_SUCCESSFUL, EXIT_ERROR = 0, 1, 2
ALGORITHMS = ("sdbo", "dbo", "pso", "idbo", "sdbo-idwa", "dwa")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan the object path of a scenario offline and write a JSON result",
                       description="Plan the object path of SCENARIO (a shipped name, see `mcss scenario "
                                   "list`, or a file) and write one mcss.plan_result/1 JSON document. "
                                   "Exit 0: success; 1: planned but not collision-free; 2: bad input.")
    p.add_argument("scenario", help="shipped scenario name or path to a scenario file")
    p.add_argument("--algorithm", default="sdbo",
                   help=f"one of {', '.join(ALGORITHMS)} (default sdbo). sdbo-idwa plans on the static "
                        "obstacles and executes with IDWA among the moving ones; dwa is the classic DWA "
                        "toward the goal without a global path")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=100)
    p.add_argument("--population", type=int, default=30)
    p.add_argument("--collision", choices=("exact", "paper"), default="exact",
                   help="collision model the planner optimises (results are always checked exactly)")
    p.add_argument("--output", "-o", help="write the JSON here (default: stdout)")
    p.set_defaults(handler=run)


def stability_for(scenario, quiet: bool = False):
    """S_c lookup for a scenario's rig and workspace (cached map, spec §2.5); built on first use."""
    from mcss_core.stability import stability_map_for_rig

    if not quiet:
        print(f"mcss: loading the stability map of {scenario.rig.name} (built once, then cached)",
              file=sys.stderr)
    smap = stability_map_for_rig(scenario.rig, workspace=scenario.workspace)
    return smap.evaluate


def run(args: argparse.Namespace) -> int:
    from mcss_core.config import load_scenario
    from mcss_planning.fused import plan_sdbo_idwa
    from mcss_planning.planners import PlanRequest, plan_global
    from mcss_planning.results import plan_result_document

    if args.algorithm not in ALGORITHMS:
        raise McssError(ErrorCode.UNKNOWN_PLANNER,
                        f"--algorithm {args.algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    scenario = load_scenario(args.scenario)
    fused = args.algorithm in ("sdbo-idwa", "dwa")
    request = PlanRequest(algorithm="sdbo" if fused else args.algorithm, seed=args.seed,
                          iterations=args.iterations, population=args.population, collision_mode=args.collision)
    if fused:
        outcome = plan_sdbo_idwa(scenario, request, stability_for(scenario),
                                 mode="idwa" if args.algorithm == "sdbo-idwa" else "dwa")
    else:
        outcome = plan_global(scenario, request, stability=stability_for(scenario))
    doc = plan_result_document(outcome, extra={"algorithm": args.algorithm})
    text = json.dumps(doc, indent=1)
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(text + "\n")
    else:
        print(text)
    if outcome.evaluation is None:
        raise McssError(outcome.error_code, outcome.error_message)
    summary = (f"mcss plan: {scenario.name} {doc['algorithm_label']} seed {args.seed}: "
               f"{'success' if outcome.success else 'NOT collision-free'}, length "
               f"{doc['path_length_m']:.3f} m, fitness {doc['fitness']:.4f}, collisions {doc['collisions']}, "
               f"min clearance {doc['min_clearance_m']:.3f} m, runtime {doc['runtime_s']:.2f} s")
    print(summary, file=sys.stderr)
    if not outcome.success:
        print(f"mcss plan: {outcome.error_message}", file=sys.stderr)
        return EXIT_NOT_SUCCESSFUL
    return EXIT_OK


def demo(args: argparse.Namespace) -> int:
    """`make demo` until the node graph exists: plan the reference scenario (scenario1) with SDBO."""
    out = Path("results") / "demo_plan_scenario1_sdbo.json"
    ns = argparse.Namespace(scenario="scenario1", algorithm="sdbo", seed=1, iterations=100, population=30,
                            collision="exact", output=str(out))
    rc = run(ns)
    print(f"mcss demo: wrote {out}", file=sys.stderr)
    return rc
