"""Segment (cable centre line) distances to an :class:`ObstacleSet` (spec §3.2): spheres in closed form,
cylinders and boxes by a convex 1-D minimisation along the segment with a certified stationary point."""
from __future__ import annotations

import numpy as np

from .. import validation
from .distances import align_points, as_points
from .obstacle_set import ObstacleSet
from .signed_distance import check_mode, signed_distance_core

__all__ = ["segment_distances", "min_segment_distances"]

_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0  # golden-section ratio 0.618...


def _sd_cylinder(px, py, pz, r, hz):
    """Signed distance to the vertical solid cylinder ρ <= r, |z| <= hz (offsets from its centre)."""
    sa = np.sqrt(px * px + py * py) - r
    sz = np.abs(pz) - hz
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    return np.sqrt(oa * oa + oz * oz) + np.minimum(np.maximum(sa, sz), 0.0)


def _sd_box(px, py, pz, hx, hy, hz):
    """Signed distance to the axis-aligned box |x| <= hx, |y| <= hy, |z| <= hz."""
    qx = np.abs(px) - hx
    qy = np.abs(py) - hy
    qz = np.abs(pz) - hz
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    oz = np.maximum(qz, 0.0)
    return np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def _box_stationary(t, ox, oy, oz, dx, dy, dz, hx, hy, hz):
    """Stationary point of the exterior squared distance on the piece containing t: with the set S of
    axes outside their slab at t, |q(t)|^2 = Σ_S (σ_i (o_i + t d_i) − h_i)^2 is quadratic in t."""
    num = np.zeros_like(t)
    den = np.zeros_like(t)
    for o, d, h in ((ox, dx, hx), (oy, dy, hy), (oz, dz, hz)):
        p = o + t * d
        sg = np.sign(p)
        act = np.abs(p) > h
        beta = np.where(act, sg * d, 0.0)
        num += (sg * o - h) * beta
        den += beta * beta
    return np.where(den > 0.0, -np.divide(num, den, out=np.zeros_like(num), where=den > 0.0), t)


def _cylinder_stationary(t, ox, oy, oz, dx, dy, dz, r, hz, newton_steps=3):
    """Stationary point of the exterior distance on the piece containing t: side piece in closed form
    (closest approach of the line to the axis); rim piece by Newton steps on (ρ − r)² + (|z| − hz)²."""
    dxy2 = dx * dx + dy * dy
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    rho = np.sqrt(px * px + py * py)
    side = (rho > r) & (np.abs(pz) <= hz) & (dxy2 > 0.0)
    t_side = -np.divide(ox * dx + oy * dy, dxy2, out=np.zeros_like(t), where=dxy2 > 0.0)
    rim = (rho > r) & (np.abs(pz) > hz)
    tn = t
    for _ in range(newton_steps):
        px, py, pz = ox + tn * dx, oy + tn * dy, oz + tn * dz
        rho = np.maximum(np.sqrt(px * px + py * py), 1e-300)
        rp = (px * dx + py * dy) / rho
        a = rho - r
        sg = np.sign(pz)
        b = np.abs(pz) - hz
        g1 = a * rp + b * sg * dz
        g2 = rp * rp + a * (dxy2 - rp * rp) / rho + dz * dz
        tn = tn - np.divide(g1, g2, out=np.zeros_like(g1), where=g2 > 0.0)
    return np.where(side, t_side, np.where(rim, tn, t))


def _convex_segment_min(f, stationary, lo, hi, length, tol_m, coarse_m=0.02):
    """min over t ∈ [lo, hi] ⊂ [0, 1] of a convex 1-Lipschitz (per metre of segment) f; flat (M,) arrays.

    1. Golden-section search (exact for convex functions) until every bracket is <= ``coarse_m``.
    2. ``stationary(t)`` proposes the exact minimiser of the smooth piece containing the current best
       point; it is accepted when convexity certifies it: f(t_s ± ε) >= f(t_s) with ε = tol_m (then
       the minimiser lies within ε of t_s, so f(t_s) − min f <= tol_m).
    3. Elements without a certificate continue golden-section search to bracket length <= tol_m.

    Returns the smallest value of f actually evaluated: never below the true minimum, at most
    ``tol_m`` above it.
    """
    m = lo.size
    if m == 0:
        return np.zeros(0)
    g = _INV_PHI
    best = np.minimum(f(lo, None), f(hi, None))
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1 = f(x1, None)
    f2 = f(x2, None)

    def iterations(width_m, target_m):
        return 0 if width_m <= target_m else int(np.ceil(np.log(target_m / width_m) / np.log(g)))

    def golden(n_iter, lo, hi, x1, x2, f1, f2, sel):
        for _ in range(n_iter):
            left = f1 <= f2                       # convex: a minimiser lies in [lo, x2]
            lo = np.where(left, lo, x1)
            hi = np.where(left, x2, hi)
            x_new = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
            f_new = f(x_new, sel)
            x1, x2 = np.where(left, x_new, x2), np.where(left, x1, x_new)
            f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
        return lo, hi, x1, x2, f1, f2

    w0 = float(np.max((hi - lo) * length))
    lo, hi, x1, x2, f1, f2 = golden(iterations(w0, coarse_m), lo, hi, x1, x2, f1, f2, None)
    best = np.minimum(best, np.minimum(f1, f2))
    # certificate step
    t_b = np.where(f1 <= f2, x1, x2)
    t_s = np.clip(stationary(t_b, None), lo, hi)
    eps = np.divide(tol_m, length, out=np.ones_like(length), where=length > 0.0)
    f_s = f(t_s, None)
    ok = (f(np.maximum(t_s - eps, lo), None) >= f_s) & (f(np.minimum(t_s + eps, hi), None) >= f_s)
    best = np.minimum(best, f_s)
    ok |= (hi - lo) * length <= tol_m
    if np.all(ok):
        return best
    sel = np.nonzero(~ok)[0]
    w = float(np.max((hi[sel] - lo[sel]) * length[sel]))
    *_, f1s, f2s = golden(iterations(w, tol_m), lo[sel], hi[sel], x1[sel], x2[sel], f1[sel], f2[sel], sel)
    best[sel] = np.minimum(best[sel], np.minimum(f1s, f2s))
    return best


def _round_mask(obstacles: ObstacleSet) -> np.ndarray:
    """Obstacles that are pure balls (spheres): their segment distance is closed-form."""
    o = obstacles
    return (o.half_xy_m[:, 0] == 0.0) & (o.half_xy_m[:, 1] == 0.0) & (o.radius_xy_m == 0.0) & (o.half_z_m == 0.0)


class _SegmentFrame:
    """Segments a + t·ab against obstacle centres, per component, broadcast to (*batch, n)."""

    def __init__(self, a: np.ndarray, b: np.ndarray, obstacles: ObstacleSet):
        (ax, ay, az), (cx, cy, cz), out = align_points(a, obstacles, "a")
        (bx, by, bz), _, _ = align_points(b, obstacles, "b")
        self.shape = out
        self.ab = (bx - ax, by - ay, bz - az)
        abx, aby, abz = self.ab
        l2 = abx * abx + aby * aby + abz * abz
        self.length = np.sqrt(l2)
        inv_l2 = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > 0.0)
        self.off = (ax - cx, ay - cy, az - cz)          # segment start relative to each centre
        ox, oy, oz = self.off
        self.t_c = np.clip(-(ox * abx + oy * aby + oz * abz) * inv_l2, 0.0, 1.0)
        ex = ox + self.t_c * abx
        ey = oy + self.t_c * aby
        ez = oz + self.t_c * abz
        self.u = np.sqrt(ex * ex + ey * ey + ez * ez)   # segment distance to each centre

    def gather(self, obstacles: ObstacleSet, mask: np.ndarray) -> dict:
        """Per-candidate flat arrays for the True entries of ``mask`` (shape self.shape)."""
        idx = np.nonzero(mask)
        take = lambda arr: np.broadcast_to(arr, self.shape)[idx]  # noqa: E731
        obs_i = idx[-1]
        o = obstacles
        rec = {"o": tuple(take(v) for v in self.off), "d": tuple(take(v) for v in self.ab),
               "length": take(self.length), "obs": obs_i}
        u = self.u[idx] if self.u.shape == self.shape else take(self.u)
        t_c = take(self.t_c)
        # Window: sd(p) >= |p - c| - D_G and min sd <= u - depth(c), so a minimiser has
        # |p - c| <= rho = u - depth + D_G, while |p(t) - c|^2 >= u^2 + L^2 (t - t_c)^2.
        rho = u - o.center_depths_m[obs_i] + o.bounding_radii_m[obs_i]
        half = np.divide(np.sqrt(np.maximum(rho * rho - u * u, 0.0)), rec["length"],
                         out=np.zeros_like(u), where=rec["length"] > 0.0)
        rec["lo"] = np.maximum(t_c - half, 0.0)
        rec["hi"] = np.minimum(t_c + half, 1.0)
        return rec


def _solve_candidates(recs, obstacles: ObstacleSet, tol_m: float) -> np.ndarray:
    """Exact (to tol_m) segment signed distances for gathered candidates of non-round obstacles."""
    cat = lambda key: np.concatenate([r[key] for r in recs]) if recs else np.zeros(0)  # noqa: E731
    obs_i = np.concatenate([r["obs"] for r in recs]).astype(np.intp) if recs else np.zeros(0, np.intp)
    if obs_i.size == 0:
        return np.zeros(0)
    ox, oy, oz = (np.concatenate([r["o"][k] for r in recs]) for k in range(3))
    dx, dy, dz = (np.concatenate([r["d"][k] for r in recs]) for k in range(3))
    length, lo, hi = cat("length"), cat("lo"), cat("hi")
    o = obstacles
    out = np.empty(obs_i.size)
    is_cyl = o.radius_xy_m[obs_i] > 0.0
    for group, cyl in ((np.nonzero(is_cyl)[0], True), (np.nonzero(~is_cyl)[0], False)):
        if group.size == 0:
            continue
        gx, gy, gz = ox[group], oy[group], oz[group]
        ex, ey, ez = dx[group], dy[group], dz[group]
        j = obs_i[group]
        hx, hy, r, hz = o.half_xy_m[j, 0], o.half_xy_m[j, 1], o.radius_xy_m[j], o.half_z_m[j]

        def pick(arr, sel):
            return arr if sel is None else arr[sel]

        if cyl:
            def f(t, sel):
                return _sd_cylinder(pick(gx, sel) + t * pick(ex, sel), pick(gy, sel) + t * pick(ey, sel),
                                    pick(gz, sel) + t * pick(ez, sel), pick(r, sel), pick(hz, sel))

            def stationary(t, sel):
                return _cylinder_stationary(t, gx, gy, gz, ex, ey, ez, r, hz)
        else:
            def f(t, sel):
                return _sd_box(pick(gx, sel) + t * pick(ex, sel), pick(gy, sel) + t * pick(ey, sel),
                               pick(gz, sel) + t * pick(ez, sel), pick(hx, sel), pick(hy, sel), pick(hz, sel))

            def stationary(t, sel):
                return _box_stationary(t, gx, gy, gz, ex, ey, ez, hx, hy, hz)

        out[group] = _convex_segment_min(f, stationary, lo[group], hi[group], length[group], tol_m)
    return out


def _chunks(a: np.ndarray, obstacles: ObstacleSet, chunk_size: int):
    """Split along the leading point axis (and the aligned obstacle batch axis) for cache-sized work."""
    n_pb = a.ndim - 1
    cb = obstacles.batch_shape
    if n_pb == 0 or len(cb) > n_pb or a.shape[0] <= chunk_size:
        yield slice(None), obstacles
        return
    slice_obs = len(cb) > 0 and cb[0] == a.shape[0]
    for start in range(0, a.shape[0], chunk_size):
        sl = slice(start, min(start + chunk_size, a.shape[0]))
        yield sl, (obstacles.sample(sl) if slice_obs else obstacles)


def _segment_inputs(a, b, obstacles: ObstacleSet, chunk_size):
    a = as_points(a, "a")
    b = as_points(b, "b")
    if a.shape != b.shape:
        raise ValueError(f"b: shape {b.shape} differs from a: {a.shape}")
    _, _, out_shape = align_points(a, obstacles, "a")
    chunk = int(chunk_size)
    if chunk < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size!r}")
    return a, b, out_shape, chunk


def segment_distances(a, b, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0, *,
                      method: str = "exact", tol_m: float = 1e-6, sample_spacing_m: float = 0.05,
                      chunk_size: int = 1024) -> np.ndarray:
    """Distance from segments [a, b] (..., 3) (cable centre lines) to every obstacle -> (..., n_obs).

    * ``mode="paper"`` (spec §3.2 table): distance from the obstacle's geometric centre to the
      segment, minus D_G.
    * ``mode="exact"``: min over the segment of the exact signed point distance (negative = the
      deepest point of the segment lies that far inside; this is a lower bound on the segment's
      translational penetration depth, the sign is exact).
      - ``method="exact"`` (default): spheres in closed form (segment–centre distance − r); cylinders and
        boxes by a convex 1-D minimisation along the segment (sd is convex along a line for a convex
        solid): golden-section search inside the window of t that can hold the minimiser, then a
        closed-form/Newton stationary point certified by convexity, else golden-section to the end.
        Never under-estimates; at most ``tol_m`` above the true value.
      - ``method="sampled"``: the spec's literal §3.2 rule [DESIGN CHOICE, superseded]: samples every
        ``sample_spacing_m`` (0.05 m) along each segment (both ends included), minimum taken;
        over-estimates by up to half the spacing.
    """
    check_mode(mode)
    o = obstacles
    a, b, out_shape, chunk = _segment_inputs(a, b, o, chunk_size)
    if method not in ("exact", "sampled"):
        raise ValueError(f"method: expected 'exact' or 'sampled', got {method!r}")
    tol = validation.positive(tol_m, "tol_m")
    out = np.empty(out_shape)
    if o.n_obstacles == 0:
        return out
    round_ = _round_mask(o)
    recs, positions = [], []
    flat_index = np.arange(out.size).reshape(out_shape)
    for sl, obs in _chunks(a, o, chunk):
        seg = _SegmentFrame(a[sl], b[sl], obs)
        if mode == "paper":
            out[sl] = seg.u - o.bounding_radii(cuboid_divisor)
        elif method == "sampled":
            spacing = validation.positive(sample_spacing_m, "sample_spacing_m")
            n = int(np.ceil(float(np.max(seg.length, initial=0.0)) / spacing)) + 1
            step = np.divide(spacing, seg.length, out=np.ones_like(seg.length), where=seg.length > 0.0)
            best = np.full(seg.shape, np.inf)
            (ox, oy, oz), (dx, dy, dz) = seg.off, seg.ab
            for k in range(n):
                t = np.minimum(k * step, 1.0)
                best = np.minimum(best, signed_distance_core(
                    ox + t * dx, oy + t * dy, oz + t * dz, o.half_xy_m[:, 0], o.half_xy_m[:, 1],
                    o.radius_xy_m, o.half_z_m, o.rounding_m))
            out[sl] = best
        else:
            out[sl] = seg.u - o.rounding_m       # exact for spheres
            mask = np.broadcast_to(~round_, seg.shape)
            recs.append(seg.gather(o, mask))
            positions.append(flat_index[sl][mask])
    if recs:
        out.reshape(-1)[np.concatenate(positions)] = _solve_candidates(recs, o, tol)
    return out


def min_segment_distances(a, b, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0, *,
                          tol_m: float = 1e-6, chunk_size: int = 1024):
    """Nearest obstacle to each segment: (distance (...,), index (...,)); +inf and −1 if there are none.

    Same values as ``segment_distances(...)`` reduced with min/argmin, but in exact mode only the
    obstacles whose lower bound (centre distance − D_G) does not exceed the smallest upper bound
    (centre distance − depth of the centre) are evaluated exactly; the others cannot be the minimum.
    """
    check_mode(mode)
    o = obstacles
    a, b, out_shape, chunk = _segment_inputs(a, b, o, chunk_size)
    if o.n_obstacles == 0:
        return np.full(out_shape[:-1], np.inf), np.full(out_shape[:-1], -1, dtype=np.int64)
    tol = validation.positive(tol_m, "tol_m")
    d = np.empty(out_shape)
    round_ = _round_mask(o)
    recs, positions = [], []
    flat_index = np.arange(d.size).reshape(out_shape)
    for sl, obs in _chunks(a, o, chunk):
        seg = _SegmentFrame(a[sl], b[sl], obs)
        u = seg.u
        if mode == "paper":
            d[sl] = u - o.bounding_radii(cuboid_divisor)
            continue
        upper = u - o.center_depths_m
        lower = u - o.bounding_radii_m
        candidates = np.broadcast_to((lower <= np.min(upper, axis=-1, keepdims=True)) & ~round_, seg.shape)
        d[sl] = np.where(round_, u - o.rounding_m, np.inf)
        recs.append(seg.gather(o, candidates))
        positions.append(flat_index[sl][candidates])
    if recs:
        d.reshape(-1)[np.concatenate(positions)] = _solve_candidates(recs, o, tol)
    idx = np.argmin(d, axis=-1)
    return np.take_along_axis(d, idx[..., None], axis=-1)[..., 0], idx

