"""Shared fixtures: bundled scenarios, a small scenario builder, the TINY map and plan, the
command line in-process; the hypothesis profiles."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, settings

from swarmpath.scenario.io import scenario_from_mapping

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "swarmpath" / "scenarios").glob("*.yaml"))

#: Hypothesis profiles, chosen by HYPOTHESIS_PROFILE. ``ci`` (the default, what ``make test``
#: and CI run): each test's own max_examples, derandomized (the same examples every run, so
#: no example database either) and no deadline (a loaded machine must not fail a test).
#: ``dev`` (``make test-fast``): the same, at most DEV_EXAMPLES examples a test.
DEV_EXAMPLES = 10
settings.register_profile("ci", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", settings.get_profile("ci"), max_examples=DEV_EXAMPLES)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)


def pytest_collection_modifyitems(config, items):
    # A test's own @settings(max_examples=...) outranks the profile: dev caps it here.
    if PROFILE != "dev":
        return
    for item in items:
        fn = getattr(item, "obj", None)
        own = getattr(fn, "_hypothesis_internal_use_settings", None)
        if own is not None and own.max_examples > DEV_EXAMPLES:
            fn._hypothesis_internal_use_settings = settings(own, max_examples=DEV_EXAMPLES)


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

#: A 5 x 3 m map, one wall, two MAVs: plans in a moment and flies in a few seconds (flight tests).
TINY = """
name: tiny
world:
  bounds: [0, 0, 5, 3]
  obstacles:
    - [[2.3, 0], [2.8, 0], [2.8, 1.5], [2.3, 1.5]]
  goal_areas:
    - [[3.6, 0.2], [4.8, 0.2], [4.8, 1.3], [3.6, 1.3]]
team:
  start: [[0.7, 0.7], [1.5, 0.7]]
constraints: {min_separation: 0.5, max_range: 2.5}
"""
#: A feasible plan on TINY, over the wall to the goal area: about 5 m a MAV.
TINY_WAYPOINTS = [[[0.7, 0.7], [1.5, 0.7]], [[1.4, 2.2], [2.2, 2.2]], [[3.0, 2.2], [3.8, 2.2]], [[3.9, 0.8], [4.5, 0.8]]]


def tiny_files(folder: Path) -> tuple[Path, Path]:
    """TINY and its plan as files in ``folder``: (scenario.yaml, plan.json)."""
    import json

    scenario, plan = folder / "tiny.yaml", folder / "tiny-plan.json"
    scenario.write_text(TINY)
    plan.write_text(json.dumps({"format": "swarmpath.plan/1", "scenario": "tiny", "waypoints": TINY_WAYPOINTS}))
    return scenario, plan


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


class CliResult(NamedTuple):
    """What a run of the command line gave; named as ``subprocess.CompletedProcess``'s fields."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capfd):
    """The command line in this process: ``cli("verify", scenario, plan)`` -> CliResult.

    ``swarmpath.cli.main`` with the arguments as strings; stdout and stderr captured at the
    file descriptors (so output of worker processes is caught too); an argparse exit (usage,
    ``--help``) gives its code. An exception that escapes ``main`` fails the test, as its
    traceback would in a real process. tests/test_cli_process.py keeps what only a real
    process shows (the console script, ``python -m swarmpath``, exit codes, a light import).
    """
    from swarmpath.cli import main

    def run(*args) -> CliResult:
        capfd.readouterr()  # what came before is not this command's
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        out, err = capfd.readouterr()
        return CliResult(code, out, err)

    return run
