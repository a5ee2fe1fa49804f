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

    Along a segment the localization graph changes only at the checker's events (a pair
    entering or leaving ``max_range`` or, with line of sight, an obstacle vertex crossing
    its sight: :meth:`~FeasibilityChecker.edge_timeline`). Greedily from ``s = 0``, each
    piece takes the most elementary intervals whose common edges still obey rule 4 and
    is cut in the middle of the last one, so that the edges of both sides are strictly
    within their limits at the new configuration; where even two intervals share too few
    edges, the cut falls on the event between them (whose edges include both sides').
    """
    n = checker.n
    lo, hi = within_interval(*pair_offsets(W[:-1], W[1:]), checker.max_range + SLACK)  # (r-1, P)
    cuts: dict[int, list[float]] = {}
    for k in range(W.shape[0] - 1):
        member = (lo[k] <= 0.0) & (hi[k] >= 1.0)
        if not checker.line_of_sight and graph_ok(adjacency(member, n), checker.mode, checker.min_neighbors):
            continue
        events, member = checker.edge_timeline(W[k], W[k + 1])
        E = member.shape[0]
        common = np.logical_and.accumulate  # edges shared by intervals a..b, for every b
        here: list[float] = []
        a, from_mid = 0, False  # the piece starts in interval a (at its middle or its start)
        while True:
            shared = common(member[a:], axis=0)
            ok = graph_ok(adjacency(shared, n), checker.mode, checker.min_neighbors)
            if not ok[0]:
                break  # rule 4 fails inside the segment: no split can help
            b = a + (int(np.flatnonzero(~ok)[0]) - 1 if not ok.all() else E - a - 1)
            if b == E - 1:
                break
            if b > a or not from_mid:
                here.append(float(0.5 * (events[b] + events[b + 1])))  # the middle of interval b
                a, from_mid = b, True
            else:
                here.append(float(events[a + 1]))  # the event after interval a
                a, from_mid = a + 1, False
        if here:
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


def prune(W: np.ndarray, checker: FeasibilityChecker, *, keep: np.ndarray | None = None) -> np.ndarray:
    """Drop interior configurations whose neighbours the checker joins directly.

    Dropping a configuration never lengthens a path (triangle inequality for each MAV).
    Each pass tests every interior configuration at once and drops a set of
    non-adjacent ones, the best savers first. Configurations marked in ``keep`` (r,)
    bool stay.
    """
    W = np.array(W, dtype=float)
    keep = np.zeros(W.shape[0], dtype=bool) if keep is None else np.array(keep, dtype=bool)
    while W.shape[0] > 2:
        ok = checker.is_valid_motions(W[:-2], W[2:]) & ~keep[1:-1]  # ok[k-1]: may W[k] go?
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
        W, keep = candidate, np.delete(keep, [d + 1 for d in drop])
    return W
