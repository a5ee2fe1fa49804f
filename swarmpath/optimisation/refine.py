"""Path surgery for the 'fast' minimiser: subdivide, back off, prune.

Each operation returns a new path and leaves its input untouched. Subdividing a segment
at progress ``s`` inserts the configuration ``(1 - s) W[k] + s W[k + 1]``: the motion is
the same, only a vertex where the path may later bend is added. Back-off and pruning ask
the checker about every segment they make.
"""

from __future__ import annotations

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import adjacency, graph_ok, pair_offsets, within_interval
from swarmpath.geometry.tolerances import SLACK

#: Two progress values closer than this on one segment make one inserted configuration.
_MERGE_S = 0.05


def subdivide(W: np.ndarray, cuts: dict[int, list[float]], *, merge: float = _MERGE_S) -> np.ndarray:
    """Insert configurations at the progress values ``cuts[k]`` in (0, 1) of segments k.

    Values closer than ``merge`` to each other or to a segment's ends make one cut (or
    none); ``merge=0`` keeps every value strictly inside (0, 1).
    """
    out = [W[:1]]
    for k in range(W.shape[0] - 1):
        s = np.unique(np.asarray(cuts.get(k, []), dtype=float))
        s = s[(s > merge / 2) & (s < 1 - merge / 2)] if merge > 0 else s[(s > 0.0) & (s < 1.0)]
        if s.size and merge > 0:
            keep = [s[0]]
            for v in s[1:]:
                if v - keep[-1] >= merge:
                    keep.append(v)
            s = np.array(keep)
        if s.size:
            out.append(W[k][None] + s[:, None, None] * (W[k + 1] - W[k])[None])
        out.append(W[k + 1][None])
    return np.concatenate(out)


def split_for_localization(W: np.ndarray, checker: FeasibilityChecker) -> np.ndarray:
    """Subdivide segments so that on each piece a fixed set of edges keeps rule 4.

    Along a segment the localization graph changes only where a pair enters or leaves
    ``max_range`` (the checker's events). Greedily from ``s = 0``, each piece reaches
    the furthest event up to which the edges in range throughout the piece still obey
    rule 4 (``connected``, ``nearest`` or ``all``), and is cut in the middle of the
    elementary interval before that event.
    """
    n = checker.n
    lo, hi = within_interval(*pair_offsets(W[:-1], W[1:]), checker.max_range + SLACK)  # (r-1, P)
    cuts: dict[int, list[float]] = {}
    for k in range(W.shape[0] - 1):
        member = (lo[k] <= 0.0) & (hi[k] >= 1.0)
        if graph_ok(adjacency(member, n), checker.mode, checker.min_neighbors):
            continue
        events = np.unique(np.concatenate([lo[k], hi[k], [1.0]]))
        events = events[(events > 0.0) & (events <= 1.0)]
        a, here = 0.0, []
        while a < 1.0:
            ends = events[events > a + 1e-12]
            if ends.size == 0:
                break
            member = (lo[k][None] <= a + 1e-9) & (hi[k][None] >= ends[:, None] - 1e-9)
            ok = graph_ok(adjacency(member, n), checker.mode, checker.min_neighbors)
            # The graph is constant inside each elementary interval: the first end works
            # on a feasible segment; take the furthest that still does.
            j = int(np.flatnonzero(ok)[-1]) if ok.any() else 0
            if ends[j] >= 1.0:
                break
            # Cut inside the elementary interval that ends there, not at its end: the
            # edges leaving at the end and those that took over before it are then
            # both strictly within range at the new configuration.
            a = float(0.5 * (ends[j - 1] + ends[j])) if j > 0 else float(ends[j])
            here.append(a)
        cuts[k] = here
    return subdivide(W, cuts, merge=0.0)


def back_off(W0: np.ndarray, W1: np.ndarray, checker: FeasibilityChecker, *, halvings: int = 6) -> np.ndarray:
    """The certified path nearest to ``W1`` on the way from the certified ``W0``.

    Each configuration k moves a fraction ``alpha_k`` of its step ``W1[k] - W0[k]``.
    Segments the checker rejects halve the fractions of both their ends (after
    ``halvings`` rounds they are set to 0, the certified path there), until every
    segment passes. If the mixed steps made the path longer than ``W0``, one fraction
    for the whole path is bisected instead (length is convex in the path, so a shorter
    ``W1`` gives shorter paths all along the way).

    Returns ``W1`` itself when the checker passes it and it is shorter, ``W0`` itself
    when nothing shorter is certified, else a new array.
    """
    L0 = metrics.length(W0)
    step = W1 - W0
    alpha = np.ones(W0.shape[0])
    alpha[[0, -1]] = 0.0
    rounds = 0
    while True:
        a = alpha[:, None, None]
        P = np.where(a == 1.0, W1, W0 + a * step)
        ok = checker.is_valid_motions(P[:-1], P[1:])
        if ok.all():
            break
        bad = np.flatnonzero(~ok)
        ends = np.unique(np.concatenate([bad, bad + 1]))
        alpha[ends] = 0.0 if rounds >= halvings else 0.5 * alpha[ends]
        rounds += 1
    if metrics.length(P) < L0:
        return W1 if rounds == 0 else P
    if metrics.length(W1) >= L0:
        return W0
    a = 0.5
    for _ in range(halvings):
        P = W0 + a * step
        if metrics.length(P) < L0 and checker.is_valid_path(P):
            return P
        a *= 0.5
    return W0


def prune(W: np.ndarray, checker: FeasibilityChecker) -> np.ndarray:
    """Drop interior configurations whose neighbours the checker joins directly.

    Dropping a configuration never lengthens a path (triangle inequality for each MAV).
    Each pass tests every interior configuration at once and drops a set of
    non-adjacent ones, the best savers first.
    """
    W = np.array(W, dtype=float)
    while W.shape[0] > 2:
        ok = checker.is_valid_motions(W[:-2], W[2:])  # ok[k-1]: may W[k] go?
        if not ok.any():
            break
        saved = (
            np.linalg.norm(W[1:-1] - W[:-2], axis=-1).sum(axis=1)
            + np.linalg.norm(W[2:] - W[1:-1], axis=-1).sum(axis=1)
            - np.linalg.norm(W[2:] - W[:-2], axis=-1).sum(axis=1)
        )
        drop: list[int] = []
        for k in np.argsort(-saved, kind="stable"):
            if ok[k] and all(abs(int(k) - d) > 1 for d in drop):
                drop.append(int(k))
        candidate = np.delete(W, [d + 1 for d in drop], axis=0)
        if metrics.length(candidate) > metrics.length(W):
            break
        W = candidate
    return W
