"""Flying timed plans with RotorPy's quadrotor dynamics, and judging what was flown.

RotorPy (and, for the batched engine, torch) is imported lazily by
:mod:`swarmpath.simulation.rotorpy_adapter`, the one module that touches it; importing
this package needs neither. Public API:

- :class:`Disturbance` (wind, gusts, start and mass errors; :meth:`Disturbance.draw`)
- :func:`simulate_team`, :func:`simulate_teams` -> :class:`Flight`
- :func:`judge` -> :class:`FlightReport`
- :func:`fly`, :func:`fly_batch`, :func:`fly_timed` -> plain dicts (time, fly and judge one plan); :func:`summarise`, a flight's dict
- :func:`save_flight`, :func:`load_flight` (``flight.npz`` + ``flight.json``)
- :func:`check` -> :class:`CheckResult` (N draws of a level flown and counted)

The names load their module on first use (PEP 562): the command line reads the option
names (:mod:`.options`) and the disturbance levels at every start without importing
SciPy's integrators. (A module never has the name of a function it exports, or importing
it would shadow the function.)
"""

import importlib

#: public name -> the module that defines it
_HOME = {
    "Disturbance": "disturbance", "Flight": "flight", "load_flight": "flight", "save_flight": "flight",
    "FlightReport": "verdict", "FlightViolation": "verdict", "judge": "verdict", "Reference": "verdict",
    "reference": "verdict", "DEFAULT_DT": "run", "DEFAULT_T_EXTRA": "run", "fly": "run", "fly_batch": "run",
    "fly_timed": "run", "reference_of": "run", "Samples": "run", "samples_of": "run", "check": "montecarlo",
    "CheckResult": "montecarlo", "simulate_team": "run", "simulate_teams": "run", "summarise": "run",
}
__all__ = sorted(_HOME)


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)


def __dir__():
    return sorted(set(globals()) | set(_HOME))
