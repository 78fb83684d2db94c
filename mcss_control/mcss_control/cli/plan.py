"""`mcss plan`: offline planning of a scenario, one JSON result out (README §Plan result)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mcss_core.errors import ErrorCode, McssError

EXIT_OK, EXIT_NOT_SUCCESSFUL, EXIT_ERROR = 0, 1, 2
ALGORITHMS = ("sdbo", "dbo", "pso", "idbo", "sdbo-idwa", "dwa", "dqn")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan a scenario offline and write a JSON result",
                       description="Plan the object path of SCENARIO (a shipped name, see `mcss scenario "
                                   "list`, or a file) and write one mcss.plan_result/1 JSON document. "
                                   "Exit 0: success; 1: planned but not collision-free; 2: bad input.")
    p.add_argument("scenario", help="shipped scenario name or path to a scenario file")
    p.add_argument("--algorithm", default="sdbo",
                   help=f"one of {', '.join(ALGORITHMS)} (default sdbo). sdbo-idwa plans on the static "
                        "obstacles and executes with IDWA among the moving ones; dwa is the classic DWA "
                        "toward the goal without a global path; dqn runs the trained greedy DQN policy (spec "
                        "§9.1; deterministic, --seed/--iterations/--population do not apply)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=100)
    p.add_argument("--population", type=int, default=30)
    p.add_argument("--collision", choices=("exact", "paper"), default="exact",
                   help="collision model the planner optimises (results are always checked exactly)")
    p.add_argument("--output", "-o", help="write the JSON here (default: stdout)")
    p.add_argument("--cable-check", action="store_true",
                   help="also keep the cables and robot ends (the stability map's least-variance anchors) "
                        "clear of static obstacles while planning the object path; off by default, as in "
                        "the spec's global stage")
    p.add_argument("--weights", default=None,
                   help="DQN weights file (.pt with its sidecar JSON; default: the committed weights)")
    p.add_argument("--quasi-static", action="store_true",
                   help="coordinate the robots along the planner's trajectory as it is (the paper's quasi-static "
                        "model) instead of the motion law's shaped, swing-free motion (mcss_core.motion_law)")
    p.add_argument("--no-robots", action="store_true",
                   help="skip the force-position coordination (no robots/tensions_n in the result)")
    p.set_defaults(handler=run)


def stability_map_for(scenario, quiet: bool = False):
    """The cached stability map of a scenario's rig and workspace (spec §2.5); built on first use."""
    from mcss_core.stability import stability_map_for_rig

    if not quiet:
        print(f"mcss: loading the stability map of {scenario.rig.name} (built once, then cached)",
              file=sys.stderr)
    return stability_map_for_rig(scenario.rig, workspace=scenario.workspace)


def run(args: argparse.Namespace) -> int:
    from mcss_core.config import load_scenario
    from mcss_planning.results import json_safe

    if args.algorithm not in ALGORITHMS:
        raise McssError(ErrorCode.UNKNOWN_PLANNER,
                        f"--algorithm {args.algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    scenario = load_scenario(args.scenario)
    doc, outcome = plan_document(scenario, args)
    text = json.dumps(json_safe(doc), indent=1, allow_nan=False)
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(text + "\n")
    else:
        print(text)
    if outcome.evaluation is None:
        raise McssError(outcome.error_code, outcome.error_message)
    summary = (f"mcss plan: {scenario.name} {doc['algorithm_label']} seed {args.seed}: "
               f"{'success' if doc['success'] else 'NOT successful'}, length "
               f"{doc['path_length_m']:.3f} m, fitness {doc['fitness']:.4f}, collisions {doc['collisions']}, "
               f"min clearance {doc['min_clearance_m']:.3f} m, runtime {doc['runtime_s']:.2f} s")
    print(summary, file=sys.stderr)
    if "coordination" in doc:
        co = doc["coordination"]
        print(f"mcss plan: robots: tensions {co['tension_min_n']:.1f}..{co['tension_max_n']:.1f} N "
              f"(limits {co['tension_limits_n'][0]:g}..{co['tension_limits_n'][1]:g}), "
              f"{'feasible' if co['feasible'] else 'INFEASIBLE'}, {len(co['collision_events'])} cable/end "
              f"collision event(s), min separation {co['min_robot_separation_m']:.2f} m, "
              f"coordination {co['runtime_s']:.1f} s", file=sys.stderr)
    if not doc["success"]:
        print(f"mcss plan: {(doc['error'] or {}).get('message', outcome.error_message)}", file=sys.stderr)
        return EXIT_NOT_SUCCESSFUL
    return EXIT_OK


def plan_document(scenario, args: argparse.Namespace):
    """(the mcss.plan_result/1 document, the planner's outcome) of ``scenario`` with `mcss plan`'s options
    ``args`` (algorithm, seed, iterations, population, collision, cable_check, weights, no_robots,
    quasi_static); what `mcss plan` writes, for the benchmarks too."""
    from mcss_planning.fused import plan_sdbo_idwa
    from mcss_planning.planners import PlanRequest, plan_global
    from mcss_planning.results import plan_result_document

    fused = args.algorithm in ("sdbo-idwa", "dwa")
    cable_check = bool(getattr(args, "cable_check", False))
    policy = None
    if getattr(args, "weights", None) and args.algorithm != "dqn":
        raise ValueError(f"--weights: only for --algorithm dqn, not {args.algorithm}")
    if args.algorithm == "dqn":
        from mcss_planning.dqn.policy import cached_policy

        if cable_check:
            raise ValueError("--cable-check: the DQN policy navigates the object only; it has no cable check")
        weights = getattr(args, "weights", None)
        try:
            policy = cached_policy(Path(weights) if weights else None)
        except (KeyError, ValueError) as exc:
            raise ValueError(f"--weights: {exc}") from None
    request = PlanRequest(algorithm="sdbo" if fused else args.algorithm, seed=args.seed,
                          iterations=args.iterations, population=args.population, collision_mode=args.collision,
                          cable_check=cable_check)
    if policy is not None:
        from mcss_planning.dqn.policy import check_compatible

        check_compatible(scenario, policy)
    smap = stability_map_for(scenario)
    if policy is not None:
        from mcss_planning.dqn.policy import plan_dqn

        outcome = plan_dqn(scenario, request, smap.evaluate, policy=policy)
    elif fused:
        outcome = plan_sdbo_idwa(scenario, request, smap.evaluate,
                                 mode="idwa" if args.algorithm == "sdbo-idwa" else "dwa",
                                 anchors=smap.translated_ends)
    else:
        outcome = plan_global(scenario, request, stability=smap.evaluate, anchors=smap.translated_ends)
    extra = {"algorithm": args.algorithm}
    if policy is not None:
        m = policy.meta
        extra["dqn"] = {"weights_sha256": m.get("sha256"), "training_command": m.get("command"),
                        "training_seed": m.get("seed"), "training_steps": m.get("steps"),
                        "training_time_s": m.get("training_time_s"), "torch_version": m.get("torch_version"),
                        "inference_time_s": outcome.runtime_s, "env_params": m.get("env_params")}
    doc = plan_result_document(outcome, extra=extra)
    if outcome.trajectory is not None and not getattr(args, "no_robots", False):
        _add_robots(doc, scenario, outcome, args)
    return doc, outcome


def _add_robots(doc, scenario, outcome, args) -> None:
    """Robot-end/joint trajectories and tensions (spec §8) along the motion law's shaped motion (the
    `motion` entry, 0.1 s samples; `--quasi-static`: along the planner's trajectory itself); collisions
    and success then count the cables, the robot ends and the shaped payload path too."""
    from mcss_control.robots_result import coordinate_plan, motion_document, robots_document
    from mcss_core.motion_law import MotionLawParams

    # the optimiser of the robot-end trajectories: the planner's own, SDBO for the executors and the DQN
    alg = "sdbo" if args.algorithm in ("sdbo-idwa", "dwa", "dqn") else args.algorithm
    try:
        res, motion = coordinate_plan(scenario, outcome.trajectory, alg, args.seed, args.iterations,
                                      args.population, law=None if getattr(args, "quasi_static", False) else MotionLawParams())
    except McssError as exc:
        doc["success"] = False
        doc["error"] = {"code": int(exc.code), "name": exc.code.name, "message": f"coordination: {exc.message}"}
        return
    robots = robots_document(scenario, res)
    if motion is not None:
        doc["motion"] = motion_document(motion)
    doc.update(robots)
    co = robots["coordination"]
    doc["collisions"] = int(doc["collisions"] or 0) + len(co["collision_events"])
    doc["min_clearance_m"] = min(doc["min_clearance_m"], co["min_cable_clearance_m"], co["min_end_clearance_m"])
    if doc["success"] and (co["collision_events"] or not co["feasible"]):
        doc["success"] = False
        code = ErrorCode.COLLISION if co["collision_events"] else ErrorCode.TENSION_INFEASIBLE
        doc["error"] = {"code": int(code), "name": code.name,
                        "message": f"robots: {len(co['collision_events'])} cable/end collision event(s), "
                                   f"{co['infeasible_samples']} infeasible sample(s) {co['reasons']}"}
