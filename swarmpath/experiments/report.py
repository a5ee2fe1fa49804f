"""Tables and figures from the experiments database; analysis reads SQLite, never re-plans."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.experiments.store import Store
from swarmpath.files import write_atomic


def _median_iqr(values) -> str:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return "-"
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return f"{med:.3f} [{q1:.3f}, {q3:.3f}]"


def _ratio(length, bound) -> float | None:
    """length / bound, None where the bound is missing (older rows, or no ideal end)."""
    return length / bound if bound else None


def _fixed(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def markdown(header: list[str], rows: list[list]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


def _write_table(out: Path, stem: str, header: list[str], rows: list[list], title: str) -> list[Path]:
    buf = io.StringIO()
    csv.writer(buf).writerows([header, *rows])
    write_atomic(out / f"{stem}.csv", buf.getvalue())
    write_atomic(out / f"{stem}.md", f"# {title}\n\n{markdown(header, rows)}\n")
    return [out / f"{stem}.csv", out / f"{stem}.md"]


def smoothing_experiments(store: Store) -> list:
    return store.rows("SELECT * FROM experiments WHERE kind = 'smoothing' ORDER BY id")


def planner_of(experiment) -> str:
    """The experiment's planner (``rrt`` unless its config names another)."""
    return json.loads(experiment["config"]).get("planner_name", "rrt")


def runs_of(store: Store, eid: int) -> list:
    return store.rows("SELECT * FROM runs WHERE experiment_id = ? AND status = 'ok' ORDER BY trajectory, repeat", (eid,))


def summary(store: Store) -> tuple[list[str], list[list]]:
    """Per experiment: counts and median [IQR] of the thesis's figures."""
    header = ["scenario", "planner", "experiment", "trajectories", "runs", "failed", "feasible",
              "minimised / original", "length / lower bound", "length / ideal-end bound", "configurations after shortcut",
              "minimising time s"]
    rows = []
    for e in smoothing_experiments(store):
        runs = runs_of(store, e["id"])
        failed = store.rows("SELECT COUNT(*) FROM runs WHERE experiment_id = ? AND status != 'ok'", (e["id"],))[0][0]
        failed += store.rows("SELECT COUNT(*) FROM trajectories WHERE experiment_id = ? AND status != 'ok'", (e["id"],))[0][0]
        trajectories = store.rows("SELECT COUNT(*) FROM trajectories WHERE experiment_id = ? AND status = 'ok'", (e["id"],))[0][0]
        rows.append([
            e["scenario"], planner_of(e), e["key"][:8], trajectories, len(runs), failed,
            f"{sum(r['feasible'] for r in runs)}/{len(runs)}",
            _median_iqr(r["minimised_length"] / r["original_length"] for r in runs),
            _median_iqr(r["minimised_length"] / r["lower_bound"] if r["lower_bound"] else None for r in runs),
            _median_iqr(_ratio(r["minimised_length"], r["lower_bound_ideal_end"]) for r in runs),
            _median_iqr(r["shortcut_configurations"] for r in runs),
            _median_iqr(r["minimising_time"] for r in runs),
        ])
    return header, rows


def table_51(store: Store, eid: int, trajectory: int) -> tuple[list[str], list[list]]:
    """The thesis's Table 5.1 for one trajectory: one row per repeat."""
    header = ["repeat", "original length m", "configurations after shortcut", "minimising time s", "minimised length m",
              "length / lower bound", "length / ideal-end bound"]
    rows = [[r["repeat"], f"{r['original_length']:.2f}", r["shortcut_configurations"], f"{r['minimising_time']:.4f}",
             f"{r['minimised_length']:.2f}", f"{r['minimised_length'] / r['lower_bound']:.4f}" if r["lower_bound"] else "-",
             _fixed(_ratio(r["minimised_length"], r["lower_bound_ideal_end"]))]
            for r in runs_of(store, eid) if r["trajectory"] == trajectory]
    return header, rows


def _quantile(values, q) -> str:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    return f"{np.percentile(v, q):.3f}" if v.size else "-"


def _first_rules(flights) -> str:
    """How often each rule was the first broken, e.g. ``obstacles 12, separation 3``."""
    from collections import Counter

    counts = Counter(r["first_violation"].split(":")[0] for r in flights if r["first_violation"])
    return ", ".join(f"{rule} {k}" for rule, k in counts.most_common()) or "-"


#: timing profiles in the tables' order
PROFILE_ORDER = {"constant": 0, "stop": 1, "smooth": 2, "blend": 3, "snap": 4}


def _rate(successes: int, n: int) -> list[str]:
    """The success rate and its 95 % Wilson interval, as the tables print them."""
    from swarmpath.stats import wilson

    lo, hi = wilson(successes, n)
    return [f"{successes / n:.1%}" if n else "-", f"[{lo:.1%}, {hi:.1%}]"]


def success_table(store: Store, experiment_ids: list[int], *, by_round: bool = False) -> tuple[list[str], list[list]]:
    """Per experiment and timing profile (``by_round``: and round, robust's trajectories, with
    its margins): flights, successes, success rate and its 95 % Wilson interval."""
    header = ["scenario", "profile"] + (["round", "margins obstacle / separation / range m"] if by_round else [])
    header += ["flights", "successes", "success", "95 % Wilson interval"]
    rows = []
    for eid in experiment_ids:
        scenario = store.rows("SELECT scenario FROM experiments WHERE id = ?", (eid,))[0][0]
        margins = {t: json.loads(m) for t, m in store.rows(
            "SELECT trajectory, margins FROM trajectories WHERE experiment_id = ? AND margins IS NOT NULL", (eid,))}
        keys = "profile, trajectory" if by_round else "profile"
        groups = store.rows(f"SELECT {keys}, COUNT(*), SUM(success) FROM flights WHERE experiment_id = ? AND status = 'ok'"
                            f" GROUP BY {keys}", (eid,))
        for g in sorted(groups, key=lambda g: (g[1] if by_round else 0, PROFILE_ORDER.get(g[0], 9), g[0])):
            n, ok = g[-2], int(g[-1] or 0)
            where = []
            if by_round:
                m = margins.get(g[1], {})
                where = [g[1], " / ".join(f"{m[k]:.3f}" for k in ("obstacle_margin", "separation_margin", "range_margin"))
                         if m else "-"]
            rows.append([scenario, g[0], *where, n, ok, *_rate(ok, n)])
    return header, rows


def reliability_summary(store: Store) -> tuple[list[str], list[list]]:
    """Per scenario and timing profile: success rate (95 % Wilson interval), flown
    minimum separation, tracking error, and the margin the planner would need."""
    header = ["scenario", "profile", "runs", "success", "95 % interval", "min separation flown m: median [IQR]",
              "5th pct", "tracking error m: median [IQR]", "95th pct", "margin needed m: median", "95th pct", "max",
              "obstacle clearance m: 5th pct", "first broken rule", "mission s"]
    rows = []
    for e in store.rows("SELECT * FROM experiments WHERE kind = 'reliability' ORDER BY id"):
        profiles = [r[0] for r in store.rows("SELECT DISTINCT profile FROM flights WHERE experiment_id = ? ORDER BY profile", (e["id"],))]
        for profile in sorted(profiles, key=lambda p: PROFILE_ORDER.get(p, 9)):
            f = store.rows("SELECT * FROM flights WHERE experiment_id = ? AND profile = ? AND status = 'ok'", (e["id"], profile))
            n, ok = len(f), sum(r["success"] for r in f)
            margin = [r["planned_min_separation"] - r["flown_min_separation"] for r in f]
            rows.append([
                e["scenario"], profile, n, *_rate(ok, n),
                _median_iqr(r["flown_min_separation"] for r in f), _quantile([r["flown_min_separation"] for r in f], 5),
                _median_iqr(r["max_tracking_error"] for r in f), _quantile([r["max_tracking_error"] for r in f], 95),
                _quantile(margin, 50), _quantile(margin, 95), f"{max(margin):.3f}" if margin else "-",
                _quantile([r["min_clearance"] for r in f], 5), _first_rules(f),
                _quantile([r["duration"] for r in f], 50),
            ])
    return header, rows


def write_report(store: Store, out: Path, *, trajectory: int = 0) -> list[Path]:
    """Markdown and CSV tables and PNG figures into ``out``; returns the files written."""
    experiments = smoothing_experiments(store)
    reliability = store.rows("SELECT id FROM experiments WHERE kind = 'reliability'")
    if not experiments and not reliability:
        raise SwarmpathError(f"{store.path}: holds no experiments yet")
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if reliability:
        files += _write_table(out, "reliability", *reliability_summary(store),
                              title="Reliability in simulation: success = no rule broken in flight")
        from swarmpath.plots.stats import reliability_figures

        files += reliability_figures(store, out)
    if not experiments:
        return files
    files += _write_table(out, "summary", *summary(store), title="Shortcut and minimise: median [IQR] per scenario")
    for e in experiments:
        stem = f"table51-{e['scenario']}-{e['key'][:8]}"
        files += _write_table(out, stem, *table_51(store, e["id"], trajectory),
                              title=f"{e['scenario']}: trajectory {trajectory} (Table 5.1 layout)")
    from swarmpath.plots.stats import experiment_figures

    files += experiment_figures({e["id"]: runs_of(store, e["id"]) for e in experiments}, experiments, out)
    return files
