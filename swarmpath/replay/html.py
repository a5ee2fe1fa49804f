"""A replay as one self-contained HTML page: script, style and data inline, no network.

The page (``viewer.js`` and ``viewer.css`` beside this module) draws the map (axes, a
metre scale, zoom and pan), the planned and flown paths, and the team at the slider's time
with ids, footprints and localization edges, that instant's closest pair and least
clearance, and the violations the checker found at their place and time; beside it a
pair-distance panel with the limits, a colour key and the list of violations. A play
button moves the slider; the URL's ``#t=`` holds the time. The data are
:func:`page_data` of a :class:`~swarmpath.replay.frames.Replay`: the page computes no
distance and judges no rule.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from swarmpath.replay.frames import Replay, edge_intervals, palette
from swarmpath.files import write_atomic

HERE = Path(__file__).parent
#: Teams this small get every pair's distance curve in the panel (45 pairs).
ALL_PAIRS_UP_TO = 10
#: The page marks and lists at most this many violations (the first in time), and counts the rest.
MAX_MARKS = 500


def _mm(a) -> list:
    """Coordinates rounded to a millimetre: a page of 50 MAVs stays near a megabyte."""
    return np.round(np.asarray(a, dtype=float), 3).tolist()


def page_data(replay: Replay, *, title: str | None = None) -> dict:
    """The JSON the viewer draws: map, limits, colours, marks and, per track, times, flat
    positions (m, n, 2) row-major, edge runs, closest pair (distance, pair index), farthest
    nearest neighbour, least clearance (m, MAV, the point measured to)."""
    sc = replay.scenario
    c = sc.constraints
    I, J = replay.plan.pairs
    meta = replay.meta or {}
    duration = float(replay.plan.t[-1])
    subtitle = [f"{sc.n} MAVs", f"{meta.get('profile', 'timed')} profile, {duration:.1f} s",
                f"min_separation {c.min_separation:g} m, max_range {c.max_range:g} m ({c.localization}"
                + (", line of sight" if c.line_of_sight else "") + ")"]
    if replay.flight is not None:
        subtitle.append(f"flown {float(replay.flight.t[-1]):.1f} s" + (f" ({meta['vehicle']})" if meta.get("vehicle") else ""))
    data = {
        "title": title or sc.name,
        "subtitle": "; ".join(subtitle),
        "n": sc.n,
        "bounds": list(map(float, sc.world.bounds)),
        "obstacles": [_mm(p) for p in sc.world.obstacles],
        "goal_areas": [_mm(p) for p in sc.world.goal_areas],
        "footprint": list(map(float, sc.camera.footprint)),
        "mav_radius": float(sc.team.mav_radius),
        "constraints": {"min_separation": c.min_separation, "max_range": c.max_range, "localization": c.localization},
        "colors": ["#%02x%02x%02x" % tuple(int(round(255 * v)) for v in rgb) for rgb in palette(sc.n)],
        "pairs": [I.tolist(), J.tolist()],
        "tracks": [{
            "label": tr.label,
            "t": np.round(tr.t, 4).tolist(),
            "P": _mm(tr.positions[..., :2].reshape(-1)),
            "edges": edge_intervals(tr.edges).tolist(),
            "closest": _mm(tr.closest),
            "pair": tr.closest_pair.tolist(),
            "farthest": _mm(tr.nearest.max(axis=1)),
            "localized": tr.localized.astype(int).tolist(),
            "clear": _mm(tr.clearance),
            "clear_mav": tr.clearance_mav.tolist(),
            "clear_to": _mm(tr.clearance_to.reshape(-1)),
        } for tr in replay.tracks],
        "marks": [{"rule": m.rule, "mavs": list(m.mavs), "t": round(m.t, 3), "until": round(m.until, 3),
                   "place": _mm(m.place), "source": m.source, "text": m.text} for m in replay.marks[:MAX_MARKS]],
        "marks_total": len(replay.marks),
    }
    if sc.n <= ALL_PAIRS_UP_TO:
        data["pair_distances"] = _mm(replay.plan.distances().T)
    if replay.events or replay.switches:  # a mission: marked on the timeline, drawn on the map once known
        data["events"] = [{k: (_mm(v) if k in ("polygon", "goal_areas") else v) for k, v in e.items()}
                          for e in replay.events]
        data["switches"] = [dict(s) for s in replay.switches]
    return data


def viewer_block(data: dict, key: str) -> str:
    """One viewer's placeholder and its data (``</`` escaped so no string ends the script)."""
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return (f'<div class="sp-viewer" data-replay="{key}"></div>\n'
            f'<script type="application/json" id="{key}">{blob}</script>\n')


def page(title: str, body: str) -> str:
    """A whole page around ``body``, with the viewer's script and style inline."""
    css = (HERE / "viewer.css").read_text(encoding="utf-8")
    js = (HERE / "viewer.js").read_text(encoding="utf-8")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n"
            '<link rel="icon" href="data:,">\n'
            f"<style>\n{css}</style>\n</head>\n<body>\n{body}"
            f"<script>\n{js}</script>\n</body>\n</html>\n")


def write_page(replay: Replay, file: str | Path, *, title: str | None = None) -> Path:
    """Write the replay page of ``replay`` to ``file`` (atomically); returns the path."""
    file = Path(file)
    data = page_data(replay, title=title)
    file.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(file, page(data["title"], viewer_block(data, "replay-0")))
    return file
