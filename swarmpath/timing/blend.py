"""Synchronized corner blends: the team flies through waypoints without stopping.

The thesis names the fix its constant-speed dummies lacked (Hobza 2015, section 5.2):
speed up along a segment and slow down when approaching a waypoint. Here every interior
waypoint k gets a corner speed ``u_k`` (of the MAV with the longest segment; the others
fly proportionally) and a small window around it in which the team's velocity turns from
``u_k * e_{k-1}`` to ``u_k * e_k`` (``e_k = D_k / L_k``, ``D_k`` the segment's per-MAV
displacements, ``L_k`` the longest). Between the windows each segment is flown straight,
with one shared progress, by the time-optimal trapezoid from ``u_k`` to ``u_{k+1}`` under
``max_speed`` and ``max_acceleration`` (as in Hauser and Ng-Thow-Hing, ICRA 2010, the
pieces are parabolic). A corner speed of 0 is a stop: with every ``u_k = 0`` this is the
``stop`` profile, so corner speeds can only make the mission shorter.

A window turns the velocity in one of two ways, ``Delta = u_k (e_k - e_{k-1})``:

- ``cut``: one parabola of acceleration ``Delta / (2h)``, ``h = max_i |Delta_i| / (2a)``
  either side of the waypoint's time. Each MAV cuts its corner *inwards*, which enters an
  obstacle wherever the minimised path wraps tightly around one.
- ``through``: two cubic pieces meeting *at* the waypoint with the mean velocity, each
  MAV bulging *outwards* by at most ``0.074 |Delta_i| h``, ``h = 2 max_i |Delta_i| / a``
  (the cubics' peak acceleration is ``2 |Delta| / h``); speeds overshoot the ends' by up to
  ``|Delta| / 6``, which ``u_k`` is capped for.

Corner speeds start as high as the windows allow (each may use at most half of either
segment beside it) and are lowered by forward and backward passes until every segment
can accelerate and decelerate between them. Windows leave the certified segments, so
each is checked by the feasibility checker on samples at most ``CHECK_STEP / max_speed``
s apart (no MAV moves more than ``CHECK_STEP`` m between samples, so a pairwise distance
or an obstacle clearance changes by at most ``2 * CHECK_STEP`` m between them). A corner
that fails is tried ``through`` instead of ``cut``, then at half the speed
(``MAX_SHRINK`` times), then stopped at. The straight parts are sub-segments of the
certified path flown with one shared progress: feasible by its certificate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.timing.parametrise import HOVER_S, ORDER, Piece, pieces_to_path, segment_lengths
from swarmpath.timing.trajectory import TimedPath

#: Largest MAV displacement between two checked samples of a corner window, m.
CHECK_STEP = 0.01
#: Halvings of a corner's speed before it becomes a stop.
MAX_SHRINK = 3
#: Share of a segment a corner window may take.
WINDOW_SHARE = 0.5
#: Half-window per unit of |Delta| / a for each kind of window.
CUT, THROUGH = 0.5, 2.0


@dataclass(frozen=True)
class BlendResult:
    path: TimedPath
    times: np.ndarray
    n_shrunk: int
    n_stops: int
    n_through: int


def _norms(x: np.ndarray) -> np.ndarray:
    """Largest per-MAV norm: (..., n, 2) -> (...)."""
    return np.linalg.norm(x, axis=-1).max(axis=-1)


class _Corners:
    """Unit velocities of the segments and what each corner's window needs."""

    def __init__(self, W: np.ndarray, v: float, a: float):
        self.W, self.v, self.a = W, v, a
        self.L = segment_lengths(W)
        self.hover = self.L <= 0
        self.e = np.diff(W, axis=0) / np.where(self.hover, 1.0, self.L)[:, None, None]
        r = W.shape[0]
        e_in = np.concatenate([np.zeros_like(self.e[:1]), self.e])  # per unit corner speed
        e_out = np.concatenate([self.e, np.zeros_like(self.e[:1])])
        self.e_in, self.e_out = e_in, e_out
        self.turn = _norms(e_out - e_in)  # (r,)
        # through-windows overshoot: the largest speed per unit corner speed
        d = e_out - e_in
        self.through_speed = np.maximum(_norms(e_in - d / 6), _norms(e_out + d / 6))
        room = np.minimum(np.concatenate([[0.0], self.L]), np.concatenate([self.L, [0.0]]))
        self.room = WINDOW_SHARE * room  # distance a window may take on each side, m
        self.fixed_stop = np.zeros(r, dtype=bool)
        self.fixed_stop[[0, -1]] = True
        self.fixed_stop[1:-1] = self.hover[:-1] | self.hover[1:]

    def window(self, kind: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Half-window durations h (r,), s."""
        return kind * self.turn * u / self.a

    def top_speed(self, kind: np.ndarray) -> np.ndarray:
        """The highest corner speeds the speed limit and the room for windows allow."""
        limit = np.where(kind == THROUGH, self.v / np.maximum(self.through_speed, 1e-12), self.v)
        fit = np.sqrt(self.a * self.room / np.maximum(kind * self.turn, 1e-12))
        return np.where(self.fixed_stop, 0.0, np.minimum(limit, fit))

    def reachable(self, kind: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Corner speeds lowered until each straight part can change speed between its ends."""
        u = u.copy()
        for _ in range(50):
            before = u.copy()
            straight = self.straight(kind, u)
            for k in range(len(u) - 1):  # forward: accelerate along segment k
                u[k + 1] = min(u[k + 1], np.sqrt(u[k] ** 2 + 2 * self.a * straight[k]))
            straight = self.straight(kind, u)
            for k in range(len(u) - 1, 0, -1):  # backward: decelerate along segment k - 1
                u[k - 1] = min(u[k - 1], np.sqrt(u[k] ** 2 + 2 * self.a * straight[k - 1]))
            if np.allclose(u, before, rtol=0, atol=1e-12):
                break
        return u

    def straight(self, kind: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Length of each segment left between the windows at its ends, m."""
        d = u * self.window(kind, u)
        return np.maximum(self.L - d[:-1] - d[1:], 0.0)


def blend(W: np.ndarray, checker, *, v: float, a: float) -> BlendResult:
    """Blend the corners of the certified path W (r, n, 2); see the module docstring."""
    corners = _Corners(W, v, a)
    r = W.shape[0]
    kind = np.full(r, CUT)
    shrink = np.zeros(r, dtype=int)
    scale = np.ones(r)  # halvings applied to a corner's speed
    while True:
        u = corners.reachable(kind, corners.top_speed(kind) * scale)
        h = corners.window(kind, u)
        pieces, times = _pieces(corners, kind, u, h)
        path = pieces_to_path(pieces)
        failing = [k for k in range(1, r - 1) if h[k] > 0 and not _window_ok(path, checker, times[k] - h[k], times[k] + h[k], v)]
        if not failing:
            return BlendResult(path, times, int((shrink > 0).sum()), int((u[1:-1] == 0).sum()),
                               int(((kind == THROUGH) & (u > 0))[1:-1].sum()))
        for k in failing:
            if kind[k] == CUT:
                kind[k] = THROUGH
            elif shrink[k] < MAX_SHRINK:
                shrink[k] += 1
                scale[k] *= 0.5
            else:
                scale[k] = 0.0


def _pieces(c: _Corners, kind, u, h):
    """The pieces of the trajectory, and the time the team is at (or mid-way round) each waypoint."""
    W, e, a, v = c.W, c.e, c.a, c.v
    r = W.shape[0]
    pieces: list[Piece] = []
    times = np.zeros(r)
    clock = 0.0
    d = u * h  # distance each window takes on either side (of the longest segment)
    for k in range(r):
        if h[k] > 0:
            v_in, v_out = u[k] * c.e_in[k], u[k] * c.e_out[k]
            delta = v_out - v_in
            start = W[k] - v_in * h[k]
            if kind[k] == CUT:
                pieces.append(_poly(2 * h[k], start, v_in, delta / (4 * h[k])))
            else:
                pieces.append(_poly(h[k], start, v_in, -delta / (2 * h[k]), delta / (2 * h[k] ** 2)))
                pieces.append(_poly(h[k], W[k], v_in + delta / 2, delta / h[k], -delta / (2 * h[k] ** 2)))
            times[k] = clock + h[k]
            clock += 2 * h[k]
        else:
            times[k] = clock
        if k == r - 1:
            break
        if c.hover[k]:
            pieces.append(_poly(HOVER_S, W[k]))
            clock += HOVER_S
            continue
        for duration, s0, s_dot, s_ddot in _trapezoid(c.L[k] - d[k] - d[k + 1], u[k], u[k + 1], v, a):
            pieces.append(_poly(duration, W[k] + e[k] * (d[k] + s0), e[k] * s_dot, e[k] * 0.5 * s_ddot))
            clock += duration
    return pieces, times


def _trapezoid(length, u0, u1, v, a):
    """Time-optimal speed profile over ``length`` m from u0 to u1 m/s: (duration, s0, s', s'')."""
    peak = min(v, np.sqrt(max((2 * a * length + u0**2 + u1**2) / 2, 0.0)))
    peak = max(peak, u0, u1)
    t_up, t_down = (peak - u0) / a, (peak - u1) / a
    d_up, d_down = (peak**2 - u0**2) / (2 * a), (peak**2 - u1**2) / (2 * a)
    cruise = max(length - d_up - d_down, 0.0)
    out = []
    if t_up > 1e-12:
        out.append((t_up, 0.0, u0, a))
    if cruise > 1e-12:
        out.append((cruise / peak, d_up, peak, 0.0))
    if t_down > 1e-12:
        out.append((t_down, d_up + cruise, peak, -a))
    return out


def _poly(duration, *coefs) -> Piece:
    """A piece with ascending polynomial coefficients (positions, velocities, ...)."""
    coef = np.zeros((ORDER + 1,) + np.shape(coefs[0]))
    for m, c in enumerate(coefs):
        coef[m] = c
    return Piece(float(duration), coef)


def _window_ok(path: TimedPath, checker, t0: float, t1: float, v: float) -> bool:
    m = max(int(np.ceil((t1 - t0) * v / CHECK_STEP)), 1)
    return bool(checker.is_valid_configs(path.evaluate(np.linspace(t0, t1, m + 1))).all())
