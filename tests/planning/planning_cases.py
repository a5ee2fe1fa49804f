"""Scenarios for the planner tests: the bundled files and small variants built here."""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from swarmpath.scenario.io import load_scenario, scenario_from_mapping

BUNDLED_DIR = Path(__file__).resolve().parents[2] / "swarmpath" / "scenarios"
BUNDLED = sorted(p.stem for p in BUNDLED_DIR.glob("*.yaml"))
#: the bundled scenarios with up to 10 MAVs (coverage targets apply to these)
SMALL = ("corridor", "forest", "rooms", "forest-10")


def bundled(name: str):
    """A bundled scenario by name."""
    return load_scenario(BUNDLED_DIR / f"{name}.yaml")


def bundled_dict(name: str) -> dict:
    return yaml.safe_load((BUNDLED_DIR / f"{name}.yaml").read_text())


def variant(name: str, label: str = "variant.yaml", **sections):
    """A bundled scenario with some sections updated (``constraints={...}``) or replaced."""
    d = copy.deepcopy(bundled_dict(name))
    for key, value in sections.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            d[key].update(value)
        else:
            d[key] = value
    return scenario_from_mapping(d, label=label)
