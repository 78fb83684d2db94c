"""The global path Γ as IDWA follows it: an arc-length parametrised polyline (spec §6.4, §6.5).

Points and tangents at arc lengths, the projection onto the unpassed part (s >= s_min) and the
cost-to-go of the stuck detector.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from mcss_core.validation import array

__all__ = ["GlobalPath"]


@dataclass(frozen=True, eq=False)
class GlobalPath:
    """The global path Γ as a polyline with arc-length parametrisation (spec §6.4, §6.5).

    Consecutive duplicate points are removed; at least two distinct points are required.
    """

    points_m: np.ndarray

    def __post_init__(self) -> None:
        p = array(self.points_m, "global_path_points", (None, 3))
        if p.shape[0] < 2:
            raise ValueError(f"global_path_points: expected shape (M >= 2, 3), got {p.shape}")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-12])
        p = p[keep].copy()
        if p.shape[0] < 2:
            raise ValueError("global_path_points: the path has zero length")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        for name, arr in (("points_m", p), ("_seg", seg), ("_arc", arc)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def length_m(self) -> float:
        return float(self._arc[-1])

    @property
    def arc_lengths_m(self) -> np.ndarray:
        return self._arc

    @property
    def start_m(self) -> np.ndarray:
        return self.points_m[0]

    @property
    def end_m(self) -> np.ndarray:
        return self.points_m[-1]

    def point_at(self, s_m) -> np.ndarray:
        """Path point(s) at arc length(s) s (clipped to [0, L]): scalar -> (3,), (K,) -> (K, 3)."""
        s = np.clip(np.asarray(s_m, dtype=float), 0.0, self.length_m)
        flat = s.reshape(-1)
        out = np.stack([np.interp(flat, self._arc, self.points_m[:, k]) for k in range(3)], axis=-1)
        return out.reshape(s.shape + (3,))

    def tangent_at(self, s_m: float) -> np.ndarray:
        """Unit tangent of the segment containing arc length s (3,)."""
        s = float(np.clip(s_m, 0.0, self.length_m))
        i = int(np.clip(np.searchsorted(self._arc, s, side="right") - 1, 0, self._seg.size - 1))
        return (self.points_m[i + 1] - self.points_m[i]) / self._seg[i]

    def project(self, point_m, s_min_m: float = 0.0) -> Tuple[float, float]:
        """Closest point of the unpassed part s >= s_min: (s*, distance) (spec §6.4)."""
        q = np.asarray(point_m, dtype=float).reshape(3)
        s_min = float(np.clip(s_min_m, 0.0, self.length_m))
        a = self.points_m[:-1]
        d = self.points_m[1:] - a
        u = np.einsum("ij,ij->i", q - a, d) / (self._seg ** 2)
        u_lo = np.clip((s_min - self._arc[:-1]) / self._seg, 0.0, 1.0)
        valid = self._arc[1:] >= s_min - 1e-12
        u = np.clip(u, u_lo, 1.0)
        foot = a + u[:, None] * d
        dist = np.linalg.norm(q - foot, axis=1)
        dist = np.where(valid, dist, np.inf)
        i = int(np.argmin(dist))
        return float(self._arc[i] + u[i] * self._seg[i]), float(dist[i])

    def cost_to_go(self, point_m, s_min_m: float = 0.0) -> Tuple[float, float]:
        """(cost-to-go (L − s*) + ‖p − Γ(s*)‖, s*): the progress measure of the stuck detector."""
        s, dist = self.project(point_m, s_min_m)
        return (self.length_m - s) + dist, s
