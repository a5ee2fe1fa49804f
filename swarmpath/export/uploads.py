"""A timed plan cut into uploads that fit a Crazyflie's trajectory memory.

The firmware's high-level commander keeps uploaded pieces in one 4096-byte trajectory memory
(``TRAJECTORY_MEMORY_SIZE`` in crazyflie-firmware's ``crtp_commander_high_level.c``), each an
uncompressed ``struct poly4d`` of 132 bytes (x, y, z and yaw, eight float32 coefficients each,
and a float32 duration; ``pptraj.h``): 31 pieces. It evaluates a trajectory straight from that
memory, at every tick, holding the last piece's end once it is over. A plan of more pieces is
flown as several uploads:

- one upload holds the plan's own pieces where they fit (the plan, exactly), else a re-fit of
  them (:func:`swarmpath.timing.refit.refit`: degree 7, continuous up to snap, the whole team on
  the same breaks) accepted only where the checker certifies it at every instant with all four
  rules, its distance to the plan is within ``tolerance`` and its speed and acceleration within
  the scenario's limits (5 % allowed);
- uploads meet where the whole team is at rest (a ``rest`` start: the team holds there, the
  memory is free, the next upload may fill all 31 pieces) as long as the plan has such stops;
- a stretch between stops that fits no upload is flown as a chain of ``flying`` uploads of at
  most 15 pieces each, alternating between the two halves of the memory, so that the next is
  uploaded while the one before flies, and started the instant it ends.

The cut is greedy: from each stop, the farthest later stop whose stretch one upload holds
(the plan's pieces, or a re-fit found by bisection over the stops), then the same over the
plan's breaks inside a stretch that needs a chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.timing import refit as fit
from swarmpath.timing.trajectory import TimedPath

#: Bytes of the firmware's trajectory memory (crazyflie-firmware, crtp_commander_high_level.c).
MEMORY_BYTES = 4096
#: Bytes of one uncompressed piece: ``struct poly4d``, 4 x 8 float32 coefficients and a duration.
PIECE_BYTES = 4 * (4 * 8 + 1)
#: Pieces the memory holds (31).
MEMORY_PIECES = MEMORY_BYTES // PIECE_BYTES
#: Pieces of a flying upload: it goes beside the one in flight, in the other half.
HALF_PIECES = MEMORY_PIECES // 2
#: Degree of the firmware's polynomials.
DEGREE = 7
#: Default largest distance of a re-fit to the plan, m.
TOLERANCE = 1e-3
#: Share by which a re-fit may exceed ``motion.max_speed`` and ``max_acceleration``.
LIMIT_SLACK = 0.05
#: A re-fit is tried on stretches of at most this many pieces per re-fitted piece (a degree-7
#: piece continuous to snap has three free coefficients per axis; a snap plan's, one).
MAX_RATIO = 4


@dataclass(frozen=True)
class Upload:
    """One upload: plan time ``t0`` to ``t1`` (s); ``path`` its pieces in local time (degree
    <= 7, the whole team); ``refit`` whether they are a re-fit (else the plan's own);
    ``start`` what precedes it: 'takeoff' (the first), 'rest' (the team holds at rest while it
    is uploaded) or 'flying' (uploaded while the previous upload flies, started as it ends);
    ``offset`` its first piece in the trajectory memory; ``distance`` (n,) m, a bound on its
    distance to the plan, as written and in float32 (:func:`distance`)."""

    t0: float
    t1: float
    path: TimedPath
    refit: bool
    start: str
    offset: int
    distance: np.ndarray

    @property
    def pieces(self) -> int:
        return int(self.path.poly.c.shape[1])

    @property
    def trajectory_id(self) -> int:
        """The firmware trajectory id: 1 in the lower half of the memory, 2 in the upper."""
        return 1 if self.offset == 0 else 2


@dataclass(frozen=True)
class Uploads:
    """The uploads of a plan, in flight order, with what was measured: ``plan_pieces``, the
    plan's own pieces; ``distance`` (n,) m, per MAV a bound on the largest distance of the
    uploads to the plan; ``speed``, ``acceleration``: bounds on the largest of either over
    the uploads (m/s, m/s^2); ``tolerance``, m."""

    uploads: tuple[Upload, ...]
    plan_pieces: int
    distance: np.ndarray
    speed: float
    acceleration: float
    tolerance: float

    @property
    def pieces(self) -> int:
        return sum(u.pieces for u in self.uploads)

    @property
    def refit(self) -> bool:
        return any(u.refit for u in self.uploads)


def plan_uploads(path: TimedPath, checker, *, tolerance: float = TOLERANCE) -> Uploads:
    """Cut ``path`` (a certified timed plan) into uploads; see the module docstring.

    Raises
    ------
    SwarmpathError
        when the plan's own pieces are of degree above 7, or are not certified (the plan is
        then not one of this scenario's feasible plans).
    """
    if not tolerance > 0:
        raise SwarmpathError(f"tolerance must be > 0 m (got {tolerance:g})", key="tolerance")
    degree = path.poly.c.shape[0] - 1
    if degree > DEGREE:
        raise SwarmpathError(f"the plan's pieces are of degree {degree}, the Crazyflie's at most {DEGREE}: export it "
                             "re-timed with profile snap", key="profile")
    found = certify(path, checker)
    if found:
        raise SwarmpathError(f"the timed trajectory is not certified ({found[0]}); nothing exported: time the plan "
                             "with swarmpath.time(scenario, plan, profile='snap') (swarmpath time SCENARIO PLAN "
                             "--profile snap), which certifies it or falls back to stop, and export that")
    motion = checker.scenario.motion
    judge = _Judge(path, checker, tolerance, motion.max_speed * (1 + LIMIT_SLACK),
                   motion.max_acceleration * (1 + LIMIT_SLACK))
    rests = fit.rest_breaks(path)
    uploads: list[Upload] = []
    i = 0
    while i < rests.size - 1:
        j, part, refit = judge.farthest(rests, i, MEMORY_PIECES)
        if part is not None:
            uploads.append(_upload(part, refit, rests[i], rests[j], "takeoff" if not uploads else "rest", 0, path))
            i = j
            continue
        # No upload holds the stretch to the next stop: a chain over the plan's breaks.
        x = path.breaks
        x = x[(x >= rests[i] - 1e-12) & (x <= rests[i + 1] + 1e-12)]
        a = 0
        while a < x.size - 1:
            b, part, refit = judge.farthest(x, a, HALF_PIECES, balance=True)
            first = a == 0
            start = ("takeoff" if not uploads else "rest") if first else "flying"
            offset = 0 if first else HALF_PIECES - uploads[-1].offset
            uploads.append(_upload(part, refit, x[a], x[b], start, offset, path))
            a = b
        i += 1
    far = np.max([u.distance for u in uploads], axis=0)
    speed = max(float(fit.peak(u.path, 1).max()) for u in uploads)
    acceleration = max(float(fit.peak(u.path, 2).max()) for u in uploads)
    return Uploads(tuple(uploads), int(path.poly.c.shape[1]), far, speed, acceleration, tolerance)


def certify(path: TimedPath, checker) -> list:
    """The checker's records of every piece of ``path`` not certified at every instant (rules
    1 to 4); empty when all are. The one place the export asks for piece certificates."""
    return checker.piece_violations(*path.pieces())


# ---------------------------------------------------------------------------------------


class _Judge:
    """Finds, from a boundary, the farthest later one whose stretch fits one upload."""

    def __init__(self, path: TimedPath, checker, tolerance: float, speed: float, acceleration: float):
        self.path, self.checker, self.tolerance = path, checker, tolerance
        self.speed, self.acceleration = speed, acceleration

    def farthest(self, bounds: np.ndarray, i: int, capacity: int, *,
                 balance: bool = False) -> tuple[int, TimedPath | None, bool]:
        """(j, pieces, re-fitted) for the farthest bounds[j] whose stretch from bounds[i] one
        upload of ``capacity`` pieces holds: the plan's own, else a re-fit; (i + 1, None,
        False) if none does (bounds at the plan's breaks always find one). With ``balance``
        (bounds at every break), the plan's own pieces are shared evenly among the uploads
        the rest needs, so none is left with a piece or two."""
        counts = np.array([fit.count(self.path, bounds[i], b) for b in bounds])
        exact = int(np.flatnonzero(counts <= capacity).max())
        if balance and exact < bounds.size - 1:
            even = -(-counts[-1] // -(-counts[-1] // capacity))  # ceil(R / ceil(R / capacity))
            even_at = int(np.flatnonzero(counts <= even).max())
        else:
            even_at = exact
        if exact == bounds.size - 1:
            return exact, fit.stretch(self.path, bounds[i], bounds[exact]), False
        # Bisection between the farthest exact stretch and the farthest one a re-fit may hold.
        lo, hi = exact, int(np.flatnonzero(counts <= MAX_RATIO * capacity).max())
        best = None
        while lo < hi:
            mid = (lo + hi + 1) // 2
            part = self.refit(bounds[i], bounds[mid], capacity)
            if part is not None:
                lo, best = mid, (mid, part, True)
            else:
                hi = mid - 1
        if best is not None:
            return best
        if even_at > i:
            return even_at, fit.stretch(self.path, bounds[i], bounds[even_at]), False
        return i + 1, None, False

    def refit(self, t0: float, t1: float, capacity: int) -> TimedPath | None:
        """The re-fit of [t0, t1] into ``capacity`` pieces if it is accepted, else None."""
        candidate = fit.refit(self.path, capacity, t0=t0, t1=t1)
        if distance(candidate, self.path, t0).max() > self.tolerance:
            return None
        if fit.peak(candidate, 1).max() > self.speed or fit.peak(candidate, 2).max() > self.acceleration:
            return None
        return None if certify(candidate, self.checker) else candidate


def _upload(part: TimedPath, refit: bool, t0: float, t1: float, start: str, offset: int, plan: TimedPath) -> Upload:
    if part.poly.c.shape[1] == 1:  # Crazyswarm's loader reads a one-row table as one number
        part = fit.halve(part)
    return Upload(float(t0), float(t1), part, refit, start, int(offset), distance(part, plan, t0))


def distance(part: TimedPath, plan: TimedPath, t0: float) -> np.ndarray:
    """(n,) m: a bound on the distance to the plan of the pieces of an upload from plan time
    ``t0``, as written (float64, the CSV) and as the firmware stores them (float32)."""
    return np.maximum(fit.distance(part, plan, offset=t0), fit.distance(fit.to_float32(part), plan, offset=t0))
