"""Bernstein forms of polynomial motion: the algebra behind the checker's certificates of pieces.

A timed plan is a list of pieces, each ``p(tau) = sum_m C[m] tau^m`` for tau in [0, T]
with ``C`` of shape (d + 1, n, 2). On u = tau / T in [0, 1] a piece has Bernstein control
points; the curve lies in their convex hull, and de Casteljau halving makes the hulls
converge quadratically to the curve (Farin, *Curves and Surfaces for CAGD*, ch. 4-6). A
piece lies on one synchronized segment exactly when its control points do (all MAVs
affine images of one shared scalar progress). A pair's squared distance ``|offset|^2`` is
a polynomial of degree 2d whose Bernstein coefficients bound it from both sides.

Pure functions over arrays, as :mod:`~swarmpath.geometry.primitives` for linear motion;
the rules are judged by :meth:`FeasibilityChecker.is_valid_pieces
<swarmpath.geometry.feasibility.FeasibilityChecker.is_valid_pieces>` and
:meth:`~swarmpath.geometry.feasibility.FeasibilityChecker.piece_violations`.
"""

from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np
import shapely

#: A piece whose control points are this close (m) to one line is straight: rounding only.
STRAIGHT_TOL = 1e-12


def stack(durations, coefs) -> tuple[np.ndarray, np.ndarray]:
    """Durations (J,) and coefficients (J, d + 1, n, 2) of pieces given as arrays or lists
    of mixed degrees (a lower degree is a higher one with zero terms)."""
    T = np.asarray(durations, dtype=float).reshape(-1)
    if isinstance(coefs, np.ndarray):
        return T, coefs.astype(float, copy=False)
    coefs = [np.asarray(c, dtype=float) for c in coefs]
    if not coefs:
        return T, np.zeros((0, 1, 0, 2))
    rows = max(c.shape[0] for c in coefs)
    C = np.zeros((len(coefs), rows) + coefs[0].shape[1:])
    for j, c in enumerate(coefs):
        C[j, : c.shape[0]] = c
    return T, C


def bernstein(durations, coefs) -> np.ndarray:
    """Bernstein control points (J, d + 1, n, 2) of each piece on u = tau / T in [0, 1]."""
    T, C = stack(durations, coefs)
    d = C.shape[1] - 1
    A = C * (T[:, None] ** np.arange(d + 1))[:, :, None, None]  # powers of u
    return np.einsum("km,jm...->jk...", _to_bernstein(d), A)


def straight(B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces on one synchronized segment: mask (J,), and the segment's ends (J, n, 2) each.

    The progress f has Bernstein coefficients ``<b_k - b_0, D> / |D|^2`` (D = b_d - b_0,
    joint over the team); its range lies within theirs, so the segment from their least
    to their greatest value holds the whole piece.
    """
    rel = B - B[:, :1]
    D = rel[:, -1]
    DD = np.einsum("jnc,jnc->j", D, D)
    beta = np.einsum("jknc,jnc->jk", rel, D) / np.where(DD > 0, DD, 1.0)[:, None]
    off = rel - beta[:, :, None, None] * D[:, None]
    on_line = np.linalg.norm(off, axis=-1).max(axis=(1, 2)) <= STRAIGHT_TOL * (1.0 + np.abs(B).max(axis=(1, 2, 3)))
    Q0 = B[:, 0] + beta.min(axis=1)[:, None, None] * D
    Q1 = B[:, 0] + beta.max(axis=1)[:, None, None] * D
    return on_line, Q0, Q1


def split_mid(B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left and right halves (K, d + 1, n, 2) of control points B (de Casteljau at u = 1/2)
    and the curve at the middle (K, n, 2)."""
    L, R = _halves(B.shape[1] - 1)
    Lb = np.einsum("ij,kj...->ki...", L, B)
    Rb = np.einsum("ij,kj...->ki...", R, B)
    return Lb, Rb, Lb[:, -1]


def box_sq_bounds(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds from below and above (...,) of ``|offset|^2`` from the box around the
    offset's control points D (..., d + 1, 2)."""
    mn, mx = D.min(axis=-2), D.max(axis=-2)
    lower = ((np.maximum(mn, 0.0) + np.maximum(-mx, 0.0)) ** 2).sum(axis=-1)
    upper = (np.maximum(-mn, mx) ** 2).sum(axis=-1)
    return lower, upper


def sq_bounds(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds from below and above (m,) of ``|offset|^2`` from its Bernstein coefficients
    (degree 2d), given the offset's control points D (m, d + 1, 2)."""
    G = D @ np.swapaxes(D, 1, 2)  # inner products of control points
    M = _product(D.shape[1] - 1)
    sq = G.reshape(D.shape[0], -1) @ M.reshape(M.shape[0], -1).T
    return sq.min(axis=-1), sq.max(axis=-1)


def hulls(points: np.ndarray) -> np.ndarray:
    """Convex hulls (points, lines or polygons) of point sets (K, m, 2)."""
    return shapely.convex_hull(shapely.multipoints(points))


# ---------------------------------------------------------------------------------------


@lru_cache(maxsize=16)
def _to_bernstein(d: int) -> np.ndarray:
    """b_k = sum_{m <= k} C(k, m) / C(d, m) a_m for power coefficients a in u."""
    return np.array([[comb(k, m) / comb(d, m) if m <= k else 0.0 for m in range(d + 1)] for k in range(d + 1)])


@lru_cache(maxsize=16)
def _halves(d: int) -> tuple[np.ndarray, np.ndarray]:
    """De Casteljau at u = 1/2 as matrices: left and right control points from the parent's."""
    L = np.array([[comb(k, j) / 2.0**k if j <= k else 0.0 for j in range(d + 1)] for k in range(d + 1)])
    return L, L[::-1, ::-1]


@lru_cache(maxsize=16)
def _product(d: int) -> np.ndarray:
    """(2d + 1, d + 1, d + 1): Bernstein coefficients of f g from those of f and g."""
    M = np.zeros((2 * d + 1, d + 1, d + 1))
    for i in range(d + 1):
        for j in range(d + 1):
            M[i + j, i, j] = comb(d, i) * comb(d, j) / comb(2 * d, i + j)
    return M
