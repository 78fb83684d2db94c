"""The quasi-static plant of the emulator: where the object hangs from its cables and what they carry.
Spec §1.2/§2.1/§2.4; the physics behind :class:`mcss_drivers.fake.FakeRig` (see :mod:`.plant` for the
interface). Pure: numpy and mcss_core only.

* Robot ends: forward kinematics of the emulated joints (spec §2.1 Eq. 1, ``mcss_core.kinematics``).
* Object (lumped attachment, spec §1.2/§2.4): quasi-static. The attachment point A is where the object
  hangs from inextensible cables of length L: the lowest point of the intersection of the balls
  ‖x − P_k‖ ≤ L (:func:`hanging_point`; with three taut cables this is the lower intersection of three
  spheres, with fewer taut cables the object hangs lower on those and the others are slack). The
  object's centre is A − B' (B' = the top-centre offset). Velocity and acceleration are finite
  differences of the centre over the steps.
* Tensions (:meth:`QuasiStaticPlant.tensions`): equilibrium at the actual ends, the object's position
  and acceleration (``mcss_core.statics.tensions``, U T = m(v̇ − g), spec §2.4) on the taut cables;
  slack cables carry 0 N. Reported as the physics gives them, out-of-range included — never clamped.

Only the lumped attachment is emulated; a rig with ``attachment: distinct`` is refused.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from mcss_core import kinematics as kin
from mcss_core import statics
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.geometry import cross3

from .plant import CableTensions, PlantState, frozen_array

__all__ = ["HangingPoint", "hanging_point", "QuasiStaticPlant", "TAUT_TOL"]

TAUT_TOL = 1e-7  # relative: a cable within L(1 − tol) of its end is taut
_FEAS_TOL = 1e-9  # relative: a candidate hanging point may exceed L by this much (rounding)
_ZERO3 = np.zeros(3).tobytes()  # the bytes of (+0, +0, +0): a state exactly at rest


@dataclass(frozen=True)
class HangingPoint:
    """Where a point load hangs from n inextensible cables (see :func:`hanging_point`).

    attachment_m (3,) the cables' common end A (NaN when ``ok`` is False); taut (n,) cables at full
    length; ok: False when the balls ‖x − P_k‖ ≤ L have no common point (the ends are too far apart
    for cables of length L: no equilibrium exists).
    """

    attachment_m: np.ndarray
    taut: np.ndarray
    ok: bool


@functools.lru_cache(maxsize=None)
def _combinations(n: int, r: int) -> np.ndarray:
    """(r, C(n, r)) index rows of the r-subsets of n cables (constant per n: built once, read-only)."""
    idx = np.array(list(itertools.combinations(range(n), r))).T
    idx.setflags(write=False)
    return idx


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not n > 0.0:
        raise ValueError(f"{name}: must be a non-zero vector")
    return v / n


def hanging_point(ends_m, cable_length_m: float, load_direction=(0.0, 0.0, 1.0)) -> HangingPoint:
    """Equilibrium of a point load on inextensible cables of length L from the ends P_k (n ≥ 1).

    The load point minimises d·x over ∩_k {‖x − P_k‖ ≤ L} (its potential energy; d = the direction of
    the load f = m(v̇ − g), straight up for a quasi-static load, so x is the lowest common point). The
    problem is strictly convex; its minimiser is on the intersection of 1, 2 or 3 sphere surfaces, so
    every such candidate is computed in closed form (the ball bottoms P_k − L d; the extreme points of
    the pairwise intersection circles; the lower intersection points of sphere triples) and the
    feasible one with the least d·x is taken. With three taut cables this is the lower intersection of
    the three spheres; the KKT multipliers of the active spheres are the (non-negative) cable tensions.
    """
    P = val.array(ends_m, "ends_m", (None, 3))
    if P.shape[0] < 1:
        raise ValueError(f"ends_m: expected shape (n, 3) with n >= 1, got {P.shape}")
    L = val.positive(cable_length_m, "cable_length_m")
    d = _unit(val.vector3(load_direction, "load_direction"), "load_direction")
    n = len(P)
    cands = [P - L * d]
    if n >= 2:
        i, j = _combinations(n, 2)
        delta = P[j] - P[i]
        dist = np.linalg.norm(delta, axis=1)
        ok = (dist > 1e-12 * L) & (dist <= 2.0 * L)
        nh = delta / np.where(ok, dist, 1.0)[:, None]
        rho = np.sqrt(np.maximum(L * L - 0.25 * dist * dist, 0.0))
        w = d - (nh @ d)[:, None] * nh
        wn = np.linalg.norm(w, axis=1)
        ok &= wn > 1e-12
        x = 0.5 * (P[i] + P[j]) - rho[:, None] * w / np.where(ok, wn, 1.0)[:, None]
        cands.append(x[ok])
    if n >= 3:
        i, j, k = _combinations(n, 3)
        a, b = P[i] - P[k], P[j] - P[k]
        axb = cross3(a, b)
        nn = np.einsum("ij,ij->i", axb, axb)
        ok = nn > (1e-12 * L * L) ** 2
        safe = np.where(ok, nn, 1.0)
        num = cross3(np.einsum("ij,ij->i", a, a)[:, None] * b - np.einsum("ij,ij->i", b, b)[:, None] * a, axb)
        off = num / (2.0 * safe[:, None])
        center = P[k] + off
        h2 = L * L - np.einsum("ij,ij->i", off, off)
        ok &= h2 >= 0.0
        m = axb / np.sqrt(safe)[:, None]
        h = np.sqrt(np.maximum(h2, 0.0))
        x1, x2 = center + h[:, None] * m, center - h[:, None] * m
        x = np.where(((x1 @ d) <= (x2 @ d))[:, None], x1, x2)
        cands.append(x[ok])
    X = np.concatenate(cands, axis=0)
    dist = np.linalg.norm(X[:, None, :] - P[None, :, :], axis=2)
    feasible = np.all(dist <= L * (1.0 + _FEAS_TOL), axis=1)
    if not np.any(feasible):
        return HangingPoint(frozen_array(np.full(3, np.nan)), np.zeros(n, dtype=bool), False)
    idx = np.nonzero(feasible)[0]
    best = idx[np.argmin(X[idx] @ d)]
    x = X[best]
    taut = np.linalg.norm(P - x, axis=1) >= L * (1.0 - TAUT_TOL)
    taut.setflags(write=False)
    return HangingPoint(frozen_array(x), taut, True)


class QuasiStaticPlant:
    """The object of ``rig`` hanging quasi-statically from the robot ends (see the module docstring):
    :meth:`advance` (the :class:`~mcss_drivers.fake.plant.Plant` interface) and the equilibrium
    tensions at given ends and object state (:meth:`tensions`)."""

    name = "quasi-static"
    drives_joints = False

    def __init__(self, rig: RigConfig):
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
        offs = rig.object.attachment_offsets_m(rig.n_robots)
        if not np.allclose(offs, offs[0]):
            raise ValueError("rig.object.attachment: the emulator supports the lumped attachment only")
        self.rig = rig
        self.n_cables = rig.n_robots
        self.offset_m = np.asarray(offs[0], dtype=float)
        self._bases, self._links, self._length_m = rig.bases_m, rig.links_m, rig.cable.length_m
        tmin, tmax = rig.tension_limits_n
        # statics.tensions needs 0 < T_min; the limits only affect its feasibility flags (and the bounded
        # least-variance distribution for n >= 4, the spec's model), never the reported values otherwise
        self._limits = (tmin if tmin > 0.0 else 1e-9, tmax)
        self._prev_object: Optional[np.ndarray] = None
        self._prev_velocity: Optional[np.ndarray] = None
        self._last: Optional[Tuple[bytes, PlantState]] = None  # (joints' bytes, the state they gave)

    def tensions(self, ends_m, object_m, accel_mps2=None) -> CableTensions:
        """Equilibrium tensions (N) at robot ends (n,3) and object centre (3,) with its acceleration:
        ``mcss_core.statics.tensions`` (U T = m(v̇ − g)) over the taut cables (length ≥ L(1 − 1e-7)),
        0 N in slack ones; one taut cable carries u·f. Never clamped."""
        n = self.n_cables
        P = val.array(ends_m, "ends_m", (n, 3))
        A = val.array(object_m, "object_m", (3,)) + self.offset_m
        acc = np.zeros(3) if accel_mps2 is None else val.array(accel_mps2, "accel_mps2", (3,))
        L = self.rig.cable.length_m
        lengths = np.linalg.norm(P - A, axis=1)
        taut = lengths >= L * (1.0 - TAUT_TOL)
        taut.setflags(write=False)
        T = np.zeros(n)
        if np.any(lengths > L * (1.0 + 1e-6)):
            return CableTensions(frozen_array(T), taut, False, "overstretched")
        idx = np.nonzero(taut)[0]
        obj = self.rig.object
        if len(idx) == 1:
            u = (P[idx[0]] - A) / lengths[idx[0]]
            T[idx[0]] = float(u @ statics.load_vector(obj.mass_kg, acc, self.rig.gravity_mps2))
        elif len(idx) >= 2:
            res = statics.tensions(P[idx], A[None, :], obj.mass_kg, self._limits, acc, self.rig.gravity_mps2)
            if res.reason_code == statics.SINGULAR or not np.all(np.isfinite(res.tensions_n)):
                return CableTensions(frozen_array(T), taut, False, "singular")
            T[idx] = res.tensions_n
        return CableTensions(frozen_array(T), taut, True, "ok")

    def advance(self, joints_rad, dt_s: float) -> PlantState:
        """Robot ends by FK, the hanging point, the object's centre and its finite-difference velocity
        and acceleration over the steps (zero at the first state and after a state without
        equilibrium), and the equilibrium tensions.

        A state at rest is not recomputed: when the joints are bit for bit those of the previous call and
        that state had zero velocity and acceleration (or no equilibrium), every quantity of this one is
        the same (FK, the hanging point and the tensions are functions of the joints and of the
        acceleration, which is again exactly +0), so the previous state is returned. An idle rig then
        spends nothing on the plant, which was ~70 % of a physics step (FK 48 us, hanging point 245 us,
        tensions 210 us on the 2-core VM)."""
        dt = float(dt_s)
        q = np.asarray(joints_rad, dtype=float)
        key = q.tobytes()
        if self._last is not None and self._last[0] == key:
            last = self._last[1]
            if not last.object_ok or (last.object_velocity_mps.tobytes() == _ZERO3
                                      and last.object_accel_mps2.tobytes() == _ZERO3):
                return last
        state = self._advance(q, dt)
        self._last = (key, state)
        return state

    def _advance(self, q: np.ndarray, dt: float) -> PlantState:
        ends = kin.forward_kinematics(q, self._bases, self._links)
        hp = hanging_point(ends, self._length_m)
        if hp.ok:
            obj = hp.attachment_m - self.offset_m
            if dt > 0.0 and self._prev_object is not None:
                vel = (obj - self._prev_object) / dt
                acc = (vel - self._prev_velocity) / dt
            else:
                vel, acc = np.zeros(3), np.zeros(3)
            ct = self.tensions(ends, obj, acc)
            self._prev_object, self._prev_velocity = obj, vel
        else:
            obj = np.full(3, np.nan)
            vel, acc = np.zeros(3), np.zeros(3)
            ct = CableTensions(frozen_array(np.zeros(len(ends))), hp.taut, False, "no_equilibrium")
            self._prev_object, self._prev_velocity = None, None
        return PlantState(ends_m=frozen_array(ends), attachment_m=frozen_array(hp.attachment_m),
                          object_m=frozen_array(obj), object_velocity_mps=frozen_array(vel),
                          object_accel_mps2=frozen_array(acc), tensions=ct, object_ok=bool(hp.ok))
