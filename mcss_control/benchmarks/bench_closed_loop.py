"""Physical tensions of the online coordination in closed loop with the emulator, without ROS.

    python mcss_control/benchmarks/bench_closed_loop.py [--level-weight W ...] [--speed V]
        [--profile constant|trapezoid] [--legs paper|goals] [--target T ...]

FakeRig (servo lag ω_n 4 rad/s as in mcss.yaml, speed and acceleration limits) + OnlineCoordinator +
CommandInterpolator: straight-line object setpoints at 10 Hz along the paper's path and back twice
((0, 2, 1) → (0, −2, 3) → (0.5, −1, 3) → (0, −2, 3) → (0.5, −1, 3)), joint commands at 50 Hz with the
drivers' 0.5 rad/s speed cap, physics at 100 Hz. Prints, per leg and per level_weight value, the range
of the emulated (physical, equilibrium) tensions in motion, the tensions at the leg's end and the
largest joint step of a setpoint. It is how the tension creep without the level term (40 -> 59 N) and
the level term's effect were measured (see the OnlineCoordinator docstring).

``--profile trapezoid`` times each leg as the local planner does (v_nom = --speed, a_max 0.5 m/s²)
instead of a constant speed from rest; ``--legs goals`` runs (0, 2, 1) → (0, −2, 3) → (0.5, −1, 3) →
(0, −2.5, 3) → (−0.5, −1, 3) instead; ``--target`` replaces the rig's tension_target_n (one run per
value). ``--profile trapezoid --legs goals --target 40 45 50 60`` compares levels (see README).
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from mcss_control.coordination.interpolation import CommandInterpolator
from mcss_control.coordination.online import OnlineCoordinator, OnlineParams
from mcss_core.config import load_scenario
from mcss_core.statics import DEFAULT_LEVEL_WEIGHT
from mcss_drivers.fake import FakeRig, FakeRigOptions
from mcss_drivers.protocol import JointCommand

LEGS = {"paper": [(0.0, 2.0, 1.0), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0)],
        "goals": [(0.0, 2.0, 1.0), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0), (0.0, -2.5, 3.0), (-0.5, -1.0, 3.0)]}
DRIVER_CAP_RADPS = 0.5
A_MAX_MPS2 = 0.5  # the local planner's a_max (mcss.yaml)


def leg_points(a, b, speed_mps: float, profile: str, dt_s: float):
    """The setpoints of one leg: constant speed from the first sample, or the trapezoid (a_max, then
    v_nom, braking to the end), then 2 s at the end point."""
    L = float(np.linalg.norm(b - a))
    if profile == "constant":
        n = int(np.ceil(L / (speed_mps * dt_s)))
        pts = [a + (b - a) * i / n for i in range(1, n + 1)]
    else:
        s, v, pts = 0.0, 0.0, []
        while s < L - 1e-9:
            v = min(speed_mps, v + A_MAX_MPS2 * dt_s, np.sqrt(max(0.0, 2.0 * A_MAX_MPS2 * (L - s))))
            v = max(v, 0.02)  # creep the last millimetres in
            s = min(L, s + v * dt_s)
            pts.append(a + (b - a) * s / L)
    return pts + [b] * 20


def run(level_weight: float, speed_mps: float, dt_s: float = 0.1, profile: str = "constant", legs: str = "paper",
        target_n=None) -> None:
    sc = load_scenario("scenario1")
    if target_n is not None:
        sc = dataclasses.replace(sc, rig=dataclasses.replace(sc.rig, tension_target_n=float(target_n)))
    rig = FakeRig.from_scenario(sc, np.random.default_rng(0),
                                options=FakeRigOptions(servo_natural_frequency_radps=4.0))
    oc = OnlineCoordinator(sc.rig, OnlineParams(level_weight=level_weight))
    oc.seed_from_joints(rig.state.joints_rad)
    label = f"level_weight {level_weight}, target {sc.rig.tension_target_n:g} N, {profile}"
    print(f"{label}: start, tensions {np.round(rig.state.tensions_n, 1).tolist()} N")
    interp = CommandInterpolator()
    t, steps = 0.0, []
    all_lo, all_hi = np.inf, -np.inf
    for a, b in zip(LEGS[legs][:-1], LEGS[legs][1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        lo, hi = np.inf, -np.inf
        for point in leg_points(a, b, speed_mps, profile, dt_s):
            q_prev = oc.joints_rad.copy()
            sol = oc.solve(point, (0.0, 0.0, 0.0), dt_s)
            if not sol.feasible:
                print(f"{label}: infeasible setpoint: {sol.reason}")
                return
            steps.append(float(np.abs(sol.joints_rad - q_prev).max()))
            speeds = np.minimum(sol.max_speeds_radps, DRIVER_CAP_RADPS)
            interp.start(q_prev, sol.joints_rad, t, dt_s)
            for _ in range(5):  # 50 Hz commands, 100 Hz physics
                q_cmd = interp.target(t)
                if q_cmd is not None:
                    for k, card in enumerate(rig.motion_cards):
                        card.apply_command(JointCommand(tuple(q_cmd[k]), tuple(speeds[k])))
                for _ in range(2):
                    rig.step(0.01)
                    st = rig.state
                    if st.physics_ok:
                        lo, hi = min(lo, float(np.min(st.tensions_n))), max(hi, float(np.max(st.tensions_n)))
                    else:
                        lo = -np.inf  # no equilibrium: a cable went slack
                t += 2.0 * 0.01
        rest = np.round(rig.state.tensions_n, 1).tolist()
        all_lo, all_hi = min(all_lo, lo), max(all_hi, hi)
        print(f"{label}: {np.round(a, 1).tolist()} -> {np.round(b, 1).tolist()}: physical "
              f"tensions {lo:.1f}..{hi:.1f} N, at the end {rest} N")
    print(f"{label}: all legs {all_lo:.1f}..{all_hi:.1f} N; largest joint step of a setpoint {max(steps):.3f} rad")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level-weight", type=float, nargs="+", default=[0.0, DEFAULT_LEVEL_WEIGHT],
                    help="w_T of the tension level term (0 = off)")
    ap.add_argument("--speed", type=float, default=0.3, help="object speed along the legs, m/s")
    ap.add_argument("--profile", choices=("constant", "trapezoid"), default="constant")
    ap.add_argument("--legs", choices=sorted(LEGS), default="paper")
    ap.add_argument("--target", type=float, nargs="+", default=[None], help="tension_target_n override(s), N")
    args = ap.parse_args()
    for w in args.level_weight:
        for target in args.target:
            run(w, args.speed, profile=args.profile, legs=args.legs, target_n=target)


if __name__ == "__main__":
    main()
