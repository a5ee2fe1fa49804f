"""Speed, acceleration and mutual distances over time (the thesis's Figure 5.5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.geometry.primitives import pair_distances, pair_indices
from swarmpath.plots.common import pyplot, save


def timing_figures(path, scenario, out_dir: Path, *, label: str, dt: float = 0.01) -> list[Path]:
    """Write ``timing-speed.png`` and ``timing-distances.png`` for a timed path."""
    plt = pyplot()
    out_dir = Path(out_dir)
    t = np.linspace(0.0, path.duration, max(int(path.duration / dt), 2) + 1)
    speed = np.linalg.norm(path.evaluate(t, 1), axis=-1)
    accel = np.linalg.norm(path.evaluate(t, 2), axis=-1)
    n = path.n
    colors = plt.cm.tab10(np.arange(n) % 10) if n <= 10 else plt.cm.viridis(np.linspace(0, 1, n))

    fig, (ax_v, ax_a) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i in range(n):
        ax_v.plot(t, speed[:, i], color=colors[i], lw=1.2, label=f"MAV {i}" if n <= 10 else None)
        ax_a.plot(t, accel[:, i], color=colors[i], lw=1.2)
    ax_v.axhline(scenario.motion.max_speed, color="crimson", ls="--", lw=1.5, label="max_speed")
    ax_a.axhline(scenario.motion.max_acceleration, color="crimson", ls="--", lw=1.5, label="max_acceleration")
    ax_v.set_ylabel("speed [m/s]")
    ax_a.set_ylabel("acceleration [m/s²]")
    ax_a.set_xlabel("time [s]")
    ax_v.set_title(f"{scenario.name}: {label} profile, {path.duration:.1f} s")
    ax_v.set_ylim(0, scenario.motion.max_speed * 1.15)
    ax_a.set_ylim(0, scenario.motion.max_acceleration * 1.15)
    ax_v.legend(loc="lower right", ncol=min(n + 1, 6), fontsize=8)
    ax_a.legend(loc="upper right", fontsize=8)
    for ax in (ax_v, ax_a):
        ax.grid(alpha=0.3)
    files = [save(fig, out_dir / "timing-speed.png")]
    files.append(distances_figure(t, path.evaluate(t), scenario, out_dir / "timing-distances.png",
                                  title=f"{scenario.name}: mutual distances, {label} profile"))
    return files


def distances_figure(t, positions, scenario, file: Path, *, title: str) -> Path:
    """Distance of every pair over time with min_separation and max_range drawn."""
    plt = pyplot()
    I, J = pair_indices(positions.shape[1])
    d = pair_distances(positions)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    few = len(I) <= 10
    for p in range(len(I)):
        ax.plot(t, d[:, p], lw=1.0 if few else 0.5, alpha=1.0 if few else 0.35,
                label=f"MAVs {I[p]}-{J[p]}" if few else None)
    c = scenario.constraints
    ax.axhline(c.min_separation, color="crimson", ls="--", lw=1.5, label="min_separation")
    ax.axhline(c.max_range, color="darkorange", ls="--", lw=1.5, label="max_range")
    if not few:  # with many pairs, the nearest neighbour of each MAV tells more
        ax.plot(t, d.min(axis=1), color="black", lw=1.5, label="closest pair")
    ax.set_ylim(0, max(c.max_range * 1.6, 1.0))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", ncol=2, fontsize=8)
    return save(fig, file)
