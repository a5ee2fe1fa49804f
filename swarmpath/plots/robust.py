"""Figures of a robust run: success and length against the safety margins."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.plots.common import pyplot, save

_LABELS = {"obstacle_margin": "obstacle margin", "separation_margin": "separation margin", "range_margin": "range margin"}
_COLORS = {"obstacle_margin": "#1565c0", "separation_margin": "#ef6c00", "range_margin": "#2e7d32"}


def robust_figures(rounds: list[dict], out: Path, *, title: str = "", allowance: float = 0.0) -> list[Path]:
    """``robust-success.png`` and ``robust-length.png`` from robust.json's ``rounds``.

    Success: each flown round's success rate with its Wilson interval at its margins
    (points), and per rule the share of the last round's flights whose deviation a margin
    would have covered (deviation <= margin - allowance, the reference keeping the margin
    less the timing allowance), a curve. Length: each round's team length at its margins.
    """
    plt = pyplot()
    files = []
    flown = [r for r in rounds if "flights" in r]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    last = flown[-1] if flown else None
    for key, label in _LABELS.items():
        color = _COLORS[key]
        if last is not None and last.get("deviations"):
            dev = np.sort(np.asarray(last["deviations"][key], dtype=float))
            top = max(dev.max() + allowance, max(r["margins"][key] for r in rounds)) * 1.2 + 1e-3
            x = np.linspace(0.0, top, 200)
            ax.plot(x, np.searchsorted(dev, x - allowance, side="right") / dev.size, color=color, alpha=0.6,
                    linestyle="--", label=f"{label}: share of round {last['round']}'s flights covered")
        err = [[r["success"] - r["wilson_low"] for r in flown], [r["wilson_high"] - r["success"] for r in flown]]
        ax.errorbar([r["margins"][key] for r in flown], [r["success"] for r in flown], yerr=err, color=color,
                    marker="o", linestyle="none", capsize=3, label=f"{label}: round's success")
    for r in flown:
        ax.annotate(f"round {r['round']}: {r['successes']}/{r['flights']}", (r["margins"]["obstacle_margin"], r["success"]),
                    textcoords="offset points", xytext=(5, -12), fontsize=7)
    ax.set_xlabel("margin [m]")
    ax.set_ylabel("success rate (95 % Wilson interval)")
    ax.set_title(f"{title}: success against margin" if title else "success against margin")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center right")
    files.append(save(fig, Path(out) / "robust-success.png"))

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for key, label in _LABELS.items():
        ax.plot([r["margins"][key] for r in rounds], [r["length"] for r in rounds], marker="o", linestyle="none",
                color=_COLORS[key], label=label)
    for r in rounds:
        ax.annotate(f"round {r['round']} ({100 * r['length_cost']:+.1f} %)", (r["margins"]["obstacle_margin"], r["length"]),
                    textcoords="offset points", xytext=(5, 4), fontsize=7)
    ax.set_xlabel("margin [m]")
    ax.set_ylabel("team length [m]")
    ax.set_title(f"{title}: length against margin" if title else "length against margin")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    files.append(save(fig, Path(out) / "robust-length.png"))
    return files
