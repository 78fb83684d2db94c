"""Physical tensions of the online coordination in closed loop with the emulator, without ROS.

    python mcss_control/benchmarks/bench_closed_loop.py [--level-weight W ...] [--speed V]

FakeRig (servo lag ω_n 4 rad/s as in mcss.yaml, speed and acceleration limits) + OnlineCoordinator +
CommandInterpolator: straight-line object setpoints at 10 Hz along the paper's path and back twice
((0, 2, 1) → (0, −2, 3) → (0.5, −1, 3) → (0, −2, 3) → (0.5, −1, 3)), joint commands at 50 Hz with the
drivers' 0.5 rad/s speed cap, physics at 100 Hz. Prints, per leg and per level_weight value, the range
of the emulated (physical, equilibrium) tensions in motion, the tensions at the leg's end and the
largest joint step of a setpoint. It is how the tension creep without the level term (45 -> 69 N) and
the level term's effect were measured (see the OnlineCoordinator docstring).
"""
from __future__ import annotations

import argparse

import numpy as np

from mcss_control.coordination.interpolation import CommandInterpolator
from mcss_control.coordination.online import OnlineCoordinator, OnlineParams
from mcss_core.config import load_scenario
from mcss_core.statics import DEFAULT_LEVEL_WEIGHT
from mcss_drivers.fake import FakeRig, FakeRigOptions
from mcss_drivers.protocol import JointCommand

LEGS = [(0.0, 2.0, 1.0), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0)]
DRIVER_CAP_RADPS = 0.5


def run(level_weight: float, speed_mps: float, dt_s: float = 0.1) -> None:
    sc = load_scenario("scenario1")
    rig = FakeRig.from_scenario(sc, np.random.default_rng(0),
                                options=FakeRigOptions(servo_natural_frequency_radps=4.0))
    oc = OnlineCoordinator(sc.rig, OnlineParams(level_weight=level_weight))
    oc.seed_from_joints(rig.state.joints_rad)
    label = f"level_weight {level_weight}"
    print(f"{label}: start, tensions {np.round(rig.state.tensions_n, 1).tolist()} N")
    interp = CommandInterpolator()
    t, steps = 0.0, []
    for a, b in zip(LEGS[:-1], LEGS[1:]):
        a, b = np.asarray(a), np.asarray(b)
        n = int(np.ceil(np.linalg.norm(b - a) / (speed_mps * dt_s)))
        lo, hi = np.inf, -np.inf
        for i in range(1, n + 21):  # the leg, then 2 s at the end point
            q_prev = oc.joints_rad.copy()
            sol = oc.solve(a + (b - a) * min(i, n) / n, (0.0, 0.0, 0.0), dt_s)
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
        print(f"{label}: {np.round(a, 1).tolist()} -> {np.round(b, 1).tolist()}: physical "
              f"tensions {lo:.1f}..{hi:.1f} N, at the end {rest} N")
    print(f"{label}: largest joint step of a setpoint {max(steps):.3f} rad")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level-weight", type=float, nargs="+", default=[0.0, DEFAULT_LEVEL_WEIGHT],
                    help="w_T of the tension level term (0 = off)")
    ap.add_argument("--speed", type=float, default=0.3, help="object speed along the legs, m/s")
    args = ap.parse_args()
    for w in args.level_weight:
        run(w, args.speed)


if __name__ == "__main__":
    main()
