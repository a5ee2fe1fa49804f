"""Fly a timed plan with RotorPy's quadrotors, and judge what was flown.

The thesis checked its plans in V-REP and watched the mutual distances during flight
(Hobza 2015, section 5.2, Figure 5.5); here every MAV is RotorPy's quadrotor model with
its SE(3) controller tracking the MAV's trajectory of the timed plan, in wind, and the
feasibility checker judges the flown centres at every simulation sample.

- :func:`simulate_team` flies one team through one disturbance -> :class:`Flight`.
- :func:`simulate_teams` flies many disturbance draws at once (Monte Carlo; one batched
  simulation when torch is installed).
- :func:`fly` and :func:`fly_batch` go from waypoints to plain dicts of results, one per
  draw, for the command line and the experiment store; :func:`fly_timed` from a timed
  plan (the flights of one plan share its timing and its :class:`~.verdict.Reference`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.simulation import rotorpy_adapter as adapter
from swarmpath.simulation.disturbance import Disturbance
from swarmpath.simulation.flight import Flight, save_flight
from swarmpath.simulation.verdict import FlightReport, judge, reference

#: RotorPy's default simulation rate is 100 Hz.
DEFAULT_DT = 0.01
#: Hover this long after the plan ends, s, so late tracking errors are seen settling.
DEFAULT_T_EXTRA = 2.0


def sample_times(duration: float, dt: float = DEFAULT_DT, t_extra: float = DEFAULT_T_EXTRA) -> np.ndarray:
    """The simulation's time grid, s: every dt from 0 to the plan's duration plus t_extra."""
    return np.arange(int(np.ceil((duration + t_extra) / dt - 1e-9)) + 1) * dt


def flat_outputs(path, t: np.ndarray, altitude: float) -> dict:
    """The flat outputs of every MAV at times t, vectorised: dict of (m, n, 3) arrays.

    The same values as ``path.for_mav(i, altitude).update(t)`` (x, x_dot, ..., x_ddddot;
    yaw is held at 0), computed in one polynomial evaluation per derivative.
    """
    out = {}
    for order, key in enumerate(adapter.FLAT_KEYS):
        xy = path.evaluate(t, order)
        a = np.zeros(xy.shape[:-1] + (3,))
        a[..., :2] = xy
        if order == 0:
            a[..., 2] = altitude
        out[key] = a
    return out


@dataclass(frozen=True)
class Samples:
    """A timed plan at its flights' times, kept for many flights of it (:func:`samples_of`).

    t (m,) s; flat, the flat outputs at t (:func:`flat_outputs`); rates, the body rates and
    angular accelerations the reference's jerk and snap demand, two (m, n, 3) (the
    controllers' feed-forward, ``control.thrust_rates``).
    """

    t: np.ndarray
    flat: dict
    rates: tuple


def samples_of(timed_path, altitude: float, dt: float = DEFAULT_DT, t_extra: float = DEFAULT_T_EXTRA) -> Samples:
    """The :class:`Samples` of a timed plan flown at ``altitude`` m."""
    t = sample_times(timed_path.duration, dt, t_extra)
    flat = flat_outputs(timed_path, t, altitude)
    return Samples(t=t, flat=flat, rates=adapter.feedforward_rates(flat))


def simulate_team(scenario, timed_path, *, vehicle: str = "crazyflie", disturbance: Disturbance | None = None,
                  rng: np.random.Generator | None = None, dt: float = DEFAULT_DT, t_extra: float = DEFAULT_T_EXTRA,
                  engine: str = "auto", workers: int = 1, controller: str = adapter.DEFAULT_CONTROLLER) -> Flight:
    """Fly the team through ``timed_path`` with RotorPy and return what was flown.

    Parameters
    ----------
    scenario : Scenario, for the altitude (``motion.altitude``) and team size
    timed_path : TimedPath, e.g. ``parametrise(W, checker).path``
    vehicle : 'crazyflie' (30 g) | 'hummingbird' (500 g), RotorPy's parameter sets
    disturbance : wind, gusts, start and mass errors (default calm air, exact hardware)
    rng : draws the start offsets and per-MAV mass errors (default ``default_rng(0)``)
    dt : s, control and sample period (default 0.01, RotorPy's 100 Hz)
    t_extra : s, hover time simulated after the plan's end
    engine : 'auto' (compiled) | 'compiled' | 'per-mav' | 'batched' (see :mod:`swarmpath.simulation.rotorpy_adapter`)
    workers : processes for the per-MAV engine (MAVs split between them)
    controller : 'plain' | 'feedforward' | 'integral' (default), see
        :mod:`swarmpath.simulation.control`

    Raises
    ------
    SwarmpathError
        when RotorPy is missing, or for an unknown vehicle or engine, a plan for a
        different team, or dt / t_extra out of range.
    """
    return simulate_teams(scenario, timed_path, [disturbance or Disturbance()], vehicle=vehicle,
                          rngs=[rng if rng is not None else np.random.default_rng(0)], dt=dt, t_extra=t_extra,
                          engine=engine, workers=workers, controller=controller)[0]


def simulate_teams(scenario, timed_path, disturbances: Sequence[Disturbance], *, vehicle: str = "crazyflie",
                   rngs: Sequence[np.random.Generator], dt: float = DEFAULT_DT, t_extra: float = DEFAULT_T_EXTRA,
                   engine: str = "auto", workers: int = 1, threads: int | None = None,
                   controller: str = adapter.DEFAULT_CONTROLLER, samples: Samples | None = None) -> list[Flight]:
    """Fly the same plan once per disturbance (with its own rng): Monte Carlo in one go.

    The flights are independent, so they are simulated together, as one mission of
    ``len(disturbances) * n`` MAV-flights (the batched engine steps them as one batch).
    Same parameters as :func:`simulate_team`, plus ``threads`` (torch threads for the
    batched engine) and ``samples``, the plan's :class:`Samples` at this dt and t_extra
    when the caller keeps them for its many calls (made here when None).
    """
    adapter.require_rotorpy()
    if vehicle not in adapter.VEHICLES:
        raise SwarmpathError(f"vehicle must be one of {', '.join(adapter.VEHICLES)} (got {vehicle!r})")
    adapter.check_controller(controller)
    if not 0.001 <= dt <= 0.02:
        raise SwarmpathError(f"dt must be in [0.001, 0.02] s (got {dt:g})")
    if not 0 <= t_extra <= 60:
        raise SwarmpathError(f"t_extra must be in [0, 60] s (got {t_extra:g})")
    if len(rngs) != len(disturbances) or not disturbances:
        raise ValueError("give one rng per disturbance (and at least one)")
    n = scenario.n
    if timed_path.n != n:
        raise SwarmpathError(f"the timed plan is for {timed_path.n} MAVs but {scenario.source} has {n}")
    started = time.perf_counter()
    altitude = scenario.motion.altitude
    samples = samples or samples_of(timed_path, altitude, dt, t_extra)
    t, flat = samples.t, samples.flat
    starts, masses, phases, winds = [], [], [], []
    for d, rng in zip(disturbances, rngs):
        x0 = flat["x"][0].copy()
        x0[:, :2] += d.start_offsets(n, rng)
        starts.append(x0)
        masses.append(d.mass_factors(n, rng))
        phases.append(d.gust_phases(n, rng))
        winds.append(adapter.wind_series(d, t, phases[-1]))
    mission = adapter.Mission(t=t, flat=flat, start=np.concatenate(starts), mass_factor=np.concatenate(masses),
                              wind=np.concatenate(winds, axis=1), vehicle=vehicle, controller=controller,
                              rates=samples.rates)
    chosen = adapter.choose_engine(engine)
    if chosen == "compiled":
        flown = adapter.fly_compiled(mission)
    elif chosen == "batched":
        flown = adapter.fly_batched(mission, threads=threads)
    else:
        flown = adapter.fly_per_mav_parallel(mission, workers)
    wall = time.perf_counter() - started
    flights = []
    for r, d in enumerate(disturbances):
        cols = slice(r * n, (r + 1) * n)
        meta = {"vehicle": vehicle, "controller": controller, "engine": chosen, "dt": dt, "t_extra": t_extra, "altitude": altitude,
                "plan_duration": timed_path.duration, "disturbance": d.to_dict(), "mass_factor": masses[r].tolist(), "gust_phase": phases[r].tolist(),
                "start_offset": (starts[r][:, :2] - flat["x"][0][:, :2]).tolist(), "batch": len(disturbances),
                "wall_time_s": wall / len(disturbances)}
        flights.append(Flight(t=t, positions=flown.positions[:, cols], planned=flat["x"],
                              velocities=flown.velocities[:, cols], lost_at=flown.lost_at[cols], meta=meta))
    return flights


def fly(scenario, waypoints, *, profile: str = "smooth", vehicle: str = "crazyflie",
        disturbance: Disturbance | None = None, seed: int = 0, dt: float = DEFAULT_DT,
        t_extra: float = DEFAULT_T_EXTRA, engine: str = "auto", workers: int = 1, out=None,
        controller: str = adapter.DEFAULT_CONTROLLER) -> dict:
    """Time, fly and judge a plan for one disturbance draw; a plain dict of the results.

    Parameters
    ----------
    scenario : Scenario
    waypoints : (r, n, 2) joint path, m (a plan's ``waypoints``)
    profile : timing profile for :func:`swarmpath.timing.parametrise.parametrise`
    seed : seeds the rng of the start offsets and mass errors
    out : a folder to write flight.npz and flight.json into (optional)
    others : as :func:`simulate_team`

    Returns
    -------
    dict with the keys of :meth:`FlightReport.to_dict` (feasible, violations,
    min_separation, localized_share, min_clearance, max_tracking_error, ...) plus
    scenario, mavs, profile, vehicle, engine, seed, dt, plan_duration, disturbance
    (dict), sim_time_s and wall_time_s; JSON-able.
    """
    return fly_batch(scenario, waypoints, profile=profile, vehicle=vehicle, disturbances=[disturbance or Disturbance()],
                     seeds=[seed], dt=dt, t_extra=t_extra, engine=engine, workers=workers, out=out,
                     controller=controller)[0]


def fly_batch(scenario, waypoints, *, profile: str = "smooth", vehicle: str = "crazyflie",
              disturbances: Sequence[Disturbance], seeds: Sequence[int], dt: float = DEFAULT_DT,
              t_extra: float = DEFAULT_T_EXTRA, engine: str = "auto", workers: int = 1,
              threads: int | None = None, out=None, controller: str = adapter.DEFAULT_CONTROLLER,
              timing_checker=None) -> list[dict]:
    """:func:`fly` for many (disturbance, seed) draws of one plan, simulated together.

    Each result equals what :func:`fly` returns for that draw alone (same seed, same
    numbers up to round-off between engines). With ``out``, draw j is written to
    ``out/run-j`` (or to ``out`` itself when there is one draw). ``timing_checker`` times
    the waypoints (default: the rules as written, which also judge the flights), e.g. one
    keeping safety margins so that the reference keeps them too.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.timing.parametrise import parametrise

    started = time.perf_counter()
    checker = FeasibilityChecker(scenario)
    timing = parametrise(np.asarray(waypoints, dtype=float), timing_checker or checker, profile=profile)
    results, flights = fly_timed(scenario, timing.path, disturbances, seeds, profile=profile, vehicle=vehicle, dt=dt,
                                 t_extra=t_extra, engine=engine, workers=workers, threads=threads,
                                 controller=controller, checker=checker, keep=out is not None)
    for result in results:  # timing, simulation and judging, shared out over the draws
        result["wall_time_s"] = (time.perf_counter() - started) / len(results)
    if out is not None:
        from pathlib import Path

        for j, (flight, result) in enumerate(zip(flights, results)):
            save_flight(Path(out) if len(flights) == 1 else Path(out) / f"run-{j}", flight, result)
    return results


def fly_timed(scenario, timed_path, disturbances: Sequence[Disturbance], seeds: Sequence[int], *,
              profile: str | None = None, vehicle: str = "crazyflie", dt: float = DEFAULT_DT,
              t_extra: float = DEFAULT_T_EXTRA, engine: str = "auto", workers: int = 1, threads: int | None = None,
              controller: str = adapter.DEFAULT_CONTROLLER, checker=None, samples: Samples | None = None,
              against=None, keep: bool = False) -> tuple[list[dict], list[Flight]]:
    """Fly and judge draws of one timed plan: (the plain dicts of :func:`fly`, one per draw,
    and the flights when ``keep``, else an empty list).

    ``checker`` judges the flights (default the scenario's rules as written); ``samples``
    (:func:`samples_of`) and ``against``, the plan's
    :class:`~swarmpath.simulation.verdict.Reference` at them (:func:`reference_of`), are the
    same for every flight of the plan: callers flying it many times keep them (made here
    when None). Each result's ``wall_time_s`` is its share of the simulation and the judging.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker

    if len(seeds) != len(disturbances):
        raise ValueError("give one seed per disturbance")
    started = time.perf_counter()
    checker = checker or FeasibilityChecker(scenario)
    flights = simulate_teams(scenario, timed_path, disturbances, vehicle=vehicle,
                             rngs=[np.random.default_rng(s) for s in seeds], dt=dt, t_extra=t_extra,
                             engine=engine, workers=workers, threads=threads, controller=controller, samples=samples)
    against = against or reference(flights[0].planned, checker, scenario)  # one timed plan: the same for every draw
    results = [summarise(judge(flight, checker, scenario, against=against), flight, scenario, profile=profile, seed=seed)
               for flight, seed in zip(flights, seeds)]
    for result in results:
        result["wall_time_s"] = (time.perf_counter() - started) / len(results)
    return results, flights if keep else []


def reference_of(scenario, samples: Samples, checker):
    """The :class:`~swarmpath.simulation.verdict.Reference` of a timed plan at its :class:`Samples`."""
    return reference(samples.flat["x"], checker, scenario)


def summarise(report: FlightReport, flight: Flight, scenario, *, profile: str | None = None,
              seed: int | None = None) -> dict:
    """The plain dict of :func:`fly`: the report's figures and how the flight was made."""
    meta = flight.meta
    out = report.to_dict()
    out.update(scenario=scenario.name, mavs=flight.n, profile=profile, seed=seed, vehicle=meta.get("vehicle"),
               controller=meta.get("controller"),
               engine=meta.get("engine"), dt=flight.dt, plan_duration=meta.get("plan_duration"),
               disturbance=meta.get("disturbance"), min_separation_limit=scenario.constraints.min_separation,
               max_range=scenario.constraints.max_range, sim_time_s=float(flight.t[-1]),
               sim_wall_time_s=meta.get("wall_time_s"))
    return out
