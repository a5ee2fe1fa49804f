"""A moving start (FORMATS.md, Moving start): the first piece brings the team from its state to rest.

Every MAV brakes along the quartic of least jerk from its position ``p0``, velocity ``v0``
and acceleration ``a0`` to rest, its end left free (the free end's transversality condition
makes the minimum-jerk quintic's fifth coefficient vanish):

    p(t) = p0 + v0 t + a0 t^2 / 2 + c3 t^3 + c4 t^4,   t in [0, T],
    c4 = (v0 + a0 T / 2) / (2 T^3),   c3 = -v0 / T^2 - 2 a0 / (3 T),

so ``p'(T) = p''(T) = 0`` and it stops at ``p0 + v0 T / 2 + a0 T^2 / 12``. With ``a0 = 0`` all
MAVs move along their velocities' lines with one shared progress ``t - t^3 / T^2 + t^4 / (2 T^3)``:
a synchronized straight segment, whose peak deceleration is ``1.5 |v0| / T``. A brake may
also be steered to a given stop ``q`` (the quintic to rest there): a mission pulls the stops
towards the team's middle where the free brake would leave the graph (a MAV lost from its
middle, the rest flying apart).

The team brakes over one duration T, the least of a geometric grid at which every MAV's
velocity and acceleration keep ``max_speed`` and ``max_acceleration`` (within
``LIMIT_TOLERANCE``): decided from the Bernstein control points of ``p'`` and ``p''`` on a few
halvings of [0, T] (the curve lies in their convex hull, so a disk holding them holds it). A state whose acceleration the quartic
cannot brake on from within the limits (at a corner, a turn at full acceleration with the
brake's deceleration on top; near full speed, still speeding up) first relaxes its
acceleration along a cubic of jerk about ``max_acceleration / RELAX_S``, to nothing or to a
slight deceleration along its velocity (a turn at full speed straightens without speeding
up), then brakes with the quartic; its speed grows meanwhile by at most
``|a0|^2 RELAX_S / (2 max_acceleration)``, less than a reference of continuous snap keeps
below the limit while it speeds up that hard. The piece is then certified at every
instant with rules 1 to 4 (the checker's ``piece_violations``); a state from which it is
refused cannot come to rest keeping the rules, an input error that says so. The plan goes
on from the stop, at rest: the waypoints of a moving start are ``team.start``, the stop,
then the path planned from the stop.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.timing.pieces import Piece, shifted

#: Braking durations tried grow by this factor from the least the peak deceleration allows.
GROWTH = 1.05
#: Longest braking tried, as a multiple of that least duration (plus a second).
LONGEST = 4.0
#: Halvings of [0, T] whose control points bound the speed and acceleration.
HALVINGS = 3
#: A state this close to rest (m/s, m/s^2) needs no brake.
AT_REST = 1e-9
#: Relative tolerance on the limits: a curve tangent to the speed limit's circle (a turn at full
#: speed) has control points just outside it at any subdivision; 1e-5 of 2 m/s is 20 um/s.
LIMIT_TOLERANCE = 1e-5


#: A relaxed acceleration goes from its value to 0 in this many seconds per max_acceleration.
RELAX_S = 0.1


@dataclass(frozen=True)
class Continuation:
    """The first pieces of a moving start and where they end: pieces (ascending coefficients
    (d + 1, n, 2), durations s), stop (n, 2) m, the team at rest there."""

    pieces: tuple[Piece, ...]
    stop: np.ndarray

    @property
    def duration(self) -> float:
        return float(sum(p.duration for p in self.pieces))


def end_of(pieces) -> np.ndarray:
    """Where consecutive pieces end, (n, 2) m."""
    last = pieces[-1]
    return np.tensordot(last.duration ** np.arange(last.coef.shape[0]), last.coef, axes=1)


def natural_stop(position, velocity, acceleration, T: float) -> np.ndarray:
    """Where the free quartic brake over T s comes to rest, (n, 2) m."""
    return np.asarray(position, dtype=float) + np.asarray(velocity) * T / 2 + np.asarray(acceleration) * T**2 / 12


def brake_coefficients(position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, T: float,
                       stop: np.ndarray | None = None) -> np.ndarray:
    """Ascending coefficients (6, n, 2) of the brake over T s to rest at ``stop`` (default the
    free brake's own stop, where the quintic is the quartic of the module docstring).

    >>> C = brake_coefficients(np.zeros((1, 2)), np.array([[1.0, 0.0]]), np.zeros((1, 2)), 2.0)
    >>> float(sum(C[:, 0, 0] * 2.0 ** np.arange(6)))  # stops v0 T / 2 further on
    1.0
    """
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in (position, velocity, acceleration))
    d = (natural_stop(p0, v0, a0, T) if stop is None else np.asarray(stop, dtype=float)) - p0
    C = np.zeros((6,) + p0.shape)
    C[0], C[1], C[2] = p0, v0, a0 / 2
    C[3] = (20 * d - 12 * v0 * T - 3 * a0 * T**2) / (2 * T**3)
    C[4] = (-30 * d + 16 * v0 * T + 3 * a0 * T**2) / (2 * T**4)
    C[5] = (12 * d - 6 * v0 * T - a0 * T**2) / (2 * T**5)
    return C


def peak_derivative(coef: np.ndarray, T: float, order: int, halvings: int = HALVINGS) -> float:
    """An upper bound of the largest norm of the ``order``-th derivative of the piece (ascending
    coefficients (d + 1, n, 2) in local time over [0, T]), from Bernstein control points on
    ``2 ** halvings`` equal parts of [0, T]."""
    d = coef.shape[0] - 1
    D = np.asarray(coef, dtype=float)
    for _ in range(order):
        D = D[1:] * np.arange(1, D.shape[0]).reshape((-1,) + (1,) * (D.ndim - 1))
    if D.shape[0] == 0 or d < order:
        return 0.0
    parts = 2 ** halvings
    width = T / parts
    k = D.shape[0] - 1
    worst = 0.0
    for j in range(parts):
        part = shifted(D, j * width) * (width ** np.arange(k + 1)).reshape((-1,) + (1,) * (D.ndim - 1))
        B = np.einsum("im,m...->i...", _to_bernstein(k), part)
        worst = max(worst, float(np.linalg.norm(B, axis=-1).max()))
    return worst


def brake(position, velocity, acceleration, *, max_speed: float, max_acceleration: float,
          toward: np.ndarray | None = None, pull: float = 0.0) -> tuple[Piece, ...]:
    """The team's brake to rest of least duration within the limits (module docstring): the
    quartic, or a relaxing cubic then the quartic; with ``toward`` (2,) m, each stop is moved
    the share ``pull`` of the way from the free brake's stop towards that point.

    Raises
    ------
    SwarmpathError
        when no duration tried keeps both limits.
    """
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in (position, velocity, acceleration))
    found = _quartic(p0, v0, a0, max_speed, max_acceleration, toward, pull)
    if found is not None:
        return (found,)
    # Relax the acceleration first: a cubic taking it linearly from a0 to a small deceleration
    # along the velocity (a turn at full speed must slow down as it straightens, or the speed
    # grows), then the quartic from there.
    tau = RELAX_S * float(np.linalg.norm(a0, axis=-1).max(initial=0.0)) / max_acceleration
    speed = np.linalg.norm(v0, axis=-1, keepdims=True)
    along = np.divide(v0, speed, out=np.zeros_like(v0), where=speed > 0)
    for share in (0.0, 0.05, 0.2, 0.5) if tau > 0 else ():
        a1 = -share * max_acceleration * along
        C = np.zeros((4,) + p0.shape)
        C[0], C[1], C[2], C[3] = p0, v0, a0 / 2, (a1 - a0) / (6 * tau)
        if peak_derivative(C, tau, 1) > max_speed * (1 + LIMIT_TOLERANCE):
            continue
        p1 = np.tensordot(tau ** np.arange(4), C, axes=1)
        v1 = v0 + (a0 + a1) * tau / 2
        rest = _quartic(p1, v1, a1, max_speed, max_acceleration, toward, pull)
        if rest is not None:
            return (Piece(tau, C), rest)
    raise SwarmpathError(f"the team cannot come to rest within motion.max_speed {max_speed:g} m/s and "
                         f"motion.max_acceleration {max_acceleration:g} m/s^2 from its start state")


def _quartic(p0, v0, a0, max_speed, max_acceleration, toward, pull) -> Piece | None:
    """The least-duration brake (the quartic, or the quintic to a pulled stop) within the limits, or None."""
    fastest = float(np.linalg.norm(v0, axis=-1).max(initial=0.0))
    least = max(1.5 * fastest / max_acceleration, 0.05)
    if toward is not None and pull > 0:  # moving the stops asks for more time
        free = natural_stop(p0, v0, a0, least)
        least = max(least, float(np.sqrt(5.8 * pull * np.linalg.norm(toward - free, axis=-1).max() / max_acceleration)))
    T = least
    while T <= LONGEST * least + 1.0:
        stop = None
        if toward is not None and pull > 0:
            free = natural_stop(p0, v0, a0, T)
            stop = free + pull * (np.asarray(toward, dtype=float) - free)
        C = brake_coefficients(p0, v0, a0, T, stop)
        if (peak_derivative(C, T, 1) <= max_speed * (1 + LIMIT_TOLERANCE)
                and peak_derivative(C, T, 2) <= max_acceleration * (1 + LIMIT_TOLERANCE)):
            return Piece(float(T), C)
        T *= GROWTH
    return None


def continuation(scenario, checker, *, max_speed: float | None = None,
                 max_acceleration: float | None = None) -> Continuation | None:
    """The certified brake of a moving start, or None for a team at rest.

    ``checker`` judges the piece (the rules, or the rules tightened by the margins);
    the limits default to the scenario's ``motion``.

    Raises
    ------
    SwarmpathError
        naming the scenario file and ``team.start_velocity`` (or ``team.start_acceleration``)
        when the team cannot come to rest from its state within the limits and the rules.
    """
    team = scenario.team
    if not team.is_moving:
        return None
    p0, v0, a0 = team.state()
    key = "team.start_velocity" if team.start_velocity is not None else "team.start_acceleration"
    motion = scenario.motion
    try:
        pieces = brake(p0, v0, a0, max_speed=max_speed or motion.max_speed,
                       max_acceleration=max_acceleration or motion.max_acceleration)
    except SwarmpathError as exc:
        raise SwarmpathError(f"{scenario.source}: {key}: {exc}") from None
    found = checker.piece_violations([p.duration for p in pieces], [p.coef for p in pieces])
    if found:
        raise SwarmpathError(f"{scenario.source}: {key}: the team cannot come to rest from its start state "
                             f"keeping the rules: {found[0].describe(with_index=False)}")
    return Continuation(pieces, end_of(pieces))


def _to_bernstein(k: int) -> np.ndarray:
    """b_i = sum_{m <= i} C(i, m) / C(k, m) a_m for power coefficients a on [0, 1]."""
    return np.array([[comb(i, m) / comb(k, m) if m <= i else 0.0 for m in range(k + 1)] for i in range(k + 1)])
