"""Random shortcuts that exploit the MAVs' interchangeability (Hobza 2015, section 4.2).

The raw path of a sampling planner is feasible but full of detours. Shortcutting picks
two configurations ``i < j`` at random and replaces everything between them by the one
synchronized segment ``W[i] -> W[j]`` when the exact checker passes it. Because the MAVs
are interchangeable in the mission, a segment that fails only on MAV-to-MAV rules
(separation, localization) may still be taken with another assignment of MAVs to the
positions of ``W[j]``: MAV ``a`` flies to where MAV ``b`` would have been and then follows
``b``'s remaining path, so the columns of ``W[j:]`` are permuted (docs/formats.md: a column is
always the same physical MAV).

The thesis tries all ``n!`` assignments; that is kept for small teams. Larger teams start
from the assignment of least total distance (``scipy.optimize.linear_sum_assignment``)
and repair it by swapping the targets of MAVs that break separation. Neither step
enumerates every pair for every candidate: the MAV-to-target segments are checked only
where the assignment looks (lazily), and a swap is scored by the pairs of its two MAVs.

Every rule is decided by :class:`~swarmpath.geometry.feasibility.FeasibilityChecker`;
permuting the columns of a feasible path keeps it feasible (every rule treats the MAVs
alike), so only the new segment needs a check.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import pair_indices

#: A cost that ``linear_sum_assignment`` accepts for a forbidden MAV-to-target pair, m.
_FORBIDDEN = 1e9
#: Least-distance solves with the MAV-to-target table asked lazily before it is asked whole.
_LAZY_SOLVES = 8
#: Targets near a failing segment's target (and MAVs near its MAV) asked with it.
_BAND = 20


@dataclass(frozen=True)
class ShortcutResult:
    """Outcome of :func:`shortcut`.

    W, (r, n, 2) the shortened joint path, m
    n_iter, shortcut attempts made
    n_accepted, shortcuts taken
    n_permuted, shortcuts taken with MAVs exchanging roles
    n_motion_checks, joint segments the checker judged during the call
    time_s, wall-clock time, s
    """

    W: np.ndarray
    n_iter: int
    n_accepted: int
    n_permuted: int
    n_motion_checks: int
    time_s: float


def shortcut(
    W: np.ndarray,
    checker: FeasibilityChecker,
    *,
    rng: np.random.Generator,
    min_points: int = 3,
    max_iters: int = 1000,
    exhaustive_up_to: int = 4,
    max_repairs: int = 8,
    greedy: bool | None = None,
) -> ShortcutResult:
    """Shorten a feasible joint path by random interchangeable shortcuts.

    Hobza (2015), section 4.2: repeatedly pick configurations ``i < j`` and try the
    straight synchronized segment ``W[i] -> W[j]``; where it fails only because of
    separation or localization, try other assignments of MAVs to the positions of
    ``W[j]`` (all ``n!`` for ``n <= exhaustive_up_to``, else a least-distance assignment
    repaired by pair swaps). A shortcut is taken only when the checker passes it and
    the team's total length does not grow.

    Parameters
    ----------
    W : (r, n, 2) array
        feasible joint path, m; not modified.
    checker : FeasibilityChecker
        decides every motion; its counters grow.
    rng : numpy.random.Generator
        the only source of randomness: the same seed gives the same result.
    min_points : int
        stop once the path has this many configurations (the thesis's NumPoints); a
        shortcut never takes the path below it.
    max_iters : int
        most shortcut attempts. The loop also stops when every pair ``(i, j)`` has
        been tried since the last change.
    exhaustive_up_to : int
        teams up to this size try every assignment.
    max_repairs : int
        rounds of pair swaps for larger teams.
    greedy : bool, optional
        first join each kept configuration to the farthest later one the checker
        passes as it is (:func:`_greedy_jumps`): the long easy shortcuts in one batched
        check per kept configuration, where random pairs would need many attempts each
        (a long raw path of a large team has thousands of pairs, most of them refused).
        Default: for teams larger than ``exhaustive_up_to`` (small teams keep the
        thesis's random order, which ends a little shorter on the corridor).

    Returns
    -------
    ShortcutResult
        ``W`` is a new array, never longer (``metrics.length``) than the input.

    Raises
    ------
    ValueError
        if ``W`` is not a (r, n, 2) path or ``min_points < 2``.

    Examples
    --------
    >>> from swarmpath.scenario.io import scenario_from_mapping
    >>> scn = scenario_from_mapping({"world": {"bounds": [0, 0, 10, 10], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]},
    ...     "team": {"start": [[1, 1], [2, 1]]}, "constraints": {"min_separation": 0.5, "max_range": 4}})
    >>> W = np.array([[[1, 1], [2, 1]], [[1, 3], [2, 3]], [[4, 3], [5, 3]], [[4, 1], [5, 1]]], dtype=float)
    >>> out = shortcut(W, FeasibilityChecker(scn), rng=np.random.default_rng(0), min_points=2)
    >>> out.W.shape, round(metrics.length(out.W), 6)
    ((2, 2, 2), 6.0)
    """
    t0 = time.perf_counter()
    W = np.array(W, dtype=float)
    if W.ndim != 3 or W.shape[1:] != (checker.n, 2):
        raise ValueError(f"W must have shape (r, {checker.n}, 2), got {W.shape}")
    if min_points < 2:
        raise ValueError(f"min_points must be >= 2, got {min_points}")
    checks0 = checker.n_motion_checks
    n_iter = n_accepted = n_permuted = 0
    if greedy if greedy is not None else checker.n > exhaustive_up_to:
        W, n_accepted = _greedy_jumps(W, checker, min_points)
    tried = np.zeros((W.shape[0], W.shape[0]), dtype=bool)
    current_length = metrics.length(W)
    # Configuration pairs (by content) that found no assignment, and the budget they had:
    # a shortcut elsewhere clears ``tried`` but not what a pair's own ends decide, and a
    # smaller budget cannot find one either (every test of it is ``cost <= budget``).
    refused: dict[bytes, float] = {}
    while n_iter < max_iters and W.shape[0] > min_points:
        pair = _pick_pair(W.shape[0], min_points, tried, rng)
        if pair is None:
            break
        i, j = pair
        tried[i, j] = True
        n_iter += 1
        key = W[i].tobytes() + W[j].tobytes()
        budget = metrics.length(W[i : j + 1])
        if refused.get(key, -np.inf) >= budget:
            continue
        perm = _shortcut_assignment(W, i, j, checker, budget=budget, exhaustive_up_to=exhaustive_up_to,
                                    max_repairs=max_repairs)
        if perm is None:
            refused[key] = budget
            continue
        candidate = np.concatenate([W[: i + 1], W[j:][:, perm]])
        candidate_length = metrics.length(candidate)
        # Rounding in the sum may make a collinear shortcut a hair longer: refuse it.
        if candidate_length > current_length:
            continue
        W, current_length = candidate, candidate_length
        n_accepted += 1
        n_permuted += int(np.any(perm != np.arange(checker.n)))
        tried = np.zeros((W.shape[0], W.shape[0]), dtype=bool)
    return ShortcutResult(
        W=W,
        n_iter=n_iter,
        n_accepted=n_accepted,
        n_permuted=n_permuted,
        n_motion_checks=checker.n_motion_checks - checks0,
        time_s=time.perf_counter() - t0,
    )


def _greedy_jumps(W: np.ndarray, checker: FeasibilityChecker, min_points: int, *, batch: int = 16) -> tuple[np.ndarray, int]:
    """The path through the configurations kept by greedy jumps, and how many jumps.

    From configuration 0, the farthest later configuration whose straight segment the
    checker passes (the identity assignment) is kept next, and so on; the farthest
    ones are asked first, ``batch`` segments per call. A jump never lengthens the path
    (each MAV's straight segment is no longer than its way through the configurations
    left out), and the path keeps ``min_points`` configurations.
    """
    r = W.shape[0]
    keep, jumps, i = [0], 0, 0
    room = r - min_points  # configurations that may still be left out
    while i < r - 1:
        j = i + 1
        far = min(r - 1, i + 1 + room)
        for hi in range(far, i + 1, -batch):
            js = np.arange(hi, max(i + 1, hi - batch), -1)
            ok = checker.is_valid_motions(np.broadcast_to(W[i], (js.size,) + W[i].shape), W[js])
            if ok.any():
                j = int(js[int(np.argmax(ok))])
                break
        if j > i + 1 and metrics.length(W[[i, j]]) <= metrics.length(W[i : j + 1]):
            room -= j - i - 1
            jumps += 1
        else:
            j = i + 1
        keep.append(j)
        i = j
    return W[keep], jumps


def _pick_pair(r: int, min_points: int, tried: np.ndarray, rng: np.random.Generator) -> tuple[int, int] | None:
    """A random untried pair ``i < j`` that removes configurations but keeps min_points."""
    I, J = np.triu_indices(r, k=2)
    keep = (J - I - 1 <= r - min_points) & ~tried[I, J]
    if not keep.any():
        return None
    k = int(rng.integers(np.count_nonzero(keep)))
    return int(I[keep][k]), int(J[keep][k])


def _shortcut_assignment(
    W: np.ndarray, i: int, j: int, checker: FeasibilityChecker, *, budget: float, exhaustive_up_to: int,
    max_repairs: int,
) -> np.ndarray | None:
    """The assignment ``perm`` (MAV a flies to ``W[j, perm[a]]``) of a valid shortcut, or None.

    The identity is tried first; other assignments only when it fails on MAV-to-MAV
    rules alone (each MAV's own segment obeys bounds and obstacles), as in the thesis.
    Among valid assignments the shortest shortcut is chosen, and only one no longer
    than ``budget`` (the team's length from ``W[i]`` to ``W[j]``).
    """
    n = checker.n
    identity = np.arange(n)
    a, b = W[i], W[j]
    if checker.is_valid_motion(a, b):
        return identity
    if not checker.mav_motions_valid(a, b).all():
        return None
    dist = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)  # dist[a, target]
    own = _OwnMotions(a, b, checker)
    if n <= exhaustive_up_to:
        perms = np.array(list(itertools.permutations(range(n)))[1:], dtype=int).reshape(-1, n)
        return _best_valid(perms, a, b, dist, own.all(), budget, checker)
    return _repaired_assignment(a, b, dist, own, budget, checker, max_repairs=max_repairs)


class _OwnMotions:
    """Rules 1 and 2 of MAV-to-target segments ``a[m] -> b[t]``, asked for lazily.

    A large team's assignment search looks at a few entries per MAV of the ``n x n``
    table; each entry is decided by the checker once and remembered (-1: not asked).
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, checker: FeasibilityChecker):
        self.a, self.b, self.checker = a, b, checker
        n = a.shape[0]
        self.known = np.full((n, n), -1, dtype=np.int8)
        self.known[np.arange(n), np.arange(n)] = 1  # the identity's segments passed already

    def __call__(self, m: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Whether each MAV m may fly straight to target t (broadcast index arrays)."""
        m, t = np.broadcast_arrays(np.asarray(m), np.asarray(t))
        ask = self.known[m, t] < 0
        if ask.any():
            mm, tt = m[ask], t[ask]
            self.known[mm, tt] = self.checker.mav_motions_valid(self.a[mm], self.b[tt])
        return self.known[m, t] == 1

    def all(self) -> np.ndarray:
        n = self.known.shape[0]
        return self(np.arange(n)[:, None], np.arange(n)[None, :])


def _least_distance(dist: np.ndarray, own: _OwnMotions) -> np.ndarray | None:
    """The assignment of least total distance among those whose segments all obey rules
    1 and 2, or None. Solved with only the entries known to fail forbidden, its segments
    checked, and solved again until they pass: the optimum of a relaxation that turns
    out feasible is the optimum. Where a segment fails, the segments of that MAV to the
    targets near its target, and of the MAVs near it to that target, are asked too (an
    obstacle blocks a band of similar segments: fields-200's fallbacks to the whole table
    took 12-40 solves one failure at a time, 2-6 so, the same optima). After
    ``_LAZY_SOLVES`` solves the whole table is asked."""
    n = dist.shape[0]
    rows = np.arange(n)
    k = min(_BAND, n)
    near_target = near_mav = None
    for attempt in range(_LAZY_SOLVES + 1):
        if attempt == _LAZY_SOLVES:
            own.all()
        _, perm = linear_sum_assignment(np.where(own.known == 0, _FORBIDDEN, dist))
        if (own.known[rows, perm] == 0).any():
            return None  # every assignment uses a segment known to fail
        ok = own(rows, perm)
        if ok.all():
            return perm
        if near_target is None:
            near_target = cKDTree(own.b).query(own.b, k=k)[1].reshape(n, k)
            near_mav = cKDTree(own.a).query(own.a, k=k)[1].reshape(n, k)
        m, t = rows[~ok], perm[~ok]
        own(np.repeat(m, k), near_target[t].reshape(-1))
        own(near_mav[m].reshape(-1), np.repeat(t, k))
    return None


def _best_valid(perms, a, b, dist, own_ok, budget, checker) -> np.ndarray | None:
    """The shortest of the candidate assignments (rows of ``perms``) that the checker passes."""
    if perms.shape[0] == 0:
        return None
    rows = np.arange(perms.shape[1])
    cost = dist[rows, perms].sum(axis=1)
    keep = own_ok[rows, perms].all(axis=1) & (cost <= budget)
    perms, cost = perms[keep], cost[keep]
    if perms.shape[0] == 0:
        return None
    perms = perms[np.argsort(cost, kind="stable")]
    ok = checker.is_valid_motions(np.broadcast_to(a, (perms.shape[0],) + a.shape), b[perms])
    return perms[int(np.argmax(ok))] if ok.any() else None


def _repaired_assignment(a, b, dist, own, budget, checker, *, max_repairs: int) -> np.ndarray | None:
    """Least-distance assignment, then greedy swaps of targets between MAVs that collide.

    Each round proposes, for every pair that breaks separation along the segment, the
    swap of the two MAVs' targets and the swaps of each with its nearest other MAVs,
    keeps the proposal with the fewest separation failures (then the shortest), and
    stops when the checker passes it or no proposal helps. A swap changes only the
    pairs of its two MAVs, so a proposal's failures are the round's less those of its
    two MAVs plus theirs after the swap, found by the checker among the MAVs whose
    segments come near (:meth:`~FeasibilityChecker.separation_breaks`), not all pairs.
    A pair whose MAVs keep their targets stays broken, so the search ends as soon as the
    rounds left cannot swap enough MAVs to cover every broken pair.
    """
    n = a.shape[0]
    perm = _least_distance(dist, own)
    if perm is None:
        return None
    I, J = pair_indices(n)
    near = cKDTree(a).query(a, k=min(4, n))[1][:, 1:]  # each MAV's nearest others
    for done in range(max_repairs + 1):
        pair_bad = ~checker.pair_motions_valid(a[I], b[perm][I], a[J], b[perm][J])
        bad = np.flatnonzero(pair_bad)
        if bad.size == 0:
            # The checker's full verdict; localization alone may fail, which swaps of
            # colliding MAVs do not address.
            ok = dist[np.arange(n), perm].sum() <= budget and checker.is_valid_motion(a, b[perm])
            return perm if ok else None
        left = max_repairs - done  # swaps still to come, each of two MAVs
        bad_of = np.bincount(I[bad], minlength=n) + np.bincount(J[bad], minlength=n)  # broken pairs per MAV
        if bad.size > np.sort(bad_of)[n - min(n, 2 * left):].sum():
            return None
        X, Y = _swap_candidates(I[bad], J[bad], near, n)
        keep = own(X, perm[Y]) & own(Y, perm[X])
        X, Y = X[keep], Y[keep]
        if X.size == 0:
            return None
        proposals = np.repeat(perm[None], X.size, axis=0)
        proposals[np.arange(X.size), X], proposals[np.arange(X.size), Y] = perm[Y], perm[X]
        fails = _swap_failures(a, b, perm, pair_bad, bad_of, X, Y, checker)
        costs = dist[np.arange(n), proposals].sum(axis=1)
        k = int(np.lexsort((costs, fails))[0])
        if fails[k] >= bad.size:
            return None
        perm = proposals[k]
    return None


def _swap_candidates(bi: np.ndarray, bj: np.ndarray, near: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique swaps ``X < Y``: the broken pairs ``(bi, bj)`` and each of their MAVs
    with its nearest others (``near``, (n, k))."""
    mavs = np.unique(np.concatenate([bi, bj]))
    m = np.repeat(mavs, near.shape[1])
    o = near[mavs].reshape(-1)
    keep = o != m
    x = np.concatenate([bi, np.minimum(m, o)[keep]])
    y = np.concatenate([bj, np.maximum(m, o)[keep]])
    code = np.unique(x * n + y)
    return code // n, code % n


def _swap_failures(a, b, perm, pair_bad, bad_of, X, Y, checker) -> np.ndarray:
    """Separation failures of ``perm`` with the targets of MAVs X[k] and Y[k] swapped, (K,).

    ``bad_of`` (n,) counts the broken pairs of ``perm`` each MAV is in."""
    n = a.shape[0]
    K = X.size
    both = pair_bad[_pair_index(np.minimum(X, Y), np.maximum(X, Y), n)]
    before = bad_of[X] + bad_of[Y] - both
    # After the swap: X and Y with their new targets against every other MAV o (on its
    # own target), and the pair (X, Y) with both new targets.
    M = np.concatenate([X, Y])  # (2K,) the moved MAVs, row r of proposal r % K
    T = b[perm[np.concatenate([Y, X])]]  # their new targets
    r, o = checker.separation_breaks(a[M], T, a, b[perm])
    other = (o != X[r % K]) & (o != Y[r % K])
    count = np.bincount(r[other] % K, minlength=K)
    count += ~checker.pair_motions_valid(a[X], T[:K], a[Y], T[K:])
    return np.count_nonzero(pair_bad) - before + count


def _pair_index(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """Position of the pairs ``i < j`` in :func:`~swarmpath.geometry.primitives.pair_indices`."""
    return i * n - i * (i + 1) // 2 + (j - i - 1)
