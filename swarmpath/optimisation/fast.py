"""Exact length minimisation by interior-point rounds, each certified by the checker.

Hobza (2015, section 4.3) minimised the team's length with Nelder-Mead and a NaN
penalty. Here each round

1. builds a smooth model of the problem around the last certified path
   (:class:`~swarmpath.optimisation.model.LengthModel`: length objective, box bounds,
   closed-form separation along each segment, localization edges kept at both ends of
   each segment, clearance of MAV segments from convex obstacle pieces; analytic first
   and second derivatives; a trust region),
2. solves it by a primal-dual log-barrier Newton method
   (:func:`~swarmpath.optimisation.barrier.solve_barrier`),
3. lets the exact checker judge the result: a candidate it rejects is backed off towards
   the certified path segment by segment (:func:`~swarmpath.optimisation.refine.back_off`)
   and the trust radius shrinks,
4. inserts a configuration where a MAV's segment presses on an obstacle corner or on
   another MAV mid-segment, so that the path can bend there in the next round.

At the end, configurations whose neighbours the checker joins directly are pruned.

A team of more than ``_GROUP`` MAVs solves each round in spatial groups, one after the
other, the others held where they are (steps 1 to 4 per group): a Newton system's cost
grows with the cube of the MAVs it moves, the team's length is a sum over its MAVs, and
only the rules of nearby pairs couple them.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation.barrier import BLOCKS_FROM_TEAM, solve_barrier
from swarmpath.optimisation.features import ConvexPieces, convex_pieces
from swarmpath.optimisation.model import LengthModel, localization_edges
from swarmpath.optimisation.refine import back_off, prune, split_for_localization, subdivide
from swarmpath.optimisation.result import OptimisationResult, Status

#: Barrier weight of the first round (the objective is scaled to about 1) ...
_MU_FIRST = 1e-3
#: ... and of later rounds, which start next to their active constraints. Teams of
#: BLOCKS_FROM_TEAM MAVs or more start with it too: the objective is the length scaled to
#: 1, so a contact's dual estimate is about 1 / L per metre and the barrier keeps the
#: iterates about mu L from their limits. The first round's weight keeps a 3-MAV path of
#: 90 m 9 cm away, fields-200's shortcut path (16.4 km) 16 m: that round took 29 Newton
#: steps for 0.5 % of the length, with the later weight 31 steps for 5.8 %.
_MU_LATER = 1e-6
#: A contact is worth a new configuration when relaxing it by 1 m would save this
#: much length, m (its dual estimate).
_MIN_FORCE = 1e-3
#: ... and when the pressing MAV's own segment has no configuration within this of the
#: contact, m (nearer, it bends there). Each configuration costs every MAV's variables:
#: on fields-50's shortcut path (68 configurations) the first minimisation inserted up
#: to 144 and took 44 CPU s to 4590.3 m; with 0.5 m 15 s to 4586.6 m (plaza-20 10.8 ->
#: 5.0 s, 1094.30 -> 1094.17 m; the 3-MAV cases within 0.3 mm, forest-10's 5
#: configurations 2.6 cm longer). For teams of BLOCKS_FROM_TEAM MAVs or more only: on small
#: maps the room is coarse (a 5 x 3 m test map's margined 2-MAV plan came out 5 % longer and
#: failed its flights), and small teams' configurations are cheap.
_BEND_ROOM = 0.5
#: Large teams end the minimisation after a round that gains less than this share of the
#: length (:func:`minimise_fast`'s ``stop_gain``): their rounds are cut short by the guard
#: (pairs the model leaves out come close), so the rule for small teams (a round whose
#: optimum the checker passes as it is) never ends them, and each later round gains less
#: (fields-200's shortcut path: after round 7 gained 0.07 %, rounds 8 to 12 gained 0.05 to
#: 0.02 % each, 132 of its 251 Newton steps for 24 m of 15113 m).
_STOP_GAIN = 1e-3
#: Most MAVs one barrier solve moves (:func:`minimise_fast`'s ``group``). A Newton system
#: of m free MAVs over r configurations costs r (2 m)^3 / 3 flops and more (its 2m x 2m
#: blocks fill in: the Schur complement of one configuration on the next is dense), so
#: a larger team's round solves spatial groups of at most this many in turn, the others
#: held where they are (their lengths do not couple: only the rules of nearby pairs do).
_GROUP = 128


def minimise_fast(
    W: np.ndarray,
    checker: FeasibilityChecker,
    *,
    max_rounds: int = 12,
    trust: float = 4.0,
    margin: float = 1e-4,
    tol: float = 1e-4,
    insert: bool = True,
    max_configs: int | None = None,
    contact: float = 1e-2,
    max_newton: int = 150,
    step_cap: float = 1.0,
    time_limit_s: float | None = None,
    room: float | None = None,
    prune_rounds: bool | None = None,
    stop_gain: float | None = None,
    group: int | None = None,
) -> OptimisationResult:
    """Minimise the team's length, start and end fixed, every rule kept exactly.

    Parameters
    ----------
    W : (r, n, 2) array
        feasible joint path, m; not modified.
    checker : FeasibilityChecker
        certifies every path kept.
    max_rounds : int
        most rounds (each one barrier solve and one certification).
    trust : float
        initial trust radius, m: how far a coordinate may move in one round.
    margin : float
        safety margin added to every distance limit of the model, m.
    tol : float
        stop when a round that inserted nothing shortened the path by less than
        ``tol`` times its length.
    insert : bool
        insert configurations where segments press on obstacles or on other MAVs
        mid-segment, and prune redundant ones at the end.
    room : float, optional
        insert only where the pressing MAV's segment has no configuration within this
        of the contact, m; default ``_BEND_ROOM`` for teams of
        :data:`~.barrier.BLOCKS_FROM_TEAM` MAVs or more, else 0.
    prune_rounds : bool, optional
        prune after every round that gained, not only at the end (with ``insert``);
        default: for teams of :data:`~.barrier.BLOCKS_FROM_TEAM` MAVs or more, whose
        configurations each add a dense 2n x 2n block to every Newton system (fields-100's
        shortcut path, 12 rounds: 357 -> 126 CPU s, 125 -> 90 configurations, 1.0230 ->
        1.0197 times the lower bound; fields-50 15.6 -> 8.4 s, 4586.6 -> 4582.9 m; on
        small teams it costs length: the corridor's 10 configurations 6 cm).
    stop_gain : float, optional
        an early stop: end after a round that shortened the path by less than this share
        of its length, even one the guard cut short (the next might gain more); default
        ``_STOP_GAIN`` for teams of :data:`~.barrier.BLOCKS_FROM_TEAM` MAVs or more, else
        none (0).
    group : int, optional
        most MAVs whose positions one barrier solve moves (default ``_GROUP``): a larger
        team's round solves spatial groups of them in turn, the others held where they
        are (:func:`spatial_groups`).
    max_configs : int, optional
        most configurations the path may grow to; default ``2 r + 8``.
    contact : float
        a constraint within this much of its limit counts as pressing, m.
    max_newton : int
        Newton steps per round.
    step_cap : float
        most a MAV position moves in one Newton step, m.
    time_limit_s : float, optional
        stop after the round that crosses this wall-clock budget, s.

    Returns
    -------
    OptimisationResult
        the path is certified by the checker and never longer than the input;
        ``n_iter`` counts rounds.

    Raises
    ------
    ValueError
        if ``W`` is not a (r, n, 2) path feasible for ``checker``.
    """
    t0 = time.perf_counter()
    W = np.array(W, dtype=float)
    checks0 = checker.n_motion_checks
    if W.ndim != 3 or W.shape[1:] != (checker.n, 2):
        raise ValueError(f"W must have shape (r, {checker.n}, 2), got {W.shape}")
    if not checker.is_valid_path(W):
        raise ValueError("W is infeasible: the minimiser needs a certified path to start from")
    before = metrics.length(W)
    newton = 0  # Newton systems solved, all rounds
    max_configs = max_configs or 2 * W.shape[0] + 8
    if prune_rounds is None:
        prune_rounds = checker.n >= BLOCKS_FROM_TEAM
    if room is None:
        room = _BEND_ROOM if checker.n >= BLOCKS_FROM_TEAM else 0.0
    if stop_gain is None:
        stop_gain = _STOP_GAIN if checker.n >= BLOCKS_FROM_TEAM else 0.0
    mu_first = _MU_LATER if checker.n >= BLOCKS_FROM_TEAM else _MU_FIRST

    def result(best, status, message, rounds):
        return OptimisationResult(
            W=best,
            success=status is Status.CONVERGED,
            status=status,
            message=message,
            n_iter=rounds,
            n_motion_checks=checker.n_motion_checks - checks0,
            time_s=time.perf_counter() - t0,
            length_before=before,
            length_after=metrics.length(best),
            n_newton=newton,
        )

    if W.shape[0] <= 2:
        return result(W, Status.NO_IMPROVEMENT, "no interior configuration to move", 0)
    pieces = convex_pieces(checker)
    cert = W
    status, message, rounds = Status.MAX_ITERATIONS, f"stopped after {max_rounds} rounds", 0
    idle = 0  # rounds in a row that gained at most tol
    trusts = np.full(checker.n, float(trust))  # each MAV's trust radius, halved where the checker refuses
    group = group or _GROUP
    for rounds in range(1, max_rounds + 1):
        gain = 0.0  # the solves' gains (inserting keeps the motion, and the length)
        lost = False  # no localization graph to keep
        passed = settled = True  # every solve's candidate passed as it was / settled its problem
        guarded = False
        new = np.zeros(cert.shape[0], dtype=bool)  # configurations this round inserted after a solve
        for free in spatial_groups(cert, group, rounds):
            # The first round also inserts where the input already presses (shortcuts
            # tend to graze obstacle corners); later ones insert where the solve pressed.
            before_split = cert
            cert, model = _round_model(
                cert, checker, pieces, trust=float(trusts[free].min()), margin=margin,
                contact=contact if insert and rounds == 1 else None, max_configs=max_configs, room=room, free=free,
            )
            if model is None:
                lost = True
                break
            new = _carry(new, before_split, cert, False)
            solved = solve_barrier(
                model, mu0=mu_first if rounds == 1 else _MU_LATER, max_newton=max_newton, step_cap=step_cap
            )
            newton += solved.n_newton
            candidate = model.path(solved.x)
            kept = back_off(cert, candidate, checker)
            if kept is not candidate:
                trusts[free] *= 0.5
            if metrics.length(kept) < metrics.length(cert):
                gain += metrics.length(cert) - metrics.length(kept)
                cert = kept
            if insert and cert.shape[0] < max_configs:
                found = model.contacts(solved.x, within=contact, z=solved.z, min_force=_MIN_FORCE, room=room)
                finer = _subdivided(cert, checker, found, max_configs)
                new = _carry(new, cert, finer, True)
                cert = finer
            # A solve settles its problem when its model's optimum passed the checker as
            # it was, inside the trust box: the next round's model would pose the same
            # problem (but for its choice of localization edges) and find the same optimum.
            passed &= kept is candidate
            settled &= solved.converged and kept is candidate and not model.at_trust_edge(solved.x)
            guarded |= solved.guarded
        if lost:
            status, message = Status.CONVERGED, f"no localization graph to keep after {rounds - 1} rounds"
            break
        inserted = bool(new.any())
        idle = idle + 1 if gain <= tol * metrics.length(cert) else 0
        # A round that gained nothing because the checker refused its candidate is not
        # the end: the trust radius has halved, and the next round may be certified.
        if (settled or (idle and passed)) and not inserted and not guarded:
            status, message = Status.CONVERGED, f"converged in {rounds} rounds"
            break
        # Two rounds in a row that gained nothing, configurations inserted or not: the
        # checker keeps refusing what the model offers here, and more vertices do not help.
        if idle >= 2:
            status, message = Status.CONVERGED, f"no gain in rounds {rounds - 1} and {rounds}"
            break
        # The early stop, where the checker passed the round's candidates as they were
        # (one it refused is not the end: the trust radius has halved).
        if passed and gain < stop_gain * metrics.length(cert):
            status, message = Status.CONVERGED, f"round {rounds} gained less than {stop_gain:g} of the length"
            break
        if prune_rounds and insert and gain > 0:
            # Configurations the round has made redundant cost the next rounds' systems;
            # those just inserted stay for the next round to bend at.
            cert = prune(cert, checker, keep=new)
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            status, message = Status.TIME_LIMIT, f"time limit after {rounds} rounds"
            break
    if insert:
        cert = prune(cert, checker)
    # Every path kept was certified on the way; one last word from the checker costs
    # one call and makes the promise independent of the bookkeeping above.
    if metrics.length(cert) >= before or not checker.is_valid_path(cert):
        return result(W, Status.NO_IMPROVEMENT, "nothing shorter was certified", rounds)
    return result(cert, status, message, rounds)


def _round_model(
    cert: np.ndarray,
    checker: FeasibilityChecker,
    pieces: ConvexPieces,
    *,
    trust: float,
    margin: float,
    contact: float | None,
    max_configs: int,
    room: float = 0.0,
    free: np.ndarray | None = None,
) -> tuple[np.ndarray, LengthModel | None]:
    """The path and model of the next round, after the splits (and insertions) it needs.

    Segments whose localization relies on edges that change along them are split first.
    With ``contact``, configurations are inserted where the path already presses
    within ``contact`` of a limit mid-segment. Returns ``(cert, None)`` when no
    localization graph can be kept (rule 4 would be beyond the model).
    """
    graph = localization_edges(cert, checker)
    if graph is None:
        finer = split_for_localization(cert, checker)
        graph = localization_edges(finer, checker) if checker.is_valid_path(finer) else None
        if graph is None:
            return cert, None
        cert = finer
    model = LengthModel(cert, checker, pieces, graph, trust=trust, margin=margin, free=free)
    if contact is None:
        return cert, model
    finer = _subdivided(cert, checker, model.contacts(model.x0, within=contact, room=room), max_configs)
    graph = localization_edges(finer, checker) if finer is not cert else None
    if graph is None:
        return cert, model
    return finer, LengthModel(finer, checker, pieces, graph, trust=trust, margin=margin, free=free)


def _subdivided(cert: np.ndarray, checker: FeasibilityChecker, found, max_configs: int) -> np.ndarray:
    """``cert`` with configurations inserted at the contacts found, most pressing first.

    Returns ``cert`` itself when there is nothing (or no room) to insert, or when
    rounding would make the subdivided path fail the checker.
    """
    room = max_configs - cert.shape[0]
    found = sorted(found)[: max(room, 0)]
    if not found:
        return cert
    cuts: dict[int, list[float]] = {}
    for _, k, s in found:
        cuts.setdefault(k, []).append(s)
    finer = subdivide(cert, cuts)
    # Subdividing keeps the motion, but rounding must not make it fail the checker.
    return finer if finer.shape[0] > cert.shape[0] and checker.is_valid_path(finer) else cert


def spatial_groups(W: np.ndarray, size: int, turn: int = 0) -> list[np.ndarray]:
    """The team split into 2^d groups of at most ``size`` MAVs each (d as small as that
    allows; one group of all when the team fits), by halving at the median of the MAVs'
    mean positions along ``W``, across x and y in turn. ``turn`` picks the axis of the
    first cut (x when even), so that MAVs on one round's border are inside a group in the
    next. Each group sorted; together they are every MAV once.
    """
    n = W.shape[1]
    groups = [np.arange(n)]
    centre = W.mean(axis=0)
    axis = turn % 2
    while max(len(g) for g in groups) > size:
        groups = [half for g in groups for half in np.array_split(g[np.argsort(centre[g, axis], kind="stable")], 2)]
        axis = 1 - axis
    return [np.sort(g) for g in groups]


def _carry(mask: np.ndarray, W: np.ndarray, finer: np.ndarray, mark: bool) -> np.ndarray:
    """``mask`` over the configurations of W, carried to ``finer`` (W subdivided): the
    configurations ``finer`` adds get ``mark``."""
    if finer is W:
        return mask
    added = _inserted(W, finer)
    out = np.full(finer.shape[0], mark)
    if (~added).sum() == len(mask):  # else (an inserted copy of a configuration) the marks go
        out[~added] = mask
    return out


def _inserted(W: np.ndarray, finer: np.ndarray) -> np.ndarray:
    """Which configurations of ``finer`` (``W`` subdivided) are new: (r',) bool."""
    new = np.ones(finer.shape[0], dtype=bool)
    j = 0
    for k in range(finer.shape[0]):
        if j < W.shape[0] and np.array_equal(finer[k], W[j]):
            new[k], j = False, j + 1
    return new


@functools.cache
def warm_up() -> None:
    """Compile the kernels of :mod:`.kernels` (or load them from Numba's cache, about
    0.2 s) on a tiny problem, once per process, so that a first real call pays neither."""
    from swarmpath.scenario.io import scenario_from_mapping

    scenario = scenario_from_mapping({
        "world": {"bounds": [0, 0, 10, 10], "obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]},
        "team": {"start": [[1, 1], [2, 1]]},
        "constraints": {"min_separation": 0.5, "max_range": 4},
    })
    W = np.array([[[1, 1], [2, 1]], [[2, 3], [3, 3]], [[7, 2], [8, 2]], [[8, 8], [9, 8]]], dtype=float)
    minimise_fast(W, FeasibilityChecker(scenario))
