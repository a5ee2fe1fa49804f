"""Figures of a flown mission: mutual distances, paths from above, and an animation.

``flight-distances.png`` is the thesis's Figure 5.5 (Hobza 2015, section 5.2) from the
dynamics: every pair's distance over time, flown solid and planned dashed, with
``min_separation`` and ``max_range``. ``flight-paths.png`` shows planned and flown paths
over the map with the tracking error below; ``flight.gif`` the team with its camera
footprints. They read a :class:`~swarmpath.simulation.flight.Flight` and, optionally,
its :class:`~swarmpath.simulation.verdict.FlightReport`; they never simulate.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from swarmpath.geometry.primitives import pair_distances, pair_indices
from swarmpath.plots.common import pyplot, save
from swarmpath.plots.paths import _rect, draw_map, mav_colors

#: Pairs drawn one by one (with a legend) up to this count; beyond it, the closest pair.
FEW_PAIRS = 10
#: Points per curve at most (time is subsampled beyond it).
MAX_POINTS = 2000
RULE_COLORS = {"separation": "crimson", "localization": "darkorange", "obstacles": "purple",
               "bounds": "saddlebrown", "control": "black"}


def flight_figures(flight, scenario, out_dir, *, report=None, animate: bool = True, progress=None) -> list[Path]:
    """Write flight-distances.png, flight-paths.png and (``animate``) flight.gif into out_dir;
    ``progress(frame, frames)`` hears of each animation frame written (the slow part)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [distances_figure(flight, scenario, out_dir / "flight-distances.png", report=report),
             paths_figure(flight, scenario, out_dir / "flight-paths.png", report=report)]
    if animate:
        files.append(animation(flight, scenario, out_dir / "flight.gif", progress=progress))
    return files


def _title(flight, scenario) -> str:
    meta = flight.meta
    d = meta.get("disturbance") or {}
    wind = np.hypot(*d.get("wind", (0.0, 0.0)))
    gust = np.abs(d.get("gust", (0.0, 0.0))).max()
    air = "calm air" if wind == 0 and gust == 0 else f"wind {wind:.1f} m/s" + (f", gusts {gust:.1f} m/s" if gust else "")
    return f"{scenario.name}: {flight.n} {meta.get('vehicle', 'MAV')}s in {air}"


def _every(m: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(m / MAX_POINTS))))


def distances_figure(flight, scenario, file, *, report=None) -> Path:
    """Distance of every pair over time, flown (solid) and planned (dashed), with the limits.

    With more than FEW_PAIRS pairs, all flown pairs are drawn faint and the closest pair
    (flown and planned) bold. Episodes of broken rules are shaded.
    """
    plt = pyplot()
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    step = _every(flight.t.shape[0])
    t = flight.t[step]
    I, J = pair_indices(flight.n)
    flown = pair_distances(flight.positions[step][..., :2])
    plan = pair_distances(flight.planned[step][..., :2])
    c = scenario.constraints
    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(10, 6.6), sharex=True, height_ratios=[3.2, 1.4])
    handles = []
    change = (flown - plan) * 100  # cm
    if len(I) <= FEW_PAIRS:
        # tab10 without its orange and red: those mark max_range and min_separation
        colors = plt.cm.tab10([0, 2, 4, 5, 6, 7, 8, 9, 0, 2][: len(I)])
        for p in range(len(I)):
            ax.plot(t, plan[:, p], color=colors[p], lw=1.0, ls="--", alpha=0.8)
            ax.plot(t, flown[:, p], color=colors[p], lw=1.4)
            ax_d.plot(t, change[:, p], color=colors[p], lw=1.1)
            handles.append(Line2D([], [], color=colors[p], lw=1.4, label=f"MAVs {I[p]}-{J[p]}"))
        ax_d.set_title("flown - planned distance of each pair", fontsize=9)
    else:
        segs = np.stack([np.broadcast_to(t[:, None], flown.shape), flown], axis=-1).transpose(1, 0, 2)
        ax.add_collection(LineCollection(segs, colors="#607d8b", lw=0.4, alpha=0.25))
        handles.append(Line2D([], [], color="#607d8b", lw=0.8, alpha=0.5, label="every pair (flown)"))
        ax.plot(t, plan.min(axis=1), color="black", lw=1.2, ls="--")
        ax.plot(t, flown.min(axis=1), color="black", lw=1.6)
        handles.append(Line2D([], [], color="black", lw=1.6, label="closest pair"))
        ax_d.fill_between(t, change.min(axis=1), change.max(axis=1), color="#607d8b", alpha=0.35, lw=0)
        ax_d.plot(t, (flown.min(axis=1) - plan.min(axis=1)) * 100, color="black", lw=1.1)
        ax_d.set_title("flown - planned distance: range over all pairs (band), closest pair (line)", fontsize=9)
    ax.axhline(c.min_separation, color="crimson", lw=2.0)
    ax.axhline(c.max_range, color="darkorange", lw=2.0)
    handles += [Line2D([], [], color="crimson", lw=2.0, label=f"min_separation {c.min_separation:g} m"),
                Line2D([], [], color="darkorange", lw=2.0, label=f"max_range {c.max_range:g} m"),
                Line2D([], [], color="gray", lw=1.4, label="flown"),
                Line2D([], [], color="gray", lw=1.0, ls="--", label="planned")]
    shaded = set()
    if report is not None:
        for v in report.violations:
            ax_d.axvspan(v.time - flight.dt / 2, v.until + flight.dt / 2, color=RULE_COLORS.get(v.rule, "gray"),
                         alpha=0.18, lw=0)
            ax.axvspan(v.time - flight.dt / 2, v.until + flight.dt / 2, color=RULE_COLORS.get(v.rule, "gray"),
                       alpha=0.18, lw=0)
            shaded.add(v.rule)
        k = int(np.searchsorted(flight.t, report.min_separation_time))
        ax.plot(flight.t[k], report.min_separation, marker="v", color="black", ms=7, zorder=5)
        i, j = report.min_separation_pair
        ax.annotate(f"closest {report.min_separation:.3f} m\nMAVs {i}-{j}, t={flight.t[k]:.1f} s",
                    (flight.t[k], report.min_separation), xytext=(10, 22), textcoords="offset points", fontsize=8,
                    arrowprops={"arrowstyle": "-", "color": "black", "lw": 0.6})
    handles += [Patch(fc=RULE_COLORS[r], alpha=0.3, label=f"{r} broken") for r in sorted(shaded)]
    if flight.meta.get("plan_duration"):
        for a in (ax, ax_d):
            a.axvline(flight.meta["plan_duration"], color="gray", lw=0.8, ls=":")
        handles.append(Line2D([], [], color="gray", lw=0.8, ls=":", label="plan ends (hover)"))
    ax.set_ylim(0, c.max_range * 1.5)
    ax.set_xlim(t[0], t[-1])
    ax_d.axhline(0, color="gray", lw=0.6)
    ax_d.set_xlabel("time [s]")
    ax_d.set_ylabel("change [cm]")
    ax_d.grid(alpha=0.3)
    ax.set_ylabel("distance [m]")
    ax.set_title(f"{_title(flight, scenario)}: mutual distances")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return save(fig, file)


def paths_figure(flight, scenario, file, *, report=None) -> Path:
    """Planned (dashed) and flown (solid) paths over the map, tracking error per MAV below."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    n = flight.n
    colors = mav_colors(n)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(9, 9 * aspect + 3.2), height_ratios=[9 * aspect, 2.6])
    draw_map(ax, scenario)
    step = _every(flight.t.shape[0])
    P, Q = flight.positions[step], flight.planned[step]
    for i in range(n):
        ax.plot(Q[:, i, 0], Q[:, i, 1], color=colors[i], lw=1.0, ls="--", alpha=0.9, zorder=5)
        ax.plot(P[:, i, 0], P[:, i, 1], color=colors[i], lw=1.6, alpha=0.85, zorder=6)
    ax.scatter(*flight.positions[0, :, :2].T, s=22, c=list(colors), edgecolors="black", zorder=7)
    ax.scatter(*flight.positions[-1, :, :2].T, s=22, c=list(colors), marker="s", edgecolors="black", zorder=7)
    handles = [Line2D([], [], color="gray", lw=1.6, label="flown"),
               Line2D([], [], color="gray", lw=1.0, ls="--", label="planned"),
               Line2D([], [], color="black", marker="o", ls="", mfc="white", label="start"),
               Line2D([], [], color="black", marker="s", ls="", mfc="white", label="end")]
    if report is not None and report.violations:
        for rule in sorted({v.rule for v in report.violations}):
            pts = np.array([v.place for v in report.violations if v.rule == rule])
            ax.scatter(pts[:, 0], pts[:, 1], marker="x", s=60, lw=2, color=RULE_COLORS.get(rule, "red"), zorder=8)
            handles.append(Line2D([], [], color=RULE_COLORS.get(rule, "red"), marker="x", ls="", mew=2,
                                  label=f"{rule} broken"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(f"{_title(flight, scenario)}: paths from above")
    err = flight.tracking_error[step]
    for i in range(n):
        ax_e.plot(flight.t[step], err[:, i] * 100, color=colors[i], lw=1.0 if n <= 10 else 0.5,
                  label=f"MAV {i}" if n <= 10 else None)
    if flight.meta.get("plan_duration"):
        ax_e.axvline(flight.meta["plan_duration"], color="gray", lw=0.8, ls=":")
    ax_e.set_xlim(flight.t[0], flight.t[-1])
    ax_e.set_ylim(0, None)
    ax_e.set_xlabel("time [s]")
    ax_e.set_ylabel("tracking error [cm]")
    ax_e.grid(alpha=0.3)
    ax_e.set_title(f"horizontal |flown - planned|, worst {flight.tracking_error.max() * 100:.1f} cm", fontsize=10)
    if n <= 10:
        ax_e.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return save(fig, file)


def animation(flight, scenario, file, *, fps: int = 10, max_frames: int = 120, trail_s: float = 3.0,
              dpi: int = 72, progress=None) -> Path:
    """An animated GIF of the team over the map: centres, camera footprints, recent trails.

    Frames are ``1 / fps`` s of flight apart, or further apart (the clip plays faster than
    real time, as its title says) so that there are at most ``max_frames``; saved with
    matplotlib's PillowWriter, atomically.
    """
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.collections import PatchCollection

    n = flight.n
    colors = mav_colors(n)
    duration = float(flight.t[-1])
    frames = min(max_frames, int(duration * fps) + 1)
    speed = max(1.0, duration / max(frames - 1, 1) * fps)
    times = np.linspace(0.0, duration, frames)
    idx = np.searchsorted(flight.t, times).clip(0, len(flight.t) - 1)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, ax = plt.subplots(figsize=(6.4, max(3.0, 6.4 * aspect) + 0.4))
    draw_map(ax, scenario)
    w, h = scenario.camera.footprint
    P = flight.positions[..., :2]
    feet = PatchCollection([_rect(-w / 2, -h / 2, w / 2, h / 2) for _ in range(n)], fc=list(colors),
                           ec=list(colors), alpha=0.3, zorder=5)
    ax.add_collection(feet)
    trails = [ax.plot([], [], color=colors[i], lw=1.0, zorder=6)[0] for i in range(n)]
    planned = ax.scatter(*flight.planned[0, :, :2].T, s=26, facecolors="none", edgecolors="black", lw=0.7, zorder=7)
    dots = ax.scatter(*P[0].T, s=16, c=list(colors), edgecolors="black", lw=0.5, zorder=8)
    title = ax.set_title("", fontsize=10)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax.legend(handles=[Line2D([], [], marker="o", ls="", color="gray", mec="black", label="flown"),
                       Line2D([], [], marker="o", ls="", mfc="none", mec="black", label="planned"),
                       Patch(fc="gray", alpha=0.3, label="camera footprint")],
              loc="lower right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    trail = max(1, int(round(trail_s / flight.dt)))
    label = f"{scenario.name}: {flight.meta.get('vehicle', 'MAV')} team" + (f", x{speed:.1f} speed" if speed > 1.01 else "")

    def draw(f):
        k = idx[f]
        q = P[k]
        feet.set_paths([_rect(x - w / 2, y - h / 2, x + w / 2, y + h / 2) for x, y in q])
        for i in range(n):
            seg = P[max(0, k - trail):k + 1, i]
            trails[i].set_data(seg[:, 0], seg[:, 1])
        dots.set_offsets(q)
        planned.set_offsets(flight.planned[k, :, :2])
        title.set_text(f"{label}   t = {flight.t[k]:5.1f} s")
        return [feet, dots, planned, title, *trails]

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    file = Path(file)
    fd, tmp = tempfile.mkstemp(dir=file.parent, prefix=f".{file.stem}.", suffix=".gif")
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi,
                  progress_callback=(lambda i, total: progress(i + 1, total)) if progress else None)
        os.chmod(tmp, 0o644)
        os.replace(tmp, file)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        plt.close(fig)
    return file
