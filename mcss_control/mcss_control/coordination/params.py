"""Options of the offline force–position coordination (spec §8.3–§8.4 defaults, [DESIGN CHOICE] marked)
and the optimiser names it accepts; the design choices are explained in :mod:`.offline`. Pure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np

from mcss_core import trajectory as trj
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_planning.optim import available_algorithms

#: rad; the offline placement's joint-limit margin (see CoordinationParams.joint_limit_margin_rad)
OFFLINE_JOINT_LIMIT_MARGIN_RAD = 0.02

__all__ = ["ALGORITHMS", "CoordinationParams", "check_rig_lumped", "OFFLINE_JOINT_LIMIT_MARGIN_RAD"]

#: optimiser names accepted by :func:`coordinate`; 'nominal' skips the optimisation (zero offsets).
ALGORITHMS = tuple(available_algorithms()) + ("nominal",)


@dataclass(frozen=True)
class CoordinationParams:
    """Options of :func:`coordinate` (spec §8.3–§8.4 defaults; [DESIGN CHOICE] marked).

    n_samples: n_s, samples at equal time steps (spec §8.3 default 100); None: the object trajectory's
        own time stamps (`mcss plan` uses this so robots and object share the 0.1 s samples).
    n_basis: M cubic B-spline offset bases per robot and axis (spec §8.4 default 4; at least 2).
    c_max_m: offset coefficient bound; None → ``c_max_per_length`` × cable length [DESIGN CHOICE, see the
        docstring of :mod:`.offline`].
    w_sm, w_T, w_S, w_F, w_pen: weights of F_rob (spec §8.4 defaults 1, 1, 10, 0.1, 1000).
    continuity_weight: w_c of the nominal placement (spec §8.3 default 0.1).
    constraint_margin: m, [DESIGN CHOICE] tightening of the hard constraints inside the penalties only,
        so that a solution the optimiser leaves with a tiny residual penalty is still feasible for the
        true limits: tensions in [T_min + mΔT, T_max − mΔT], reach shell [|a2−a3|(1+m), (a2+a3)(1−m)],
        joint limits shrunk by m rad (joints with a full-turn range unchanged), separation ≥ d_safe(1+m),
        cable/end sizes + m·L. 0 gives the spec's penalties exactly. Default 5e-5: half the inner margin
        the §2.5 placement keeps on its scaled constraints (1e-4), so the nominal itself is not penalised.
    w_tension_balance: weight of an optional extra term Σ_u Var_k(T(u))/T̄(u)² (the §2.5 least-variance
        objective along the trajectory) [DESIGN CHOICE, not in spec Eq. 20–22; default 0 = spec F_rob].
    collision_mode: 'exact' (default, [DESIGN CHOICE]) or 'paper' for P_cab/P_end (spec §3.2).
    resample_method: 'linear' (default, [DESIGN CHOICE]: keeps the executed polyline) or 'cubic'.
    sg_window, sg_polyorder: Savitzky–Golay filter of the acceleration estimate (trajectory defaults).
    optimizer_options: keyword options passed to ``mcss_planning.optim.minimize`` (e.g. {'obl': False}).
    joint_limit_margin_rad: the placement and the joint penalty keep every joint this far inside its
        limits [DESIGN CHOICE, default :data:`OFFLINE_JOINT_LIMIT_MARGIN_RAD` 0.02 rad]: the base joint's
        ±π stop included (IK angles taken modulo 2π let formations cross it), and room for the servo
        feed-forward's lead (2ζ/ω_n q̇ = 0.5 s × q̇ ahead of a joint moving toward a limit). Narrower than
        the online coordinator's 0.05 rad (:data:`.joint_limits.JOINT_LIMIT_MARGIN_RAD`, room for a
        warm-started solver): on scenario1 (sdbo-idwa, seed 1) 0.05 rad put the nominal start formation's
        cable 3 through an obstacle (32 colliding samples, 12 left after the optimisation), 0.02 rad none.
        The reported feasibility uses the rig's limits.
    joint_limit_margin_joints: which joints keep that margin: (0,) by default, the base joint's stop
        only (the spec's quasi-static coordination otherwise unchanged: the lab's §10.9 tension target of
        8.2 N held, 8.21 N with every joint's margin); (0, 1, 2) along the motion law's shaped motion,
        which the servo feed-forward executes.
    end_smoothing_s: along a shaped motion (:mod:`mcss_core.motion_law`), the final ends are smoothed over
        this width and put back on the cable spheres (:func:`.offline.smooth_ends`; 0: off) [DESIGN CHOICE].
    offset_end_order: 1 (spec §8.4): the offsets vanish at the first and last sample; 2: with zero slope
        there too (:func:`.sampling.offset_basis`), so the ends start and stop at rest with the payload.
    reach_margin: the reach penalty keeps the ends this share of the shell inside it, as the nominal
        placement does (its m_r, 0.02); 0 (spec §8.4) lets the optimised ends reach a stretched elbow,
        where the joint rates for a smooth end motion grow without bound (seen: 1.1 rad/s² at the elbow
        of an arm at 99.9 % of its reach).
    axis_margin: the nominal placement and the reach penalty keep every end this share of a2 + a3 away
        from its base's vertical axis (0: off, spec), where the base joint turns fast for a slow end
        (``statics.AnchorProblem.axis_margin``).
    """

    n_samples: Optional[int] = 100
    n_basis: int = 4
    c_max_m: Optional[float] = None
    c_max_per_length: float = 0.1
    w_sm: float = 1.0
    w_T: float = 1.0
    w_S: float = 10.0
    w_F: float = 0.1
    w_pen: float = 1000.0
    continuity_weight: float = 0.1
    constraint_margin: float = 5e-5
    w_tension_balance: float = 0.0
    collision_mode: str = "exact"
    resample_method: str = "linear"
    sg_window: int = trj.DEFAULT_SG_WINDOW
    sg_polyorder: int = trj.DEFAULT_SG_POLYORDER
    optimizer_options: Optional[Mapping[str, Any]] = None
    joint_limit_margin_rad: float = OFFLINE_JOINT_LIMIT_MARGIN_RAD
    joint_limit_margin_joints: tuple = (0,)
    end_smoothing_s: float = 0.5
    offset_end_order: int = 1
    reach_margin: float = 0.0
    axis_margin: float = 0.0

    def __post_init__(self) -> None:
        src = "CoordinationParams"
        if self.n_samples is not None:
            val.integer(self.n_samples, f"{src}.n_samples", ge=3)
        val.integer(self.n_basis, f"{src}.n_basis", ge=2)
        if self.c_max_m is not None:
            val.positive(self.c_max_m, f"{src}.c_max_m")
        val.positive(self.c_max_per_length, f"{src}.c_max_per_length")
        if self.c_max_per_length >= 0.5:
            raise ValueError(f"{src}.c_max_per_length: must be < 0.5 (offsets must stay well below the "
                             f"cable length), got {self.c_max_per_length!r}")
        for name in ("w_sm", "w_T", "w_S", "w_F", "w_pen", "continuity_weight", "w_tension_balance"):
            val.non_negative(getattr(self, name), f"{src}.{name}")
        val.number(self.constraint_margin, f"{src}.constraint_margin", ge=0.0, lt=0.1)
        val.number(self.joint_limit_margin_rad, f"{src}.joint_limit_margin_rad", ge=0.0, lt=0.5)
        val.non_negative(self.end_smoothing_s, f"{src}.end_smoothing_s")
        if not set(self.joint_limit_margin_joints) <= {0, 1, 2}:
            raise ValueError(f"{src}.joint_limit_margin_joints: expected joint indices 0..2, got "
                             f"{self.joint_limit_margin_joints!r}")
        val.one_of(self.offset_end_order, f"{src}.offset_end_order", (1, 2))
        val.number(self.reach_margin, f"{src}.reach_margin", ge=0.0, lt=0.5)
        val.number(self.axis_margin, f"{src}.axis_margin", ge=0.0, lt=0.5)
        val.one_of(self.collision_mode, f"{src}.collision_mode", ("exact", "paper"))
        val.one_of(self.resample_method, f"{src}.resample_method", ("linear", "cubic"))
        val.integer(self.sg_window, f"{src}.sg_window", ge=1)
        val.integer(self.sg_polyorder, f"{src}.sg_polyorder", ge=0)
        if self.optimizer_options is not None and not isinstance(self.optimizer_options, Mapping):
            raise ValueError(f"{src}.optimizer_options: expected a mapping or None, "
                             f"got {type(self.optimizer_options).__name__}")

    def c_max_for(self, cable_length_m: float) -> float:
        """The coefficient bound used for a cable of this length."""
        return float(self.c_max_m) if self.c_max_m is not None else self.c_max_per_length * float(cable_length_m)


def check_rig_lumped(rig: RigConfig) -> None:
    """ValueError unless every cable meets the payload at one point (the lumped attachment, spec §2.5)."""
    offs = rig.attachment_offsets_m
    if not np.allclose(offs, offs[0]):
        raise ValueError("scenario.rig.object.attachment: force–position coordination supports the lumped "
                         "attachment only (spec §2.5, §8.3)")

