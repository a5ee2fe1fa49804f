"""swarmpath: feasible, synchronized trajectories for teams of cooperating MAVs."""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

# The Python API (docs/api.md), imported on first use so that ``import swarmpath`` stays light.
_API = {
    "load_scenario": "swarmpath.api", "run": "swarmpath.api", "time": "swarmpath.api",
    "simulate": "swarmpath.api", "view": "swarmpath.api", "export_plan": "swarmpath.api", "TimedPlan": "swarmpath.api", "SimulationResult": "swarmpath.api",
    "SmoothingConfig": "swarmpath.pipeline", "RunResult": "swarmpath.pipeline",
    "Plan": "swarmpath.scenario.io", "load_plan": "swarmpath.scenario.io", "save_plan": "swarmpath.scenario.io",
    "Scenario": "swarmpath.scenario.model", "SwarmpathError": "swarmpath.errors",
    "Disturbance": "swarmpath.simulation.disturbance",
}
__all__ = ["__version__", "verify", *_API]


def __getattr__(name: str):
    if name == "verify":  # the module swarmpath/verify.py, callable as swarmpath.api.verify
        import importlib

        return importlib.import_module("swarmpath.verify")
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'swarmpath' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
