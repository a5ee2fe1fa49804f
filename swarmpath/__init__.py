"""swarmpath: feasible, synchronized trajectories for teams of cooperating MAVs."""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

# The Python API (docs/api.md), imported on first use so that ``import swarmpath`` stays light.
_API = {
    **{name: "swarmpath.api" for name in (
        "load_scenario", "scenario_to_mapping", "load_plan", "save_plan", "run", "flight_margins", "plan", "smooth",
        "time", "verify", "simulate", "check", "view", "replay_of", "export_plan", "trajectory", "margins_for",
        "predicted_success", "TimedPlan", "SimulationResult")},
    "SmoothingConfig": "swarmpath.pipeline", "RunResult": "swarmpath.pipeline", "Plan": "swarmpath.plans",
    "Scenario": "swarmpath.scenario.model", "SwarmpathError": "swarmpath.errors",
    "Disturbance": "swarmpath.simulation.disturbance",
    "mission": "swarmpath.api", "mission_replay": "swarmpath.api", "export_mission": "swarmpath.api",
    "MissionOptions": "swarmpath.missions.loop", "MissionResult": "swarmpath.missions.verdict",
    "load_events": "swarmpath.missions.events",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'swarmpath' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
