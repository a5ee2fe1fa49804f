"""Figures of a mission that re-planned in flight: where the events happened and the plans switched.

``mission-paths.png``: the map with the events' obstacles (hatched, labelled with the time
they are known and solid) and goal areas (outlined), the flown paths, where lost MAVs
landed, and the team's middle at each switch (numbered). ``mission-timeline.png``: over time,
the closest flown pair of the MAVs still flying against ``min_separation``, every flying MAV's
distance from its reference, with the events and the switches marked where they happen.
They read plain data (a flight, the events' and re-plans' dicts); they never plan or simulate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.geometry.primitives import pair_distances
from swarmpath.plots.common import pyplot, save
from swarmpath.plots.paths import draw_map, mav_colors

EVENT_COLORS = {"obstacle": "#6a1b9a", "lose": "#c62828", "goal": "#2e7d32", "wind": "#1565c0",
                "drift": "#ef6c00", "settled": "#ef6c00", "split": "#c62828"}


def mission_figures(scenario, flight, events: list[dict], replans: list[dict], out_dir) -> list[Path]:
    """Write mission-paths.png and mission-timeline.png into out_dir; returns their paths.

    events: the events file's entries (t, kind, ...); replans: mission.json's re-plans
    (trigger, t, outcome, commit, start, strategy)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [paths_figure(scenario, flight, events, replans, out_dir / "mission-paths.png"),
            timeline_figure(scenario, flight, events, replans, out_dir / "mission-timeline.png")]


def _flying(flight, events) -> np.ndarray:
    """(m, n) bool: MAV i still flying at sample k."""
    out = np.ones(flight.positions.shape[:2], dtype=bool)
    for e in events:
        if e["kind"] == "lose":
            out[flight.t >= e["t"], e["mav"]] = False
    return out


def paths_figure(scenario, flight, events, replans, file) -> Path:
    plt = pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    n = flight.n
    colors = mav_colors(n)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, ax = plt.subplots(figsize=(9, 9 * aspect + 0.8))
    draw_map(ax, scenario)
    flying = _flying(flight, events)
    P = flight.positions
    for i in range(n):
        k = flying[:, i]
        ax.plot(P[k, i, 0], P[k, i, 1], color=colors[i], lw=1.5, alpha=0.9, zorder=6)
    ax.scatter(*P[0, :, :2].T, s=22, c=list(colors), edgecolors="black", zorder=7)
    handles = [Line2D([], [], color="gray", lw=1.5, label="flown")]
    for e in events:
        c = EVENT_COLORS[e["kind"]]
        if e["kind"] == "obstacle":
            poly = np.asarray(e["polygon"])
            ax.fill(*poly.T, fc="none", ec=c, hatch="///", lw=1.5, zorder=4)
            ax.annotate(f"t={e['t']:.1f}, solid {e['t'] + e.get('warning', 2.0):.1f} s", poly.mean(axis=0),
                        fontsize=7, color=c, ha="center", zorder=9)
        elif e["kind"] == "goal":
            for g in e["goal_areas"]:
                g = np.asarray(g)
                ax.fill(*g.T, fc="none", ec=c, lw=2.0, ls="--", zorder=4)
                ax.annotate(f"goal from t={e['t']:.1f} s", g.mean(axis=0), fontsize=7, color=c, ha="center", zorder=9)
        elif e["kind"] == "lose":
            k = int(np.searchsorted(flight.t, e["t"]))
            x, y = P[min(k, len(flight.t) - 1), e["mav"], :2]
            ax.scatter([x], [y], marker="X", s=90, color=c, edgecolors="black", zorder=8)
            ax.annotate(f"MAV {e['mav']} lost, t={e['t']:.1f} s", (x, y), xytext=(6, 6), textcoords="offset points",
                        fontsize=7, color=c, zorder=9)
    switches = [r for r in replans if r.get("commit") is not None and r["outcome"] != "kept"]
    for j, r in enumerate(switches, 1):
        k = min(int(np.searchsorted(flight.t, r["commit"])), len(flight.t) - 1)
        mid = P[k, flying[k], :2].mean(axis=0)
        ax.scatter([mid[0]], [mid[1]], s=120, fc="white", ec="black", zorder=9)
        ax.annotate(str(j), mid, ha="center", va="center", fontsize=7, zorder=10)
    handles += [Patch(fc="none", ec=EVENT_COLORS["obstacle"], hatch="///", label="obstacle event"),
                Line2D([], [], color=EVENT_COLORS["goal"], lw=2, ls="--", label="new goal area"),
                Line2D([], [], color=EVENT_COLORS["lose"], marker="X", ls="", label="MAV lost (lands)"),
                Line2D([], [], color="black", marker="o", mfc="white", ls="", ms=9,
                       label="switch k: the team's middle")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    plural = lambda k, what: f"{k} {what}{'' if k == 1 else 'es' if what.endswith('ch') else 's'}"  # noqa: E731
    ax.set_title(f"{scenario.name}: {n} MAVs, {plural(len(events), 'event')}, {plural(len(switches), 'switch')}")
    return save(fig, file)


def timeline_figure(scenario, flight, events, replans, file) -> Path:
    plt = pyplot()
    from matplotlib.lines import Line2D

    c = scenario.constraints
    step = slice(None, None, max(1, int(np.ceil(flight.t.shape[0] / 2000))))
    t = flight.t[step]
    flying = _flying(flight, events)[step]
    D = pair_distances(flight.positions[step][..., :2])
    from swarmpath.geometry.primitives import pair_indices

    I, J = pair_indices(flight.n)
    both = flying[:, I] & flying[:, J]
    closest = np.where(both, D, np.inf).min(axis=1)
    err = np.linalg.norm(flight.positions[step][..., :2] - flight.planned[step][..., :2], axis=-1)
    err = np.where(flying, err, np.nan)
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(10, 6.2), sharex=True, height_ratios=[2.4, 1.6])
    ax.plot(t, closest, color="black", lw=1.3)
    ax.axhline(c.min_separation, color="crimson", lw=1.8)
    colors = mav_colors(flight.n)
    for i in range(flight.n):
        ax_e.plot(t, err[:, i] * 100, color=colors[i], lw=0.9 if flight.n <= 10 else 0.5)
    for a in (ax, ax_e):
        for e in events:
            a.axvline(e["t"], color=EVENT_COLORS[e["kind"]], lw=1.6)
        for r in replans:
            if r.get("commit") is not None and r["outcome"] != "kept":
                a.axvline(r["commit"], color="black", lw=1.0, ls="--")
                if r.get("start") is not None and r["start"] > r["commit"] + 1e-6:
                    a.axvspan(r["commit"], r["start"], color="gray", alpha=0.12, lw=0)
    top = max(c.min_separation * 3, float(np.nanmax(np.where(np.isfinite(closest), closest, np.nan))) * 1.1)
    for e in events:
        ax.annotate(e["kind"], (e["t"], top), xytext=(2, -10), textcoords="offset points", rotation=90, fontsize=7,
                    color=EVENT_COLORS[e["kind"]], va="top")
    ax.set_ylim(0, top)
    ax.set_ylabel("closest pair [m]")
    ax.set_title(f"{scenario.name}: closest pair of the MAVs flying, events and switches")
    ax_e.set_ylabel("|flown - reference| [cm]")
    ax_e.set_xlabel("time [s]")
    ax_e.set_ylim(0, None)
    for a in (ax, ax_e):
        a.grid(alpha=0.3)
        a.set_xlim(t[0], t[-1])
    handles = [Line2D([], [], color="black", lw=1.3, label="closest pair flown"),
               Line2D([], [], color="crimson", lw=1.8, label=f"min_separation {c.min_separation:g} m"),
               Line2D([], [], color="black", lw=1.0, ls="--", label="switch (commit)"),
               *[Line2D([], [], color=col, lw=1.6, label=f"{k} event") for k, col in EVENT_COLORS.items()
                 if k in {e["kind"] for e in events}]]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return save(fig, file)
