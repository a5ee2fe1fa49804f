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
