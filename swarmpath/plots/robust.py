"""Figures of a robust run: success and length against the safety margins, one point per round."""

from __future__ import annotations

from pathlib import Path

from swarmpath.plots.common import pyplot, save

_LABELS = {"obstacle_margin": "obstacle margin", "separation_margin": "separation margin", "range_margin": "range margin"}


def robust_figures(rounds: list[dict], out: Path, *, title: str = "") -> list[Path]:
    """``robust-success.png`` (success rate with its Wilson interval against each margin) and
    ``robust-length.png`` (team length against each margin), from robust.json's ``rounds``."""
    plt = pyplot()
    files = []
    flown = [r for r in rounds if "flights" in r]
    for name, ylabel, value in (("success", "success rate", lambda r: r["success"]),
                                ("length", "team length [m]", lambda r: r["length"])):
        data = flown if name == "success" else rounds
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        for key, label in _LABELS.items():
            x = [r["margins"][key] for r in data]
            y = [value(r) for r in data]
            if name == "success":
                err = [[r["success"] - r["wilson_low"] for r in data], [r["wilson_high"] - r["success"] for r in data]]
                ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=label)
            else:
                ax.plot(x, y, marker="o", label=label)
        for r in data:
            ax.annotate(f"r{r['round']}", (r["margins"]["obstacle_margin"], value(r)), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
        ax.set_xlabel("margin [m] (each round's three margins)")
        ax.set_ylabel(ylabel + (" (95 % Wilson interval)" if name == "success" else ""))
        ax.set_title(f"{title}: {ylabel} against margin" if title else f"{ylabel} against margin")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        files.append(save(fig, Path(out) / f"robust-{name}.png"))
    return files
