"""Synchronized time parametrisation of a certified joint path.

Every MAV flies its straight segment ``W[k] -> W[k+1]`` with one shared progress
``s(t)``, so MAV i's speed is ``L_ik * s'(t)`` and, on a straight line, its acceleration
``L_ik * s''(t)``: the limits of the MAV with the longest segment ``L_k = max_i L_ik``
bind for the whole team. Profiles:

- ``constant``: the thesis's dummies (Hobza 2015, section 5.2): ``s`` linear, the longest
  segment at ``max_speed``, instant turns (infinite acceleration at waypoints). Baseline.
- ``stop``: rest to rest on each segment, time-optimal under both limits (trapezoid or
  triangle in speed); the team stays on the certified segments.
- ``smooth``: rest to rest with the minimum-jerk quintic ``s = 10u^3 - 15u^4 + 6u^5``,
  acceleration continuous everywhere; the default for flying.
- ``blend``: through waypoints without stopping (:mod:`swarmpath.timing.blend`).
- ``snap``: ``blend`` mollified, continuous snap everywhere (:mod:`swarmpath.timing.snap`);
  the profile to fly: a controller can be handed its jerk and snap.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.timing.blend import blend
from swarmpath.timing.continuation import continuation
from swarmpath.timing.snap import snap
from swarmpath.timing.profiles import PROFILES, Profile  # noqa: F401 (re-exported)
from swarmpath.timing.pieces import HOVER_S, ORDER, Piece, pieces_to_path, progress_piece, segment_lengths  # noqa: F401 (re-exported)
from swarmpath.timing.trajectory import TimedPath

#: Peak of s' and s'' of the minimum-jerk quintic over unit time: 15/8 and 10/sqrt(3).
QUINTIC_PEAK_SPEED = 1.875
QUINTIC_PEAK_ACCEL = 10.0 / np.sqrt(3.0)


@dataclass(frozen=True)
class TimingResult:
    """A timed path and how it was made.

    path, the trajectory; times (r,), when the team is at each configuration, s (for
    ``blend``, the middle of the corner's window); duration s; profile; time_s, run time of
    the stage; for ``blend``, n_through corners flown through their waypoint (the others
    are cut), n_blends_shrunk corners it had to slow down, n_stops corners it stops at.
    """

    path: TimedPath
    times: np.ndarray
    duration: float
    profile: str
    time_s: float
    n_blends_shrunk: int = 0
    n_stops: int = 0
    n_through: int = 0


def trapezoid(length: float, v: float, a: float) -> tuple[float, float]:
    """Time-optimal rest-to-rest over ``length`` m under speed v and acceleration a.

    Returns (duration s, time spent accelerating s). A triangle when the distance is too
    short to reach v (``length < v^2 / a``).

    >>> trapezoid(10.0, 2.0, 1.0)
    (7.0, 2.0)
    >>> trapezoid(1.0, 2.0, 1.0)
    (2.0, 1.0)
    """
    if length * a >= v * v:
        return length / v + v / a, v / a
    ramp = float(np.sqrt(length / a))
    return 2.0 * ramp, ramp


def _stop_pieces(q0, q1, length, v, a) -> list[Piece]:
    """Trapezoid in s: accelerate, cruise, decelerate (in units of the longest segment)."""
    delta = q1 - q0
    duration, ramp = trapezoid(length, v, a)
    acc = a / length  # s''
    peak = acc * ramp  # s' at cruise
    cruise = duration - 2 * ramp
    s1 = 0.5 * acc * ramp**2
    return [
        progress_piece(q0, delta, ramp, [0.0, 0.0, 0.5 * acc]),
        progress_piece(q0, delta, cruise, [s1, peak]),
        progress_piece(q0, delta, ramp, [1.0 - s1, peak, -0.5 * acc]),
    ]


def _smooth_piece(q0, q1, length, v, a) -> Piece:
    T = max(QUINTIC_PEAK_SPEED * length / v, float(np.sqrt(QUINTIC_PEAK_ACCEL * length / a)))
    return progress_piece(q0, q1 - q0, T, [0.0, 0.0, 0.0, 10 / T**3, -15 / T**4, 6 / T**5])


def _rest_to_rest(W: np.ndarray, v: float, a: float, profile: Profile) -> tuple[list[Piece], np.ndarray]:
    pieces: list[Piece] = []
    times = [0.0]
    for k, L in enumerate(segment_lengths(W)):
        q0, q1 = W[k], W[k + 1]
        if L <= 0:
            new = [Piece(HOVER_S, progress_piece(q0, q1 - q0, 1.0, [0.0]).coef)]
        elif profile is Profile.CONSTANT:
            new = [progress_piece(q0, q1 - q0, L / v, [0.0, v / L])]
        elif profile is Profile.STOP:
            new = _stop_pieces(q0, q1, L, v, a)
        else:
            new = [_smooth_piece(q0, q1, L, v, a)]
        pieces += new
        times.append(times[-1] + sum(p.duration for p in new))
    return pieces, np.array(times)


def parametrise(
    W: np.ndarray,
    checker=None,
    *,
    profile: str = "smooth",
    max_speed: float | None = None,
    max_acceleration: float | None = None,
) -> TimingResult:
    """Time a certified joint path (r, n, 2) under per-MAV speed and acceleration limits.

    Parameters
    ----------
    W : (r, n, 2) joint waypoint path, m, feasible by the checker
    checker : FeasibilityChecker, required for ``blend`` and ``snap`` (their pieces leave
        the segments)
    profile : 'constant' | 'stop' | 'smooth' | 'blend' | 'snap'
    max_speed, max_acceleration : limits in m/s and m/s^2 (default: the checker's
        scenario's ``motion``)

    Raises
    ------
    SwarmpathError
        for a path of one configuration, an unknown profile, or non-positive limits.
    """
    started = time.perf_counter()
    W = np.asarray(W, dtype=float)
    if profile not in PROFILES:
        raise SwarmpathError(f"profile must be one of {', '.join(PROFILES)} (got {profile!r})", key="profile")
    motion = checker.scenario.motion if checker is not None else None
    v = float(max_speed if max_speed is not None else motion.max_speed)
    a = float(max_acceleration if max_acceleration is not None else motion.max_acceleration)
    if not (v > 0 and a > 0):
        raise SwarmpathError(f"max_speed and max_acceleration must be > 0 (got {v:g}, {a:g})")
    if W.shape[0] < 2:
        raise SwarmpathError("the plan has a single configuration: there is no motion to time")
    kind = Profile(profile)
    if kind in (Profile.BLEND, Profile.SNAP) and checker is None:
        raise ValueError(f"{profile} needs the feasibility checker to certify its corners")
    if checker is not None and checker.scenario.team.is_moving:
        return _moving_start(W, checker, kind, v, a, started)
    return _from_rest(W, checker, kind, v, a, started)


def _from_rest(W: np.ndarray, checker, kind: Profile, v: float, a: float, started: float) -> TimingResult:
    """:func:`parametrise` of a path whose team starts at rest."""
    profile = kind.value
    if kind is Profile.SNAP:
        out = snap(W, checker, v=v, a=a)
        return TimingResult(out.path, out.times, out.path.duration, profile, time.perf_counter() - started,
                            n_blends_shrunk=out.n_shrunk, n_stops=out.n_stops, n_through=out.n_through)
    if kind is Profile.BLEND:
        out = blend(W, checker, v=v, a=a)
        pieces, times = _rest_to_rest(W, v, a, Profile.STOP)
        if out.path.duration > times[-1]:  # never slower than stopping everywhere
            path = pieces_to_path(pieces)
            return TimingResult(path, times, path.duration, profile, time.perf_counter() - started, n_stops=W.shape[0] - 2)
        return TimingResult(out.path, out.times, out.path.duration, profile, time.perf_counter() - started,
                            n_blends_shrunk=out.n_shrunk, n_stops=out.n_stops, n_through=out.n_through)
    pieces, times = _rest_to_rest(W, v, a, kind)
    path = pieces_to_path(pieces)
    return TimingResult(path, times, path.duration, profile, time.perf_counter() - started)


def _moving_start(W: np.ndarray, checker, kind: Profile, v: float, a: float, started: float) -> TimingResult:
    """A moving start (FORMATS.md): the certified brake to rest (:mod:`.continuation`), then
    the path from the stop ``W[1]`` timed from rest with the profile."""
    scenario = checker.scenario
    start = continuation(scenario, checker, max_speed=v, max_acceleration=a)
    gap = np.abs(W[0] - scenario.team.start).max()
    if gap > 1e-6 or np.abs(W[1] - start.stop).max() > 1e-6:
        raise SwarmpathError(f"a plan of a moving start goes from team.start to where its brake comes to rest "
                             f"({np.round(start.stop, 3).tolist()}), then on")
    if W.shape[0] == 2:
        path = pieces_to_path(list(start.pieces))
        return TimingResult(path, np.array([0.0, start.duration]), path.duration, kind.value,
                            time.perf_counter() - started)
    rest = _from_rest(W[1:], checker, kind, v, a, started)
    durations, coefs = rest.path.pieces()
    path = pieces_to_path(list(start.pieces) + [Piece(float(T), C) for T, C in zip(durations, coefs)])
    times = np.concatenate([[0.0], start.duration + np.asarray(rest.times)])
    return TimingResult(path, times, path.duration, kind.value, time.perf_counter() - started,
                        n_blends_shrunk=rest.n_blends_shrunk, n_stops=rest.n_stops, n_through=rest.n_through)
