"""The trajectory generator of IDWA and DWA: every candidate's straight rollout and its clearances
(spec §6.1–§6.3).

The payload is a holonomic point (§6.1); each candidate velocity is held over the horizon,
p(t + jΔt) = p(t) + jΔt·v. Each candidate's trajectory is checked against the static obstacles and the
*predicted* moving obstacles at the same future times (time-indexed, §6.3 D(v)), which gives dist(v)
for V_a. Obstacles whose Lipschitz lower bound (clearance along the window-centre trajectory minus the
window's radius at that step) exceeds d_cap at every step are skipped (lossless: C and D are capped at
d_cap, and an obstacle beyond d_cap cannot cause an Eq. 7 violation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from mcss_planning.tracking import PredictedObstacles

from .clearance import KernelObstacles, grid_clearances, point_clearances
from .window import VelocityWindow
from .world import LocalWorld

__all__ = ["Rollout", "Scene", "scene_at", "window_centre_path", "rollout_parts", "rollout_core", "rollout"]


@dataclass(frozen=True, eq=False)
class Rollout:
    """Predicted straight trajectories of every candidate and their clearances (spec §6.1–§6.3).

    ``times_s`` (J_s,) absolute times t + jΔt, j = 1..J_s (J_s = ``IdwaParams.n_stop`` >= J = n_horizon);
    ``static_clearance_m`` / ``dynamic_clearance_m`` (N, J_s): min Eq. 7 clearance to the static / the
    predicted moving obstacles at those times — exact wherever <= d_cap; above d_cap it may ignore pruned
    obstacles (+inf when all are pruned), which is lossless for the capped critics and for Eq. 7; ``free_distance_m`` (N,) dist(v) of V_a: distance
    travelled to the last sample before the first Eq. 7 violation (+inf if none in J_s steps);
    ``in_workspace`` (N,) the horizon endpoint (hence the whole segment) inside Ω.
    """

    times_s: np.ndarray
    n_horizon: int
    t0_s: float
    static_clearance_m: np.ndarray
    dynamic_clearance_m: np.ndarray
    free_distance_m: np.ndarray
    in_workspace: np.ndarray

    def horizon_static(self) -> np.ndarray:
        return self.static_clearance_m[:, :self.n_horizon]

    def horizon_dynamic(self) -> np.ndarray:
        return self.dynamic_clearance_m[:, :self.n_horizon]

    def positions_m(self, p, window: VelocityWindow) -> np.ndarray:
        """Candidate positions (N, J_s, 3) (for inspection/plots; the hot path never forms them)."""
        steps = self.times_s - self.t0_s
        return np.asarray(p, dtype=float) + steps[None, :, None] * window.velocities_mps[:, None, :]


@dataclass(frozen=True, eq=False)
class Scene:
    """Static + predicted moving obstacles stacked for one decision: centres (T, n, 3) at the times
    t + jΔt, j = 0..J_s (static ones repeated), their kernel arrays, and the number of static ones."""

    centres: np.ndarray
    kernel: KernelObstacles
    n_static: int


def scene_at(world: LocalWorld, predicted: PredictedObstacles, times_s: np.ndarray) -> Scene:
    """The :class:`Scene` of ``world``'s static obstacles and the ``predicted`` ones at ``times_s`` (T,)."""
    ns = world.static.n_obstacles
    if predicted.n_obstacles == 0:
        return Scene(np.broadcast_to(world.static.centers_m, (times_s.size, ns, 3)), world.static_kernel, ns)
    dyn_c = predicted.centers_at(times_s)
    centres = np.concatenate([np.broadcast_to(world.static.centers_m, (times_s.size, ns, 3)), dyn_c], axis=1)
    kernel = world.static_kernel.concatenate(world.kernel_obstacles(predicted.obstacles))
    return Scene(centres, kernel, ns)


def window_centre_path(p: np.ndarray, axes: np.ndarray, steps: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Window-box centre trajectory (J_s, 3) and the radius ρ_j (J_s,) that contains every candidate."""
    lo, hi = axes.min(axis=1), axes.max(axis=1)
    return p + steps[:, None] * (0.5 * (lo + hi)), steps * math.sqrt(float(np.sum((0.5 * (hi - lo)) ** 2)))


def rollout_parts(world: LocalWorld, p: np.ndarray, t_s: float, axes: np.ndarray, predicted: PredictedObstacles,
                  dt_s: float, n_steps: int, *, with_start: bool = False):
    """The parts :func:`rollout_core` needs for the window box ``axes`` (3, n_v): step times
    jΔt, j = 1..n_steps, the :class:`Scene` at t + jΔt (j = 0..n_steps), the clearances (n_steps, n) along
    the window-centre path and its radii ρ_j. ``with_start``: the clearances (n_steps + 1, n) start with
    those of p itself (d_min of §6.2), from the same kernel call."""
    steps = float(dt_s) * np.arange(1, n_steps + 1)
    scene = scene_at(world, predicted, float(t_s) + np.concatenate([[0.0], steps]))
    path, rho = window_centre_path(p, axes, steps)
    points, centres = (np.vstack([p, path]), scene.centres) if with_start else (path, scene.centres[1:])
    clear = point_clearances(points, centres, scene.kernel, world.collision_mode, world.safety_margin_m)
    return steps, scene, clear, rho


def rollout_core(world: LocalWorld, p: np.ndarray, t_s: float, window: VelocityWindow, scene: Scene,
                 path_clearances: np.ndarray, rho: np.ndarray, steps: np.ndarray, n_horizon: int,
                 d_cap_m: float) -> Rollout:
    """:func:`rollout` from its precomputed parts: the scene, the clearances (J_s, n) along the
    window-centre path with its radii ``rho`` (J_s,) (:func:`window_centre_path`), the step times."""
    n_s = steps.size
    n_v = window.n_v
    axes = window.axis_values_mps
    # prune (lossless): lower bound of the clearance at every step above d_cap -> skipped
    keep = np.nonzero((path_clearances - rho[:, None]).min(axis=0) <= d_cap_m)[0]
    shape = (n_v ** 3, n_s)
    st = np.full(shape, np.inf)
    dy = np.full(shape, np.inf)
    if keep.size:
        d = grid_clearances(p, axes, steps, scene.centres[1:, keep], scene.kernel.take(keep),
                            world.collision_mode, world.safety_margin_m, reduce=False)   # (k, nv,nv,nv, J)
        is_static = keep < scene.n_static
        if is_static.any():
            st = d[is_static].min(axis=0).reshape(shape)
        if not is_static.all():
            dy = d[~is_static].min(axis=0).reshape(shape)
    bad = (st < 0.0) | (dy < 0.0)
    any_bad = bad.any(axis=1)
    first = np.argmax(bad, axis=1)                                      # 0-based index of step j = first + 1
    v = window.velocities_mps
    speeds = np.sqrt(np.einsum("ij,ij->i", v, v))
    free = np.where(any_bad, first * (steps[0]) * speeds, np.inf)
    ws_lo, ws_hi = world.workspace_lo_m, world.workspace_hi_m
    end = p[:, None] + steps[n_horizon - 1] * axes                      # (3, n_v) horizon endpoints per axis
    ok = (end >= ws_lo[:, None]) & (end <= ws_hi[:, None])
    in_ws = (ok[0][:, None, None] & ok[1][None, :, None] & ok[2][None, None, :]).reshape(-1)
    if not (np.all(p >= ws_lo) and np.all(p <= ws_hi)):
        in_ws = np.ones_like(in_ws)                                     # outside Ω already: do not freeze
    times = float(t_s) + steps
    for arr in (times, st, dy, free, in_ws):
        arr.setflags(write=False)
    return Rollout(times, int(n_horizon), float(t_s), st, dy, free, in_ws)


def rollout(world: LocalWorld, position_m, t_s: float, window: VelocityWindow, predicted: PredictedObstacles,
            *, dt_s: float, n_horizon: int, n_stop: int, d_cap_m: float) -> Rollout:
    """Clearances of every candidate's trajectory p + jΔt·v, j = 1..n_stop, against the static obstacles
    and the predicted moving obstacles at t + jΔt (time-indexed, §6.3 D(v)); dist(v) for V_a (§6.2).

    Pruning (lossless): every candidate lies within ρ_j = t_j·‖w‖ of the window-centre trajectory
    p + t_j·v_c (w = half the window box diagonal), and clearance is 1-Lipschitz in position, so an obstacle
    whose clearance along the centre trajectory exceeds d_cap + ρ_j at every step is skipped.
    """
    p = np.asarray(position_m, dtype=float).reshape(3)
    n_s = max(int(n_stop), int(n_horizon))
    steps, scene, clear, rho = rollout_parts(world, p, t_s, window.axis_values_mps, predicted, dt_s, n_s)
    return rollout_core(world, p, t_s, window, scene, clear, rho, steps, n_horizon, d_cap_m)
