"""Figures of batch experiments (the thesis's Figure 5.1 and friends)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.plots.common import pyplot, save


def experiment_figures(runs: dict, experiments, out: Path) -> list[Path]:
    """Figures 5.1 and 5.2 of each experiment from its rows ``runs[id]`` (plain data: the
    report reads the store, plots import nothing of the experiments layer)."""
    plt = pyplot()
    files = []
    data = runs
    label = {e["id"]: f"{e['scenario']}" + (f" ({e['key'][:6]})" if sum(x["scenario"] == e["scenario"] for x in experiments) > 1 else "")
             for e in experiments}

    # Figure 5.1: per series (trajectory), the original length then each repeat's minimised length.
    for e in experiments:
        runs = data[e["id"]]
        if not runs:
            continue
        fig, ax = plt.subplots(figsize=(10, 4.5))
        series = sorted({r["trajectory"] for r in runs})
        for x, t in enumerate(series):
            mine = [r for r in runs if r["trajectory"] == t]
            ax.bar(x, mine[0]["original_length"], width=0.8, color="#cfd8dc", edgecolor="#78909c",
                   label="original (raw RRT)" if x == 0 else None)
            jitter = np.linspace(-0.25, 0.25, len(mine)) if len(mine) > 1 else [0.0]
            ax.scatter(x + np.asarray(jitter), [r["minimised_length"] for r in mine], s=14, color="#1565c0", zorder=3,
                       label="minimised (each repeat)" if x == 0 else None)
            ax.scatter([x], [mine[0]["lower_bound"]], marker="_", s=300, color="#c62828", zorder=4,
                       label="lower bound" if x == 0 else None)
        ax.set_xticks(range(len(series)), [str(t) for t in series])
        ax.set_xlabel("series (planner seed)")
        ax.set_ylabel("team length [m]")
        ax.set_title(f"{label[e['id']]}: original and minimised lengths (cf. thesis Fig. 5.1)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        files.append(save(fig, out / f"fig51-{e['scenario']}-{e['key'][:8]}.png"))

    # Minimising time against the number of configurations.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for e in experiments:
        runs = data[e["id"]]
        if runs:
            ax.scatter([r["shortcut_configurations"] for r in runs], [r["minimising_time"] for r in runs], s=14,
                       alpha=0.7, label=label[e["id"]])
    ax.set_xlabel("configurations after shortcutting")
    ax.set_ylabel("minimising time [s]")
    ax.set_yscale("log")
    ax.set_title("Minimising time against path size")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    files.append(save(fig, out / "time-vs-configurations.png"))

    # Distribution of length / lower bound.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups = [[r["minimised_length"] / r["lower_bound"] for r in data[e["id"]] if r["lower_bound"]] for e in experiments]
    names = [label[e["id"]] for e in experiments]
    keep = [(g, n) for g, n in zip(groups, names) if g]
    if keep:
        ax.boxplot([g for g, _ in keep], showfliers=True)
        ax.set_xticks(range(1, len(keep) + 1), [n for _, n in keep], rotation=20)
    ax.axhline(1.0, color="#c62828", ls="--", lw=1, label="lower bound")
    ax.set_ylabel("minimised length / lower bound")
    ax.set_title("How close to the lower bound")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    files.append(save(fig, out / "length-over-bound.png"))
    return files


def reliability_figures(store, out: Path) -> list[Path]:
    """Distributions of the flown minimum separation and of the worst tracking error, per profile."""
    plt = pyplot()
    experiments = store.rows("SELECT * FROM experiments WHERE kind = 'reliability' ORDER BY id")
    order = ["constant", "stop", "smooth", "blend"]
    files = []
    for column, ylabel, stem, limit in (("flown_min_separation", "minimum separation flown [m]", "reliability-separation", "min"),
                                        ("max_tracking_error", "worst tracking error [m]", "reliability-tracking", None)):
        fig, axes = plt.subplots(1, len(experiments), figsize=(4.2 * len(experiments), 4.2), squeeze=False, sharey=True)
        for ax, e in zip(axes[0], experiments):
            profiles = [p for p in order if store.rows("SELECT 1 FROM flights WHERE experiment_id = ? AND profile = ? LIMIT 1", (e["id"], p))]
            data = [[r[0] for r in store.rows(f"SELECT {column} FROM flights WHERE experiment_id = ? AND profile = ? AND status = 'ok'",
                                               (e["id"], p))] for p in profiles]
            if data:
                ax.boxplot(data, showfliers=True)
                ax.set_xticks(range(1, len(profiles) + 1), profiles)
            if limit:
                from swarmpath.scenario.io import scenario_from_text

                scn = scenario_from_text(e["scenario_text"], e["scenario"] + ".yaml")
                ax.axhline(scn.constraints.min_separation, color="#c62828", ls="--", lw=1, label="min_separation")
                ax.legend(fontsize=8, loc="lower right")
            ax.set_title(e["scenario"])
            ax.grid(axis="y", alpha=0.3)
        axes[0][0].set_ylabel(ylabel)
        files.append(save(fig, out / f"{stem}.png"))
    return files
