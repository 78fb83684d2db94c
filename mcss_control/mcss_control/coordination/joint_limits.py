"""The joint-limit penalty P_joint of the §8.4 cost function: the violation (rad) of the IK branch nearest
to its limits (spec §2.2), with a trigonometry-free test of the default branch that settles most samples.
Tests check it against ``kinematics``. Pure."""
from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["JointLimits", "joint_violation", "JOINT_LIMIT_MARGIN_RAD", "rig_within_margin"]

#: rad; online and offline placement keep every joint this far inside its limits [DESIGN CHOICE]
JOINT_LIMIT_MARGIN_RAD = 0.05

_TWO_PI = 2.0 * np.pi


def rig_within_margin(rig, margin_rad: float, joints=(0, 1, 2)):
    """``rig`` with the ranges of ``joints`` (indices, default all three) shrunk by ``margin_rad`` at both
    ends, the base joint's [-π, π] too: its ends are one hard stop (a formation crossing it would need a
    near-full turn of the arm), and a placement on a limit leaves a warm-started solver no room.
    ValueError if a range empties."""
    lim = np.array(rig.joint_limits_rad, dtype=float)
    m = float(margin_rad)
    if not np.isfinite(m) or m < 0.0:
        raise ValueError(f"joint_limit_margin_rad: expected a finite number >= 0, got {margin_rad!r}")
    sel = list(joints)
    lim[:, sel, 0] += m
    lim[:, sel, 1] -= m
    if np.any(lim[..., 1] <= lim[..., 0]):
        raise ValueError(f"joint_limit_margin_rad: {m} leaves an empty joint range")
    robots = tuple(dataclasses.replace(r, joint_limits_rad=tuple(tuple(map(float, lim[k, j])) for j in range(3)))
                   for k, r in enumerate(rig.robots))
    return dataclasses.replace(rig, robots=robots)


def _limit_excess(q, lo, hi):
    """Angular distance (rad) of q outside [lo, hi] modulo 2π (0 inside, kinematics' 1e-9 tolerance)."""
    rep = lo + np.mod(q - lo, _TWO_PI)
    # an angle just below lo wraps to ≈ lo + 2π: its excess lo + 2π − rep is rounding, and kinematics
    # (its 1e-9 tolerance on both sides) counts it inside
    excess = np.minimum(rep - hi, lo + _TWO_PI - rep)
    return np.where((rep <= hi + 1e-9) | (excess <= 1e-9), 0.0, excess)


def _min_branch_violation(x, y, s, r, D, sq, links, lo, hi, full):
    """min over the 4 IK branches of Σ_j the excess of φ_j (spec §2.2): φ1 = atan2(y, x) (+π for the
    back branches), φ2 = atan2(s, ±r) ± γ with γ = atan2(a3√(1−D²), a2 + a3 D),
    φ3 = ∓atan2(√(1−D²), D) (elbow-up: −); the 2π wrap of the kinematics module does not change the
    excess. All arguments are flat arrays (h,), the constants gathered per element (links, lo, hi, full:
    (h, 3)). The branches are stacked in the order front-up, front-down, back-up, back-down."""
    v = np.zeros((4,) + x.shape)
    if not np.all(full[:, 0]):
        phi1 = np.arctan2(y, x)
        q = np.stack([phi1, phi1, phi1 + np.pi, phi1 + np.pi])
        v += np.where(full[:, 0], 0.0, _limit_excess(q, lo[:, 0], hi[:, 0]))
    if not np.all(full[:, 1]):
        a2, a3 = links[:, 1], links[:, 2]
        gamma = np.arctan2(a3 * sq, a2 + a3 * D)
        base_f = np.arctan2(s, r)
        base_b = np.where(s >= 0.0, np.pi, -np.pi) - base_f
        q = np.stack([base_f + gamma, base_f - gamma, base_b + gamma, base_b - gamma])
        v += np.where(full[:, 1], 0.0, _limit_excess(q, lo[:, 1], hi[:, 1]))
    if not np.all(full[:, 2]):
        p3 = np.arctan2(sq, D)
        e3 = np.where(full[:, 2], 0.0, _limit_excess(np.stack([-p3, p3]), lo[:, 2], hi[:, 2]))
        v += e3[[0, 1, 0, 1]]
    return v.min(axis=0)


class JointLimits:
    """Joint-limit constants of `joint_violation` (per robot, (n, 3)), computed once."""

    def __init__(self, limits):
        lim = np.asarray(limits, dtype=float)
        self.limits = lim
        self.lo, self.hi = lim[..., 0], lim[..., 1]
        self.full = (self.hi - self.lo) >= _TWO_PI - 1e-9
        self.any_limited = ~np.all(self.full, axis=0)  # (3,)
        mid, half = 0.5 * (self.lo + self.hi), 0.5 * (self.hi - self.lo)
        self.cos_mid, self.sin_mid = np.cos(mid), np.sin(mid)
        self.threshold = np.where(self.full, -np.inf, np.cos(half) + 1e-12)
        # the elbow-up φ3 = −atan2(√(1−D²), D) lies in [−π, 0]: nothing to test if the limits contain it
        self.up3_inside = bool(np.all(self.full[:, 2] | ((self.lo[:, 2] <= -np.pi) & (self.hi[:, 2] >= 0.0))))


def _strictly_inside(re, im, abs_z, jl: "JointLimits", j: int):
    """True where the angle of re + i·im (modulus abs_z) lies strictly inside the limits of joint j
    (mod 2π), without atan2: Re(z·e^{−i·mid}) > (cos(half width) + 1e-12)·|z| (full turn: always)."""
    return re * jl.cos_mid[:, j] + im * jl.sin_mid[:, j] > jl.threshold[:, j] * abs_z


def joint_violation(px, py, pz, bases, links, limits, return_rho: bool = False):
    """min over the 4 IK branches (spec §2.2, the branches of ``kinematics.inverse_kinematics``) of
    Σ_j the angular distance (rad) of φ_j outside [lo_j, hi_j], for end components (..., n); 0 exactly
    where ``kinematics`` finds a valid branch inside the shell; 0 outside the reach shell (no IK there:
    P_reach penalises it). ``limits``: (n, 3, 2) or a precomputed `JointLimits`.

    The default branch (front, elbow-up) is tested everywhere without trigonometry (its joint angles as
    complex numbers: φ1 ∠(x + iy), φ2 ∠((r + is)(a2 + a3 D + i a3√(1−D²))),
    φ3 ∠(D − i√(1−D²)));
    wherever it is not strictly inside the limits, the exact excess of all four branches is computed and
    the minimum taken. With ``return_rho`` also returns the shoulder distances ‖P − S_k‖ (reach shell)."""
    jl = limits if isinstance(limits, JointLimits) else JointLimits(limits)
    n = px.shape[-1]
    x = px - bases[:, 0]
    y = py - bases[:, 1]
    s = pz - (bases[:, 2] + links[:, 0])
    r2 = x * x + y * y
    r = np.sqrt(r2)
    rho = np.sqrt(r2 + s * s)
    a2, a3 = links[:, 1], links[:, 2]
    D = np.clip((rho * rho - (a2 * a2 + a3 * a3)) / (2.0 * a2 * a3), -1.0, 1.0)
    sq = np.sqrt(1.0 - D * D)
    ok = None
    if jl.any_limited[0]:
        ok = _strictly_inside(x, y, r, jl, 0)
    if jl.any_limited[1]:
        gr, gi = a2 + a3 * D, a3 * sq
        # |z| = |r + is|·|a2 + a3 e^{iφ3}| = ρ·√(a2² + a3² + 2 a2 a3 D)
        o2 = _strictly_inside(r * gr - s * gi, r * gi + s * gr, rho * np.sqrt(gr * gr + gi * gi), jl, 1)
        ok = o2 if ok is None else ok & o2
    if not jl.up3_inside:
        o3 = _strictly_inside(D, -sq, 1.0, jl, 2)
        ok = o3 if ok is None else ok & o3
    v = np.zeros(px.shape)
    if ok is not None:
        bad = np.flatnonzero(~ok)
        if bad.size:
            k = bad % n
            args = [arr.reshape(-1)[bad] for arr in (x, y, s, r, D, sq)]
            vb = _min_branch_violation(*args, links[k], jl.lo[k], jl.hi[k], jl.full[k])
            # outside the reach shell (kinematics' tolerance) there is no IK: P_reach applies, not P_joint
            rb = rho.reshape(-1)[bad]
            rmin, rmax = np.abs(a2 - a3)[k], (a2 + a3)[k]
            in_shell = (rb >= rmin * (1 - 1e-9) - 1e-12) & (rb <= rmax * (1 + 1e-9) + 1e-12)
            v.reshape(-1)[bad] = np.where(in_shell, vb, 0.0)
    if return_rho:
        return v, rho
    return v

