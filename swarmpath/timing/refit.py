"""A timed trajectory re-fitted into fewer pieces: degree 7, continuous up to snap.

Flight firmware holds few polynomial pieces (the Crazyflie's trajectory memory: 31 pieces of
degree 7), while a ``snap`` plan has a piece for every change of its kernel's support (a few
per corner: 91-470 on the bundled maps' seed-1 plans). :func:`refit` approximates a stretch
of a timed trajectory by a spline of degree 7 with ``pieces`` pieces, its position,
velocity, acceleration, jerk and snap continuous at every break (B-splines of degree 7 whose
interior knots are triple, de Boor, *A Practical Guide to Splines*, ch. IX), fitted by least
squares (the L2 distance over time, Gauss-Legendre quadrature on every piece of the plan,
cut to a quarter of a re-fitted piece) with the stretch's state at both ends, up to snap,
imposed (those fix the first and last five B-spline coefficients; the rest solve banded
normal equations). The whole team shares the breaks, so the result is joint motion that the
checker certifies as it certifies a plan.

Where the breaks go decides the error: the plan is polynomial between its own breaks, and a
degree-7 piece over a stretch of length ``h`` that holds a break where the plan's crackle (the
fifth derivative) jumps by ``J`` misses it by about ``J h^5``. So the breaks are moved to
share out equally the density ``e_j^(1/5) / h_j`` (``e_j`` the error measured on piece
``j``, of length ``h_j``): damped rounds, until six bring no better fit, keeping the best.

:func:`distance` bounds ``sup_t |a(t) - b(t)|`` per MAV conservatively and :func:`peak` the
largest speed or acceleration: on every interval where both are polynomials, the curve lies
in the convex hull of its Bernstein control points (Farin, *Curves and Surfaces for CAGD*),
so the largest control point's norm bounds it; the intervals are subdivided so that the
bound is within a few per cent of the true maximum.
"""

from __future__ import annotations

from functools import lru_cache
from math import factorial

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.interpolate import BSpline, PPoly
from scipy.linalg import solveh_banded

from swarmpath.geometry.curves import bernstein
from swarmpath.timing.trajectory import TimedPath

#: Degree of the re-fitted pieces (the Crazyflie firmware's polynomials).
DEGREE = 7
#: Continuity at the re-fitted breaks: position, velocity, acceleration, jerk and snap.
SMOOTH = 4
#: Rounds of moving the breaks, and rounds without a better fit before it stops.
ROUNDS = 24
PATIENCE = 6
#: Gauss-Legendre nodes per quadrature interval (exact for the degree-14 integrands of the
#: normal equations where both splines are single polynomials).
NODES = 8
#: Sub-intervals of every polynomial interval for the Bernstein bounds (the hull's excess
#: over the curve shrinks with the square of the interval).
SUBDIVIDE = 8


def refit(path: TimedPath, pieces: int, *, t0: float = 0.0, t1: float | None = None) -> TimedPath:
    """The least-squares spline of degree 7, continuous up to snap, with ``pieces`` pieces,
    closest to ``path`` on ``[t0, t1]`` (default: the whole path), sharing its state up to
    snap at both ends (one-sided: the limits from inside the stretch).

    Returns the spline in local time (``0`` at ``t0``) as a :class:`TimedPath`, coefficients
    ``(8, pieces, n, 2)``.
    """
    t1 = path.duration if t1 is None else float(t1)
    t0 = float(t0)
    nodes, weights, target = _quadrature(path, t0, t1, pieces)
    ends = np.stack([_state(path, t0, +1), _state(path, t1, -1)])  # (2, SMOOTH + 1, n, 2)
    x = np.linspace(t0, t1, pieces + 1)
    best, since = None, 0
    for _ in range(ROUNDS):
        spline = _fit(x, nodes, weights, target, ends)
        err = _piece_errors(spline, x, nodes, target)
        if best is None or err.max() < best[0]:
            best, since = (err.max(), x, spline), 0
        elif (since := since + 1) >= PATIENCE:
            break
        x = 0.5 * x + 0.5 * _equidistribute(x, err)
    _, x, spline = best
    coef = np.stack([spline(x[:-1], nu=m) / factorial(m) for m in range(DEGREE + 1)])[::-1]
    return TimedPath(PPoly(coef, x - t0))


def stretch(path: TimedPath, t0: float, t1: float) -> TimedPath:
    """The pieces of ``path`` between two of its breaks ``t0 < t1``, in local time."""
    x = path.breaks
    i, j = (int(np.argmin(np.abs(x - t))) for t in (t0, t1))
    return TimedPath(PPoly(path.poly.c[:, i:j].copy(), x[i:j + 1] - x[i]))


def rest_breaks(path: TimedPath) -> np.ndarray:
    """The breaks where every MAV is at rest (the ends included), s."""
    x = path.breaks
    v = np.abs(path.poly.derivative(1)(x)).max(axis=(1, 2))
    left = np.abs(_left_derivative(path, x[1:], 1)).max(axis=(1, 2))
    v[1:] = np.maximum(v[1:], left)
    rest = v <= 1e-9
    rest[[0, -1]] = True
    return x[rest]


def count(path: TimedPath, t0: float, t1: float) -> int:
    """Pieces of ``path`` between its breaks ``t0`` and ``t1``."""
    x = path.breaks
    return int(np.argmin(np.abs(x - t1)) - np.argmin(np.abs(x - t0)))


def halve(path: TimedPath) -> TimedPath:
    """The same trajectory with every piece cut in two at its middle (Taylor coefficients there)."""
    x = path.breaks
    mid = (x[:-1] + x[1:]) / 2
    fine = np.sort(np.concatenate([x, mid]))
    d = path.poly.c.shape[0] - 1
    # each half's coefficients from the derivatives inside it (polynomials: exact up to rounding)
    at = np.stack([x[:-1], mid], axis=1).ravel()
    coef = np.stack([(path.poly.derivative(m)(at) if m else path.poly(at)) / factorial(m) for m in range(d + 1)])
    # at a break, PPoly takes the piece to the right, the half beginning there
    return TimedPath(PPoly(coef[::-1].copy(), fine))


def to_float32(path: TimedPath) -> TimedPath:
    """``path`` as firmware stores it: durations and ascending coefficients in float32."""
    T, C = path.pieces()
    T = T.astype(np.float32).astype(float)
    C = C.astype(np.float32).astype(float)
    return TimedPath(PPoly(np.moveaxis(C, 1, 0)[::-1].copy(), np.concatenate([[0.0], np.cumsum(T)])))


def distance(a: TimedPath, b: TimedPath, *, offset: float = 0.0) -> np.ndarray:
    """(n,) m: per MAV, an upper bound on ``sup |a(t) - b(t + offset)|`` over a's duration."""
    breaks = np.union1d(a.breaks, b.breaks - offset)
    breaks = breaks[(breaks >= 0) & (breaks <= a.duration)]
    breaks = np.union1d(breaks, [0.0, a.duration])
    return _sup_norm(lambda t: a.poly(t) - b.poly(t + offset), breaks)


def peak(path: TimedPath, order: int) -> np.ndarray:
    """(n,): per MAV, an upper bound on the largest norm of the ``order``-th derivative (speed,
    m/s, for 1; acceleration, m/s^2, for 2)."""
    d = path.poly.derivative(order)
    return _sup_norm(d, path.breaks)


# ---------------------------------------------------------------------------------------


def _quadrature(path: TimedPath, t0: float, t1: float, pieces: int):
    """Gauss nodes (m,), weights (m,) and the path there (m, n * 2): every piece of the path
    in [t0, t1], cut so no interval is longer than a quarter of a re-fitted piece."""
    x = path.breaks
    edges = np.union1d(x[(x > t0) & (x < t1)], [t0, t1])
    longest = (t1 - t0) / (4 * pieces)
    cuts = np.maximum(np.ceil(np.diff(edges) / longest).astype(int), 1)
    edges = np.concatenate([np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(edges[:-1], edges[1:], cuts)] + [[t1]])
    g, w = leggauss(NODES)
    lo, h = edges[:-1, None], np.diff(edges)[:, None]
    nodes = (lo + h * (g + 1) / 2).ravel()
    weights = (h / 2 * w).ravel()
    return nodes, weights, path.poly(nodes).reshape(nodes.size, -1)


def _knots(x: np.ndarray) -> np.ndarray:
    """Clamped knots of a degree-7 spline whose breaks x are C^4 (interior knots triple)."""
    inner = np.repeat(x[1:-1], DEGREE - SMOOTH)
    return np.concatenate([[x[0]] * (DEGREE + 1), inner, [x[-1]] * (DEGREE + 1)])


def _fit(x, nodes, weights, target, ends) -> BSpline:
    """The least-squares spline on breaks x with the end states ``ends`` (2, 5, n, 2) imposed.

    A clamped spline's derivatives up to snap at an end depend on its first (last) five
    coefficients alone, through a triangular matrix: those are solved from the end states,
    and the others from the normal equations, banded (degree 7: bandwidth 7), by Cholesky.
    """
    t = _knots(x)
    nb = t.size - DEGREE - 1
    A = BSpline.design_matrix(nodes, t, DEGREE)
    WA = A.multiply(weights[:, None]).tocsr()
    G = (A.T @ WA).toarray()
    r = WA.T @ target
    k = SMOOTH + 1
    fixed = np.r_[0:k, nb - k:nb]
    free = np.r_[k:nb - k]
    c = np.zeros((nb, target.shape[1]))
    for idx, at, state in ((fixed[:k], x[0], ends[0]), (fixed[k:], x[-1], ends[1])):
        E = np.stack([BSpline(t, np.eye(nb)[:, idx], DEGREE)(at, nu=m) for m in range(k)])
        c[idx] = np.linalg.solve(E, state.reshape(k, -1))
    rhs = r[free] - G[np.ix_(free, fixed)] @ c[fixed]
    Gf = G[np.ix_(free, free)]
    band = np.zeros((DEGREE + 1, free.size))
    for d in range(DEGREE + 1):
        band[DEGREE - d, d:] = np.diagonal(Gf, d)
    c[free] = solveh_banded(band, rhs)
    return BSpline(t, c.reshape((nb,) + ends.shape[2:]), DEGREE)


def _piece_errors(spline: BSpline, x, nodes, target) -> np.ndarray:
    """(pieces,): the largest distance of any MAV at the nodes of each re-fitted piece."""
    diff = (spline(nodes) - target.reshape((nodes.size,) + spline.c.shape[1:])).reshape(nodes.size, -1, 2)
    e = np.linalg.norm(diff, axis=-1).max(axis=-1)
    j = np.clip(np.searchsorted(x, nodes, side="right") - 1, 0, x.size - 2)
    out = np.zeros(x.size - 1)
    np.maximum.at(out, j, e)
    return out


def _equidistribute(x: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Breaks that share the density ``(e_j / h_j^5)^(1/5)`` equally (error ~ C h^5)."""
    h = np.diff(x)
    density = np.maximum(err, 1e-15 * max(err.max(), 1e-300)) ** 0.2 / h
    mass = np.concatenate([[0.0], np.cumsum(density * h)])
    return np.interp(np.linspace(0.0, mass[-1], x.size), mass, x)


def _state(path: TimedPath, t: float, side: int) -> np.ndarray:
    """(SMOOTH + 1, n, 2): position to snap at t, the limit from the right (+1) or left (-1)."""
    if side > 0:
        return np.stack([path.poly.derivative(m)(t) if m else path.poly(t) for m in range(SMOOTH + 1)])
    return np.stack([_left_derivative(path, np.array([t]), m)[0] for m in range(SMOOTH + 1)])


def _left_derivative(path: TimedPath, t: np.ndarray, order: int) -> np.ndarray:
    """(len(t), n, 2): the order-th derivative at t as a limit from the left (the piece ending there)."""
    x = path.breaks
    j = np.clip(np.searchsorted(x, t, side="left") - 1, 0, x.size - 2)
    c = path.poly.derivative(order).c if order else path.poly.c
    tau = (t - x[j])[:, None] ** np.arange(c.shape[0])[::-1]
    return np.einsum("km,mk...->k...", tau, c[:, j])


@lru_cache(maxsize=4)
def _interpolation(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev nodes u (d + 1,) inside (0, 1) and the matrix from values there to ascending
    power coefficients in u."""
    k = np.arange(d + 1)
    u = (1 - np.cos((2 * k + 1) * np.pi / (2 * d + 2))) / 2
    return u, np.linalg.inv(u[:, None] ** k)


def _sup_norm(f, breaks: np.ndarray) -> np.ndarray:
    """(n,): an upper bound on max |f(t)| per MAV, f polynomial of degree <= 7 between breaks."""
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-12])]
    lo = breaks[:-1, None] + np.diff(breaks)[:, None] * np.arange(SUBDIVIDE) / SUBDIVIDE
    h = np.repeat(np.diff(breaks) / SUBDIVIDE, SUBDIVIDE)
    lo = lo.ravel()
    u, V = _interpolation(DEGREE)
    values = f((lo[:, None] + h[:, None] * u).ravel())
    values = values.reshape((lo.size, DEGREE + 1) + values.shape[1:])
    C = np.einsum("mk,jk...->jm...", V, values)  # ascending powers of u on [0, 1]
    B = bernstein(np.ones(lo.size), C)
    # the interpolation's rounding, far below the bound's own excess, kept on the safe side
    return np.linalg.norm(B, axis=-1).max(axis=(0, 1)) * (1 + 1e-9) + 1e-15
