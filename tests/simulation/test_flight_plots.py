"""The flight figures render (PNG and a small GIF) from a synthetic flight."""

import numpy as np
import pytest

from conftest import make_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.simulation import Flight, judge

pytest.importorskip("matplotlib")


def test_figures_are_written(tmp_path):
    from PIL import Image

    from swarmpath.plots.flight import flight_figures

    scenario = make_scenario(world={"bounds": [0, 0, 10, 10], "obstacles": [[[4, 6], [6, 6], [6, 8], [4, 8]]]},
                             team={"start": [[1, 2], [3, 2.3], [2, 4]]},
                             constraints={"min_separation": 0.5, "max_range": 4.0})
    t = np.arange(801) * 0.01
    P = np.zeros((t.size, 3, 3))
    P[:, 0, 0], P[:, 1, 0], P[:, 2, 0] = 1 + t, 9 - t, 5
    P[:, 0, 1], P[:, 1, 1], P[:, 2, 1] = 2.0, 2.3, 4 + 0.05 * np.sin(t)
    P[..., 2] = 2.0
    flight = Flight(t=t, positions=P, planned=P + 0.02, velocities=np.zeros_like(P), lost_at=np.full(3, np.inf),
                    meta={"vehicle": "crazyflie", "plan_duration": 7.0, "disturbance": {"wind": [3, 0], "gust": [0, 1]}})
    report = judge(flight, FeasibilityChecker(scenario))
    heard = []
    files = flight_figures(flight, scenario, tmp_path, report=report, progress=lambda i, n: heard.append((i, n)))
    assert [f.name for f in files] == ["flight-distances.png", "flight-paths.png", "flight.gif"]
    assert all(f.stat().st_size > 5000 for f in files)
    gif = Image.open(files[-1])
    assert gif.n_frames <= 120 and max(gif.size) <= 600
    assert heard == [(i + 1, gif.n_frames) for i in range(gif.n_frames)]  # every frame, as it is written
