"""The joint-step guard of the online coordination (:mod:`.online`), per setpoint.

A solution whose joints move more than ``max_joint_step_rad`` (default 0.35 rad) in one
setpoint of 0.1 s (scaled with the setpoints' Δt when it is longer) is solved again with the
continuity weight 100× heavier, and refused ('discontinuous', UNREACHABLE) if that still jumps: the
arms would have to jump, and the payload would swing. The guard is for branch flips and wrap-arounds
(1 to 6.3 rad); the least-variance placement itself moves single joints by up to a quarter radian
in one setpoint where the formation turns (refused steps seen on the graph with tighter guards:
0.117, 0.147, 0.191 and 0.248 rad, each ending a goal that was otherwise fine). Such a step is
executed over the setpoint's Δt at the drivers' capped speed, so the arm lags it; that the
placement is this uneven along a path is a known weakness, not fixed. Pure.
"""
from __future__ import annotations

import numpy as np

__all__ = ["REFERENCE_PERIOD_S", "step_limit_rad", "jumps", "retry_continuity_weight", "refusal_reason"]

#: the setpoint period (s) that ``max_joint_step_rad`` is given for: IDWA's 0.1 s of reference
REFERENCE_PERIOD_S = 0.1


def step_limit_rad(max_joint_step_rad: float, dt_s: float) -> float:
    """The largest joint step (rad) allowed in one setpoint of ``dt_s``: ``max_joint_step_rad`` per 0.1 s
    of reference, scaled with Δt when it is longer."""
    return max_joint_step_rad * max(1.0, float(dt_s) / REFERENCE_PERIOD_S)


def jumps(joint_steps_rad: np.ndarray, limit_rad: float) -> bool:
    """True when some joint step |Δφ| (n, 3) exceeds the limit."""
    return float(joint_steps_rad.max()) > limit_rad


def retry_continuity_weight(continuity_weight: float) -> float:
    """The continuity weight of the second placement after a jump: 100× heavier, at least 1."""
    return max(100.0 * continuity_weight, 1.0)


def refusal_reason(position_m: np.ndarray, joint_steps_rad: np.ndarray, limit_rad: float) -> str:
    """The 'discontinuous' reason naming the largest step of the first placement."""
    dq = joint_steps_rad
    k, j = np.unravel_index(int(np.argmax(dq)), dq.shape)
    return (f"discontinuous: the placement at {np.round(position_m, 3).tolist()} moves joint {j + 1} of robot "
            f"{k + 1} by {dq[k, j]:.3f} rad in one setpoint (limit {limit_rad:.3f} rad)")
