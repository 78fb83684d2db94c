"""Reproducible static-obstacle generator and the shipped scenario set (spec §10.7; also §10.2, §10.3, §10.6,
§10.9, §3.4).

The paper gives only obstacle counts, so every static layout is generated [DESIGN CHOICE, spec §10.7]::

    rng = default_rng(seed); repeat (at most max_tries attempts) until valid:
      obstacles = []
      while len(obstacles) < n:                 # one candidate per iteration, drawn in this order:
        type ~ uniform{sphere, cylinder, cuboid}            rng.integers(3)
        t ~ U(0.15, 0.85)                                   rng.uniform
        c = q_s + t (q_e - q_s) + N(0, [0.6, 0.6, 0.5])     rng.normal (3 values)
        sphere r ~ U(0.20, 0.40); cylinder r ~ U(0.15, 0.30) then h ~ U(0.4, 0.9); cuboid edges ~ U(0.3, 0.7)^3
        (all lengths, including the noise, are multiplied by `length_scale`; then rounded to
         `round_decimals` — the rules below are evaluated on the rounded obstacle, so rounding never breaks
         them). c is the geometric centre (a cylinder's bottom centre is c - [0, 0, h/2]).
        R = bounding size (Table 1, /2 for cuboids)
        reject if c_z - R < 0, c outside the box, |c - q_s| or |c - q_e| < R + D_C + 0.3·length_scale,
               or |c - c'| < R + R' + gap for an accepted obstacle c' (bounding spheres)
      valid iff >= min_block of the FIRST 6 obstacles have a bounding sphere intersecting the segment
               q_s q_e inflated by D_C (distance(c, segment) < R + D_C),
            and a 26-connected A* on a voxel lattice (spacing voxel_m, obstacles inflated by D_C using the
               exact point-to-solid distance of §3.2 "exact" mode) connects q_s to q_e.
    The scenario with n' < n obstacles is the first n' obstacles (nested sets).

A* details [DESIGN CHOICE]: lattice nodes at ``workspace.min + i·voxel_m`` covering the closed box; a node is
blocked when its exact distance to some obstacle solid is < D_C (Eq. 7 with D_G = 0); start and goal connect
to their nearest lattice node by a straight segment; diagonal moves between free nodes are allowed; the
heuristic is the (consistent) 3-D octile distance. The reported length is start→node + lattice path +
node→goal.

Pure module (numpy only, no ROS). Randomness only from ``numpy.random.default_rng(seed)``.
"""
from __future__ import annotations

import argparse
import heapq
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from mcss_core import validation
from mcss_core.config import (ConfigError, DynamicObstacle, Scenario, Workspace, dump_scenario_text,
                              load_rig, save_scenario)
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Shape, Sphere, bounding_radius, point_distances

__all__ = [
    "GenerationError",
    "GeneratedLayout",
    "AStarResult",
    "point_solid_distances",
    "corridor_blocking",
    "voxel_astar",
    "generate_layout",
    "generate_obstacles",
    "build_shipped_scenarios",
    "SHIPPED_NAMES",
    "main",
]

# Sampling distributions of spec §10.7 (metres at length_scale = 1).
_CORRIDOR_T = (0.15, 0.85)
_NOISE_SIGMA_M = (0.6, 0.6, 0.5)
_SPHERE_R_M = (0.20, 0.40)
_CYLINDER_R_M = (0.15, 0.30)
_CYLINDER_H_M = (0.4, 0.9)
_CUBOID_EDGE_M = (0.3, 0.7)
_ENDPOINT_EXTRA_M = 0.3
_TYPES = ("sphere", "cylinder", "cuboid")
_FIRST_K = 6
_MAX_NODES = 5_000_000


class GenerationError(RuntimeError):
    """No valid layout was found within the allowed attempts."""


# ---------------------------------------------------------------------------------------------------------
# Geometry helpers (vectorised over points)
# ---------------------------------------------------------------------------------------------------------

def point_solid_distances(points, shapes: Sequence[Shape], *, chunk: int = 32768) -> np.ndarray:
    """Minimum exact (signed) point-to-solid distance over ``shapes`` for points (..., 3); +inf if none.

    Uses :func:`mcss_core.geometry.point_distances` (``mode="exact"``, §3.2), in chunks of ``chunk``
    points to bound memory.
    """
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points: expected shape (..., 3), got {p.shape}")
    flat = p.reshape(-1, 3)
    out = np.full(flat.shape[0], np.inf)
    if len(shapes) and flat.shape[0]:
        obs = ObstacleSet.from_shapes(shapes)
        for i in range(0, flat.shape[0], chunk):
            out[i:i + chunk] = point_distances(flat[i:i + chunk], obs, mode="exact").min(axis=-1)
    return out.reshape(p.shape[:-1])


def _point_segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points c (..., 3) to the segment [a, b]."""
    ab = b - a
    denom = float(ab @ ab)
    if denom == 0.0:
        return np.linalg.norm(c - a, axis=-1)
    t = np.clip(((c - a) @ ab) / denom, 0.0, 1.0)
    return np.linalg.norm(c - (a + t[..., None] * ab), axis=-1)


def corridor_blocking(shapes: Sequence[Shape], start, goal, object_clearance_m: float) -> np.ndarray:
    """Bool per shape: its bounding sphere meets the segment start–goal inflated by D_C (§10.7)."""
    if len(shapes) == 0:
        return np.zeros(0, dtype=bool)
    c = np.array([s.geometric_center_m for s in shapes])
    r = np.array([bounding_radius(s) for s in shapes])
    d = _point_segment_distance(c, np.asarray(start, float), np.asarray(goal, float))
    return d < r + object_clearance_m


# ---------------------------------------------------------------------------------------------------------
# 26-connected voxel A*
# ---------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AStarResult:
    """Result of :func:`voxel_astar`. ``path_m`` is (K, 3): start, lattice nodes, goal (None if no path)."""

    found: bool
    length_m: float
    path_m: Optional[np.ndarray]
    expanded: int
    reason: str = ""


def _lattice(workspace: Workspace, voxel_m: float) -> Tuple[np.ndarray, Tuple[int, int, int]]:
    lo = np.asarray(workspace.min_m)
    counts = np.floor(workspace.size_m / voxel_m + 1e-9).astype(int) + 1
    if int(np.prod(counts)) > _MAX_NODES:
        raise ValueError(f"voxel_m: {voxel_m} gives {int(np.prod(counts))} lattice nodes (limit {_MAX_NODES})")
    return lo, (int(counts[0]), int(counts[1]), int(counts[2]))


def voxel_astar(shapes: Sequence[Shape], start, goal, workspace: Workspace, object_clearance_m: float,
                voxel_m: float = 0.1) -> AStarResult:
    """Shortest 26-connected lattice path from ``start`` to ``goal`` avoiding obstacles inflated by D_C.

    Occupancy uses the exact point-to-solid distance (blocked iff distance < D_C). Vectorised occupancy,
    heapq A* with the 3-D octile heuristic over a padded flat grid. See the module docstring for the exact
    lattice conventions.
    """
    qs = np.asarray(start, dtype=float)
    qe = np.asarray(goal, dtype=float)
    lo, (nx, ny, nz) = _lattice(workspace, voxel_m)
    xs = lo[0] + voxel_m * np.arange(nx)
    ys = lo[1] + voxel_m * np.arange(ny)
    zs = lo[2] + voxel_m * np.arange(nz)
    pts = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1)
    blocked_core = point_solid_distances(pts, shapes) < object_clearance_m
    # Pad by one blocked layer so neighbour indices never leave the array.
    px, py, pz = nx + 2, ny + 2, nz + 2
    blocked = np.ones((px, py, pz), dtype=bool)
    blocked[1:-1, 1:-1, 1:-1] = blocked_core

    def nearest(q: np.ndarray) -> Tuple[int, int, int]:
        idx = np.clip(np.rint((q - lo) / voxel_m).astype(int), 0, [nx - 1, ny - 1, nz - 1])
        return int(idx[0]), int(idx[1]), int(idx[2])

    si, gi = nearest(qs), nearest(qe)
    if blocked_core[si]:
        return AStarResult(False, math.inf, None, 0, "start node blocked")
    if blocked_core[gi]:
        return AStarResult(False, math.inf, None, 0, "goal node blocked")

    def flat(i: Tuple[int, int, int]) -> int:
        return ((i[0] + 1) * py + (i[1] + 1)) * pz + (i[2] + 1)

    s, g_node = flat(si), flat(gi)
    # Heuristic for all nodes at once (voxel units): sorted |d| = a >= b >= c -> √3 c + √2 (b-c) + (a-b).
    ii, jj, kk = np.meshgrid(np.arange(px) - (gi[0] + 1), np.arange(py) - (gi[1] + 1),
                             np.arange(pz) - (gi[2] + 1), indexing="ij")
    dd = np.sort(np.abs(np.stack([ii, jj, kk], axis=-1)), axis=-1).astype(float)
    h_arr = math.sqrt(3.0) * dd[..., 0] + math.sqrt(2.0) * (dd[..., 1] - dd[..., 0]) + (dd[..., 2] - dd[..., 1])
    h = h_arr.ravel().tolist()
    blk = bytearray(blocked.ravel().astype(np.uint8).tobytes())
    nbrs = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for dk in (-1, 0, 1):
                m = abs(di) + abs(dj) + abs(dk)
                if m:
                    nbrs.append(((di * py + dj) * pz + dk, math.sqrt(m)))
    size = px * py * pz
    gscore: Dict[int, float] = {s: 0.0}
    parent: Dict[int, int] = {}
    closed = bytearray(size)
    heap = [(h[s], 0.0, s)]
    expanded = 0
    push, pop = heapq.heappush, heapq.heappop
    found = False
    while heap:
        _, gu, u = pop(heap)
        if closed[u]:
            continue
        if u == g_node:
            found = True
            break
        closed[u] = 1
        expanded += 1
        for off, cost in nbrs:
            v = u + off
            if blk[v] or closed[v]:
                continue
            ng = gu + cost
            if ng < gscore.get(v, math.inf):
                gscore[v] = ng
                parent[v] = u
                push(heap, (ng + h[v], ng, v))
    if not found:
        return AStarResult(False, math.inf, None, expanded, "no lattice path")
    nodes = [g_node]
    while nodes[-1] != s:
        nodes.append(parent[nodes[-1]])
    nodes.reverse()
    idx = np.array(np.unravel_index(np.array(nodes), (px, py, pz))).T - 1
    lattice_pts = lo + voxel_m * idx
    path = np.vstack([qs, lattice_pts, qe])
    length = (gscore[g_node] * voxel_m + float(np.linalg.norm(lattice_pts[0] - qs))
              + float(np.linalg.norm(qe - lattice_pts[-1])))
    return AStarResult(True, length, path, expanded)


# ---------------------------------------------------------------------------------------------------------
# Generator (§10.7)
# ---------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GeneratedLayout:
    """A valid layout: the obstacles (in generation order), diagnostics and the A* check."""

    obstacles: Tuple[Shape, ...]
    seed: int
    attempts: int
    n_blocking_first6: int
    astar_path_length_m: float
    astar_path_m: np.ndarray
    parameters: Dict[str, Any]


def _check_point(value, name: str, workspace: Workspace) -> np.ndarray:
    p = validation.vector3(value, name)
    if not bool(workspace.contains(p)):
        raise ValueError(f"{name}: {p.tolist()} lies outside the workspace {workspace.min_m}..{workspace.max_m}")
    return p


def _rounder(decimals: Optional[int]):
    if decimals is None:
        return float
    return lambda x: round(float(x), decimals) + 0.0  # + 0.0 turns -0.0 into 0.0


def _sample_candidate(rng: np.random.Generator, qs: np.ndarray, qe: np.ndarray, scale: float, rnd):
    """Draw one candidate (draw order as in the module docstring), rounded.

    Returns (kind, reference point, sizes, geometric centre, bounding radius) as Python floats so the
    rejection rules run without per-candidate numpy overhead; the arithmetic equals the Shape properties.
    """
    kind = _TYPES[int(rng.integers(3))]
    t = rng.uniform(*_CORRIDOR_T)
    c = qs + t * (qe - qs) + rng.normal(0.0, scale * np.asarray(_NOISE_SIGMA_M))
    cx, cy, cz = rnd(c[0]), rnd(c[1]), c[2]
    if kind == "sphere":
        r = rnd(scale * rng.uniform(*_SPHERE_R_M))
        z = rnd(cz)
        return kind, (cx, cy, z), (r,), (cx, cy, z), r
    if kind == "cylinder":
        r = rnd(scale * rng.uniform(*_CYLINDER_R_M))
        h = rnd(scale * rng.uniform(*_CYLINDER_H_M))
        zb = rnd(cz - 0.5 * h)
        return kind, (cx, cy, zb), (r, h), (cx, cy, zb + 0.5 * h), math.sqrt(0.25 * h ** 2 + r ** 2)
    edges = scale * rng.uniform(*_CUBOID_EDGE_M, size=3)
    e = (rnd(edges[0]), rnd(edges[1]), rnd(edges[2]))
    z = rnd(cz)
    return kind, (cx, cy, z), e, (cx, cy, z), 0.5 * math.sqrt(sum(x * x for x in e))


def _make_shape(kind: str, ref: Tuple[float, float, float], sizes: Tuple[float, ...]) -> Shape:
    if kind == "sphere":
        return Sphere(ref, sizes[0])
    if kind == "cylinder":
        return Cylinder(ref, sizes[0], sizes[1])
    return Cuboid(ref, sizes)


def generate_layout(seed: int, n: int, start, goal, workspace: Workspace, object_clearance_m: float,
                    gap_m: float = 0.55, min_block: int = 3, voxel_m: float = 0.1, max_tries: int = 1000, *,
                    length_scale: float = 1.0, round_decimals: Optional[int] = 4,
                    max_candidates: int = 20000, rig=None) -> GeneratedLayout:
    """Run the §10.7 generator and return the layout with its diagnostics (see the module docstring).

    DESIGN CHOICE keyword options (spec defaults): ``gap_m=0.55``, ``min_block=3``, ``voxel_m=0.1``.
    ``length_scale`` multiplies the sampling distributions (sizes, corridor noise) and the 0.3 m endpoint
    clearance, for scaled rigs such as the lab (0.231); ``gap_m``/``voxel_m`` are taken as given.
    ``round_decimals`` rounds every obstacle coordinate/size when drawn (None: no rounding).
    ``max_candidates`` bounds the candidate draws of one attempt (an attempt that cannot place n obstacles
    is invalid). Raises :class:`GenerationError` if no valid layout is found in ``max_tries`` attempts.

    ``rig`` [DESIGN CHOICE, not in spec §10.7]: when given, a layout is also rejected if, with the rig's
    least-variance robot ends at the start or the goal (spec §2.5), a cable (capsule) or a robot-end sphere
    comes within the safety margin of an obstacle (exact geometry). Without it the payload can be clear at
    the start while a cable runs through an obstacle, and no motion can then start collision-free.
    """
    seed = validation.integer(seed, "seed", ge=0)
    n = validation.integer(n, "n", ge=1)
    if not isinstance(workspace, Workspace):
        raise ValueError(f"workspace: expected a Workspace, got {type(workspace).__name__}")
    qs = _check_point(start, "start", workspace)
    qe = _check_point(goal, "goal", workspace)
    dc = validation.number(object_clearance_m, "object_clearance_m", ge=0.0)
    gap = validation.number(gap_m, "gap_m", ge=0.0)
    min_block = validation.integer(min_block, "min_block", ge=0)
    if min_block > min(_FIRST_K, n):
        raise ValueError(f"min_block: {min_block} can never be met by the first {min(_FIRST_K, n)} obstacles")
    voxel = validation.number(voxel_m, "voxel_m", gt=0.0)
    _lattice(workspace, voxel)  # size check up front
    max_tries = validation.integer(max_tries, "max_tries", ge=1)
    scale = validation.number(length_scale, "length_scale", gt=0.0)
    if round_decimals is not None:
        round_decimals = validation.integer(round_decimals, "round_decimals", ge=0)
    max_candidates = validation.integer(max_candidates, "max_candidates", ge=1)
    rnd = _rounder(round_decimals)
    endpoint_extra = _ENDPOINT_EXTRA_M * scale

    endpoint_cables = None if rig is None else _endpoint_cables(rig, qs, qe)
    lo, hi = workspace.min_m, workspace.max_m
    qs_t, qe_t = tuple(qs.tolist()), tuple(qe.tolist())
    rng = np.random.default_rng(seed)
    for attempt in range(1, max_tries + 1):
        obstacles: List[Shape] = []
        centers: List[Tuple[float, float, float]] = []
        radii: List[float] = []
        draws = 0
        while len(obstacles) < n and draws < max_candidates:
            draws += 1
            kind, ref, sizes, c, r = _sample_candidate(rng, qs, qe, scale, rnd)
            if c[2] - r < 0.0 or not all(lo[i] <= c[i] <= hi[i] for i in range(3)):
                continue
            if math.dist(c, qs_t) < r + dc + endpoint_extra or math.dist(c, qe_t) < r + dc + endpoint_extra:
                continue
            if any(math.dist(c, c2) < r + r2 + gap for c2, r2 in zip(centers, radii)):
                continue
            obstacles.append(_make_shape(kind, ref, sizes))
            centers.append(c)
            radii.append(r)
        if len(obstacles) < n:
            continue
        n_block = int(np.count_nonzero(corridor_blocking(obstacles[:_FIRST_K], qs, qe, dc)))
        if n_block < min_block:
            continue
        if endpoint_cables is not None and not endpoint_cables(obstacles):
            continue
        res = voxel_astar(obstacles, qs, qe, workspace, dc, voxel)
        if not res.found:
            continue
        params = {"n": n, "object_clearance_m": dc, "gap_m": gap, "min_block": min_block, "voxel_m": voxel,
                  "max_tries": max_tries, "length_scale": scale, "round_decimals": round_decimals,
                  "max_candidates": max_candidates, "endpoint_cables_clear_for_rig": None if rig is None else rig.name}
        return GeneratedLayout(tuple(obstacles), seed, attempt, n_block, res.length_m, res.path_m, params)
    raise GenerationError(f"no valid layout for seed {seed} with {n} obstacles in {max_tries} attempts")


def _endpoint_cables(rig, qs: np.ndarray, qe: np.ndarray):
    """A predicate obstacles -> True when the cables and robot ends of the least-variance configurations at
    qs and qe keep the safety margin to every obstacle (exact distances).

    The configurations are the spec's §2.5 least-variance placement without the tension level term
    (``level_weight`` 0), the one the shipped sets were generated with, so that the generator stays a
    pure function of its seed and settings across changes of the coordination's formation; the shipped
    scenarios are checked clear with the coordination's own placement too (test_generator)."""
    from .collision import SystemGeometry, system_clearances
    from .statics import place_anchors_rig

    pts = np.stack([qs, qe])
    placement = place_anchors_rig(rig, pts, level_weight=0.0)
    if not np.all(placement.feasible):
        raise GenerationError(f"no feasible robot-end placement at the start or goal: {list(placement.reason)}")
    ends = placement.ends_m
    attach = np.repeat((pts + rig.attachment_offsets_m[0])[:, None, :], ends.shape[1], axis=1)
    geom = SystemGeometry.from_rig(rig)

    def clear(obstacles) -> bool:
        c = system_clearances(pts, ends, attach, ObstacleSet.from_shapes(obstacles), geom, "exact")
        return bool(c.cable_clearance_m.min() >= 0.0 and c.end_clearance_m.min() >= 0.0)

    return clear


def generate_obstacles(seed: int, n: int, start, goal, workspace: Workspace, object_clearance_m: float,
                       gap_m: float = 0.55, min_block: int = 3, voxel_m: float = 0.1, max_tries: int = 1000,
                       **options) -> List[Shape]:
    """The §10.7 generator: ``n`` static obstacles for ``seed`` (nested: a smaller scenario uses a prefix).

    Same arguments as :func:`generate_layout` (which also returns the A* path length and diagnostics).
    """
    return list(generate_layout(seed, n, start, goal, workspace, object_clearance_m, gap_m, min_block, voxel_m,
                                max_tries, **options).obstacles)


# ---------------------------------------------------------------------------------------------------------
# Shipped scenario set
# ---------------------------------------------------------------------------------------------------------

_WS_6x6x9 = Workspace((-3.0, -3.0, 0.0), (3.0, 3.0, 9.0))
_A = ((0.0, 2.0, 1.0), (0.0, -2.0, 3.0))
_B = ((-2.0, 2.0, 2.0), (2.0, -2.0, 4.0))
_LAB_SCALE = 0.231


def _paper_dynamic() -> Tuple[DynamicObstacle, ...]:
    """S_1 and C_1 of spec §3.4 (sizes DESIGN CHOICE; the cylinder's points are its bottom centre)."""
    s1 = DynamicObstacle("S1", Sphere((1.3, 0.0, 2.5), 0.25), (1.3, 0.0, 2.5), (-1.0, 0.0, 3.0), 0.1)
    c1 = DynamicObstacle("C1", Cylinder((-1.0, -0.5, 1.5), 0.2, 0.6), (-1.0, -0.5, 1.5), (1.0, 0.0, 1.5), 0.1)
    return (s1, c1)


def _lab_dynamic() -> Tuple[DynamicObstacle, ...]:
    """The moving red cuboid of spec §1.3 (size DESIGN CHOICE 0.10 x 0.10 x 0.20 m)."""
    return (DynamicObstacle("B1", Cuboid((-0.25, 0.48, 0.2), (0.1, 0.1, 0.2)), (-0.25, 0.48, 0.2),
                            (0.35, -0.25, 0.2), 0.1),)


# name -> (group key, obstacles used, description)
_GROUPS = {
    # group: (seed, n generated, start/goal, workspace, rig, length_scale, gap, voxel)
    "A": (0, 12, _A, _WS_6x6x9, "paper_sim", 1.0),
    "B": (1, 12, _B, _WS_6x6x9, "paper_sim", 1.0),
    "E8": (2, 12, ((0.0, 3.0, 1.0), (0.0, -3.0, 3.0)), Workspace((-4.0, -4.0, 0.0), (4.0, 4.0, 9.0)),
           "paper_sim", 1.0),
    "E10": (3, 12, ((0.0, 4.0, 1.0), (0.0, -4.0, 3.0)), Workspace((-5.0, -5.0, 0.0), (5.0, 5.0, 9.0)),
            "paper_sim", 1.0),
    "LAB": (4, 4, ((0.0, 0.5, 0.25), (0.17, -0.2, 0.31)), Workspace((-0.8, -0.8, 0.0), (0.8, 0.8, 1.2)),
            "lab_rig", _LAB_SCALE),
}

_SHIPPED = (
    ("scenario1", "A", 12, "Spec §10.2/§10.6 scenario 1 (= Table 2 6x6x9): start/end A, 12 static obstacles"),
    ("scenario2", "B", 12, "Spec §10.6 scenario 2: start/end B, 12 static obstacles"),
    ("scenario3", "A", 9, "Spec §10.6 scenario 3: start/end A, the first 9 obstacles of scenario 1"),
    ("scenario4", "B", 9, "Spec §10.6 scenario 4: start/end B, the first 9 obstacles of scenario 2"),
    ("scenario5", "A", 6, "Spec §10.6 scenario 5: start/end A, the first 6 obstacles of scenario 1"),
    ("scenario6", "B", 6, "Spec §10.6 scenario 6: start/end B, the first 6 obstacles of scenario 2"),
    ("env_8x8x9", "E8", 12, "Spec §10.3 Table 2, 8x8x9 environment: 12 static obstacles"),
    ("env_10x10x9", "E10", 12, "Spec §10.3 Table 2, 10x10x9 environment: 12 static obstacles"),
    ("lab", "LAB", 4, "Spec §1.3/§10.9 laboratory experiment: 4 static obstacles generated with every "
                      "length of §10.7 scaled by 0.231 (sizes, noise, endpoint clearance, gap, voxel), "
                      "lab D_C = 0.07 + 0.01 m"),
)

#: Names of the shipped scenarios, in build order.
SHIPPED_NAMES = tuple(s[0] for s in _SHIPPED)


def _fmt_vec(v) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def build_shipped_scenarios(out_dir: Union[str, os.PathLike], *, verbose: bool = False) -> Dict[str, Path]:
    """Generate the shipped scenario set (spec §10.2, §10.3, §10.6, §10.9) as JSON files in ``out_dir``.

    Deterministic: rebuilding reproduces the committed ``mcss_core/data/scenarios/*.json`` byte for byte.
    Each file records its seed, generator parameters, A* length and a description. Every file is loaded
    back and its layout re-validated (rounded values) before returning. Returns name -> path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    layouts: Dict[str, Tuple[GeneratedLayout, float]] = {}
    for key, (seed, n, (qs, qe), ws, rig_name, scale) in _GROUPS.items():
        rig = load_rig(rig_name)
        t0 = time.perf_counter()
        lay = generate_layout(seed, n, qs, qe, ws, rig.object_clearance_m, gap_m=0.55 * scale,
                              min_block=3, voxel_m=0.1 * scale, length_scale=scale, rig=rig)
        layouts[key] = (lay, time.perf_counter() - t0)
    written: Dict[str, Path] = {}
    for name, key, count, desc in _SHIPPED:
        lay, seconds = layouts[key]
        scen = _scenario_from_layout(name, key, count, desc, lay)
        path = out / f"{name}.json"
        path.write_text(dump_scenario_text(scen, "json"), encoding="utf-8")
        written[name] = path
        if verbose:
            print(f"{name}: {count} obstacles, attempts {lay.attempts}, A* "
                  f"{scen.generator['astar_path_length_m']:.4f} m (straight {scen.generator['straight_line_m']} m), "
                  f"generator {seconds:.2f} s")
    return written


def generated_scenario(group: str, seed: int, count: Optional[int] = None, name: Optional[str] = None,
                       max_tries: int = 10000) -> Scenario:
    """A scenario of a shipped group's settings (spec §10.7: 'A' = start/end A of scenarios 1, 3, 5 on
    paper_sim, 'B', 'E8', 'E10', 'LAB' = the lab scaling of §10.9 on lab_rig) with another generator
    ``seed``: its first ``count`` obstacles (default: all the group generates), the group's moving
    obstacles. For figures on scenarios no planner was tuned on (``mcss bench motion``). ``max_tries``
    is higher than the shipped set's 1000: the lab settings need 1063 attempts with seed 7."""
    if group not in _GROUPS:
        raise ValueError(f"group: expected one of {', '.join(_GROUPS)}, got {group!r}")
    seed = validation.integer(seed, "seed", ge=0)
    _, n, (qs, qe), ws, rig_name, scale = _GROUPS[group]
    count = n if count is None else validation.integer(count, "count", ge=1)
    if count > n:
        raise ValueError(f"count: group {group} generates {n} obstacles, got {count}")
    rig = load_rig(rig_name)
    lay = generate_layout(seed, n, qs, qe, ws, rig.object_clearance_m, gap_m=0.55 * scale, min_block=3,
                          voxel_m=0.1 * scale, max_tries=max_tries, length_scale=scale, rig=rig)
    name = name or f"gen_{group.lower()}_seed{seed}"
    return _scenario_from_layout(name, group, count, f"Generated: group {group}'s settings with seed {seed}", lay,
                                 seed=seed)


def _scenario_from_layout(name: str, key: str, count: int, desc: str, lay: GeneratedLayout,
                          seed: Optional[int] = None) -> Scenario:
    """The Scenario of a group's layout: its first ``count`` obstacles, the group's moving obstacles."""
    group_seed, n, (qs, qe), ws, rig_name, scale = _GROUPS[key]
    seed = group_seed if seed is None else seed
    rig = load_rig(rig_name)
    obstacles = lay.obstacles[:count]
    dc = lay.parameters["object_clearance_m"]
    astar = voxel_astar(obstacles, qs, qe, ws, dc, lay.parameters["voxel_m"])
    if not astar.found:  # impossible for a prefix of a valid layout; guard anyway
        raise GenerationError(f"{name}: A* found no path for the nested set")
    dynamic = _lab_dynamic() if key == "LAB" else _paper_dynamic()
    dyn_txt = ", ".join(d.id for d in dynamic)
    description = (f"{desc}. Workspace {_fmt_vec(ws.min_m)}..{_fmt_vec(ws.max_m)} m, start {_fmt_vec(qs)}, "
                   f"goal {_fmt_vec(qe)}, rig {rig_name}, dynamic obstacles {dyn_txt} (spec §3.4/§1.3). "
                   f"Static obstacles: mcss_core.generator (spec §10.7), seed {seed}, first {count} of "
                   f"{n} generated.")
    generator = {
        "algorithm": "mcss_core.generator.generate_layout (spec §10.7)",
        "seed": seed,
        "count_generated": n,
        "count_used": count,
        **{k: v for k, v in lay.parameters.items() if k != "n"},
        "attempts": lay.attempts,
        "blocking_first6": lay.n_blocking_first6,
        "astar_path_length_m": round(astar.length_m, 4),
        "straight_line_m": round(float(np.linalg.norm(np.subtract(qe, qs))), 4),
    }
    return Scenario(name, rig, rig_name, ws, qs, qe, obstacles, dynamic, seed, description, generator)


# ---------------------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------------------

def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m mcss_core.generator",
        description="Reproducible static-obstacle generator (spec §10.7). Either --shipped DIR, or "
                    "--seed/--count/--start/--goal/--output for one scenario.")
    p.add_argument("--shipped", metavar="DIR", help="rebuild the shipped scenario set into DIR")
    p.add_argument("--seed", type=int, help="generator seed (>= 0)")
    p.add_argument("--count", type=int, default=12, help="number of static obstacles (default 12)")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "Z"), help="start q_s (m)")
    p.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "Z"), help="goal q_e (m)")
    p.add_argument("--workspace", type=float, nargs=6, metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                   default=[-3.0, -3.0, 0.0, 3.0, 3.0, 9.0], help="workspace box (default 6x6x9)")
    p.add_argument("--rig", default="paper_sim", help="shipped rig name or rig file (default paper_sim)")
    p.add_argument("--clearance", type=float, default=None,
                   help="payload D_C in m (default: rig bounding radius + safety margin)")
    p.add_argument("--gap", type=float, default=0.55, help="bounding-sphere gap between obstacles (m)")
    p.add_argument("--min-block", type=int, default=3, help="min obstacles of the first 6 on the corridor")
    p.add_argument("--voxel", type=float, default=0.1, help="A* lattice spacing (m)")
    p.add_argument("--payload-only", action="store_true",
                   help="the spec's rules only: do not require the cables and robot ends at the start and goal "
                        "to clear the obstacles")
    p.add_argument("--length-scale", type=float, default=1.0, help="scale of the sampling distributions")
    p.add_argument("--max-tries", type=int, default=1000, help="maximum generation attempts")
    p.add_argument("--name", default=None, help="scenario name (default: output file stem)")
    p.add_argument("--description", default=None, help="scenario description")
    p.add_argument("--output", metavar="FILE", help="output scenario file (.json, .yaml or .yml)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI entry point; returns the exit status (0 ok, 1 generation/config error, 2 usage error)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed usage and the error
        return int(exc.code) if isinstance(exc.code, int) else 2
    try:
        if args.shipped is not None:
            if any(v is not None for v in (args.seed, args.start, args.goal, args.output)):
                parser.print_usage(sys.stderr)
                print("error: --shipped cannot be combined with --seed/--start/--goal/--output", file=sys.stderr)
                return 2
            t0 = time.perf_counter()
            paths = build_shipped_scenarios(args.shipped, verbose=True)
            print(f"wrote {len(paths)} scenarios to {args.shipped} in {time.perf_counter() - t0:.2f} s")
            return 0
        missing = [f for f, v in (("--seed", args.seed), ("--start", args.start), ("--goal", args.goal),
                                  ("--output", args.output)) if v is None]
        if missing:
            parser.print_usage(sys.stderr)
            print(f"error: missing {', '.join(missing)} (or use --shipped DIR)", file=sys.stderr)
            return 2
        out = Path(args.output)
        if out.suffix.lower() not in (".json", ".yaml", ".yml"):
            print(f"error: --output: unsupported extension {out.suffix!r} (use .json, .yaml or .yml)",
                  file=sys.stderr)
            return 2
        ws = Workspace(tuple(args.workspace[:3]), tuple(args.workspace[3:]))
        rig = load_rig(args.rig)
        dc = rig.object_clearance_m if args.clearance is None else args.clearance
        t0 = time.perf_counter()
        lay = generate_layout(args.seed, args.count, args.start, args.goal, ws, dc, gap_m=args.gap,
                              min_block=args.min_block, voxel_m=args.voxel, max_tries=args.max_tries,
                              length_scale=args.length_scale, rig=None if args.payload_only else rig)
        seconds = time.perf_counter() - t0
        rig_ref = args.rig if isinstance(args.rig, str) and Path(args.rig).suffix == "" else \
            os.path.abspath(args.rig)
        name = args.name or out.stem
        desc = args.description or (f"Generated by mcss_core.generator (spec §10.7), seed {args.seed}, "
                                    f"{args.count} static obstacles, no dynamic obstacles.")
        generator = {"algorithm": "mcss_core.generator.generate_layout (spec §10.7)", "seed": args.seed,
                     "count_generated": args.count, "count_used": args.count,
                     **{k: v for k, v in lay.parameters.items() if k != "n"}, "attempts": lay.attempts,
                     "blocking_first6": lay.n_blocking_first6,
                     "astar_path_length_m": round(lay.astar_path_length_m, 4),
                     "straight_line_m": round(float(np.linalg.norm(np.subtract(args.goal, args.start))), 4)}
        scen = Scenario(name, rig, rig_ref, ws, tuple(args.start), tuple(args.goal), lay.obstacles, (),
                        args.seed, desc, generator)
        save_scenario(scen, out)
        print(f"wrote {out}: {args.count} obstacles, attempts {lay.attempts}, "
              f"A* {lay.astar_path_length_m:.4f} m, {seconds:.2f} s")
        return 0
    except (ConfigError, GenerationError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
