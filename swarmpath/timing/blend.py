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

A window turns the velocity, ``Delta = u_k (e_k - e_{k-1})``, with one shared half-window
``h`` either side of the waypoint's time and a shape per MAV (all start on the incoming
line with its velocity and end on the outgoing one with its velocity):

- ``cut``: one parabola of acceleration ``Delta_i / (2h)``, needing ``h >= |Delta_i| / (2a)``.
  The MAV cuts its corner *inwards*, which enters an obstacle wherever the minimised path
  wraps tightly around one.
- ``through`` the waypoint, reached at the window's middle with the mean velocity, the MAV
  bulging *outwards*; either of two shapes (``THROUGH_SHAPES``):

  - ``cubic``: two cubic pieces, peak acceleration ``2 |Delta_i| / h``, so
    ``h >= 2 |Delta_i| / a``; bulge at most ``0.074 |Delta_i| h``; speeds overshoot the
    ends' by up to ``|Delta_i| / 6``.
  - ``bang``: bang-bang acceleration ``-A, +A, -A`` switching at ``(1 - 1/sqrt(2)) h`` and
    ``(1 + 1/sqrt(2)) h``, ``A = (sqrt(2) + 1) / 2 * Delta_i / h``, so
    ``h >= 1.207 |Delta_i| / a``; bulge at most ``0.104 |Delta_i| h``; speeds overshoot
    the ends' by up to ``|Delta_i| / (2 sqrt(2))``.
    With ``THROUGH_SHAPES = (BANG, CUBIC)`` (the default) each corner takes the shape
    that allows the higher corner speed (a through MAV whose turn fits a cubic in the
    shared window flies the cubic, which overshoots less).

So ``h = max_i c_i |Delta_i| / a`` over the team (``c_i`` 0.5 cut, 2 cubic, 1.207 bang), and
``u_k`` is capped so that no shape's overshoot exceeds ``max_speed``. Every MAV starts with
``cut``; only the MAVs that the checker's violation records name go ``through``.

Corner speeds start as high as the windows allow (each may use at most half of either
segment beside it) and are lowered by forward and backward passes until every segment
can accelerate and decelerate between them. Windows leave the certified segments, so
their pieces are certified at every instant by the checker's ``piece_violations``
(Bernstein hulls, subdivided until decided; conservative). In a corner that fails or
cannot be certified, the MAVs named by the violations (all cut MAVs if none is named) are
switched to ``through``; when all named MAVs already fly through, the corner is tried at
half the speed (``MAX_SHRINK`` times), then stopped at. The straight parts are
sub-segments of the certified path flown with one shared progress: feasible by its
certificate, so a stop at every corner is always feasible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.timing.pieces import HOVER_S, ORDER, Piece, pieces_to_path, segment_lengths
from swarmpath.timing.trajectory import TimedPath

#: Halvings of a corner's speed before it becomes a stop.
MAX_SHRINK = 3
#: Share of a segment a corner window may take.
WINDOW_SHARE = 0.5
#: Half-window per unit of |Delta_i| / a for each shape of a MAV's turn.
CUT, BANG, CUBIC = 0.5, (np.sqrt(2.0) + 1.0) / 2.0, 2.0
#: The bang-bang shape's switch (per unit h) and its speed overshoot (per unit |Delta|).
BANG_SWITCH, BANG_OVERSHOOT = 1.0 - 1.0 / np.sqrt(2.0), np.sqrt(2.0) / 4.0
#: The through shapes a corner may choose from (the one allowing the higher corner speed).
#: BANG's window is 40 % shorter than CUBIC's. It is off by default for now: with it, the
#: wrap-around corner of test_blend_shrinks_or_stops_where_a_corner_cut_would_collide is
#: flown through faster than stopping, where that test expects a shrink or a stop.
THROUGH_SHAPES: tuple[float, ...] = (BANG, CUBIC)


@dataclass(frozen=True)
class BlendResult:
    """The blended trajectory; times (r,) at (or mid-way round) each waypoint, s; corner
    counts; speeds (r,), each corner's speed (of the longest segment), m/s, 0 at a stop."""

    path: TimedPath
    times: np.ndarray
    n_shrunk: int
    n_stops: int
    n_through: int
    speeds: np.ndarray | None = None


def _norms(x: np.ndarray) -> np.ndarray:
    """Per-MAV norms: (..., n, 2) -> (..., n)."""
    return np.linalg.norm(x, axis=-1)


class _Corners:
    """Unit velocities of the segments and what each corner's window needs.

    ``through`` (r, n) marks the MAVs that fly through their waypoint; ``style`` (r,) is the
    half-window coefficient of the through MAVs, BANG or CUBIC.
    """

    def __init__(self, W: np.ndarray, v: float, a: float):
        self.W, self.v, self.a = W, v, a
        self.L = segment_lengths(W)
        self.hover = self.L <= 0
        self.e = np.diff(W, axis=0) / np.where(self.hover, 1.0, self.L)[:, None, None]
        r = W.shape[0]
        e_in = np.concatenate([np.zeros_like(self.e[:1]), self.e])  # per unit corner speed
        e_out = np.concatenate([self.e, np.zeros_like(self.e[:1])])
        self.e_in, self.e_out = e_in, e_out
        d = e_out - e_in
        self.turn = _norms(d)  # (r, n)
        # the largest speed per unit corner speed of each shape (speed is convex along the
        # velocity's line v_in + s Delta, so the extreme s decide)
        self.speed_cut = np.maximum(_norms(e_in), _norms(e_out))
        self.speed_cubic = np.maximum(_norms(e_in - d / 6), _norms(e_out + d / 6))
        self.speed_bang = np.maximum(_norms(e_in - BANG_OVERSHOOT * d), _norms(e_out + BANG_OVERSHOOT * d))
        room = np.minimum(np.concatenate([[0.0], self.L]), np.concatenate([self.L, [0.0]]))
        self.room = WINDOW_SHARE * room  # distance a window may take on each side, m
        self.fixed_stop = np.zeros(r, dtype=bool)
        self.fixed_stop[[0, -1]] = True
        self.fixed_stop[1:-1] = self.hover[:-1] | self.hover[1:]

    def need(self, through: np.ndarray, style: np.ndarray) -> np.ndarray:
        """H (r,): half-window h = H u / a."""
        c = np.where(through, style[:, None], CUT)
        return (c * self.turn).max(axis=1)

    def cubic_fits(self, through, style) -> np.ndarray:
        """(r, n): through MAVs whose turn fits a cubic in the shared window."""
        return through & (CUBIC * self.turn <= self.need(through, style)[:, None] * (1 + 1e-12))

    def speed_factor(self, through, style) -> np.ndarray:
        cubic = self.cubic_fits(through, style)
        f = np.where(through, np.where(cubic, self.speed_cubic, self.speed_bang), self.speed_cut)
        return f.max(axis=1)

    def window(self, through, style, u: np.ndarray) -> np.ndarray:
        """Half-window durations h (r,), s."""
        return self.need(through, style) * u / self.a

    def top_speed(self, through, style) -> np.ndarray:
        """The highest corner speeds the speed limit and the room for windows allow."""
        H = np.maximum(self.need(through, style), 1e-12)
        limit = self.v / np.maximum(self.speed_factor(through, style), 1e-12)
        fit = np.sqrt(self.a * self.room / H)
        return np.where(self.fixed_stop, 0.0, np.minimum(limit, fit))

    def reachable(self, through, style, u: np.ndarray) -> np.ndarray:
        """Corner speeds lowered until each straight part can change speed between its ends."""
        u = u.copy()
        for _ in range(50):
            before = u.copy()
            straight = self.straight(through, style, u)
            for k in range(len(u) - 1):  # forward: accelerate along segment k
                u[k + 1] = min(u[k + 1], np.sqrt(u[k] ** 2 + 2 * self.a * straight[k]))
            straight = self.straight(through, style, u)
            for k in range(len(u) - 1, 0, -1):  # backward: decelerate along segment k - 1
                u[k - 1] = min(u[k - 1], np.sqrt(u[k] ** 2 + 2 * self.a * straight[k - 1]))
            if np.allclose(u, before, rtol=0, atol=1e-12):
                break
        return u

    def straight(self, through, style, u: np.ndarray) -> np.ndarray:
        """Length of each segment left between the windows at its ends, m."""
        d = u * self.window(through, style, u)
        return np.maximum(self.L - d[:-1] - d[1:], 0.0)


def blend(W: np.ndarray, checker, *, v: float, a: float, stops=()) -> BlendResult:
    """Blend the corners of the certified path W (r, n, 2); see the module docstring.

    stops: indices of configurations the team must stop at (for :mod:`swarmpath.timing.snap`).
    """
    corners = _Corners(W, v, a)
    r, n = W.shape[:2]
    through = np.zeros((r, n), dtype=bool)
    shrink = np.zeros(r, dtype=int)
    scale = np.ones(r)  # halvings applied to a corner's speed
    scale[list(stops)] = 0.0
    while True:
        style = _style(corners, through)
        u = corners.reachable(through, style, corners.top_speed(through, style) * scale)
        h = corners.window(through, style, u)
        pieces, times, owner = _pieces(corners, through, style, u, h)
        failing = _window_offenders(pieces, owner, checker)
        if not failing:
            path = pieces_to_path(pieces)
            flown = u > 0
            return BlendResult(path, times, int((shrink > 0).sum()), int((~flown[1:-1]).sum()),
                               int((through.any(axis=1) & flown)[1:-1].sum()), u)
        for k, offenders in failing.items():
            cut = [i for i in offenders if not through[k, i]] or ([] if offenders else list(np.flatnonzero(~through[k])))
            if cut:
                through[k, cut] = True  # these MAVs fly through their waypoint instead
            elif shrink[k] < MAX_SHRINK:
                shrink[k] += 1
                scale[k] *= 0.5
            else:
                scale[k] = 0.0


def _style(c: _Corners, through: np.ndarray) -> np.ndarray:
    """Per corner, the shape of ``THROUGH_SHAPES`` that allows the higher corner speed."""
    r = through.shape[0]
    best, top = np.full(r, THROUGH_SHAPES[0]), np.full(r, -1.0)
    for shape in THROUGH_SHAPES:
        style = np.full(r, shape)
        speed = np.minimum(c.v / np.maximum(c.speed_factor(through, style), 1e-12),
                           np.sqrt(c.a * c.room / np.maximum(c.need(through, style), 1e-12)))
        better = speed > top * (1 + 1e-9)
        best[better], top[better] = shape, speed[better]
    return best


def _window_state(c: _Corners, k: int, through, style, u: float, h: float, t: float):
    """Position, velocity, acceleration and jerk (4, n, 2) of every MAV at time t of corner k's
    window (0 <= t < 2h, right limits), the window starting on the incoming line."""
    W = c.W[k]
    v_in, v_out = u * c.e_in[k], u * c.e_out[k]
    D = v_out - v_in
    S = W - v_in * h
    zero = np.zeros_like(W)
    # cut: one parabola
    cut = np.stack([S + v_in * t + D * t**2 / (4 * h), v_in + D * t / (2 * h), D / (2 * h), zero])
    # cubic: two cubics meeting at the waypoint
    if t < h:
        cub = np.stack([S + v_in * t - D * t**2 / (2 * h) + D * t**3 / (2 * h**2),
                        v_in - D * t / h + 1.5 * D * t**2 / h**2, -D / h + 3 * D * t / h**2, 3 * D / h**2])
    else:
        s = t - h
        cub = np.stack([W + (v_in + D / 2) * s + D * s**2 / h - D * s**3 / (2 * h**2),
                        v_in + D / 2 + 2 * D * s / h - 1.5 * D * s**2 / h**2, 2 * D / h - 3 * D * s / h**2,
                        -3 * D / h**2])
    # bang-bang: -A, +A, -A switching at t1 and 2h - t1
    A = BANG * D / h
    t1, t2 = BANG_SWITCH * h, (2 - BANG_SWITCH) * h
    if t < t1:
        bang = np.stack([S + v_in * t - A * t**2 / 2, v_in - A * t, -A, zero])
    else:
        p1, v1 = S + v_in * t1 - A * t1**2 / 2, v_in - A * t1
        if t < t2:
            s = t - t1
            bang = np.stack([p1 + v1 * s + A * s**2 / 2, v1 + A * s, A, zero])
        else:
            s2 = t2 - t1
            p2, v2 = p1 + v1 * s2 + A * s2**2 / 2, v1 + A * s2
            s = t - t2
            bang = np.stack([p2 + v2 * s - A * s**2 / 2, v2 - A * s, -A, zero])
    cubic = c.cubic_fits(through, style)[k][None, :, None]
    thr = through[k][None, :, None]
    return np.where(thr, np.where(cubic, cub, bang), cut)


def _pieces(c: _Corners, through, style, u, h):
    """The pieces of the trajectory, the time the team is at (or mid-way round) each
    waypoint, and each piece's corner (-1 for the straight parts)."""
    W, e, a, v = c.W, c.e, c.a, c.v
    r = W.shape[0]
    pieces: list[Piece] = []
    owner: list[int] = []
    times = np.zeros(r)
    clock = 0.0
    d = u * h  # distance each window takes on either side (of the longest segment)
    for k in range(r):
        if h[k] > 0:
            cuts = [0.0, h[k], 2 * h[k]]
            if (through[k] & ~c.cubic_fits(through, style)[k]).any():
                cuts = [0.0, BANG_SWITCH * h[k], h[k], (2 - BANG_SWITCH) * h[k], 2 * h[k]]
            for t0, t1 in zip(cuts[:-1], cuts[1:]):
                p, vel, acc, jerk = _window_state(c, k, through, style, u[k], h[k], t0)
                pieces.append(_poly(t1 - t0, p, vel, acc / 2, jerk / 6))
                owner.append(k)
            times[k] = clock + h[k]
            clock += 2 * h[k]
        else:
            times[k] = clock
        if k == r - 1:
            break
        if c.hover[k]:
            pieces.append(_poly(HOVER_S, W[k]))
            owner.append(-1)
            clock += HOVER_S
            continue
        for duration, s0, s_dot, s_ddot in _trapezoid(c.L[k] - d[k] - d[k + 1], u[k], u[k + 1], v, a):
            pieces.append(_poly(duration, W[k] + e[k] * (d[k] + s0), e[k] * s_dot, e[k] * 0.5 * s_ddot))
            owner.append(-1)
            clock += duration
    return pieces, times, owner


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


def _window_offenders(pieces: list[Piece], owner: list[int], checker) -> dict[int, list[int]]:
    """Corners whose window is not certified, each with the MAVs its violations name."""
    idx = [j for j, k in enumerate(owner) if k >= 0 and pieces[j].duration > 0]
    found = checker.piece_violations([pieces[j].duration for j in idx], [pieces[j].coef for j in idx])
    failing: dict[int, set[int]] = {}
    for rec in found:
        failing.setdefault(owner[idx[rec.index]], set()).update(rec.mavs)
    return {k: sorted(m) for k, m in failing.items()}
