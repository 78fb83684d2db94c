"""Robot-end, joint and tension trajectories for a plan result (issue: force–position coordination).

`mcss plan` runs the coordination of spec §8 on the executed object trajectory at its own 0.1 s time
stamps, then re-checks the reported robot configuration with exact geometry: cables (capsules from the
attachment to the robot end) and robot-end spheres against static and moving obstacles. Pure: no ROS.
"""
from __future__ import annotations

import dataclasses
from typing import Dict, List, Optional, Tuple

import numpy as np

from mcss_core import statics as st
from mcss_core.motion_law import MotionLawParams, ShapedMotion, retime, shape_motion
from mcss_core.world import World

from .coordination import CoordinationParams, CoordinationResult, coordinate


def element_events(t: np.ndarray, clearance: np.ndarray, prefix: str) -> List[Dict]:
    """Contiguous runs of clearance < 0 per robot column -> [{element, t_start_s, t_end_s, max_depth_m}]."""
    out = []
    for k in range(clearance.shape[1]):
        bad = (clearance[:, k] < 0.0).astype(np.int8)
        edges = np.diff(np.concatenate([[0], bad, [0]]))
        for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
            out.append({"element": f"{prefix}[{k + 1}]", "t_start_s": float(t[a]), "t_end_s": float(t[b - 1]),
                        "max_depth_m": float(-clearance[a:b, k].min())})
    return out


def coordinate_plan(scenario, trajectory, algorithm: str, seed: int, iterations: int = 100,
                    population: int = 30, law: Optional[MotionLawParams] = MotionLawParams()
                    ) -> Tuple[CoordinationResult, Optional[ShapedMotion]]:
    """Coordination along the motion the robots execute, optimised with the planner's algorithm: the
    planner's trajectory shaped by the motion law (:func:`mcss_core.motion_law.shape_motion`, centred: it
    passes each point when the planner's does, at the same 0.1 s step; the attachment ahead of the centre,
    the dynamic load), or with ``law`` None the trajectory
    itself at its own samples (the quasi-static model, accelerations by smoothed differences).
    Along a shaped motion whose joints would ask more than :data:`JOINT_RATE_USE` of the joint speed
    cap or of the servo's acceleration limit (:func:`joint_demand`), the planner's trajectory is run
    slower there (:func:`mcss_core.motion_law.retime`, the same path) and shaped and coordinated again,
    up to :data:`RETIME_PASSES` times; samples still beyond the caps themselves are then infeasible
    ('joint_rate'). Returns the coordination and the shaped motion (None without a law)."""
    # along a shaped motion the formation's continuity is 100x the spec's w_c: the least-variance family
    # is flat, and with w_c = 0.1 a formation slid round a nearly resting payload (a robot end 3 m in 2 s
    # on gen_a_seed2, 1.8x the joint rates the cards allow), a reconfiguration per sample that no slower
    # time law removes. gen_a_seed2's nominal, joint demand / tensions: w_c 0.1: 1.81 / 39-46 N, 1: 0.81
    # / 39-46 N, 10: 0.81 / 34-48 N, 100: 0.50 / 16-78 N (`mcss bench motion`, 29 scenarios: w_c 1 met
    # issue 17's figures on 23, w_c 10 with the rotated starts on 25: not a clean comparison of w_c);
    # and the optimised offsets start and stop at rest (the payload hangs still there) and keep the
    # placement's reach margin (a stretched elbow turns a smooth end motion into a joint kink)
    params = CoordinationParams(n_samples=None) if law is None else \
        CoordinationParams(n_samples=None, continuity_weight=MOTION_CONTINUITY_WEIGHT, offset_end_order=2,
                           reach_margin=st.anchor_problem_from_rig(scenario.rig).reach_margin,
                           joint_limit_margin_joints=(0, 1, 2), axis_margin=MOTION_AXIS_MARGIN)

    def run(traj_or_motion):
        return coordinate(scenario, traj_or_motion, algorithm, np.random.default_rng([seed, 8]),
                          iterations=iterations, population=population, params=params)

    if law is None:
        return run(trajectory), None
    rig = scenario.rig
    t = np.asarray(trajectory.t_s, dtype=float)
    H = np.asarray(trajectory.positions_m, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    v_cap, a_cap = (JOINT_RATE_USE * joint_speed_cap_radps(), JOINT_RATE_USE * rig.servo_max_accel_radps2)
    for attempt in range(RETIME_PASSES + 1):
        # at rest after the motion for twice the ends' smoothing: the formation settles inside the plan
        motion = shape_motion(t, H, rig, law, dt_s=dt, centred=True, rest_s=2.0 * params.end_smoothing_s)
        res = run(motion)
        demand = joint_demand(res.joints_rad, dt, v_cap, a_cap)
        if attempt == RETIME_PASSES or not np.nanmax(demand) > 1.0:
            break
        # slower where the arms cannot follow: the rate 1/demand, a little under it (the warp's smoothing)
        rate = np.clip(0.95 / np.maximum(np.nan_to_num(demand, nan=1.0), 1.0), 0.02, 1.0)
        t, H = retime(t, H, motion.t_s, rate, law.kernel_s(motion.omega_radps), dt)
    # what is still beyond the caps themselves (a formation that reconfigures per sample, which no slower
    # time law removes) is infeasible: the arms cannot follow it
    over = np.nan_to_num(joint_demand(res.joints_rad, dt, v_cap / JOINT_RATE_USE, a_cap / JOINT_RATE_USE),
                         nan=0.0) > 1.0
    if np.any(over):
        reason = tuple("joint_rate" if o and r == "ok" else r for o, r in zip(over, res.reason))
        res = dataclasses.replace(res, reason=reason, feasible=res.feasible & ~over)
    return res, motion


#: w_c of the nominal placement along a shaped motion [DESIGN CHOICE; spec §8.3: 0.1] (coordinate_plan)
MOTION_CONTINUITY_WEIGHT = 10.0
#: the ends' distance from their bases' vertical axes along a shaped motion, × (a2 + a3) [DESIGN CHOICE]
MOTION_AXIS_MARGIN = 0.2
#: offline plans keep every joint's speed and acceleration within this share of the caps (the drivers'
#: max_joint_speed_radps, the rig's servo max_accel_radps2); the mission's joint_speed_use for paths
JOINT_RATE_USE = 0.8
#: times a plan is slowed where its joints ask too much before it is reported as it is
RETIME_PASSES = 3


def joint_speed_cap_radps() -> float:
    """The motion-card drivers' joint speed cap (their max_joint_speed_radps default; one definition)."""
    from mcss_drivers.driver_core.params import MAX_JOINT_SPEED

    return float(MAX_JOINT_SPEED.default)


def joint_demand(joints_rad, dt_s: float, v_cap: float, a_cap: float) -> np.ndarray:
    """Per sample (K,), how far the joints (K, n, 3) at a uniform ``dt_s`` exceed the caps: the largest of
    |q̇|/v_cap and sqrt(|q̈|/a_cap) over the robots and joints (1: on a cap; a time law run slower by that
    factor meets them). Central differences, the base joints unwrapped; NaN where IK failed."""
    q = np.array(joints_rad, dtype=float)
    q[..., 0] = np.unwrap(q[..., 0], axis=0)
    qd = np.gradient(q, dt_s, axis=0)
    qdd = np.gradient(qd, dt_s, axis=0)
    d = np.maximum(np.abs(qd) / v_cap, np.sqrt(np.abs(qdd) / a_cap))
    return np.max(d.reshape(len(q), -1), axis=1)


def motion_document(motion: ShapedMotion) -> Dict:
    """The `motion` entry of mcss.plan_result/1: what the payload is planned to do (the robots part's
    samples), and the law that made it from the planner's trajectory (`object`)."""
    p = motion.params
    return {"t_s": np.round(motion.t_s, 6).tolist(), "position_m": np.round(motion.position_m, 6).tolist(),
            "velocity_mps": np.round(motion.velocity_mps, 6).tolist(),
            "acceleration_mps2": np.round(motion.acceleration_mps2, 6).tolist(),
            "attachment_m": np.round(motion.attachment_m, 6).tolist(), "axis": np.round(motion.axis, 6).tolist(),
            "law": {"shaper": p.shaper, "n_boxes": p.n_boxes, "box_width_periods": p.box_width_periods,
                    "lead": p.lead, "lead_iterations": p.lead_iterations, "centred": motion.centred,
                    "pendulum_frequency_hz": motion.omega_radps / (2 * np.pi), "delay_s": motion.delay_s,
                    "kernel_s": motion.kernel_s, "deviation_max_m": motion.deviation_max_m,
                    "acceleration_max_mps2": float(np.max(np.linalg.norm(motion.acceleration_mps2, axis=1))),
                    "jerk_max_mps3": float(np.max(np.linalg.norm(motion.jerk_mps3, axis=1))),
                    "tilt_max_deg": float(np.degrees(np.max(np.arccos(np.clip(motion.axis[:, 2], -1, 1)))))}}


def _degrees(rad: Optional[float]) -> Optional[float]:
    return None if rad is None else float(np.degrees(rad))


def robots_document(scenario, res: CoordinationResult) -> Dict:
    """The `robots`, `tensions_n` and `coordination` entries of mcss.plan_result/1."""
    t = res.t_s
    n = res.ends_m.shape[1]
    attach = np.asarray(res.attachments_m, dtype=float)
    if attach.ndim == 2:  # lumped: one attachment point per sample, shared by every cable
        attach = np.repeat(attach[:, None, :], n, axis=1)
    clr = World(scenario).clearances(t, res.object_positions_m, res.ends_m, attach)
    events = element_events(t, clr.cable_clearance_m, "cable") + element_events(t, clr.end_clearance_m, "end")
    # the payload along the coordinated samples (the shaped motion cuts the planner's corners)
    events += element_events(t, np.asarray(clr.object_clearance_m, dtype=float).reshape(len(t), 1), "object")
    tmin, tmax = scenario.rig.tension_limits_n
    T = res.tensions_n
    return {
        "robots": [{"end_m": np.round(res.ends_m[:, k], 6).tolist(),
                    "joints_rad": np.round(res.joints_rad[:, k], 6).tolist()} for k in range(res.ends_m.shape[1])],
        "tensions_n": np.round(T, 6).tolist(),
        "coordination": {
            "algorithm": res.algorithm,
            "feasible": bool(np.all(res.feasible)),
            "infeasible_samples": int(np.count_nonzero(~res.feasible)),
            "reasons": sorted(set(r for r in res.reason if r and r != "ok")),
            "tension_min_n": float(np.nanmin(T)), "tension_max_n": float(np.nanmax(T)),
            "tension_limits_n": [float(tmin), float(tmax)],
            "cable_length_error_max_m": res.cable_length_error_max_m,
            "fk_error_max_m": res.fk_error_max_m,
            "min_robot_separation_m": res.min_robot_separation_m,
            "min_cable_clearance_m": float(np.min(clr.cable_clearance_m)),
            "min_end_clearance_m": float(np.min(clr.end_clearance_m)),
            "min_object_clearance_m": float(np.min(clr.object_clearance_m)),
            "collision_events": events,
            "total_robot_end_length_m": res.total_length_m, "fitness": res.fitness,
            "average_curvature_radius_m": res.average_curvature_radius_m,
            "runtime_s": res.runtime_s,
            "nominal_start_rotation_deg": _degrees(res.nominal_start_rotation_rad),
        },
    }
