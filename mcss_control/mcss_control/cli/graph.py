"""`mcss bringup | goal | reset | stop | status | echo | record`: run the graph and talk to it (architecture §5).

bringup is pure process management (:mod:`mcss_control.cli.bringup`); goal, echo and record speak ROS and
live in :mod:`mcss_control.cli.ros_tools` (imported only when used).
"""
from __future__ import annotations

import argparse
import os
import secrets
import signal
import sys
import time
from pathlib import Path

from mcss_core.graph import DEFAULT_UDP_BASE_PORT


def register(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("bringup", help="start the whole node graph (fake rig by default) until Ctrl-C",
                       description="Start every node of the MCSS graph as its own process, with the params file "
                                   "config/mcss.yaml of mcss_control, and stop them all on Ctrl-C or SIGTERM.")
    b.add_argument("--scenario", default=None, help="shipped scenario name or path (default: the params file's, "
                                                     "scenario1 = the paper's reference scenario)")
    b.add_argument("--rig", default=None, help="shipped rig name or path (default: the scenario's rig, paper_sim)")
    fake = b.add_mutually_exclusive_group()
    fake.add_argument("--fake", dest="fake", action="store_true", default=True,
                      help="also start the fake rig (hardware emulator on loopback UDP); the default")
    fake.add_argument("--real", dest="fake", action="store_false",
                      help="no fake rig: the drivers talk to real devices at device_host")
    b.add_argument("--params-file", type=Path, default=None, help="params file (default: mcss_control's mcss.yaml)")
    b.add_argument("--namespace", default="mcss")
    b.add_argument("--udp-base-port", type=int, default=None,
                   help=f"UDP port plan base (default: the params file's, {DEFAULT_UDP_BASE_PORT})")
    b.add_argument("--log-dir", type=Path, default=None, help="one log file per process (default .ros/mcss/<time>)")
    b.add_argument("--record", type=Path, default=None, help="also record every topic to this MCAP file")
    b.add_argument("--plant", choices=("mujoco", "quasi-static"), default=None,
                   help="fake rig only: the physics behind the emulated devices (default: the params file's, "
                        "mujoco: rigid-body dynamics; quasi-static: statics, for fast tests)")
    b.add_argument("--truth-log", type=Path, default=None,
                   help="fake rig only: JSON-lines ground truth of the emulated rig (10 Hz)")
    b.add_argument("--param", "-p", action="append", default=[], metavar="NAME:=VALUE",
                   help="override a parameter of every node (repeatable)")
    b.add_argument("--exit-on-failure", action="store_true", help="stop everything when one process dies")
    b.add_argument("--separate-drivers", action="store_true",
                   help="one process per driver node (default: all driver nodes in one process, `drivers`)")
    b.set_defaults(handler=run_bringup)

    g = sub.add_parser("goal", help="send a MoveObject goal and print feedback and the result",
                       description="Send a move_object goal (object centre X Y Z in the world frame, m). "
                                   "Exit 0: reached; 1: the mission failed (error code printed); 2: bad input or "
                                   "no mission server.")
    g.add_argument("x", type=float)
    g.add_argument("y", type=float)
    g.add_argument("z", type=float)
    g.add_argument("--planner", default="", help="sdbo | dbo | pso | idbo (default: the global planner's)")
    g.add_argument("--namespace", default="mcss")
    g.add_argument("--timeout", type=float, default=600.0, help="give up waiting after this many seconds")
    g.add_argument("--cancel-after", type=float, default=None,
                   help="cancel the goal this many seconds after it was accepted (to try the hold)")
    g.add_argument("--json", action="store_true", help="print the result as one JSON line")
    g.set_defaults(handler=lambda a: _ros_tool("goal", a))

    for service, help_ in (("reset", "clear the supervisor's latched faults (refused while a check still fails)"),
                           ("stop", "hold the object where it is (the supervisor's stop; reset to go on)")):
        t = sub.add_parser(service, help=help_, description=help_ + ". Exit 0: done; 1: refused; 2: no supervisor.")
        t.add_argument("--namespace", default="mcss")
        t.set_defaults(handler=lambda a, s=service: _ros_tool("trigger", argparse.Namespace(**vars(a), service=s)))

    st = sub.add_parser("status", help="one snapshot of the graph: nodes, supervisor state and faults, "
                                       "tensions, object, last goal, the local planner's last decision",
                        description="One snapshot of the running graph. Exit 0: a supervisor answered; 2: none.")
    st.add_argument("--namespace", default="mcss")
    st.add_argument("--wait", type=float, default=2.0, help="seconds to gather the topics (default 2)")
    st.add_argument("--json", action="store_true", help="print the snapshot as one JSON line")
    st.set_defaults(handler=lambda a: _ros_tool("status", a))

    e = sub.add_parser("echo", help="print a topic of the graph (tensions, system_status, ...)")
    e.add_argument("topic", help="tensions | expected_tensions | object_state | object_setpoint | system_status "
                                 "| obstacles | robot_<k>/joint_states | robot_<k>/cable_tension | "
                                 "local_planner/decision")
    e.add_argument("--namespace", default="mcss")
    e.add_argument("--count", "-n", type=int, default=0, help="stop after this many messages (0 = until Ctrl-C)")
    e.add_argument("--timeout", type=float, default=0.0, help="give up after this many seconds (0 = never)")
    e.set_defaults(handler=lambda a: _ros_tool("echo", a))

    r = sub.add_parser("record", help="record every topic of the graph to an MCAP file",
                       description="Record every topic of the graph to an MCAP file (Foxglove, ros2 bag read it).")
    r.add_argument("file", type=Path)
    r.add_argument("--namespace", default="mcss")
    r.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0 = until Ctrl-C)")
    r.set_defaults(handler=lambda a: _ros_tool("record", a))


def _ros_tool(name: str, args: argparse.Namespace) -> int:
    from mcss_control.cli import ros_tools

    return getattr(ros_tools, name)(args)


def run_bringup(args: argparse.Namespace) -> int:
    from mcss_control.cli.bringup import Graph, ProcessSpec, find_params_file, graph_processes
    from mcss_core.config import load_rig, load_scenario
    from mcss_core.graph import effective_params, load_params, node_params, parse_override, write_params

    params_file = (args.params_file or find_params_file()).resolve()
    overrides = dict(parse_override(p) for p in args.param)
    for name, value in (("scenario", args.scenario), ("rig", args.rig), ("udp_base_port", args.udp_base_port),
                        ("plant", args.plant)):
        if value is not None:
            overrides[name] = value
    if args.udp_base_port is not None and not 1024 <= args.udp_base_port <= 65135:
        raise ValueError(f"--udp-base-port: expected 1024..65135, got {args.udp_base_port}")
    params = effective_params(load_params(params_file), overrides)
    defaults = node_params(params, "mcss")
    scenario_name = defaults.get("scenario", "scenario1")
    rig_name = defaults.get("rig", "")
    rig = load_rig(rig_name) if rig_name else load_scenario(scenario_name).rig  # fail early, one readable line
    log_dir = args.log_dir or Path(".ros") / "mcss" / time.strftime("%Y%m%d-%H%M%S")
    effective = write_params(params, Path(log_dir) / "params.yaml")
    specs = graph_processes(effective, rig.n_robots, fake=args.fake, namespace=args.namespace,
                            fake_rig_log=args.truth_log if args.fake else None,
                            shared_drivers=not args.separate_drivers)
    if args.record is not None:
        specs.append(ProcessSpec("record", (sys.executable, "-m", "mcss_control.cli", "record", str(args.record),
                                            "--namespace", args.namespace)))
    key_note = ""
    if args.fake and not os.environ.get("MCSS_MOTION_CARD_KEY") \
            and not node_params(params, "motion_card_driver").get("motion_card_key_file"):
        # the emulated cards check HMACs like real ones; with no key given, this run gets a fresh random
        # one (inherited by the fake rig and the drivers, never written anywhere). --real never does this.
        os.environ["MCSS_MOTION_CARD_KEY"] = secrets.token_hex(32)
        key_note = "; a fresh motion-card key for this run"
    graph = Graph(specs, log_dir)
    stopping = {"flag": False}

    def on_signal(signum, _frame):
        stopping["flag"] = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rc = 0
    try:
        print(f"mcss bringup: starting {len(specs)} processes (scenario {scenario_name}, rig {rig.name}, "
              f"{'fake rig' if args.fake else 'real devices'}{key_note}); logs in {log_dir}", flush=True)
        try:
            graph.start()
        except RuntimeError as exc:
            print(f"mcss bringup: error: {exc}", file=sys.stderr, flush=True)
            rc = 2
            return rc
        print(f"mcss bringup: all {len(specs)} processes ready; Ctrl-C stops them", flush=True)
        while not stopping["flag"]:
            for dead in graph.check():
                print(f"mcss bringup: process died: {dead}", file=sys.stderr, flush=True)
                if args.exit_on_failure:
                    stopping["flag"] = True
                    rc = 1
            time.sleep(0.2)
    finally:
        codes = graph.stop()
        for s, h in old.items():
            signal.signal(s, h)
        bad = {k: v for k, v in codes.items() if v not in (0, -2, 130, None) and v is not None}
        print(f"mcss bringup: stopped {len(codes)} processes" + (f"; non-zero exits: {bad}" if bad else ""),
              flush=True)
    return rc
