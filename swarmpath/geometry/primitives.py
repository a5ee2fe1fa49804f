"""Closed forms for synchronized linear motion, vectorised over segments and pairs.

Along one synchronized segment the offset between two MAVs is ``d(s) = D0 + s V`` with
``V = D1 - D0``, so ``|d(s)|^2 = |V|^2 s^2 + 2 (D0 . V) s + |D0|^2`` is a convex quadratic
in ``s``: its minimum over [0, 1] and the interval where it stays within a range have
exact formulas. Everything here works on plain arrays, any leading batch shape.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=64)
def pair_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(I, J)`` of the ``n (n - 1) / 2`` unordered pairs ``I < J``."""
    I, J = np.triu_indices(n, k=1)
    I.setflags(write=False)
    J.setflags(write=False)
    return I, J


def pair_offsets(Q0: np.ndarray, Q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets of every pair along segments ``Q0 -> Q1``.

    Parameters
    ----------
    Q0, Q1 : (..., n, 2) positions at s = 0 and s = 1, m

    Returns
    -------
    D0 : (..., P, 2) offset ``q_i - q_j`` at s = 0 for the pairs of :func:`pair_indices`
    V : (..., P, 2) its change over the segment
    """
    I, J = pair_indices(Q0.shape[-2])
    # np.take gathers the same entries as Q0[..., I, :], several times faster.
    D0 = np.take(Q0, I, axis=-2) - np.take(Q0, J, axis=-2)
    V = (np.take(Q1, I, axis=-2) - np.take(Q1, J, axis=-2)) - D0
    return D0, V


def min_sq_distance(D0: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum of ``|D0 + s V|^2`` over s in [0, 1] and the ``s`` where it occurs.

    >>> d2, s = min_sq_distance(np.array([[-1.0, 0.0]]), np.array([[2.0, 0.0]]))
    >>> float(d2[0]), float(s[0])
    (0.0, 0.5)
    """
    vv = np.einsum("...k,...k->...", V, V)
    dv = np.einsum("...k,...k->...", D0, V)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(vv > 0, np.clip(-dv / np.where(vv > 0, vv, 1.0), 0.0, 1.0), 0.0)
    d = D0 + s[..., None] * V
    return np.einsum("...k,...k->...", d, d), s


def within_interval(D0: np.ndarray, V: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The closed interval ``[lo, hi]`` of s in [0, 1] where ``|D0 + s V| <= radius``.

    A convex quadratic's sublevel set is one interval (possibly empty). Empty
    intervals come back as ``lo = 2, hi = -1`` so that ``lo <= s <= hi`` is false for
    every s; tests of membership are then plain comparisons.

    >>> lo, hi = within_interval(np.array([[-3.0, 0.0]]), np.array([[6.0, 0.0]]), 1.0)
    >>> round(float(lo[0]), 6), round(float(hi[0]), 6)
    (0.333333, 0.666667)
    """
    a = np.einsum("...k,...k->...", V, V)
    b = np.einsum("...k,...k->...", D0, V)  # half the linear coefficient
    c = np.einsum("...k,...k->...", D0, D0) - radius * radius
    moving = a > 1e-18
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    safe_a = np.where(moving, a, 1.0)
    # Numerically stable roots: avoid cancellation in -b +- root.
    q = -(b + np.copysign(root, b))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # far roots are clipped
        r1 = q / safe_a
        r2 = np.where(q != 0, c / np.where(q != 0, q, 1.0), 0.0)
    lo = np.minimum(r1, r2)
    hi = np.maximum(r1, r2)
    lo = np.where(moving, lo, np.where(c <= 0, 0.0, 2.0))
    hi = np.where(moving, hi, np.where(c <= 0, 1.0, -1.0))
    empty = (moving & (disc < 0)) | (hi < 0) | (lo > 1)
    lo = np.where(empty, 2.0, np.maximum(lo, 0.0))
    hi = np.where(empty, -1.0, np.minimum(hi, 1.0))
    return lo, hi


def pair_distances(P: np.ndarray) -> np.ndarray:
    """Distance of every pair of :func:`pair_indices` in each configuration: (..., n, 2) -> (..., P), m."""
    I, J = pair_indices(P.shape[-2])
    return np.linalg.norm(P[..., I, :] - P[..., J, :], axis=-1)


def adjacency(member: np.ndarray, n: int) -> np.ndarray:
    """Symmetric (..., n, n) adjacency from per-pair edge flags (..., P)."""
    I, J = pair_indices(n)
    A = np.zeros(member.shape[:-1] + (n, n), dtype=bool)
    A[..., I, J] = member
    A[..., J, I] = member
    return A


def is_connected(A: np.ndarray) -> np.ndarray:
    """Whether each graph of a (..., n, n) boolean adjacency stack is connected.

    Breadth-first growth of the set reached from node 0, all graphs at once.
    """
    n = A.shape[-1]
    Af = A.astype(np.float32)
    reach = np.zeros(A.shape[:-1], dtype=np.float32)
    reach[..., 0] = 1.0
    for _ in range(n):
        grown = np.minimum(reach + np.einsum("...i,...ij->...j", reach, Af), 1.0)
        if np.array_equal(grown, reach):
            break
        reach = grown
    return reach.min(axis=-1) > 0


def graph_ok(A: np.ndarray, mode: str, min_neighbors: int) -> np.ndarray:
    """docs/formats.md rule 4 on each graph of an adjacency stack (..., n, n)."""
    if mode == "connected":
        return is_connected(A)
    degree = A.sum(axis=-1)
    if mode == "nearest":
        return degree.min(axis=-1) >= min_neighbors
    if mode == "all":
        return degree.min(axis=-1) >= A.shape[-1] - 1
    raise ValueError(f"unknown localization mode {mode!r}")


def lerp(Q0: np.ndarray, Q1: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """Positions ``(1 - s) Q0 + s Q1`` (docs/formats.md motion semantics)."""
    s = np.asarray(s, dtype=float)
    return Q0 + s[..., None, None] * (Q1 - Q0) if s.ndim else Q0 + float(s) * (Q1 - Q0)
