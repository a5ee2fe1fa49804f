"""``swarmpath report --html``: the report's tables and figures on one self-contained page,
with a replay of one stored plan of each experiment (the viewer of :mod:`swarmpath.replay.html`).

It reads what ``write_report`` wrote (CSV tables, PNG figures, inlined as data URIs) and
the paths stored in SQLite; it never re-plans (the stored waypoints are only timed).
"""

from __future__ import annotations

import base64
import csv
import html
import json
from pathlib import Path

import numpy as np

from swarmpath.replay.html import page, page_data, viewer_block
from swarmpath.files import write_atomic


def _table(csv_file: Path) -> str:
    rows = list(csv.reader(csv_file.read_text(encoding="utf-8").splitlines()))
    md = csv_file.with_suffix(".md")
    title = md.read_text(encoding="utf-8").splitlines()[0].lstrip("# ") if md.exists() else csv_file.stem
    head = "".join(f"<th>{html.escape(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<h2>{html.escape(title)}</h2>\n<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>\n"


def _figure(png: Path) -> str:
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(png.stem)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(png.name)}</figcaption></figure>\n")


def stored_paths(store, *, trajectory: int = 0) -> list[tuple[str, str, np.ndarray]]:
    """(title, scenario text, final path W) of one stored plan per experiment: the first
    feasible repeat of ``trajectory`` (smoothing), or its final path (reliability)."""
    out = []
    for e in store.rows("SELECT id, kind, scenario, scenario_text FROM experiments ORDER BY id"):
        if e["kind"] == "smoothing":
            rows = store.rows("SELECT repeat, final_path FROM runs WHERE experiment_id = ? AND trajectory = ? AND "
                              "status = 'ok' AND feasible = 1 AND final_path IS NOT NULL ORDER BY repeat LIMIT 1",
                              (e["id"], trajectory))
            what = f"trajectory {trajectory}, repeat {rows[0]['repeat']}" if rows else ""
        else:
            rows = store.rows("SELECT final_path FROM trajectories WHERE experiment_id = ? AND trajectory = ? AND "
                              "status = 'ok' AND final_path IS NOT NULL", (e["id"], trajectory))
            what = f"trajectory {trajectory}"
        if rows:
            W = np.array(json.loads(rows[0]["final_path"]), dtype=float)
            out.append((f"{e['scenario']} ({e['kind']}, {what})", e["scenario_text"], W))
    return out


def write_html_report(store, out: Path, files: list[Path], *, trajectory: int = 0) -> Path:
    """Write ``out/report.html``: the tables and figures among ``files`` and the replays."""
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.replay.frames import make_replay
    from swarmpath.scenario.io import scenario_from_text
    from swarmpath.timing.parametrise import parametrise

    parts = [f"<h1>swarmpath report: {html.escape(Path(store.path).name)}</h1>\n"]
    parts += [_table(f) for f in files if f.suffix == ".csv"]
    parts += [_figure(f) for f in files if f.suffix == ".png"]
    replays = stored_paths(store, trajectory=trajectory)
    if replays:
        parts.append("<h2>Replays (smooth profile)</h2>\n")
    for k, (title, text, W) in enumerate(replays):
        scenario = scenario_from_text(text, title)
        timing = parametrise(W, FeasibilityChecker(scenario), profile="smooth")
        replay = make_replay(scenario, timing.path, meta={"profile": "smooth"})
        parts.append(viewer_block(page_data(replay, title=title), f"replay-{k}"))
    file = Path(out) / "report.html"
    write_atomic(file, page("swarmpath report", "".join(parts)))
    return file
