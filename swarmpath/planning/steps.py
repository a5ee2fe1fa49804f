"""Discretised expansion: candidate steps per MAV and their sequential, compatible choice.

Hobza 2015, section 4.1, eqs 3 and 4: from a configuration every MAV i has k candidate
steps of length d at headings ``angle_i + offset_h``, ``offset_h = -spread + 2 spread h /
(k - 1)`` for h = 0 .. k-1, where ``angle_i`` is its heading from the parent
configuration. The MAVs then choose one after another, each among its candidates that
are compatible with the choices already made: rules 1-2 for its own segment and rule 3
(separation) against every segment chosen before it, all asked of the
:class:`~swarmpath.geometry.feasibility.FeasibilityChecker`.

Everything is vectorised over B expansions at once (B proposals of one batch): the loop
runs over the n MAV ranks, each rank one array step for all proposals.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def heading_offsets(k: int, spread: float) -> np.ndarray:
    """The k offsets of thesis eq. 4, spanning ``[-spread, spread]`` rad (just 0 for k = 1).

    >>> np.round(heading_offsets(5, np.pi / 4), 4).tolist()
    [-0.7854, -0.3927, 0.0, 0.3927, 0.7854]
    """
    if k == 1:
        return np.zeros(1)
    return np.linspace(-spread, spread, k)


def candidate_steps(X: np.ndarray, H: np.ndarray, step: float, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidate positions of every MAV (thesis eq. 3).

    Parameters
    ----------
    X : (B, n, 2) present positions, m
    H : (B, n) present headings, rad
    step : d, m
    offsets : (k,) heading offsets, rad

    Returns
    -------
    C : (B, n, k, 2) candidate positions, m
    A : (B, n, k) their headings, rad
    """
    A = H[..., None] + offsets
    return steps_at(X[..., None, :], A, step), A


def steps_at(X: np.ndarray, A: np.ndarray, step) -> np.ndarray:
    """Positions one step of length ``step`` (m; a float, or an array broadcasting with
    X) from X (..., 2) at headings A (...), rad."""
    return X + step * np.stack([np.cos(A), np.sin(A)], axis=-1)


#: ``pick(i, ok, Y) -> choice``: for the MAV i (B,) of this rank, with compatibility ok
#: (B, k) and positions so far Y (B, n, 2), the candidate index per proposal, -1 for none.
Picker = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def choose_steps(
    checker, X: np.ndarray, C: np.ndarray, valid: np.ndarray, order: np.ndarray, pick: Picker, *, hover: bool = False
):
    """Let the MAVs choose their steps one by one, each compatible with those before it.

    Parameters
    ----------
    checker : FeasibilityChecker
        asked for rule 3 through ``pair_motions_valid``.
    X : (B, n, 2) present positions, m
    C : (B, n, k, 2) candidate positions, m
    valid : (B, n, k) bool, rules 1-2 of each candidate's own segment
    order : (B, n) int, the MAVs in the order they choose
    pick : Picker
        the preference among compatible candidates (nearest to a target, best gain...).
    hover : bool
        when True, a MAV none of whose candidates is compatible stays where it is
        (choice k), and a candidate is compatible only if it also keeps its distance
        from the MAVs yet to choose, standing where they are. Then staying put always
        remains compatible for them, and no proposal dies for want of a choice.

    Returns
    -------
    Y : (B, n, 2) the chosen configuration of each proposal, m
    choice : (B, n) int, the candidate index of each MAV (k: it hovers)
    alive : (B,) bool, False where some MAV had no compatible choice
    """
    B, n, k, _ = C.shape
    if hover:  # staying put is one more candidate, chosen only when no step is
        C = np.concatenate([C, X[:, :, None, :]], axis=2)
        valid = np.concatenate([valid, np.ones((B, n, 1), dtype=bool)], axis=2)
    rows = np.arange(B)
    Y = X.copy()
    choice = np.zeros((B, n), dtype=np.int64)
    alive = np.ones(B, dtype=bool)
    for t in range(n):
        i = order[:, t]
        Ci = C[rows, i]  # (B, k, 2)
        ok = valid[rows, i].copy()
        others = np.delete(order, t, axis=1) if hover else order[:, :t]  # undecided ones stand still: Y = X
        if others.shape[1]:
            Xb = X[rows[:, None], others]  # (B, m, 2)
            Yb = Y[rows[:, None], others]
            sep = checker.pair_motions_valid(X[rows, i][:, None, None, :], Ci[:, :, None, :], Xb[:, None], Yb[:, None])
            ok &= sep.all(axis=-1)
        ok &= alive[:, None]
        c = pick(i, ok[:, :k], Y)
        if hover:
            c = np.where((c < 0) & ok[:, k], k, c)
        alive &= c >= 0
        c = np.maximum(c, 0)
        choice[rows, i] = c
        Y[rows, i] = Ci[rows, c]
    return Y, choice, alive


def best_of(score: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Index of the lowest score among the ok entries of each row, -1 where none is ok."""
    s = np.where(ok, score, np.inf)
    c = np.argmin(s, axis=1)
    return np.where(ok.any(axis=1), c, -1)
