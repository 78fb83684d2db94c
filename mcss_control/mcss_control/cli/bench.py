"""`mcss bench ...`: reproduce the paper's tables and figures (markdown + PNG under docs/)."""
from __future__ import annotations

import argparse
from pathlib import Path


TABLE4_ALGORITHMS = ("pso", "dbo", "idbo", "sdbo", "sdbo-idwa", "dqn")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="reproduce the paper's tables (docs/*.md and PNG figures)")
    b = p.add_subparsers(dest="bench", metavar="BENCH")
    b.required = True
    for name, help_ in (("table2", "Table 2: environment size against runtime"),
                        ("table4", "Table 4: six scenarios, every algorithm"),
                        ("ablation", "SDBO with each improvement removed"),
                        ("ompl", "OMPL RRT*, Informed RRT*, BIT* beside SDBO"),
                        ("speed", "Fig. 13: moving-obstacle speed against runtime and success"),
                        ("obstacles", "Fig. 19: 3-12 static obstacles"),
                        ("robots", "Fig. 20: 2-5 robots"),
                        ("dwa", "DWA against SDBO-IDWA on the moving-obstacle scenes"),
                        ("table3", "Table 3: force-position coordination per algorithm, lab tensions")):
        q = b.add_parser(name, help=help_)
        q.add_argument("--runs", type=int, default=100, help="runs per cell (default 100, as the paper)")
        q.add_argument("--jobs", type=int, default=1, help="worker processes (default 1: cleanest timings)")
        q.add_argument("--out", default="docs", help="output folder (default docs/)")
        if name == "table3":
            q.add_argument("--scenario", default="scenario1", help="scenario (default scenario1, as the paper)")
            q.add_argument("--quasi-static", action="store_true",
                           help="coordinate the executed trajectory as the paper does (100 samples, no motion law)")
        if name == "table4":
            q.add_argument("--static", action="store_true",
                           help="global planners only (PSO, DBO, IDBO, SDBO), no SDBO-IDWA or DQN")
            q.add_argument("--algorithms", default=None,
                           help=f"comma-separated subset of {','.join(TABLE4_ALGORITHMS)} (default: all)")
    from mcss_control.cli import bench_goals, bench_graph_cpu, bench_motion

    bench_graph_cpu.register(b)
    bench_goals.register(b)
    bench_motion.register(b)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mcss_control.cli import bench_goals, bench_graph_cpu, bench_motion
    from mcss_planning.bench import tables

    if args.bench == "motion":
        return bench_motion.run(args)
    if args.bench == "graph-cpu":
        return bench_graph_cpu.run(args)
    if args.bench == "goals":
        return bench_goals.run(args)
    if args.runs < 1 or args.jobs < 1:
        raise ValueError("--runs and --jobs: expected positive integers")
    out = Path(args.out)
    if args.bench == "table4":
        if args.static and args.algorithms:
            raise ValueError("--static and --algorithms: give one of them")
        if args.algorithms:
            algs = tuple(a.strip() for a in args.algorithms.split(",") if a.strip())
            bad = [a for a in algs if a not in TABLE4_ALGORITHMS]
            if bad or not algs:
                raise ValueError(f"--algorithms: {','.join(bad) or 'nothing'} not in {','.join(TABLE4_ALGORITHMS)}")
        else:
            algs = tables.GLOBAL if args.static else TABLE4_ALGORITHMS
        cmd = "mcss bench table4" + (" --static" if args.static else "") + \
            (f" --algorithms {','.join(algs)}" if args.algorithms else "")
        tables.table4(args.runs, args.jobs, out, algorithms=algs,
                      name="table4_static" if args.static else "table4", cmd=cmd)
    elif args.bench == "table2":
        tables.table2(args.runs, args.jobs, out, algorithms=("pso", "dbo", "sdbo", "sdbo-idwa"))
    elif args.bench == "ablation":
        tables.ablation(args.runs, args.jobs, out)
    elif args.bench == "table3":
        from mcss_control.cli.bench_table3 import table3

        table3(args.runs, out, scenario=args.scenario, quasi_static=args.quasi_static)
    elif args.bench == "ompl":
        tables.ompl(args.runs, args.jobs, out)
    else:
        from mcss_planning.bench import dynamic

        getattr(dynamic, args.bench)(args.runs, args.jobs, out)
    return 0
