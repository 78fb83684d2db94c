"""The plan a replay runs (:mod:`mcss_control.replay`): a ``mcss.plan_result/1`` document read and checked
against a rig and against what the arms can follow. Pure: no ROS import."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from mcss_core import kinematics as kin
from mcss_core.config import RigConfig
from mcss_planning.results import SCHEMA as PLAN_SCHEMA

__all__ = ["PlanMotion", "GEOMETRY_TOLERANCE_M", "plan_motion_from_document", "load_plan_result", "check_rig",
           "check_continuity", "base_unwrapped"]

GEOMETRY_TOLERANCE_M = 1e-3  # m; plan vs rig: FK of the joints vs the ends, cable lengths
JOINT_LIMIT_TOLERANCE_RAD = 1e-5  # the plan's joints are rounded to 1e-6 rad


# -- the plan --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PlanMotion:
    """The parts of a plan result the replay uses: sample times ``t_s`` (K,) s (strictly increasing), the
    planned centre ``object_m`` (K, 3), robot ends ``ends_m`` (K, n, 3), joints ``joints_rad`` (K, n, 3),
    planned tensions ``tensions_n`` (K, n) N (NaN where none was planned), the rig and scenario names
    and ``source`` (the file, for messages); ``attachment_m`` (K, 3) the planned attachment points of a
    plan made with the motion law (``motion.attachment_m``), None for a quasi-static plan."""

    t_s: np.ndarray
    object_m: np.ndarray
    ends_m: np.ndarray
    joints_rad: np.ndarray
    tensions_n: np.ndarray
    rig_name: str
    scenario: str
    source: str = "plan result"
    attachment_m: Optional[np.ndarray] = None

    def attachments_m(self, offset_m) -> np.ndarray:
        """The planned attachment point per sample (K, 3): the motion law's (the payload tilted ahead of
        its centre) where the plan has one, else the centre + the lumped offset ``offset_m``."""
        if self.attachment_m is not None:
            return self.attachment_m
        return self.object_m + np.asarray(offset_m, dtype=float)

    @property
    def n_robots(self) -> int:
        return int(self.joints_rad.shape[1])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def has_tensions(self) -> bool:
        return bool(np.any(np.isfinite(self.tensions_n) & (self.tensions_n > 0.0)))


def _field_array(value: Any, field_name: str, shape, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float array of ``shape`` (None entries match any size); a ValueError naming the
    field, without the value (a plan's arrays are long)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name}: expected a numeric array of shape "
                         f"({', '.join('K' if s is None else str(s) for s in shape)})") from None
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        raise ValueError(f"{field_name}: expected shape ({', '.join('K' if s is None else str(s) for s in shape)}),"
                         f" got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{field_name}[{', '.join(str(int(i)) for i in bad)}]: must be finite")
    return a


def plan_motion_from_document(doc: Any, source: str = "plan result") -> PlanMotion:
    """The :class:`PlanMotion` of a parsed ``mcss.plan_result/1`` document; ValueError naming the problem
    (prefixed by ``source``): not a plan result, no payload path, no robots part, a malformed field."""
    if not isinstance(doc, dict) or "schema" not in doc:
        raise ValueError(f"{source}: not a plan result (no 'schema' key; `mcss plan` writes {PLAN_SCHEMA})")
    if doc["schema"] != PLAN_SCHEMA:
        raise ValueError(f"{source}: not a plan result (schema {doc['schema']!r}, expected {PLAN_SCHEMA!r})")
    # the robots part's samples: the motion law's shaped motion where the plan has one, else the planner's
    part = "motion" if isinstance(doc.get("motion"), dict) else "object"
    obj = doc.get(part)
    if not isinstance(obj, dict) or not obj.get("t_s"):
        raise ValueError(f"{source}: the plan result has no payload path ({part}.t_s empty: the planning failed)")
    robots = doc.get("robots")
    if not robots:
        raise ValueError(f"{source}: the plan result has no robots part (planned with --no-robots, or the "
                         f"coordination failed): no joint trajectories to replay")
    if not isinstance(robots, list) or not all(isinstance(r, dict) for r in robots):
        raise ValueError(f"{source}: robots: expected a list of {{end_m, joints_rad}} objects")
    try:
        t = _field_array(obj["t_s"], f"{part}.t_s", (None,))
        K = len(t)
        if K < 2:
            raise ValueError(f"{part}.t_s: a motion needs at least two samples")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError(f"{part}.t_s: must be strictly increasing")
        H = _field_array(obj.get("position_m"), f"{part}.position_m", (K, 3))
        ends, joints = [], []
        for k, r in enumerate(robots):
            for key in ("end_m", "joints_rad"):
                if key not in r:
                    raise ValueError(f"robots[{k}].{key}: missing")
            for key, out in (("end_m", ends), ("joints_rad", joints)):
                a = _field_array(r[key], f"robots[{k}].{key}", (K, 3), finite=False)
                if not np.all(np.isfinite(a)):
                    i = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
                    raise ValueError(f"robots[{k}].{key}[{i}]: null (no joints for robot {k + 1} at t = "
                                     f"{t[i]:.2f} s: the coordination found no IK there): nothing to replay")
                out.append(a)
        n = len(robots)
        raw_t = doc.get("tensions_n")
        if raw_t is None:
            T = np.full((K, n), np.nan)
        else:
            T = _field_array(raw_t, "tensions_n", (K, n), finite=False)  # null where none was planned
        att = None
        if part == "motion":
            att = _field_array(obj.get("attachment_m"), "motion.attachment_m", (K, 3))
        rig_name = doc.get("rig")
        if not isinstance(rig_name, str) or not rig_name:
            raise ValueError("rig: expected the rig's name")
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return PlanMotion(t_s=t, object_m=H, ends_m=np.stack(ends, axis=1), joints_rad=np.stack(joints, axis=1),
                      tensions_n=T, rig_name=rig_name, scenario=str(doc.get("scenario", "")), source=source,
                      attachment_m=att)


def load_plan_result(path) -> PlanMotion:
    """Read and check the plan result at ``path`` (:func:`plan_motion_from_document`); a missing or
    unreadable file, or one that is not JSON, is a ValueError naming it."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such file" if not p.exists() else f"{p}: not a file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read it ({exc})") from None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{p}: not a plan result (not JSON: {exc})") from None
    return plan_motion_from_document(doc, str(p))


def check_rig(motion: PlanMotion, rig: RigConfig) -> None:
    """ValueError ('rig mismatch: ...') unless ``rig`` is the plan's: same name and number of robots, the
    plan's joints inside the rig's limits, their forward kinematics on the plan's ends and every cable
    (end → planned attachment, :meth:`PlanMotion.attachments_m`) of the rig's length, within :data:`GEOMETRY_TOLERANCE_M`."""
    if not isinstance(rig, RigConfig):
        raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
    where = f"{motion.source}: rig mismatch"
    if rig.name != motion.rig_name:
        raise ValueError(f"{where}: the plan is for rig {motion.rig_name!r}, the rig given is {rig.name!r}")
    if rig.n_robots != motion.n_robots:
        raise ValueError(f"{where}: the plan has {motion.n_robots} robots, rig {rig.name!r} has {rig.n_robots}")
    q = motion.joints_rad
    lim = np.asarray(rig.joint_limits_rad, dtype=float)  # (n, 3, 2)
    out = (q < lim[None, ..., 0] - JOINT_LIMIT_TOLERANCE_RAD) | (q > lim[None, ..., 1] + JOINT_LIMIT_TOLERANCE_RAD)
    if np.any(out):
        i, k, j = (int(x) for x in np.argwhere(out)[0])
        raise ValueError(f"{where}: robot {k + 1} joint {j + 1} = {q[i, k, j]:.4f} rad at t = {motion.t_s[i]:.2f} s "
                         f"is outside rig {rig.name!r}'s limits {lim[k, j].tolist()}")
    fk = kin.forward_kinematics_rig(rig, q)
    err = np.linalg.norm(fk - motion.ends_m, axis=-1)
    if float(err.max()) > GEOMETRY_TOLERANCE_M:
        i, k = (int(x) for x in np.unravel_index(int(np.argmax(err)), err.shape))
        raise ValueError(f"{where}: on rig {rig.name!r} the plan's joints put robot {k + 1}'s end "
                         f"{err[i, k] * 1e3:.1f} mm from the plan's end_m (t = {motion.t_s[i]:.2f} s): other arms")
    offs = np.asarray(rig.attachment_offsets_m, dtype=float)
    if not np.allclose(offs, offs[0]):
        raise ValueError(f"{where}: rig {rig.name!r} has distributed attachments; the replay (the plant) "
                         f"supports the lumped attachment only")
    lengths = np.linalg.norm(motion.ends_m - motion.attachments_m(offs[0])[:, None, :], axis=-1)
    dev = np.abs(lengths - rig.cable.length_m)
    if float(dev.max()) > GEOMETRY_TOLERANCE_M:
        i, k = (int(x) for x in np.unravel_index(int(np.argmax(dev)), dev.shape))
        raise ValueError(f"{where}: cable {k + 1} of the plan is {lengths[i, k]:.4f} m long at t = "
                         f"{motion.t_s[i]:.2f} s; the cables of rig {rig.name!r} are {rig.cable.length_m:g} m")


def base_unwrapped(joints_rad: np.ndarray) -> np.ndarray:
    """``joints_rad`` (K, n, 3) with every base joint φ1 unwrapped along the samples (``numpy.unwrap``:
    a step beyond π taken as a turn through ±π, not back the long way), the other joints unchanged."""
    q = np.array(joints_rad, dtype=float)
    q[..., 0] = np.unwrap(q[..., 0], axis=0)
    return q


def check_continuity(motion: PlanMotion, path: Optional["CommandPath"] = None, *, free_base: bool = False) -> None:
    """ValueError unless every joint step of the plan's setpoints (the joints every ``dt_s``, see the
    module docstring) is within the coordinator's step guard (``max_joint_step_rad`` per 0.1 s of
    reference, :mod:`mcss_control.coordination.step_guard`): a larger step is a branch flip or a wrap of
    the base joint through ±π, which no arm with the base's ±π stop follows in one setpoint and the graph
    refuses as 'discontinuous' (the offline coordination of `mcss plan` lets φ1 wrap: its IK angles are
    taken modulo 2π). ``free_base``: the base joints turn freely (ideal ends), their wraps are no steps."""
    from mcss_control.coordination import step_guard as guard
    from mcss_control.coordination.preview import resample_at_period

    from .run import CommandPath  # the run imports this module

    path = CommandPath() if path is None else path
    q = base_unwrapped(motion.joints_rad) if free_base else motion.joints_rad
    sp_t, sp_q = resample_at_period(motion.t_s - motion.t_s[0], q, path.setpoint_period_s)
    if len(sp_t) < 2:
        return
    dt = np.diff(sp_t)
    steps = np.abs(np.diff(sp_q, axis=0))
    limit = np.array([guard.step_limit_rad(path.online.max_joint_step_rad, x) for x in dt])
    bad = steps > limit[:, None, None]
    if np.any(bad):
        i, k, j = (int(x) for x in np.argwhere(bad)[0])
        t0 = float(motion.t_s[0])
        wrap = ""
        if j == 0 and steps[i, k, j] > math.pi and not free_base:
            wrap = (" (a wrap of the base joint through ±π; --ideal-ends replays it with the base joints "
                    "turning freely)")
        raise ValueError(f"{motion.source}: robot {k + 1} joint {j + 1} steps {steps[i, k, j]:.3f} rad between "
                         f"t = {t0 + sp_t[i]:.2f} and {t0 + sp_t[i + 1]:.2f} s, more than the coordinator's step "
                         f"guard ({limit[i]:.3f} rad per setpoint): no arm follows that and the graph refuses it as "
                         f"discontinuous; {int(np.count_nonzero(bad))} such step(s), nothing replayed{wrap}")
