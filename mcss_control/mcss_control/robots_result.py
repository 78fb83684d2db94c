"""Robot-end, joint and tension trajectories for a plan result (issue: force–position coordination).

`mcss plan` runs the coordination of spec §8 on the executed object trajectory at its own 0.1 s time
stamps, then re-checks the reported robot configuration with exact geometry: cables (capsules from the
attachment to the robot end) and robot-end spheres against static and moving obstacles. Pure: no ROS.
"""
from __future__ import annotations

from typing import Dict, List

import numpy as np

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
                    population: int = 30) -> CoordinationResult:
    """Coordination at the trajectory's own samples, optimised with the planner's algorithm."""
    params = CoordinationParams(n_samples=None)
    return coordinate(scenario, trajectory, algorithm, np.random.default_rng([seed, 8]), iterations=iterations,
                      population=population, params=params)


def robots_document(scenario, res: CoordinationResult) -> Dict:
    """The `robots`, `tensions_n` and `coordination` entries of mcss.plan_result/1."""
    t = res.t_s
    n = res.ends_m.shape[1]
    attach = np.asarray(res.attachments_m, dtype=float)
    if attach.ndim == 2:  # lumped: one attachment point per sample, shared by every cable
        attach = np.repeat(attach[:, None, :], n, axis=1)
    clr = World(scenario).clearances(t, res.object_positions_m, res.ends_m, attach)
    events = element_events(t, clr.cable_clearance_m, "cable") + element_events(t, clr.end_clearance_m, "end")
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
            "collision_events": events,
            "total_robot_end_length_m": res.total_length_m, "fitness": res.fitness,
            "average_curvature_radius_m": res.average_curvature_radius_m,
            "runtime_s": res.runtime_s,
        },
    }
