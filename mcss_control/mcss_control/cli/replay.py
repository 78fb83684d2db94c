"""`mcss replay RESULT.json`: a plan result run open loop through the MuJoCo plant (issue 16). The work is
:mod:`mcss_control.replay`'s; this is its command line."""
from __future__ import annotations

import argparse
import json
import sys

EXIT_OK, EXIT_ERROR = 0, 2


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="run a plan result open loop through the MuJoCo plant",
                       description="Run the robots part of a `mcss plan` result (mcss.plan_result/1) open loop "
                                   "through the MuJoCo plant: by default the arms get the commands of the "
                                   "command path (setpoints every dt_s, a C2 spline through them with the servo's "
                                   "feed-forward at 50 Hz, the drivers' cap) through the plant's servos; with --ideal-ends the "
                                   "ends follow the plan exactly. Prints, time-aligned with the plan: the "
                                   "fitting degree R² per axis, centre error and lag, tilt, residual swing, "
                                   "tension error and slack time (definitions: mcss_control.replay). "
                                   "Exit 0: replayed; 2: bad input.")
    p.add_argument("result", metavar="RESULT.json", help="a plan result written by `mcss plan` (with robots)")
    p.add_argument("--ideal-ends", action="store_true",
                   help="move the arms exactly along the plan (C2 spline of its joints, 1 ms steps) instead of "
                        "through the servos")
    p.add_argument("--json", action="store_true", help="print one JSON line with every figure instead of text")
    p.add_argument("--plot", metavar="OUT.png", help="also draw planned vs achieved path, tensions and tilt")
    p.add_argument("--rig", help="shipped rig name or rig file (default: the rig the result names)")
    p.add_argument("--command-law", choices=("spline", "linear"), default="spline",
                   help="the coordinator's commands between setpoints: spline (default: C2 spline through the "
                        "setpoints with the servo's feed-forward, issue 17) or linear (straight lines toward each "
                        "new setpoint, the earlier law)")
    p.add_argument("--plant-servo-scale", type=float, default=1.0,
                   help="the plant's servo natural frequency as a multiple of the rig file's (the model the "
                        "feed-forward compensates): 0.9 or 1.1 replay a servo 10 %% off the model (default 1)")
    p.add_argument("--hold-s", type=float, default=None,
                   help="s the last command is held after the plan's end (the residual swing's window; default 5)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mcss_core.config import load_rig
    from mcss_control import replay as rp

    motion = rp.load_plan_result(args.result)
    try:
        rig = load_rig(args.rig or motion.rig_name)
    except ValueError as exc:
        raise ValueError(f"--rig: {exc}" if args.rig else f"{motion.source}: rig {motion.rig_name!r}: {exc} "
                         f"(give the rig file with --rig)") from None
    hold = rp.HOLD_S if args.hold_s is None else args.hold_s
    if not hold > 0.0:
        raise ValueError(f"--hold-s: must be > 0, got {args.hold_s!r}")
    rp.check_rig(motion, rig)
    mode = "ideal-ends" if args.ideal_ends else "servo"
    scale = float(args.plant_servo_scale)
    if not 0.1 <= scale <= 10.0:
        raise ValueError(f"--plant-servo-scale: expected a factor in [0.1, 10], got {scale!r}")
    path = rp.CommandPath.for_rig(rig, command_law=args.command_law, plant_servo_scale=scale)
    try:
        trace = rp.replay(motion, rig, mode, hold_s=hold, path=path)
    except RuntimeError as exc:  # the plant (mujoco missing, a diverged simulation): one line, no traceback
        print(f"mcss replay: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    figures = rp.replay_figures(motion, rig, trace)
    if args.plot:
        try:
            out = rp.plot_replay(motion, trace, figures, args.plot)
        except OSError as exc:
            raise ValueError(f"--plot: cannot write {args.plot}: {exc.strerror or exc}") from None
        print(f"mcss replay: plot written to {out}", file=sys.stderr)
    if args.json:
        print(json.dumps(figures.to_dict(), allow_nan=False))
    else:
        print("\n".join(figures.describe()))
    return EXIT_OK
