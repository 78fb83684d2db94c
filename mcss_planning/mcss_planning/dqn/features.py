"""State, actions and ray casts of the DQN navigator (spec §9.1). Pure numpy, no torch, no ROS.

* Actions (27): move ``step_m`` along one of the 26 unit grid directions (indices 0..25, in the order of
  :data:`DIRECTIONS`), or stay (index 26 = :data:`STAY`). Each step lasts ``step_m / v_nom``.
* State (46): relative goal ``(q_e − p)/‖Ω‖`` (3), velocity / v_max (3), 26 ray-cast free distances
  along the 26 grid directions, capped at ``ray_cap_m`` and divided by it (26), and for the 2 nearest
  detected moving obstacles their relative position / R_sense (3), relative velocity / v_max (3) and a
  presence flag (1), zero-padded (14).

Distances are the exact payload-to-obstacle distances of mcss_core.geometry (spec §3.2 "exact" mode:
every primitive and the payload are Minkowski sums of a rectangle, a disc, an interval and a ball, so
the payload-to-obstacle distance is the exact signed distance of the payload centre to the Minkowski
difference), with the safety margin s_th subtracted. :class:`SceneBank` evaluates them for many
episodes on different scenarios in one numpy pass: each scene's obstacles are padded to a common count
with far-away dummies (a test checks it against :func:`mcss_core.geometry.body_distances`).

A ray samples that clearance every ``ray_spacing_m`` up to ``ray_cap_m``; the first sign change is located
by linear interpolation of the distance field (exact for a head-on approach). The floor and the other
faces of the workspace box bound the payload centre as in F_obj (PathFitness: the payload's lowest point
keeps s_th above z_min); their free distances are analytic.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, fields
from typing import Dict, Sequence

import numpy as np

from mcss_core.collision import SystemGeometry
from mcss_core.config import Scenario
from mcss_core.geometry import ObstacleSet
from mcss_core.geometry import signed_distance_core  # the exact primitive of §3.2
from mcss_core.validation import integer, number

#: The 26 unit grid directions, in itertools.product((-1, 0, 1), repeat=3) order without (0, 0, 0).
DIRECTIONS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)], dtype=float)
DIRECTIONS /= np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
N_DIRECTIONS = 26
STAY = 26
N_ACTIONS = 27
#: Unit displacement of each action (the stay action has zero displacement).
ACTION_VECTORS = np.vstack([DIRECTIONS, np.zeros((1, 3))])
STATE_DIM = 46
_FAR_M = 1.0e4   # padding obstacles sit this far away


@dataclass(frozen=True)
class DqnEnvParams:
    """Environment, state and reward parameters (spec §9.1, with §6.1 and §4.3 defaults)."""

    step_m: float = 0.1                 # δ, one move
    v_nom_mps: float = 0.3              # a step lasts δ / v_nom (spec §4.3 v_nom)
    v_max_mps: float = 0.5              # velocity normalisation (spec §6.1 v_max)
    ray_cap_m: float = 1.5
    ray_spacing_m: float = 0.05         # ray sample spacing (spec §3.2 samples cables at 0.05 m too)
    sense_radius_m: float = 2.0         # R_sense: moving obstacles within this clearance are detected (§6.1)
    n_dynamic: int = 2                  # nearest detected moving obstacles in the state
    max_steps: int = 400                # time-out
    goal_radius_m: float = 0.1          # within one step of q_e the last move goes straight to q_e
    progress_weight: float = 10.0       # +10·(d_prev − d_now)
    step_cost: float = 0.01             # −0.01 per step
    proximity_weight: float = 0.5       # −0.5·max(0, 0.3 − clearance)/0.3
    proximity_range_m: float = 0.3
    collision_reward: float = -20.0     # terminal
    goal_reward: float = 20.0           # terminal

    def __post_init__(self):
        # checked, not converted: to_dict() (the saved model's metadata) keeps the values as given
        positive_fields = ("step_m", "v_nom_mps", "v_max_mps", "ray_cap_m", "ray_spacing_m", "sense_radius_m",
                           "goal_radius_m", "proximity_range_m")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("n_dynamic", "max_steps"):
                integer(v, f.name, ge=1)
            else:
                number(v, f.name, gt=0.0 if f.name in positive_fields else None)
        if self.n_dynamic != 2:
            raise ValueError(f"n_dynamic: the 46-D state of spec §9.1 has 2 moving-obstacle slots, got {self.n_dynamic}")
        if self.ray_spacing_m > self.step_m:
            raise ValueError(f"ray_spacing_m: {self.ray_spacing_m} must not exceed step_m {self.step_m} "
                             "(a move's collision is read off its ray)")

    @property
    def step_s(self) -> float:
        return self.step_m / self.v_nom_mps

    @property
    def n_half_times(self) -> int:
        """Samples of the half-step time grid t = j·step_s/2 covering every step and its middle."""
        return 2 * self.max_steps + 3

    def to_dict(self) -> Dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: Dict) -> "DqnEnvParams":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"env parameters: unknown field(s) {sorted(unknown)}")
        return cls(**d)


def _minkowski(obs: ObstacleSet, body_set: ObstacleSet) -> np.ndarray:
    """(n, 5) parameters (hx, hy, r, hz, s) of each obstacle ⊕ (−payload) (exact, spec §3.2)."""
    return np.stack([obs.half_xy_m[:, 0] + body_set.half_xy_m[0, 0], obs.half_xy_m[:, 1] + body_set.half_xy_m[0, 1],
                     obs.radius_xy_m + body_set.radius_xy_m[0], obs.half_z_m + body_set.half_z_m[0],
                     obs.rounding_m + body_set.rounding_m[0]], axis=1)


class SceneBank:
    """Scenarios as padded arrays, for vectorised state and clearance computations over episodes that
    run on different scenarios (index ``scene`` into :attr:`scenarios`)."""

    def __init__(self, scenarios: Sequence[Scenario], params: DqnEnvParams):
        if not scenarios:
            raise ValueError("scenarios: expected at least one scenario")
        self.scenarios = tuple(scenarios)
        self.params = params
        m = len(self.scenarios)
        n_static = max(1, max(len(s.static_obstacles) for s in self.scenarios))
        n_dyn = max(1, max(len(s.dynamic_obstacles) for s in self.scenarios))
        self.n_dyn_max = n_dyn
        nh = params.n_half_times
        self.half_times_s = 0.5 * params.step_s * np.arange(nh)
        self.static_centres = np.full((m, n_static, 3), _FAR_M)
        self.static_params = np.zeros((m, n_static, 5))
        self.moving_centres = np.full((m, nh, n_dyn, 3), _FAR_M)
        self.moving_params = np.zeros((m, n_dyn, 5))
        self.moving_valid = np.zeros((m, n_dyn), dtype=bool)
        self.margin = np.zeros(m)
        self.floor_z = np.zeros(m)
        self.centre_lo = np.zeros((m, 3))
        self.centre_hi = np.zeros((m, 3))
        self.scale = np.zeros(m)
        self.start = np.zeros((m, 3))
        self.goal = np.zeros((m, 3))
        for i, sc in enumerate(self.scenarios):
            body = SystemGeometry.from_rig(sc.rig).object_body
            body_set = ObstacleSet.from_shapes([body])
            static = ObstacleSet.from_shapes(sc.static_obstacles)
            if len(static):
                self.static_centres[i, :len(static)] = static.centers_m
                self.static_params[i, :len(static)] = _minkowski(static, body_set)
            dyn = sc.dynamic_obstacles
            if dyn:
                moving = ObstacleSet.from_shapes([d.shape for d in dyn])
                refs = np.stack([np.asarray(d.position_at(self.half_times_s), dtype=float) for d in dyn], axis=1)
                self.moving_centres[i, :, :len(dyn)] = refs + moving.reference_offsets_m
                self.moving_params[i, :len(dyn)] = _minkowski(moving, body_set)
                self.moving_valid[i, :len(dyn)] = True
            self.margin[i] = float(sc.rig.safety_margin_m)
            lo = np.asarray(sc.workspace.min_m, dtype=float)
            hi = np.asarray(sc.workspace.max_m, dtype=float)
            half_h = float(body.radius_m) if not hasattr(body, "height_m") else 0.5 * float(body.height_m)
            self.floor_z[i] = float(lo[2]) + half_h + self.margin[i]      # = PathFitness.floor_z_m
            self.centre_lo[i] = lo
            self.centre_lo[i, 2] = max(lo[2], self.floor_z[i])
            self.centre_hi[i] = hi
            self.scale[i] = float(np.linalg.norm(hi - lo))                 # ‖Ω‖
            self.start[i] = sc.start_m
            self.goal[i] = sc.goal_m
        # reach radius of each obstacle ⊕ (−payload) about its centre: farther than reach + cap + s_th from
        # a centre p, an obstacle can touch no ray sample (and its clearance there exceeds ray_cap_m)
        hxy = np.hypot(self.static_params[..., 0], self.static_params[..., 1]) + self.static_params[..., 2]
        self.static_reach = np.hypot(hxy, self.static_params[..., 3]) + self.static_params[..., 4]
        k = int(round(params.ray_cap_m / params.ray_spacing_m))
        self.ray_t = params.ray_spacing_m * np.arange(k + 1)                # 0, h, ..., cap
        self._ray_offsets32 = (self.ray_t[None, :, None] * DIRECTIONS[:, None, :]).astype(np.float32)  # (26, k+1, 3)

    def __len__(self) -> int:
        return len(self.scenarios)

    # -- clearances ----------------------------------------------------------------------------------
    def static_clearance(self, scene: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Centres (m, ..., 3) of episodes on scenes (m,) -> (m, ...) clearance to the nearest static
        obstacle and to the floor, s_th included (negative = Eq. 7 violation). float64, every obstacle."""
        scene = np.asarray(scene)
        pts = np.asarray(points, dtype=float)
        m = scene.shape[0]
        flat = pts.reshape(m, -1, 3)
        rel = flat[:, :, None, :] - self.static_centres[scene][:, None, :, :]     # (m, P, n, 3)
        prm = self.static_params[scene][:, None, :, :]                            # (m, 1, n, 5)
        d = signed_distance_core(rel[..., 0], rel[..., 1], rel[..., 2], prm[..., 0], prm[..., 1], prm[..., 2],
                                 prm[..., 3], prm[..., 4]).min(axis=-1)
        d = d - self.margin[scene][:, None]
        floor = flat[..., 2] - self.floor_z[scene][:, None]
        return np.minimum(d, floor).reshape(pts.shape[:-1])

    def _ray_clearance(self, scene: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Clearance (static obstacles and floor, s_th included) at every ray sample from centres p
        (m, 3) -> (m, 26, k+1), in float32 (ample for distances of metres; twice as fast).

        Only the obstacles within reach of some ray sample enter (exact: the others can make no sample
        negative, nor bring the clearance below ray_cap_m)."""
        cap = self.params.ray_cap_m
        rel_c = p[:, None, :] - self.static_centres[scene]                        # (m, n, 3)
        gap = np.linalg.norm(rel_c, axis=2) - self.static_reach[scene] - cap - self.margin[scene][:, None]
        n_near = max(1, int((gap <= 0.0).sum(axis=1).max()))
        near = np.argsort(gap, axis=1, kind="stable")[:, :n_near]                 # (m, K)
        rel = np.take_along_axis(rel_c, near[..., None], axis=1).astype(np.float32)   # (m, K, 3)
        prm = self.static_params[scene[:, None], near].astype(np.float32)         # (m, K, 5)
        off = self._ray_offsets32                                                 # (26, k+1, 3)
        dx = off[None, :, :, None, 0] + rel[:, None, None, :, 0]                  # (m, 26, k+1, K)
        dy = off[None, :, :, None, 1] + rel[:, None, None, :, 1]
        dz = off[None, :, :, None, 2] + rel[:, None, None, :, 2]
        q = prm[:, None, None, :, :]
        d = signed_distance_core(dx, dy, dz, q[..., 0], q[..., 1], q[..., 2], q[..., 3], q[..., 4]).min(axis=-1)
        d = d - np.float32(self.margin[scene])[:, None, None]
        floor = (p[:, 2] - self.floor_z[scene]).astype(np.float32)[:, None, None] + off[None, :, :, 2]
        return np.minimum(d, floor)

    def moving_clearances(self, scene: np.ndarray, points: np.ndarray, half_index: np.ndarray) -> np.ndarray:
        """Centres (m, q, 3) at half-grid time indices (m, q) -> (m, q, n_dyn_max) clearance to each
        moving obstacle, s_th included; +inf in padding slots."""
        scene = np.asarray(scene)
        idx = np.minimum(np.asarray(half_index), len(self.half_times_s) - 1)
        pts = np.asarray(points, dtype=float)
        c = self.moving_centres[scene[:, None], idx]                    # (m, q, nd, 3)
        prm = self.moving_params[scene][:, None, :, :]                  # (m, 1, nd, 5)
        d = signed_distance_core(pts[:, :, None, 0] - c[..., 0], pts[:, :, None, 1] - c[..., 1],
                                 pts[:, :, None, 2] - c[..., 2], prm[..., 0], prm[..., 1], prm[..., 2],
                                 prm[..., 3], prm[..., 4])
        d = d - self.margin[scene][:, None, None]
        return np.where(self.moving_valid[scene][:, None, :], d, np.inf)

    def wall_distances(self, scene: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Free distance from centres p (m, 3) along each direction to the centre bounds -> (m, 26)."""
        lo = self.centre_lo[scene][:, None, :]
        hi = self.centre_hi[scene][:, None, :]
        u = DIRECTIONS[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(u > 0, (hi - p[:, None, :]) / u, np.where(u < 0, (lo - p[:, None, :]) / u, np.inf))
        return np.maximum(t.min(axis=2), 0.0)

    def cast(self, scene: np.ndarray, p: np.ndarray):
        """Ray casts from centres p (m, 3): (clearance at p (m,), exact where below ray_cap_m; free
        distance to obstacles or the floor (m, 26); free distance to the centre bounds (m, 26)); the free
        distances are capped at ray_cap_m."""
        cap = self.params.ray_cap_m
        c = self._ray_clearance(scene, p).astype(float)                   # (m, 26, k+1)
        c0 = c[:, 0, 0].copy()
        neg = c < 0.0
        has = neg.any(axis=2)
        first = np.argmax(neg, axis=2)                                  # (m, 26)
        prev = np.maximum(first - 1, 0)
        c_prev = np.take_along_axis(c, prev[..., None], axis=2)[..., 0]
        c_hit = np.take_along_axis(c, first[..., None], axis=2)[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(c_prev > c_hit, c_prev / (c_prev - c_hit), 0.0)
        t_hit = np.where(first == 0, 0.0, self.ray_t[prev] + self.params.ray_spacing_m * np.clip(frac, 0.0, 1.0))
        obstacle = np.where(has, t_hit, cap)
        wall = np.minimum(self.wall_distances(scene, p), cap)
        return c0, np.minimum(obstacle, cap), wall

    # -- state ---------------------------------------------------------------------------------------
    def moving_features(self, scene: np.ndarray, p: np.ndarray, v_self: np.ndarray, step_index: np.ndarray,
                        clearance: np.ndarray) -> np.ndarray:
        """(m, 14) features of the 2 nearest detected moving obstacles at steps ``step_index`` (m,),
        given the clearances at p (m, n_dyn_max). Velocity: finite difference of the last two observed
        positions (one step apart; zero at the first step), as IDWA estimates it (spec §3.4)."""
        prm = self.params
        m = p.shape[0]
        j = np.minimum(2 * np.asarray(step_index), len(self.half_times_s) - 1)
        jp = np.maximum(j - 2, 0)
        centres = self.moving_centres[scene, j]                         # (m, nd, 3)
        vel = np.where((j > 0)[:, None, None], (centres - self.moving_centres[scene, jp]) / prm.step_s, 0.0)
        key = np.where(clearance <= prm.sense_radius_m, clearance, np.inf)
        order = np.argsort(key, axis=1, kind="stable")[:, : prm.n_dynamic]
        out = np.zeros((m, 7 * prm.n_dynamic))
        rows = np.arange(m)
        for slot in range(min(prm.n_dynamic, order.shape[1])):
            i = order[:, slot]
            on = np.isfinite(key[rows, i])
            out[:, 7 * slot: 7 * slot + 3] = np.where(on[:, None], (centres[rows, i] - p) / prm.sense_radius_m, 0.0)
            out[:, 7 * slot + 3: 7 * slot + 6] = np.where(on[:, None], (vel[rows, i] - v_self) / prm.v_max_mps, 0.0)
            out[:, 7 * slot + 6] = on
        return out

    def states(self, scene: np.ndarray, p: np.ndarray, v_self: np.ndarray, rays: np.ndarray,
               step_index: np.ndarray, moving_clearance: np.ndarray) -> np.ndarray:
        """The 46-D states (m, 46) float32 (spec §9.1)."""
        prm = self.params
        s = np.empty((p.shape[0], STATE_DIM), dtype=np.float32)
        s[:, 0:3] = (self.goal[scene] - p) / self.scale[scene][:, None]
        s[:, 3:6] = v_self / prm.v_max_mps
        s[:, 6:32] = rays / prm.ray_cap_m
        s[:, 32:46] = self.moving_features(scene, p, v_self, step_index, moving_clearance)
        return s
