"""Force–position cooperative optimisation of the robot ends (spec §8, Eqs. 20–25; Table 3 of §10.5).

Pure module: numpy/scipy and the MCSS core only, no ROS. The coordinator node serves
:func:`.configuration.solve_configuration`; the mission pipeline calls :func:`coordinate` on an executed payload trajectory.

Pipeline of :func:`coordinate` (spec §8.3–§8.5):

1. The executed, time-stamped payload trajectory is resampled to ``n_s`` samples at equal time steps
   (default 100, spec §8.3); the payload accelerations come from ``trajectory.finite_derivative``
   (Savitzky–Golay smoothing, then finite differences, applied twice).
2. Nominal robot ends P_k^0(u): §2.5 least tension variance with continuity w_c = 0.1 and the dynamic load
   m·(v̇ − g) (``statics.place_anchors_along_problem``).
3. Smooth offsets (spec §8.4): P_k(u) = P_k^0(u) + Σ_m c_km φ_m(u), φ_m the M = 4 cubic B-spline bases that
   vanish at the first and last sample, c ∈ [−c_max, c_max]^(3·M·n); then the cable length is restored
   exactly by the radial projection P_k ← B_k + L (P_k − B_k)/‖P_k − B_k‖. The coefficients minimise

       F_rob = Σ_k K_pk + w_sm·Σ_k Σ_u ‖P_k(u+1) − 2P_k(u) + P_k(u−1)‖²/Δs̄ + w_T·C_T (Eq. 20)
               + w_S·C_S (Eq. 21) + w_F·C_F (Eq. 22)
               + w_pen·[P_ten + P_reach + P_joint + P_cab + P_end + P_sep]

   with the optimiser picked by name from ``mcss_planning.optim`` ('pso', 'dbo', 'idbo', 'sdbo'); with
   SDBO the problem also returns S_c = min_u S_c(H(u), P(u), T(u)) on the actual ends (spec §8.4, Eq. 13).
   One ``evaluate`` call works on the whole population in batched numpy: ends (N, n_s, n, 3), tensions with
   the payload acceleration, reach/joint-limit violations, clearances, costs.
4. Joints by closed-form IK with branch continuity (``kinematics.joint_trajectory``), tensions recomputed
   from equilibrium at the final ends with the payload acceleration (``statics.tensions``; never clamped),
   collisions re-checked exactly (``collision.system_clearances`` / ``dynamic_clearances``), feasibility
   per sample with the reason.

Design choices where the spec leaves one (all keyword options of :class:`CoordinationParams`):

* ``c_max_m`` [spec §8.4 gives 0.5 m (paper rig) and 0.1 m (lab)]: default ``c_max_per_length = 0.1`` of
  the cable length, i.e. 0.5 m for L = 5 m and 0.125 m for the 1.25 m lab cables (the spec's lab value is
  ``c_max_m=0.1``).
* Δs̄ in the smoothness term: the mean step length of the *nominal* robot-end trajectories (a constant of
  the problem, so the term cannot be lowered by lengthening the steps).
* B-spline bases: clamped cubic B-splines on s = (t − t_0)/(t_end − t_0) with M + 2 basis functions on
  uniform knots; the first and last ones (the only ones non-zero at the ends) are dropped.
* P_joint: joint-limit violation in rad of the IK branch nearest to its limits (min over the 4 branches of
  Σ_j the angular distance of φ_j outside [lo_j, hi_j]); zero exactly where ``kinematics`` finds a valid
  branch inside the shell (the spec asks for "IK exists"; a magnitude gives the optimiser a slope).
  Outside the reach shell P_joint is 0 (no IK exists; P_reach applies).
* P_sep: the §2.5 hard constraint ‖P_i − P_j‖ ≥ d_safe (same hinge as C_S, weighted by w_pen).
* ``constraint_margin`` (5e-5): the penalties use slightly tightened limits, so that a tiny residual
  penalty left by the optimiser still means feasible for the true limits.
* ``w_tension_balance`` (0 = spec): optional Σ_u Var(T)/T̄² term (the §2.5 objective) in F_rob.
* ``collision_mode='exact'`` for P_cab/P_end (spec §3.2 default is 'paper'); the reported collision
  counts are always exact geometry, static + moving obstacles at the sample times.
* The zero-offset (nominal) solution is evaluated with the same F_rob and kept when the optimiser's best
  is not better (``CoordinationResult.used_nominal``), so the final F_rob never exceeds the nominal's
  (the nominal also joins the initial population: ``optim.minimize(initial_points=...)``).
* The offsets vanish at the first and last sample (spec §8.4), so a collision of the nominal there cannot
  be repaired; it is reported (per-sample ``reason``).

The cost function, its n = 3 fast paths and the collision broad phase: :mod:`.problem`.
"""
from __future__ import annotations

import time
from typing import Optional, Union

import numpy as np

from mcss_core import collision as col
from mcss_core import kinematics as kin
from mcss_core import stability as sb
from mcss_core import statics as st
from mcss_core import trajectory as trj
from mcss_core import validation as val
from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.motion_law import ShapedMotion
from mcss_core.world import World
from mcss_planning.optim import Termination, minimize

from .joint_limits import rig_within_margin
from .params import ALGORITHMS, CoordinationParams, check_rig_lumped
from .problem import RobotEndProblem
from .results import CoordinationResult
from .sampling import continuous_nominal, fill_nominal, nominal_placement, resample_object_trajectory

__all__ = ["coordinate", "smooth_ends"]


def smooth_ends(t, P, A, L: float, width_s: float, rig=None) -> np.ndarray:
    """The robot ends (K, n, 3) at uniform times ``t`` smoothed by two centred moving averages of
    ``width_s`` (a triangle; held at the first and last sample, a motion starts and ends at rest), then
    put back on each cable's sphere about the attachment A (K, 3). The per-sample placement switches
    its active constraints from one sample to the next (a kink: 1.9 rad/s² of elbow acceleration in one
    0.1 s sample on scenario1, beyond the cards' 1 rad/s², and the arm's lag then swings the payload);
    the ends may move along the sphere without moving the attachment, so smoothing them does not change
    what the payload does (the tensions are recomputed from equilibrium afterwards). With ``rig``, a
    sample whose smoothed ends leave some arm's reach or joint limits (an end on a constraint the
    averaging pulls across: seen on scenario6) takes the largest share 1, ½, ¼ or 0 of its smoothing that
    keeps every arm a valid IK branch."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    w = int(round(width_s / dt))
    if w < 2 or len(t) < 3:
        return P
    box = np.full(w, 1.0 / w)
    out = np.array(P, dtype=float)
    for _ in range(2):
        pad = np.concatenate([np.repeat(out[:1], w, axis=0), out, np.repeat(out[-1:], w, axis=0)])
        flat = pad.reshape(len(pad), -1)
        sm = np.stack([np.convolve(flat[:, c], box, mode="same") for c in range(flat.shape[1])], axis=1)
        out = sm.reshape(pad.shape)[w:w + len(t)]

    def on_spheres(Q, rows=slice(None)):
        a = A[rows][:, None, :]
        d = Q - a
        return a + L * d / np.linalg.norm(d, axis=-1, keepdims=True)

    if rig is None:
        return on_spheres(out)

    def valid(Q):
        ik = kin.inverse_kinematics(Q, rig.bases_m, rig.links_m, rig.joint_limits_rad)
        return np.all(np.any(ik.valid, axis=-1), axis=-1)  # (K,)

    ok_before = valid(np.asarray(P, dtype=float))
    result = on_spheres(out)
    bad = ok_before & ~valid(result)
    for share in (0.5, 0.25, 0.0):
        if not np.any(bad):
            break
        trial = on_spheres(np.asarray(P)[bad] + share * (out[bad] - np.asarray(P)[bad]), bad)
        result[bad] = trial
        bad = ok_before & ~valid(result)
    return result


def coordinate(scenario: Union[Scenario, World], object_trajectory: Union[trj.Trajectory, ShapedMotion],
               algorithm: str = "sdbo",
               rng: Optional[np.random.Generator] = None, *, iterations: int = 100, population: int = 30,
               params: CoordinationParams = CoordinationParams()) -> CoordinationResult:
    """Force–position coordination of an executed payload trajectory (spec §8; see the module docstring).

    scenario: a Scenario or its :class:`mcss_core.world.World` (rig and obstacles, static and moving ones
        evaluated at the sample times); a Scenario is made a World once here.
    object_trajectory: time-stamped payload centre positions (≥ 2 samples), or a
        :class:`mcss_core.motion_law.ShapedMotion` (coordinated at its own samples with its accelerations
        and its attachment points ahead of the centre; ``params.n_samples`` must be None).
    algorithm: 'pso', 'dbo', 'idbo', 'sdbo' (``mcss_planning.optim``) or 'nominal' (no optimisation).
    rng: numpy Generator, the only source of randomness (required unless algorithm is 'nominal').
    iterations, population: optimiser budget (spec §8.4: 100 and 30).

    Raises ValueError for bad input and McssError (TENSION_INFEASIBLE / UNREACHABLE) when no sample of the
    nominal placement exists; per-sample infeasibility is reported in the result, never hidden.
    """
    t_start = time.perf_counter()
    if isinstance(scenario, Scenario):
        scenario = World(scenario)
    if not isinstance(scenario, World):
        raise ValueError(f"scenario: expected a mcss_core.config.Scenario or World, got {type(scenario).__name__}")
    world = scenario
    if not isinstance(params, CoordinationParams):
        raise ValueError(f"params: expected CoordinationParams, got {type(params).__name__}")
    if not isinstance(algorithm, str) or algorithm.lower() not in ALGORITHMS:
        raise ValueError(f"algorithm: expected one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    algorithm = algorithm.lower()
    if algorithm != "nominal":
        val.rng(rng, "rng")
        val.integer(iterations, "iterations", ge=1)
        val.integer(population, "population", ge=5)
    rig = world.rig
    check_rig_lumped(rig)
    L = float(rig.cable.length_m)
    # the placement and the penalties keep the joints the margin inside their limits (params): the base
    # joint's ±π stop (a formation carried across it would ask the arm for a near-full turn; IK angles
    # taken modulo 2π hid that), and along a shaped motion every joint, room for the servo feed-forward,
    # which commands a joint moving toward a limit (2ζ/ω_n) q̇ ahead of it; final checks: the rig's limits
    placement_rig = rig_within_margin(rig, params.joint_limit_margin_rad, params.joint_limit_margin_joints)

    # 1. resample, accelerations (a shaped motion brings its own, and the attachment ahead of the centre)
    if isinstance(object_trajectory, ShapedMotion):
        if params.n_samples is not None:
            raise ValueError("params.n_samples: a ShapedMotion is coordinated at its own samples (None)")
        t, H = np.array(object_trajectory.t_s), np.array(object_trajectory.position_m)
        acc, A = np.array(object_trajectory.acceleration_mps2), np.array(object_trajectory.attachment_m)
    else:
        t, H, acc = resample_object_trajectory(object_trajectory, params.n_samples, params.resample_method,
                                               params.sg_window, params.sg_polyorder)
        A = H + rig.attachment_offsets_m[0]

    # 2. nominal
    t_nom = time.perf_counter()
    if isinstance(object_trajectory, ShapedMotion):  # a motion to execute: no jumps, another start if need be
        placement, start_rotation = continuous_nominal(placement_rig, H, acc, params.continuity_weight, A,
                                                       axis_margin=params.axis_margin)
    else:
        placement, start_rotation = nominal_placement(placement_rig, H, acc, params.continuity_weight), 0.0
    nominal_runtime = time.perf_counter() - t_nom
    nom_reason = tuple(str(r) for r in placement.reason)
    finite_rows = np.all(np.isfinite(placement.ends_m), axis=(1, 2))
    if not np.any(finite_rows):
        reasons = sorted(set(nom_reason))
        code = ErrorCode.UNREACHABLE if set(reasons) <= {"unreachable", "reach", "joint_limits"} \
            else ErrorCode.TENSION_INFEASIBLE
        raise McssError(code, "no nominal robot-end placement exists at any sample "
                              f"(reasons: {', '.join(reasons)})")
    P0 = fill_nominal(placement.ends_m, A, L)

    # 3. optimisation of the offsets
    t_opt = time.perf_counter()
    obstacles = world.obstacles_at(t)
    problem = RobotEndProblem(placement_rig, obstacles, t, H, acc, P0, params, with_stability=(algorithm == "sdbo"),
                              A=A)
    D = 3 * problem.M * problem.n
    zero = np.zeros((1, D))
    nominal_fitness = float(problem.combine(problem.terms(zero)[0])[0])
    optim = None
    best = zero[0]
    used_nominal = True
    if algorithm != "nominal":
        opts = dict(params.optimizer_options or {})
        # the nominal ends (zero offsets) join the initial population: the search starts from them and
        # its result is never worse than the nominal
        optim = minimize(algorithm, problem.problem(), Termination(max_iterations=int(iterations)), rng,
                         population=int(population), initial_points=zero, **opts)
        if np.isfinite(optim.best_fitness) and optim.best_fitness < nominal_fitness:
            best = np.asarray(optim.best_x, dtype=float)
            used_nominal = False
    terms, _ = problem.terms(best[None, :])
    fitness = float(problem.combine(terms)[0])
    optimisation_runtime = time.perf_counter() - t_opt
    P = np.ascontiguousarray(problem.ends(best[None, :])[0])
    if isinstance(object_trajectory, ShapedMotion) and params.end_smoothing_s > 0.0:
        P = smooth_ends(t, P, A, L, params.end_smoothing_s, rig)

    # 4. joints, tensions, checks
    choice = kin.joint_trajectory(P, rig.bases_m, rig.links_m, rig.joint_limits_rad)
    q = choice.joints_rad
    ik_ok = np.asarray(choice.ok, dtype=bool)
    if np.any(ik_ok):
        fk = kin.forward_kinematics(np.where(ik_ok[..., None], q, 0.0), rig.bases_m, rig.links_m)
        fk_err = float(np.max(np.linalg.norm(fk - P, axis=-1)[ik_ok]))
    else:
        fk_err = float("nan")
    tr = st.tensions(P, A[:, None, :], rig.object.mass_kg, rig.tension_limits_n, acc, rig.gravity_mps2)
    ten_reason = tuple(str(r) for r in tr.reason)
    stability = float(np.min(sb.stability_factor(H, P, tr.tensions_n, rig.tension_limits_n, A).sc))
    att = np.broadcast_to(A[:, None, :], P.shape)
    clr = world.clearances(t, H, P, att)  # exact Eq. 7 clearances at the sample times (static + moving)
    nom_clr = world.clearances(t, H, P0, att)
    seps = col.robot_separation(P)
    cable_hit = clr.cable_clearance_m < 0.0
    end_hit = clr.end_clearance_m < 0.0
    obj_hit = clr.object_clearance_m < 0.0
    # a base joint that steps more than π between samples went through its ±π stop (IK angles are taken
    # modulo 2π): the arm would have to turn the long way round
    wrap = np.zeros(problem.n_s, dtype=bool)
    if problem.n_s > 1:
        wrap[1:] = np.any(np.abs(np.diff(np.where(ik_ok[..., None], q, 0.0)[..., 0], axis=0)) > np.pi, axis=1)
    reasons = []
    for i in range(problem.n_s):  # per-sample labels (n_s strings; all checks above are vectorised)
        if not np.all(ik_ok[i]):
            reasons.append("unreachable")
        elif wrap[i]:
            reasons.append("base_wrap")
        elif not tr.feasible[i]:
            reasons.append(ten_reason[i])
        elif np.any(cable_hit[i]):
            reasons.append("cable_collision")
        elif np.any(end_hit[i]):
            reasons.append("end_collision")
        elif obj_hit[i]:
            reasons.append("object_collision")
        elif seps[i] < rig.min_robot_separation_m:
            reasons.append("separation")
        else:
            reasons.append("ok")
    length_err = float(np.max(np.abs(np.linalg.norm(P - A[:, None, :], axis=-1) - L)))
    coeffs = best.reshape(problem.n, problem.M, 3)
    runtime = time.perf_counter() - t_start
    return CoordinationResult(
        algorithm=algorithm, t_s=t, object_positions_m=H, object_accelerations_mps2=acc, attachments_m=A,
        nominal_ends_m=P0, ends_m=P, offset_coefficients_m=coeffs, joints_rad=q, ik_ok=ik_ok,
        ik_branch=np.asarray(choice.branch),
        tensions_n=np.asarray(tr.tensions_n), tension_feasible=np.asarray(tr.feasible, dtype=bool),
        tension_reason=ten_reason, feasible=np.array([r == "ok" for r in reasons]), reason=tuple(reasons),
        nominal_feasible=np.asarray(placement.feasible, dtype=bool), nominal_reason=nom_reason,
        cable_length_error_max_m=length_err, fk_error_max_m=fk_err,
        min_robot_separation_m=float(np.min(seps)), cable_collisions=int(np.count_nonzero(cable_hit)),
        end_collisions=int(np.count_nonzero(end_hit)), object_collisions=int(np.count_nonzero(obj_hit)),
        nominal_cable_collisions=int(np.count_nonzero(nom_clr.cable_clearance_m < 0.0)),
        nominal_end_collisions=int(np.count_nonzero(nom_clr.end_clearance_m < 0.0)),
        min_object_clearance_m=float(np.min(clr.object_clearance_m)),
        min_cable_clearance_m=float(np.min(clr.cable_clearance_m)),
        min_end_clearance_m=float(np.min(clr.end_clearance_m)),
        total_length_m=float(terms["length"][0]), fitness=fitness, nominal_fitness=nominal_fitness,
        fitness_terms={k: float(v[0]) for k, v in terms.items()}, stability=stability,
        average_curvature_radius_m=trj.mean_average_curvature_radius_m(np.swapaxes(P, 0, 1)),
        c_max_m=problem.c_max, optim=optim, used_nominal=used_nominal, runtime_s=runtime,
        nominal_runtime_s=nominal_runtime, optimisation_runtime_s=optimisation_runtime,
        nominal_start_rotation_rad=start_rotation)
