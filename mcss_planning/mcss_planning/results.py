"""The plan result document written by `mcss plan` (schema "mcss.plan_result/1", README §Plan result).

Pure: dicts and lists of floats, ready for json.dump. Arrays are rounded to 1e-6 (µm, µs) so files stay
readable and diff-able; every number is finite or null.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional

import numpy as np

from mcss_core.errors import ErrorCode

from .planners import PlanOutcome

SCHEMA = "mcss.plan_result/1"


def _num(x) -> Optional[float]:
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


def _arr(a) -> Any:
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), np.round(a, 6), np.nan).tolist()


def json_safe(obj):
    """NaN -> None recursively (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, list):
        return [json_safe(v) for v in obj]
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    return obj


def plan_result_document(outcome: PlanOutcome, extra: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    req, sc = outcome.request, outcome.scenario
    error = None
    if outcome.error_code != ErrorCode.NONE:
        error = {"code": int(outcome.error_code), "name": outcome.error_code.name,
                 "message": outcome.error_message}
    ev = outcome.evaluation
    doc: Dict[str, Any] = {
        "schema": SCHEMA,
        "scenario": sc.name,
        "rig": sc.rig.name,
        "algorithm": req.algorithm,
        "algorithm_label": outcome.algorithm_label or req.algorithm.upper(),
        "seed": req.seed,
        "success": bool(outcome.success),
        "error": error,
        "runtime_s": _num(outcome.runtime_s),
        "fitness": _num(ev.fitness) if ev else None,
        "path_length_m": _num(ev.length_m) if ev else None,
        "collisions": ev.collisions if ev else None,
        "min_clearance_m": _num(ev.min_clearance_m) if ev else None,
        "convergence": _arr(outcome.optim.convergence) if outcome.optim else [],
        "object": {
            "t_s": _arr(outcome.trajectory.t_s) if outcome.trajectory else [],
            "position_m": _arr(outcome.trajectory.positions_m) if outcome.trajectory else [],
        },
        "parameters": {
            "iterations": req.iterations, "population": req.population,
            "collision_mode": req.collision_mode, "n_waypoints": req.n_waypoints,
            "n_samples": req.n_samples, "v_nom_mps": req.v_nom_mps, "a_max_mps2": req.a_max_mps2,
            "dt_s": req.dt_s, "see_dynamic": req.see_dynamic, "cable_check": req.cable_check,
            "algorithm_options": dict(req.algorithm_options),
        },
    }
    if ev:
        t = ev.terms
        doc["evaluation"] = {
            "fitness_terms": {"length_m": _num(t.length_m[0]), "collision": _num(t.collision[0]),
                              "stability_deficit": _num(t.stability_deficit[0]),
                              "bounds": _num(t.bounds[0]), "dynamic": _num(t.dynamic[0])},
            "min_stability": _num(t.min_stability[0]),
            "min_static_clearance_m": _num(ev.min_static_clearance_m),
            "min_dynamic_clearance_m": _num(ev.min_dynamic_clearance_m),
            "reached_goal": ev.reached_goal,
            "collision_events": [{"obstacle": e.obstacle, "t_start_s": _num(e.t_start_s),
                                  "t_end_s": _num(e.t_end_s), "max_depth_m": _num(e.max_depth_m)}
                                 for e in ev.events],
        }
    if outcome.optim is not None:
        doc["optimizer"] = {"n_evaluations": outcome.optim.n_evaluations, "iterations": outcome.optim.iterations,
                            "best_fitness": _num(outcome.optim.best_fitness)}
    if extra:
        doc.update(extra)
    return json_safe(doc)
