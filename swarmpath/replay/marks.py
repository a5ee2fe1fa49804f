"""The violations a replay marks: the checker's records, placed in the replay's time.

Nothing here judges a rule. The waypoint path's records come from
``FeasibilityChecker.violations`` (a segment and its progress ``s``), the shown
trajectory's from the piece certificates (:meth:`FeasibilityChecker.piece_violations
<swarmpath.geometry.feasibility.FeasibilityChecker.piece_violations>`,
a piece and ``tau / T``), a flight's from :func:`swarmpath.simulation.judge` (episodes of
samples); this module only says when each happened and where to draw it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker, Violation

#: A segment's instant is found on the trajectory sampled this finely, s.
SEGMENT_TIME_STEP = 0.002
#: ... but at most this many instants per record (a plan without times is searched whole).
MAX_TIMES = 5000


@dataclass(frozen=True)
class Mark:
    """One broken rule as a replay shows it.

    rule, the checker's ('bounds', 'obstacles', 'separation', 'localization', or 'control'
    for a flown MAV lost); mavs, the MAVs involved; t and until, s, the first and last
    instant (equal for one instant); place (x, y), m, the checker's; source, 'waypoints'
    (the plan's path), 'trajectory' (the timed pieces shown) or 'flight'; text, the
    checker's record as ``swarmpath verify`` prints it.
    """

    rule: str
    mavs: tuple[int, ...]
    t: float
    until: float
    place: tuple[float, float]
    source: str
    text: str


def plan_marks(checker: FeasibilityChecker, W: np.ndarray, times: np.ndarray | None, path) -> list[Mark]:
    """The checker's records of a plan: its waypoint path ``W`` (r, n, 2) and the timed
    trajectory ``path`` (a TimedPath) that the replay shows.

    A segment's record is placed at the instant of the trajectory nearest the team's
    configuration at the record's ``s`` (``times``, the arrival times at the waypoints,
    s, bound the search to that segment; without them the whole trajectory is searched).
    Along profiles that keep the team on the segments this is the exact instant, up to
    :data:`SEGMENT_TIME_STEP`; across a blended corner, the nearest one.
    """
    W = np.asarray(W, dtype=float)
    marks = [_mark(v, _segment_time(v, W, times, path), "waypoints") for v in checker.violations(W)]
    durations, coefs = path.pieces()
    starts = path.breaks[:-1]
    for v in checker.piece_violations(durations, coefs):
        marks.append(_mark(v, float(starts[v.index] + v.s * durations[v.index]), "trajectory"))
    return marks


def flight_marks(report) -> list[Mark]:
    """The episodes of a :class:`~swarmpath.simulation.FlightReport` as marks."""
    return [Mark(v.rule, tuple(v.mavs), float(v.time), float(v.until), tuple(map(float, v.place)), "flight", str(v))
            for v in report.violations]


def _mark(v: Violation, t: float, source: str) -> Mark:
    return Mark(v.rule, tuple(v.mavs), t, t, (float(v.place[0]), float(v.place[1])), source, str(v))


def _segment_time(v: Violation, W: np.ndarray, times, path) -> float:
    if v.kind == "configuration":
        return 0.0
    k = v.index
    q = W[k] + v.s * (W[k + 1] - W[k])
    a, b = (float(times[k]), float(times[k + 1])) if times is not None else (0.0, path.duration)
    t = np.linspace(a, b, int(np.clip(np.ceil((b - a) / SEGMENT_TIME_STEP), 1, MAX_TIMES)) + 1)
    gap = ((path.evaluate(t) - q) ** 2).sum(axis=(1, 2))
    return float(t[int(np.argmin(gap))])
