"""PNG figures of the benchmarks (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save_log_plot(plt, fig, ax, path: Path, xlabel: str, ylabel: str, title: str) -> None:
    """Log-scale y axis, labels, grid and legend; written to ``path`` and closed."""
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def convergence(records_by_label: Dict[str, List[Dict]], path: Path, title: str) -> None:
    """Fig. 11: mean best-so-far fitness against iteration, log scale."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, recs in records_by_label.items():
        curves = [r["convergence"] for r in recs if r.get("convergence")]
        if not curves:
            continue
        n = min(len(c) for c in curves)
        mean = np.mean([c[:n] for c in curves], axis=0)
        ax.plot(np.arange(1, n + 1), mean, label=label)
    _save_log_plot(plt, fig, ax, path, "iteration", "mean best-so-far fitness F_obj (m)", title)


def per_run_fitness(records_by_label: Dict[str, List[Dict]], path: Path, title: str) -> None:
    """Fig. 12: the final fitness of every run."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, recs in records_by_label.items():
        ax.plot(np.arange(1, len(recs) + 1), [r["fitness"] for r in recs], ".-", ms=3, lw=0.6, label=label)
    _save_log_plot(plt, fig, ax, path, "run", "final fitness F_obj of the executed path (m)", title)


def _draw_obstacles(ax3, ax2, shapes, color="0.55"):
    from mcss_core.geometry import Cuboid, Cylinder, Sphere

    u = np.linspace(0, 2 * np.pi, 24)
    v = np.linspace(0, np.pi, 12)
    for s in shapes:
        if isinstance(s, Sphere):
            c, r = np.asarray(s.center_m), s.radius_m
            ax3.plot_surface(c[0] + r * np.outer(np.cos(u), np.sin(v)), c[1] + r * np.outer(np.sin(u), np.sin(v)),
                             c[2] + r * np.outer(np.ones_like(u), np.cos(v)), color=color, alpha=0.35, lw=0)
            ax2.add_patch(_circle(c[:2], r, color))
        elif isinstance(s, Cylinder):
            b, r, h = np.asarray(s.base_center_m), s.radius_m, s.height_m
            zz = np.array([b[2], b[2] + h])
            ax3.plot_surface(b[0] + r * np.outer(np.cos(u), np.ones(2)), b[1] + r * np.outer(np.sin(u), np.ones(2)),
                             np.outer(np.ones_like(u), zz), color=color, alpha=0.35, lw=0)
            ax2.add_patch(_circle(b[:2], r, color))
        elif isinstance(s, Cuboid):
            c, e = np.asarray(s.center_m), np.asarray(s.size_m)
            ax3.bar3d(c[0] - e[0] / 2, c[1] - e[1] / 2, c[2] - e[2] / 2, e[0], e[1], e[2], color=color, alpha=0.3)
            import matplotlib.patches as mp

            ax2.add_patch(mp.Rectangle(c[:2] - e[:2] / 2, e[0], e[1], color=color, alpha=0.4))


def _circle(c, r, color):
    import matplotlib.patches as mp

    return mp.Circle(c, r, color=color, alpha=0.4)


def best_paths(scenario, paths_by_label: Dict[str, np.ndarray], path: Path, title: str) -> None:
    """Fig. 9: the best path of each algorithm among the static obstacles, 3D and top (XOY) views.
    Moving obstacles are drawn as their straight routes."""
    plt = _plt()
    fig = plt.figure(figsize=(11, 4.8))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    _draw_obstacles(ax3, ax2, scenario.static_obstacles)
    for d in scenario.dynamic_obstacles:
        a, b = np.asarray(d.from_m), np.asarray(d.to_m)
        ax3.plot(*np.stack([a, b]).T, "r--", lw=1)
        ax2.plot(*np.stack([a, b])[:, :2].T, "r--", lw=1, label=f"route of {d.id}")
    for label, pts in paths_by_label.items():
        pts = np.asarray(pts)
        ax3.plot(pts[:, 0], pts[:, 1], pts[:, 2], lw=1.6, label=label)
        ax2.plot(pts[:, 0], pts[:, 1], lw=1.6, label=label)
    for ax in (ax3, ax2):
        ax.plot(*[[v] for v in scenario.start_m[: 3 if ax is ax3 else 2]], "ko")
        ax.plot(*[[v] for v in scenario.goal_m[: 3 if ax is ax3 else 2]], "k*", ms=10)
    lo, hi = scenario.workspace.min_m, scenario.workspace.max_m
    ax3.set_xlim(lo[0], hi[0]); ax3.set_ylim(lo[1], hi[1]); ax3.set_zlim(0, 6)
    ax3.set_xlabel("x (m)"); ax3.set_ylabel("y (m)"); ax3.set_zlabel("z (m)")
    ax2.set_xlim(lo[0], hi[0]); ax2.set_ylim(lo[1], hi[1]); ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)"); ax2.set_ylabel("y (m)"); ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7, loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def bars(categories: Sequence[str], series: Dict[str, Sequence[float]], path: Path, ylabel: str,
         title: str, log: bool = False) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.2, 4.2))
    k = len(series)
    w = 0.8 / max(k, 1)
    x = np.arange(len(categories))
    for i, (label, vals) in enumerate(series.items()):
        ax.bar(x + (i - (k - 1) / 2) * w, vals, w, label=label)
    ax.set_xticks(x, categories)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
