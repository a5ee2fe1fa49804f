"""Shared fixtures: bundled scenarios and a small scenario builder."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, settings

from swarmpath.scenario.io import scenario_from_mapping

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "swarmpath" / "scenarios").glob("*.yaml"))

settings.register_profile(
    "swarmpath", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("swarmpath")

BASE = {
    "name": "box",
    "world": {
        "bounds": [0, 0, 10, 10],
        "obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]],
        "goal_areas": [[[8, 8], [9.5, 8], [9.5, 9.5], [8, 9.5]]],
    },
    "team": {"start": [[1, 1], [2, 1]]},
    "constraints": {"min_separation": 0.5, "max_range": 4.0},
}


def scenario_dict(**sections) -> dict:
    """BASE with the given sections updated (``world={"obstacles": []}`` etc.)."""
    d = copy.deepcopy(BASE)
    for key, value in sections.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            d[key].update(value)
        else:
            d[key] = value
    return d


def make_scenario(**sections):
    return scenario_from_mapping(scenario_dict(**sections), label="test.yaml")


def bundled_dict(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


@pytest.fixture(params=BUNDLED, ids=[p.stem for p in BUNDLED])
def bundled_path(request) -> Path:
    return request.param


def seg(*configs) -> np.ndarray:
    """A joint path from nested lists."""
    return np.array(configs, dtype=float)


@pytest.fixture(scope="session")
def zigzag():
    """Scenario, checker and a 2-MAV plan timed with stop: a zigzag of 23 corners, a stop at
    each, 2 pieces a segment (accelerate, brake), 46 in all: more than one upload, met at rest."""
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.plans import Plan
    from swarmpath.timing.schedule import schedule

    k = np.arange(24)
    line = np.stack([1.0 + k * 2.0, 2.0 + (k % 2)], axis=-1)
    W = np.stack([line, line + [0.0, 1.5]], axis=1)
    scn = make_scenario(world={"bounds": [0, 0, 50, 10], "obstacles": [], "goal_areas": [[[20, 5], [25, 5], [25, 8], [20, 8]]]},
                        team={"start": W[0].tolist()})
    checker = FeasibilityChecker(scn)
    return scn, checker, schedule(Plan(scenario=scn.name, waypoints=W), checker, profile="stop")[0]
