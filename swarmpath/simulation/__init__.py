"""Flying timed plans with RotorPy's quadrotor dynamics, and judging what was flown.

RotorPy (and, for the batched engine, torch) is imported lazily by
:mod:`swarmpath.simulation.rotorpy_adapter`, the one module that touches it; importing
this package needs neither. Public API:

- :class:`Disturbance` (wind, gusts, start and mass errors; :meth:`Disturbance.draw`)
- :func:`simulate_team`, :func:`simulate_teams` -> :class:`Flight`
- :func:`judge` -> :class:`FlightReport`
- :func:`fly`, :func:`fly_batch` -> plain dicts (time, fly and judge one plan)
- :func:`save_flight`, :func:`load_flight` (``flight.npz`` + ``flight.json``)
"""

from swarmpath.simulation.disturbance import Disturbance
from swarmpath.simulation.flight import Flight, load_flight, save_flight
from swarmpath.simulation.judge import FlightReport, FlightViolation, judge
from swarmpath.simulation.run import DEFAULT_DT, DEFAULT_T_EXTRA, fly, fly_batch, simulate_team, simulate_teams

__all__ = [
    "DEFAULT_DT", "DEFAULT_T_EXTRA", "Disturbance", "Flight", "FlightReport", "FlightViolation", "fly",
    "fly_batch", "judge", "load_flight", "save_flight", "simulate_team", "simulate_teams",
]
