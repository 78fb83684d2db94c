"""Robot ends, joints and tensions holding the payload at one position (spec §2.5, §2.2, §2.4): the
coordinator node's configuration service and the mission's goal check. Never raises. Pure."""
from __future__ import annotations

import numpy as np

from mcss_core import collision as col
from mcss_core import kinematics as kin
from mcss_core import statics as st
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.errors import ErrorCode
from mcss_core.geometry import ObstacleSet

from .params import check_rig_lumped
from .results import ConfigurationResult

__all__ = ["solve_configuration"]

_UNREACHABLE_REASONS = ("unreachable", "reach", "joint_limits", "separation")
_TENSION_REASONS = ("singular", "out_of_plane", "negative", "slack", "over_limit")


def _nan_config(n: int):
    return np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.full(n, np.nan)


def solve_configuration(rig: RigConfig, object_position, object_acceleration=(0.0, 0.0, 0.0), *,
                        obstacles=None) -> ConfigurationResult:
    """Robot ends, joints and tensions holding the payload at one position (spec §2.5, §2.2, §2.4).

    §2.5 least tension variance placement (w_c = 0) with the load m(v̇ − g), joints by IK (spec default
    branch front/elbow-up when valid), tensions recomputed from equilibrium (never clamped).
    ``obstacles``: optional Shapes or an ObstacleSet; a cable, robot end or the payload in collision (exact
    Eq. 7 with the safety margin) makes the result infeasible with ErrorCode.COLLISION.

    Never raises: bad input (NaN, wrong shape, bad obstacles) → INVALID_GOAL; no end placement within
    reach/joint limits/separation → UNREACHABLE; tensions outside [T_min, T_max] or singular →
    TENSION_INFEASIBLE; solver not converged → UNKNOWN.
    """
    n = rig.n_robots if isinstance(rig, RigConfig) else 0
    ends, joints, tens = _nan_config(n)
    try:
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected a RigConfig, got {type(rig).__name__}")
        H = val.vector3(object_position, "object_position")
        acc = val.vector3(object_acceleration, "object_acceleration")
        obs = None
        if obstacles is not None:
            obs = obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet.from_shapes(obstacles)
            if obs.is_batched:
                raise ValueError("obstacles: expected an unbatched obstacle set")
        check_rig_lumped(rig)
    except (ValueError, TypeError) as exc:
        return ConfigurationResult(ends, joints, tens, False, ErrorCode.INVALID_GOAL, str(exc))
    try:
        # necessary conditions of U T = f with T_min ≤ T ≤ T_max and cables pulling upward (β > 0, §2.5):
        # f_z = Σ T_k u_kz > 0 and ‖f‖ ≤ Σ T_k ≤ n T_max
        f = st.load_vector(rig.object.mass_kg, acc, rig.gravity_mps2)
        tmax = float(rig.tension_limits_n[1])
        if f[2] <= 0.0:
            return ConfigurationResult(ends, joints, tens, False, ErrorCode.TENSION_INFEASIBLE,
                                       f"load m(a − g) = {np.round(f, 6).tolist()} N does not point upward: "
                                       f"cables cannot hold the payload")
        if np.linalg.norm(f) > n * tmax:
            return ConfigurationResult(ends, joints, tens, False, ErrorCode.TENSION_INFEASIBLE,
                                       f"load ‖m(a − g)‖ = {np.linalg.norm(f):.3f} N exceeds n·T_max = "
                                       f"{n * tmax:.3f} N")
        prob = st.anchor_problem_from_rig(rig)
        pl = st.place_anchors_problem(prob, H, acc)
        reason = str(pl.reason)
        P = np.asarray(pl.ends_m, dtype=float)
        if np.all(np.isfinite(P)):
            ends = P
            ik = kin.inverse_kinematics_rig(rig, P)
            choice = kin.choose_branches(
                kin.IKResult(ik.joints_rad[None], ik.valid[None], ik.in_shell[None], ik.on_axis[None]),
                rig.joint_limits_rad)
            joints = choice.joints_rad[0]
            A = H + rig.attachment_offsets_m[0]
            tr = st.tensions(P, A, rig.object.mass_kg, rig.tension_limits_n, acc, rig.gravity_mps2)
            tens = np.asarray(tr.tensions_n, dtype=float)
        if not bool(pl.feasible):
            if reason in _UNREACHABLE_REASONS:
                code = ErrorCode.UNREACHABLE
            elif reason in _TENSION_REASONS:
                code = ErrorCode.TENSION_INFEASIBLE
            else:
                code = ErrorCode.UNKNOWN
            return ConfigurationResult(ends, joints, tens, False, code,
                                       f"no robot-end placement at {H.tolist()}: {reason}")
        if not (np.all(choice.ok) and bool(tr.feasible)):  # the placement's own final check failed here
            why = "no IK branch within the joint limits" if not np.all(choice.ok) else f"tensions: {tr.reason}"
            code = ErrorCode.UNREACHABLE if not np.all(choice.ok) else ErrorCode.TENSION_INFEASIBLE
            return ConfigurationResult(ends, joints, tens, False, code, why)
        if obs is not None and obs.n_obstacles:
            geo = col.SystemGeometry.from_rig(rig)
            clr = col.system_clearances(H[None], P[None], np.broadcast_to(A, (1, n, 3)), obs, geo, "exact")
            if bool(clr.collides[0]):
                parts = []
                if clr.object_clearance_m[0] < 0:
                    parts.append(f"payload (clearance {clr.object_clearance_m[0]:.3f} m)")
                for k in np.nonzero(clr.cable_clearance_m[0] < 0)[0]:
                    parts.append(f"cable {k} (clearance {clr.cable_clearance_m[0, k]:.3f} m)")
                for k in np.nonzero(clr.end_clearance_m[0] < 0)[0]:
                    parts.append(f"robot end {k} (clearance {clr.end_clearance_m[0, k]:.3f} m)")
                return ConfigurationResult(ends, joints, tens, False, ErrorCode.COLLISION,
                                           "collision: " + ", ".join(parts))
        return ConfigurationResult(ends, joints, tens, True, ErrorCode.NONE, "")
    except Exception as exc:  # a service answer, never an exception escaping (spec of the node API)
        return ConfigurationResult(ends, joints, tens, False, ErrorCode.UNKNOWN,
                                   f"internal error: {type(exc).__name__}: {exc}")
