"""Moving-obstacle tracker for IDWA: noisy observations, velocity estimate, constant-velocity prediction.

Spec §3.4 ("obstacles within the sensing radius R_sense are detected; their velocity is estimated by a
finite difference of the last two observed positions, and the future position is predicted at constant
velocity") and §6.5 (perception once per IDWA cycle E).

Observation model [DESIGN CHOICE, the paper gives none]:

* At the tracker's rate (default 2 Hz = once per IDWA cycle E = 0.5 s, §6.5) every moving obstacle whose
  surface lies within ``sensing_radius_m`` of the payload centre (exact point-to-solid distance, spec §3.2)
  is observed. The observation is the obstacle's true reference point (the point its ``from``/``to`` refer
  to, §3.4) plus independent Gaussian noise N(0, σ² I₃) drawn from the injected generator.
* A track keeps the last ``window`` observations. Velocity = least-squares slope through them; with the
  spec default ``window = 2`` this is exactly the finite difference of the last two observations. The
  position estimate at the last observation time is the fitted line's value there (= the last observation
  for ``window = 2``). A track with one observation has velocity 0 (treated as static until re-observed).
* A track that has not been re-observed for ``max_age_s`` is dropped (the obstacle left R_sense).

Pure numpy, frozen dataclasses; the tracker is immutable: :meth:`ObstacleTracker.observe` returns a new
tracker and never modifies its input.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence, Tuple

import numpy as np

from mcss_core.geometry import ObstacleSet, point_distances
from mcss_core.validation import integer, non_negative, number, positive
from mcss_core.validation import rng as check_rng

from mcss_planning.param_checks import check_fields

__all__ = ["TrackerParams", "Track", "ObstacleTracker", "PredictedObstacles"]


@dataclass(frozen=True)
class TrackerParams:
    """Tracker settings (spec §3.4, §6.1; all [DESIGN CHOICE] except R_sense, which is §6.1).

    * ``rate_hz``: observation rate, default 2 Hz (one observation per IDWA cycle E = 0.5 s, §6.5).
    * ``noise_std_m``: per-axis standard deviation of the position noise, default 0.01 m.
    * ``sensing_radius_m``: R_sense, default 2.0 m (lab 0.5 m).
    * ``window``: observations used for the velocity estimate; 2 = the spec's finite difference of the
      last two observations (default); > 2 = least-squares slope over that many (option).
    * ``max_age_s``: a track not re-observed for this long is dropped, default 1.0 s.
    """

    rate_hz: float = 2.0
    noise_std_m: float = 0.01
    sensing_radius_m: float = 2.0
    window: int = 2
    max_age_s: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, ("rate_hz", "sensing_radius_m", "max_age_s"), positive)
        check_fields(self, ("noise_std_m",), non_negative)
        check_fields(self, ("window",), integer, ge=2)

    @classmethod
    def lab(cls, **overrides) -> "TrackerParams":
        """Laboratory rig defaults (spec §1.3/§6.1): R_sense 0.5 m, noise scaled to 0.002 m."""
        kw = dict(sensing_radius_m=0.5, noise_std_m=0.002)
        kw.update(overrides)
        return cls(**kw)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True, eq=False)
class Track:
    """Observation history of one moving obstacle (index into the scenario's dynamic obstacles)."""

    obstacle_id: str
    index: int
    times_s: np.ndarray       # (k,) increasing
    positions_m: np.ndarray   # (k, 3) observed reference points

    @property
    def last_time_s(self) -> float:
        return float(self.times_s[-1])

    def fit(self) -> Tuple[np.ndarray, np.ndarray]:
        """(position at the last observation time (3,), velocity (3,)) by least squares (§3.4).

        Two observations: exactly the finite difference (z_k − z_{k−1}) / (t_k − t_{k−1}) and z_k.
        """
        t = self.times_s
        z = self.positions_m
        if t.size < 2:
            return z[-1].copy(), np.zeros(3)
        tc = t - t.mean()
        denom = float(np.dot(tc, tc))
        zbar = z.mean(axis=0)
        vel = (tc @ (z - zbar)) / denom
        pos = zbar + vel * (t[-1] - t.mean())
        return pos, vel


@dataclass(frozen=True, eq=False)
class PredictedObstacles:
    """Detected moving obstacles with constant-velocity prediction (spec §3.4).

    ``obstacles`` is an unbatched ObstacleSet whose reference points are the estimated positions at the
    per-obstacle estimate times ``t_ref_s`` (n,); ``velocities_mps`` (n, 3).
    """

    ids: Tuple[str, ...]
    obstacles: ObstacleSet
    t_ref_s: np.ndarray
    velocities_mps: np.ndarray

    def __post_init__(self) -> None:
        n = self.obstacles.n_obstacles
        if self.obstacles.is_batched:
            raise ValueError("obstacles: expected an unbatched ObstacleSet")
        t = np.array(self.t_ref_s, dtype=float).reshape(-1)
        v = np.array(self.velocities_mps, dtype=float).reshape(-1, 3) if n else np.zeros((0, 3))
        if len(self.ids) != n or t.shape != (n,) or v.shape != (n, 3):
            raise ValueError(f"PredictedObstacles: ids/t_ref_s/velocities_mps must describe {n} obstacles")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("PredictedObstacles: t_ref_s and velocities_mps must be finite")
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "ids", tuple(self.ids))
        object.__setattr__(self, "t_ref_s", t)
        object.__setattr__(self, "velocities_mps", v)

    @classmethod
    def empty(cls) -> "PredictedObstacles":
        return cls((), ObstacleSet.empty(), np.zeros(0), np.zeros((0, 3)))

    @classmethod
    def from_truth(cls, dynamic_obstacles: Sequence, t_s: float) -> "PredictedObstacles":
        """Oracle prediction: true positions and velocities at ``t_s`` (for tests and comparisons)."""
        dyn = tuple(dynamic_obstacles)
        if not dyn:
            return cls.empty()
        base = ObstacleSet.from_shapes([d.shape for d in dyn])
        refs = np.stack([np.asarray(d.position_at(float(t_s)), dtype=float) for d in dyn])
        vels = np.stack([np.asarray(d.velocity_at(float(t_s)), dtype=float) for d in dyn])
        return cls(tuple(d.id for d in dyn), base.at_positions(refs), np.full(len(dyn), float(t_s)), vels)

    @property
    def n_obstacles(self) -> int:
        return self.obstacles.n_obstacles

    def reference_points_at(self, times_s) -> np.ndarray:
        """Predicted reference points (T, n, 3) at times (T,) (constant velocity)."""
        t = np.asarray(times_s, dtype=float).reshape(-1)
        dt = t[:, None] - self.t_ref_s[None, :]
        return self.obstacles.reference_points_m[None] + dt[..., None] * self.velocities_mps[None]

    def centers_at(self, times_s) -> np.ndarray:
        """Predicted geometric centres (T, n, 3)."""
        return self.reference_points_at(times_s) + self.obstacles.reference_offsets_m

    def at_times(self, times_s) -> ObstacleSet:
        """Batched ObstacleSet (batch shape (T,)) of the predicted obstacles."""
        return self.obstacles.at_positions(self.reference_points_at(times_s))


@dataclass(frozen=True, eq=False)
class ObstacleTracker:
    """Immutable tracker state; :meth:`observe` returns the updated tracker (spec §3.4)."""

    params: TrackerParams = field(default_factory=TrackerParams)
    tracks: Tuple[Track, ...] = ()
    last_observation_s: float = -math.inf

    def due(self, t_s: float) -> bool:
        """True when an observation is due at ``t_s`` (rate ``params.rate_hz``)."""
        return float(t_s) >= self.last_observation_s + self.params.period_s - 1e-9

    def observe(self, t_s: float, payload_position_m, dynamic_obstacles: Sequence,
                rng: np.random.Generator) -> "ObstacleTracker":
        """Observe every obstacle within R_sense at ``t_s`` and return the updated tracker.

        ``dynamic_obstacles``: the scenario's DynamicObstacle objects (true motion, ``position_at``).
        Noise is drawn from ``rng`` (one 3-vector per detected obstacle, in obstacle order).
        """
        check_rng(rng)
        t = number(t_s, "t_s")
        if t <= self.last_observation_s:
            raise ValueError(f"t_s: observation times must increase (last {self.last_observation_s}, got {t})")
        p = np.asarray(payload_position_m, dtype=float).reshape(3)
        dyn = tuple(dynamic_obstacles)
        by_index = {tr.index: tr for tr in self.tracks}
        new_tracks = []
        if dyn:
            base = ObstacleSet.from_shapes([d.shape for d in dyn])
            refs = np.stack([np.asarray(d.position_at(t), dtype=float) for d in dyn])
            dist = point_distances(p, base.at_positions(refs), "exact")        # surface distance (n,)
            for i, d in enumerate(dyn):
                old = by_index.pop(i, None)
                if dist[i] <= self.params.sensing_radius_m:
                    z = refs[i] + self.params.noise_std_m * rng.standard_normal(3)
                    if old is None:
                        times, pos = np.array([t]), z[None]
                    else:
                        times = np.append(old.times_s, t)[-self.params.window:]
                        pos = np.vstack([old.positions_m, z])[-self.params.window:]
                    times.setflags(write=False)
                    pos.setflags(write=False)
                    new_tracks.append(Track(d.id, i, times, pos))
                elif old is not None and t - old.last_time_s <= self.params.max_age_s:
                    new_tracks.append(old)
        return ObstacleTracker(self.params, tuple(sorted(new_tracks, key=lambda tr: tr.index)), t)

    def predict(self, dynamic_obstacles: Sequence) -> PredictedObstacles:
        """Detected obstacles with their estimated states (shapes taken from ``dynamic_obstacles``)."""
        if not self.tracks:
            return PredictedObstacles.empty()
        dyn = tuple(dynamic_obstacles)
        base = ObstacleSet.from_shapes([dyn[tr.index].shape for tr in self.tracks])
        fits = [tr.fit() for tr in self.tracks]
        refs = np.stack([f[0] for f in fits])
        vels = np.stack([f[1] for f in fits])
        return PredictedObstacles(tuple(tr.obstacle_id for tr in self.tracks), base.at_positions(refs),
                                  np.array([tr.last_time_s for tr in self.tracks]), vels)
