"""The §2.5 robot-end (anchor) placement problem as data: robots, cable, load, limits and the options of
the least-variance placement; built from plain arrays or from a rig."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import numpy as np

from .. import kinematics as kin
from .. import validation
from .loads import DEFAULT_GRAVITY_MPS2, tension_limits

__all__ = ["AnchorProblem", "make_anchor_problem", "anchor_problem_from_rig", "DEFAULT_LEVEL_WEIGHT"]

#: w_T of the level term for rig problems [DESIGN CHOICE, measured in the issue-17 note]
DEFAULT_LEVEL_WEIGHT = 1.0


@dataclass(frozen=True)
class AnchorProblem:
    """Fixed data of the §2.5 problem (plain arrays; see `anchor_problem_from_rig`).

    reach_margin: m_r (spec default 0.02); min_separation_m: d_safe; beta_min_rad: ends above the object,
    β ≥ β_min [DESIGN CHOICE 1°]; enforce_joint_limits: IK must exist *within the joint limits* (True,
    default) or only inside the reach shell (False, the spec's "same as the reach shell").
    tension_target_n, level_weight: the tension level term w_T (T̄ − T_ref)²/T_ref² beside the variance
    (spec §15.1: Var(T)/T̄² is blind to the level, so without it the drop h and the level drift);
    level_weight 0 or no target: off. axis_margin: each end keeps this share of a2 + a3 horizontally
    away from its base's vertical axis (0: off), where the base joint's rate for a given end speed grows
    without bound (issue 17: seen 1.4 rad/s for an end 0.8 m from the axis of a paper_sim arm pointing up).
    """

    bases_m: np.ndarray
    links_m: np.ndarray
    joint_limits_rad: np.ndarray
    cable_length_m: float
    mass_kg: float
    tension_limits_n: tuple
    attachment_offset_m: np.ndarray
    gravity_mps2: float = DEFAULT_GRAVITY_MPS2
    min_separation_m: float = 1.0
    reach_margin: float = 0.02
    beta_min_rad: float = np.radians(1.0)
    enforce_joint_limits: bool = True
    tension_target_n: Optional[float] = None
    level_weight: float = 0.0
    axis_margin: float = 0.0

    @property
    def n(self) -> int:
        return int(self.bases_m.shape[0])

    @property
    def level_on(self) -> bool:
        """Whether the objective has the tension level term."""
        return self.tension_target_n is not None and self.level_weight > 0

    @cached_property
    def shoulders_m(self) -> np.ndarray:
        s = self.bases_m.copy()
        s[:, 2] += self.links_m[:, 0]
        return s

    @cached_property
    def scale_len_m(self) -> float:
        """Length scale of the reach constraints: mean a2 + a3."""
        return float(np.mean(self.links_m[:, 1] + self.links_m[:, 2]))

    @cached_property
    def robot_rows(self) -> np.ndarray:
        return np.arange(self.n)[None, :]

    @cached_property
    def pairs(self):
        """(i, j) index arrays of the robot pairs i < j."""
        return np.triu_indices(self.n, 1)

    @cached_property
    def reach_rows(self) -> int:
        """Number of smooth reach/IK constraints per robot (see `anchor_model`)."""
        if not self.enforce_joint_limits:
            return 2
        lim = self.joint_limits_rad
        return 4 if np.all((lim[:, 0, 1] - lim[:, 0, 0]) >= 2 * np.pi - 1e-9) else 6

    @cached_property
    def ik_consts(self):
        lim = self.joint_limits_rad
        return (self.links_m[:, 1], self.links_m[:, 2], 0.5 * (lim[:, 1, 0] + lim[:, 1, 1]),
                0.5 * (lim[:, 1, 1] - lim[:, 1, 0]))

    @cached_property
    def branch_table(self):
        """(rho_lo (n,4), rho_hi (n,4), possible (n,4)) of `_branch_params`."""
        return _branch_params(self)


def make_anchor_problem(bases_m, links_m, joint_limits_rad, cable_length_m, mass_kg, tension_limits_n,
                        attachment_offset_m=(0.0, 0.0, 0.0), gravity_mps2=DEFAULT_GRAVITY_MPS2,
                        min_separation_m=1.0, reach_margin=0.02, beta_min_rad=np.radians(1.0),
                        enforce_joint_limits=True, tension_target_n=None, level_weight=0.0,
                        axis_margin=0.0) -> AnchorProblem:
    """Validated `AnchorProblem` from plain arrays."""
    bases, links, limits = kin.validate_robot_arrays(bases_m, links_m, joint_limits_rad)
    if bases.ndim != 2 or links.shape != bases.shape:
        raise ValueError(f"bases_m/links_m: expected matching (n,3), got {bases.shape} and {links.shape}")
    n = bases.shape[0]
    if n < 2:
        raise ValueError(f"bases_m: need at least 2 robots, got {n}")
    limits = np.broadcast_to(limits, (n, 3, 2)).copy()
    off = validation.array(attachment_offset_m, "attachment_offset_m")
    if off.shape != (3,):
        raise ValueError(f"attachment_offset_m: expected 3 numbers (lumped attachment), got {off.shape}")
    reach_margin = validation.number(reach_margin, "reach_margin", ge=0.0, lt=0.5)
    min_separation_m = validation.non_negative(min_separation_m, "min_separation_m")
    beta_min_rad = validation.number(beta_min_rad, "beta_min_rad", ge=0.0, lt=np.pi / 2)
    tl = tension_limits(tension_limits_n)
    level_weight = validation.non_negative(level_weight, "level_weight")
    axis_margin = validation.number(axis_margin, "axis_margin", ge=0.0, lt=0.5)
    if tension_target_n is not None:
        tension_target_n = validation.positive(tension_target_n, "tension_target_n")
    return AnchorProblem(bases_m=bases.copy(), links_m=links.copy(), joint_limits_rad=limits,
                         cable_length_m=validation.positive(cable_length_m, "cable_length_m"),
                         mass_kg=validation.positive(mass_kg, "mass_kg"), tension_limits_n=tl,
                         attachment_offset_m=off, gravity_mps2=validation.positive(gravity_mps2, "gravity_mps2"),
                         min_separation_m=min_separation_m, reach_margin=reach_margin, beta_min_rad=beta_min_rad,
                         enforce_joint_limits=bool(enforce_joint_limits), tension_target_n=tension_target_n,
                         level_weight=level_weight, axis_margin=axis_margin)


def anchor_problem_from_rig(rig, **overrides) -> AnchorProblem:
    """`AnchorProblem` from a RigConfig-like object (duck-typed: bases_m, links_m, joint_limits_rad,
    cable.length_m, object.mass_kg, object.attachment_offsets_m(n), tension_limits_n, gravity_mps2,
    min_robot_separation_m, tension_target_n). Only the lumped attachment is supported (spec §2.5). The
    rig's tension target comes with `DEFAULT_LEVEL_WEIGHT` unless ``level_weight`` is overridden."""
    try:
        bases, links, limits = kin.rig_arrays(rig)
        offs = np.asarray(rig.object.attachment_offsets_m(rig.n_robots), float)
        kw = dict(cable_length_m=rig.cable.length_m, mass_kg=rig.object.mass_kg,
                  tension_limits_n=tuple(rig.tension_limits_n), gravity_mps2=rig.gravity_mps2,
                  min_separation_m=rig.min_robot_separation_m,
                  tension_target_n=getattr(rig, "tension_target_n", None), level_weight=DEFAULT_LEVEL_WEIGHT)
    except AttributeError as exc:
        raise ValueError(f"rig: not a RigConfig-like object ({exc})") from exc
    if not np.allclose(offs, offs[0]):
        raise ValueError("rig.object.attachment: anchor placement (spec §2.5) supports the lumped model only")
    kw.update(overrides)
    return make_anchor_problem(bases, links, limits, attachment_offset_m=offs[0], **kw)


def _branch_params(prob: AnchorProblem):
    """Per robot and IK branch (order of `kinematics.BRANCH_NAMES`): the reach-radius interval
    [ρ_lo, ρ_hi] from the reach shell with margin m_r and (when enforced) the φ3 limits — on one elbow
    branch ρ² = a2² + a3² + 2 a2 a3 cos φ3 is monotonic in φ3 — and whether the branch is possible.
    Returns (rho_lo (n,4), rho_hi (n,4), possible (n,4))."""
    a2, a3 = prob.links_m[:, 1], prob.links_m[:, 2]
    lim = prob.joint_limits_rad
    lo_shell = np.abs(a2 - a3) * (1 + prob.reach_margin)
    hi_shell = (a2 + a3) * (1 - prob.reach_margin)

    def rho_of(phi3):
        return np.sqrt(np.maximum(a2 ** 2 + a3 ** 2 + 2 * a2 * a3 * np.cos(phi3), 0.0))

    los, his, poss = [], [], []
    for _front in (True, False):
        for up in (True, False):
            if not prob.enforce_joint_limits:
                los.append(lo_shell)
                his.append(hi_shell)
                poss.append(np.full(a2.shape, up))  # without limits the two elbows reach the same shell
                continue
            if up:
                l3, h3 = np.maximum(lim[:, 2, 0], -np.pi), np.minimum(lim[:, 2, 1], 0.0)
                rlo, rhi = rho_of(l3), rho_of(h3)
            else:
                l3, h3 = np.maximum(lim[:, 2, 0], 0.0), np.minimum(lim[:, 2, 1], np.pi)
                rlo, rhi = rho_of(h3), rho_of(l3)
            rlo, rhi = np.maximum(rlo, lo_shell), np.minimum(rhi, hi_shell)
            los.append(rlo)
            his.append(rhi)
            poss.append((l3 <= h3) & (rlo < rhi))
    return np.stack(los, 1), np.stack(his, 1), np.stack(poss, 1)
