"""`mcss train-dqn`: train the DQN baseline (spec §9.1) and write its weights, sidecar JSON and
learning curve. The committed weights were made by this command; the sidecar records how."""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import sys
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from mcss_planning.dqn import DEFAULT_WEIGHTS

    p = sub.add_parser("train-dqn", help="train the DQN baseline on generated scenarios (spec §9.1)",
                       description="Train the Double-DQN navigator of spec §9.1 on §10.7 layouts whose seeds are "
                                   "disjoint from the test scenarios', and write the weights (.pt), a sidecar "
                                   "JSON (command, seed, steps, training time, torch version) and a learning-curve "
                                   "PNG. The defaults are the spec's schedule (1.5e6 steps).")
    p.add_argument("--steps", type=int, default=1_500_000, help="environment steps (default 1500000, the spec's)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    p.add_argument("--envs", type=int, default=8, help="parallel episodes (default 8)")
    p.add_argument("--train-every", type=int, default=8,
                   help="environment steps per gradient step (default 8: one per vector step of 8 episodes)")
    p.add_argument("--learning-starts", type=int, default=10_000, help="steps before the first update (default 10000)")
    p.add_argument("--eps-decay-steps", type=int, default=300_000, help="ε 1.0 -> 0.05 over this many steps (spec 3e5)")
    p.add_argument("--layouts", type=int, default=64,
                   help="training layouts (each gives its 6-, 9- and 12-obstacle scenario; default 64)")
    p.add_argument("--validation-layouts", type=int, default=4, help="validation layouts (default 4)")
    p.add_argument("--eval-every", type=int, default=50_000, help="greedy validation every N steps (default 50000)")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    p.add_argument("--time-limit-min", type=float, default=None,
                   help="stop the training after this many minutes (the sidecar then records the steps "
                        "reached and the --steps command that repeats exactly this training)")
    p.add_argument("--output", "-o", default=str(DEFAULT_WEIGHTS),
                   help=f"weights file (default: the shipped {DEFAULT_WEIGHTS.name}); the sidecar JSON and "
                        "the learning curve PNG go beside it")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def canonical_command(args: argparse.Namespace, steps: int) -> str:
    """The command with every training option spelled out, for ``steps`` steps (what the sidecar records)."""
    from mcss_planning.dqn import DEFAULT_WEIGHTS

    cmd = (f"mcss train-dqn --steps {steps} --seed {args.seed} --envs {args.envs} --train-every "
           f"{args.train_every} --learning-starts {args.learning_starts} --eps-decay-steps {args.eps_decay_steps} "
           f"--layouts {args.layouts} --validation-layouts {args.validation_layouts} --eval-every {args.eval_every} "
           f"--threads {args.threads}")
    out = Path(args.output)
    if out.resolve() != DEFAULT_WEIGHTS.resolve():
        cmd += f" --output {shlex.quote(str(out))}"
    return cmd


def run(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from mcss_planning.dqn.features import DqnEnvParams
    from mcss_planning.dqn.network import save_weights
    from mcss_planning.dqn.scenarios import TRAIN_SEED_BASE, VALIDATION_SEED_BASE, training_scenarios, validation_scenarios
    from mcss_planning.dqn.trainer import DqnConfig, ProgressBar, learning_curve_png, train

    for name in ("steps", "envs", "train_every", "layouts", "validation_layouts", "eval_every", "threads"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')}: expected a positive integer, got {getattr(args, name)}")
    if args.seed < 0 or args.learning_starts < 0:
        raise ValueError("--seed, --learning-starts: expected non-negative integers")
    out = Path(args.output)
    if out.suffix != ".pt":
        raise ValueError(f"--output: expected a .pt file, got {out}")
    if args.time_limit_min is not None and not args.time_limit_min > 0:
        raise ValueError(f"--time-limit-min: expected a positive number, got {args.time_limit_min}")
    config = DqnConfig(total_steps=args.steps, seed=args.seed, n_envs=args.envs, train_every=args.train_every,
                       learning_starts=args.learning_starts, eps_decay_steps=args.eps_decay_steps,
                       eval_every=args.eval_every, threads=args.threads)
    params = DqnEnvParams()

    def say(message: str) -> None:
        if not args.no_progress:
            print(f"mcss train-dqn: {message}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    train_sc = training_scenarios(args.layouts)
    val_sc = validation_scenarios(args.validation_layouts)
    gen_s = time.perf_counter() - t0
    say(f"{len(train_sc)} training and {len(val_sc)} validation scenarios generated in {gen_s:.0f} s")
    bar = ProgressBar(args.steps, enabled=not args.no_progress)

    def log(message: str) -> None:
        if bar.tty and not args.no_progress:
            sys.stderr.write("\n")
        say(message)

    res = train(train_sc, config, params, validation=val_sc, progress=bar, log=log,
                time_limit_s=None if args.time_limit_min is None else 60.0 * args.time_limit_min)
    command = canonical_command(args, res.steps)
    final_val = res.evaluations[-1] if res.evaluations else None
    meta = {
        "command": command,
        "command_run": canonical_command(args, args.steps) + (
            f" --time-limit-min {args.time_limit_min:g}" if args.time_limit_min is not None else ""),
        "seed": args.seed,
        "steps": res.steps,
        "steps_requested": args.steps,
        "stopped_by_time_limit": res.steps < args.steps,
        "gradient_updates": res.updates,
        "training_time_s": round(res.seconds, 1),
        "scenario_generation_time_s": round(gen_s, 1),
        "torch_version": torch.__version__,
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "machine": f"{os.cpu_count()} cores, torch threads {args.threads}",
        "trained_at_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "rig": train_sc[0].rig.name,
        "training_layout_seeds": [TRAIN_SEED_BASE, TRAIN_SEED_BASE + args.layouts - 1],
        "validation_layout_seeds": [VALIDATION_SEED_BASE, VALIDATION_SEED_BASE + args.validation_layouts - 1],
        "training_scenarios": len(train_sc),
        "kept": "best greedy validation success rate (then mean return) over the evaluations",
        "kept_validation": res.best,
        "final_validation": {k: v for k, v in final_val.items() if k != "outcomes"} if final_val else None,
        "evaluations": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in e.items() if k != "outcomes"}
                        for e in res.evaluations],
        "episodes": len(res.episodes),
        "config": config.to_dict(),
        "env_params": params.to_dict(),
    }
    wpath, spath = save_weights(res.net, out, meta)
    curve = out.with_name(out.stem + "_learning_curve.png")
    learning_curve_png(res, curve, f"{command} ({res.seconds / 60:.0f} min of training)")
    kept = res.best or {}
    print(f"mcss train-dqn: {res.steps} steps, {res.updates} updates, {res.seconds:.0f} s "
          f"({res.steps / max(res.seconds, 1e-9):.0f} steps/s); kept the weights of step {kept.get('step')} "
          f"(validation success {kept.get('success_rate', float('nan')) * 100:.0f} %); wrote {wpath}, {spath}, {curve}",
          file=sys.stderr)
    return 0
