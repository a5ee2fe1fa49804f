"""The map and the team's paths from above (``plan.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from swarmpath.plots.common import pyplot, save


def mav_colors(n: int):
    plt = pyplot()
    if n <= 10:
        return plt.cm.tab10(np.arange(n))
    return plt.cm.turbo(np.linspace(0.05, 0.95, n))


def draw_map(ax, scenario) -> None:
    """Bounds, obstacles (and their inflation by mav_radius), goal areas, start."""
    xmin, ymin, xmax, ymax = scenario.world.bounds
    ax.add_patch(_rect(xmin, ymin, xmax, ymax, fill=False, ec="black", lw=1.2))
    r = scenario.team.mav_radius
    for poly in scenario.world.goal_areas:
        ax.fill(*np.asarray(poly).T, fc="#7fc97f", ec="#2e7d32", alpha=0.45, lw=1.2, zorder=1)
    for poly in scenario.world.obstacles:
        if r > 0:
            grown = shapely.Polygon(poly).buffer(r)
            ax.fill(*np.asarray(grown.exterior.coords).T, fc="#bdbdbd", ec="none", alpha=0.5, zorder=2)
        ax.fill(*np.asarray(poly).T, fc="#616161", ec="#212121", lw=0.8, zorder=3)
    if r > 0:
        ax.add_patch(_rect(xmin + r, ymin + r, xmax - r, ymax - r, fill=False, ec="#9e9e9e", ls=":", lw=1))
    ax.set_xlim(xmin - 0.5, xmax + 0.5)
    ax.set_ylim(ymin - 0.5, ymax + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _rect(x0, y0, x1, y1, **kw):
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), x1 - x0, y1 - y0, **kw)


def plan_figure(scenario, file: Path, *, final: np.ndarray, raw: np.ndarray | None = None,
                shortcut: np.ndarray | None = None, tree: tuple[np.ndarray, np.ndarray] | None = None,
                title: str | None = None) -> Path:
    """Draw the map, the RRT tree (optional), the raw path faint, the shortcut path
    dashed, the final path (one colour per MAV, waypoints marked) and final footprints."""
    plt = pyplot()
    n = scenario.n
    colors = mav_colors(n)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, ax = plt.subplots(figsize=(9, max(4.0, 9 * aspect)))
    draw_map(ax, scenario)
    if tree is not None:
        nodes, parent = tree
        has = parent >= 0
        centre = nodes.mean(axis=1)
        segs = np.stack([centre[parent[has]], centre[has]], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors="#90a4ae", lw=0.4, alpha=0.6, zorder=2,
                                         label="RRT tree (team centre)"))
    for i in range(n):
        if raw is not None:
            ax.plot(raw[:, i, 0], raw[:, i, 1], color=colors[i], lw=0.7, alpha=0.3, zorder=4)
        if shortcut is not None:
            ax.plot(shortcut[:, i, 0], shortcut[:, i, 1], color=colors[i], lw=0.9, ls="--", alpha=0.7, zorder=5)
        ax.plot(final[:, i, 0], final[:, i, 1], color=colors[i], lw=2.0, zorder=6,
                marker="o" if n <= 20 else None, ms=3)
    w, h = scenario.camera.footprint
    for i, (x, y) in enumerate(final[-1]):
        ax.add_patch(_rect(x - w / 2, y - h / 2, x + w / 2, y + h / 2, fc=colors[i], ec=colors[i], alpha=0.25, zorder=5))
    ax.scatter(*scenario.team.start.T, s=25, c=[colors[i] for i in range(n)], edgecolors="black", zorder=7)
    # legend by style, not by MAV: that is what the reader needs
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(fc="#616161", label="obstacle"), Patch(fc="#7fc97f", alpha=0.6, label="goal area"),
               Line2D([], [], color="black", marker="o", ls="", mfc="white", label="start")]
    if scenario.team.mav_radius > 0:
        handles.insert(1, Patch(fc="#bdbdbd", alpha=0.6, label="inflated by mav_radius"))
    if raw is not None:
        handles.append(Line2D([], [], color="gray", lw=0.7, alpha=0.4, label="raw RRT path"))
    if shortcut is not None:
        handles.append(Line2D([], [], color="gray", lw=0.9, ls="--", label="shortcut path"))
    handles.append(Line2D([], [], color="gray", lw=2.0, marker="o", ms=3, label="final path"))
    handles.append(Patch(fc="gray", alpha=0.3, label="camera footprint"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(title or f"{scenario.name}: {n} MAVs")
    return save(fig, file)
