"""The seed planner: RRT over joint configurations, then a greedy coverage search.

Hobza 2015, "Multiple Trajectory Smoothing for Teams of Closely Cooperating MAVs",
section 4.1, after Saska et al., ICUAS 2014. There is no goal configuration: the team
looks for a place where its cameras watch as much of the goal areas as possible.

Exploration phase
    Each iteration draws a random point P and expands the tree node nearest to it.
    *Nearest* is by the team centroid (Euclidean, m): P is a point of the plane, not a
    joint configuration, and the centroid is the team's position as a whole; a 2-d
    query is also cheap for any team size. From the node every MAV has k candidate
    steps of length d (:mod:`swarmpath.planning.steps`, thesis eqs 3-4), headings
    relative to the one it arrived with (at the root: its heading towards its target).
    The MAV nearest to P chooses first, the candidate nearest to its target; then the
    others by distance to P, each among the candidates compatible with the choices so
    far (rules 1-2 for itself, separation from those already chosen), again nearest to
    its target. The new configuration joins the tree only if the checker accepts the
    whole joint segment (all rules, localization included).

    *Target* (``targets``): the thesis sends every MAV towards P itself. Over a long
    path this draws the team onto the sample points: it contracts until separation
    jams it. By default (``formation``) MAV i aims at ``P + (x_i - centroid)``
    instead: the team translates towards P and keeps the spacing it had. Measured on
    fields-50 (50 MAVs, 10 seeds): first goal contact after a median of 1550
    iterations against 2250 with ``point``; with a goal bias of 0.1, ``point`` did not
    reach the goal within 6000 iterations in 4 seeds of 10 (``formation``: 10 of 10).

    *Goal bias* (``goal_bias``, default 0 as in the thesis): a share of the points
    may be drawn inside the goal areas, as in goal-biased RRT.

    *Batches* (``batch``): B points are expanded per round, their nearest nodes found
    in the tree as it was before the round, their candidate checks and their joint
    segments each asked of the checker in one call. Within a round the MAVs choose in
    one array loop over the n ranks for all B expansions.

    *Duplicates*: a node's children are fixed by the candidates the MAVs pick, so a
    repeated pick (or one the checker already refused) is skipped, never re-added.

Coverage phase
    Once ``coverage_start`` iterations are spent and some node has a footprint on a
    goal area, the search continues from the node of highest coverage value as a
    chain: at each iteration every MAV, in a random order, picks the compatible
    candidate step that raises ``coverage_value`` (the integral of ``log2(1 + c)``) the
    most, given the steps chosen before it and the present positions of the rest
    (exact gains, :mod:`swarmpath.planning.coverage`); when none raises it, a random
    compatible step. Where the thesis is silent or the literal rule fails, these
    choices were made (each one fixed a failure measured on the bundled scenarios):

    * *random steps keep the value*: the random step is drawn among those that do not
      lower the coverage value. A MAV whose footprint is already well placed would
      otherwise wander off the goal area, and away from the team, at every iteration;
    * *heading for the goal*: a MAV whose own footprint sees no goal area cannot raise
      the value by one step; it takes the compatible step nearest to the goal region,
      so that the whole team is drawn in rather than left to a random walk (with
      random steps instead, median coverage over ideal fell to 0.80, 0.62 and 0.25 on
      forest-10, plaza-20 and fields-50);
    * *hovering*: a MAV with no compatible (or no value-keeping) step stays where it
      is, and a step is compatible only if it also keeps its distance from the MAVs yet
      to choose, where they stand, so staying stays possible for each of them. With
      every MAV forced to move, one MAV of fifty boxed in by its neighbours vetoed the
      joint step and the team deadlocked within a few iterations;
    * *turning on the spot*: a MAV that hovered has no heading; its next fan of k
      candidates covers the full circle (a stopped multirotor may leave in any
      direction; kept, the old heading pinned MAVs facing a wall there for good);
    * *several proposals*: ``coverage_proposals`` joint steps (different random orders)
      go to the checker in one call, and the feasible one of highest value is kept.

    The phase ends when the budget is spent, when no proposal is feasible ``patience``
    iterations in a row (deadlock), when the best value has not risen for ``stall``
    iterations, or when it reaches n times the footprint area (disjoint footprints all
    inside the goal: nothing left to gain). The result is the node of highest coverage
    value in the whole tree and the path back to the root.
"""

from __future__ import annotations

import time

import numpy as np

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.planning.base import PlanResult, PlanStatus
from swarmpath.planning.config import PlannerConfig
from swarmpath.planning.coverage import CoverageModel
from swarmpath.planning.steps import best_of, candidate_steps, choose_steps, heading_offsets, steps_at
from swarmpath.planning.tree import Tree

#: A step "raises" the coverage value when it adds more than this, m^2 (float noise below).
GAIN_EPS = 1e-9


def plan(scenario, checker, *, rng: np.random.Generator | None = None, config: PlannerConfig | None = None) -> PlanResult:
    """Plan a feasible seed path for the whole team (Hobza 2015, section 4.1).

    Parameters
    ----------
    scenario : Scenario
    checker : FeasibilityChecker
        built on ``scenario``; the only judge of every motion kept.
    rng : numpy.random.Generator, optional
        source of all randomness; default ``np.random.default_rng(config.seed)``.
        The same generator state and config give the same result.
    config : PlannerConfig, optional
        default ``PlannerConfig.from_scenario(scenario)``.

    Returns
    -------
    PlanResult
        ``W`` (r, n, 2) from ``team.start`` to the tree node of highest coverage value.

    Raises
    ------
    SwarmpathError
        if ``team.start`` is infeasible, or no goal area is reached within
        ``planner.iterations``.

    Examples
    --------
    >>> from pathlib import Path
    >>> import swarmpath
    >>> from swarmpath.scenario.io import load_scenario
    >>> from swarmpath.geometry.feasibility import FeasibilityChecker
    >>> s = load_scenario(Path(swarmpath.__file__).parent / "scenarios" / "corridor.yaml")
    >>> checker = FeasibilityChecker(s)
    >>> result = plan(s, checker, rng=np.random.default_rng(0))
    >>> bool(checker.is_valid_path(result.W)), result.reached_goal
    (True, True)
    """
    config = config if config is not None else PlannerConfig.from_scenario(scenario)
    rng = rng if rng is not None else np.random.default_rng(config.seed)
    return _Search(scenario, checker, config, rng).run()


class RRTPlanner:
    """:class:`~swarmpath.planning.base.Planner` implementation wrapping :func:`plan`."""

    def plan(self, scenario, checker, *, rng=None, config=None) -> PlanResult:
        """See :func:`plan`."""
        return plan(scenario, checker, rng=rng, config=config)


class _Search:
    """State of one planner run: the tree, the budget, the counters."""

    def __init__(self, scenario, checker, config: PlannerConfig, rng: np.random.Generator):
        self.t0 = time.perf_counter()
        self.scenario = scenario
        self.checker = checker
        self.config = config
        self.rng = rng
        self.checks0 = checker.n_motion_checks
        start = np.asarray(scenario.team.start, dtype=float)
        if not checker.is_valid_config(start):
            v = checker.config_violations(start)[0]
            raise SwarmpathError(f"{scenario.source}: team.start is infeasible: {v.describe(with_index=False)}")
        self.n = scenario.n
        self.tree = Tree(start)
        self.cov = CoverageModel(scenario)
        self.offsets = heading_offsets(config.branching, config.heading_spread)
        self.lo, self.hi = checker.lower, checker.upper
        self.iterations = 0
        self._record(np.array([0]))

    # ------------------------------------------------------------------ driver

    def run(self) -> PlanResult:
        cfg = self.config
        while self.iterations < cfg.iterations:
            if self.iterations >= cfg.coverage_start and self.tree.touches[: self.tree.size].any():
                break
            self._explore(min(cfg.batch, cfg.iterations - self.iterations))
        status = PlanStatus.BUDGET
        if self.tree.touches[: self.tree.size].any():
            status = self._cover()
        return self._result(status)

    def _record(self, idx: np.ndarray) -> None:
        """Whether new nodes see a goal area, and the coverage value of those that do."""
        Q = self.tree.nodes[idx]
        t = self.cov.touches(Q)
        self.tree.touches[idx] = t
        if t.any():
            self.tree.value[idx[t]] = self.cov.values(Q[t])

    # ------------------------------------------------------------------ exploration

    def _sample(self, B: int) -> np.ndarray:
        P = self.lo + self.rng.random((B, 2)) * (self.hi - self.lo)
        goal = self.rng.random(B) < self.config.goal_bias
        if goal.any():
            P[goal] = self._sample_goal(int(goal.sum()))
        return P

    def _sample_goal(self, m: int) -> np.ndarray:
        """m points uniform in the goal region (clipped to the bounds)."""
        rects = self.cov.rects
        if rects is not None:
            area = (rects[:, 2] - rects[:, 0]) * (rects[:, 3] - rects[:, 1])
            r = self.rng.choice(len(rects), size=m, p=area / area.sum())
            P = rects[r, :2] + self.rng.random((m, 2)) * (rects[r, 2:] - rects[r, :2])
        else:
            x0, y0, x1, y1 = self.cov.goal.bounds
            got = np.empty((0, 2))
            while len(got) < m:  # rejection in the bounding box
                cand = np.array([x0, y0]) + self.rng.random((4 * m, 2)) * np.array([x1 - x0, y1 - y0])
                got = np.concatenate([got, cand[self.cov.goal_distance(cand) == 0]])
            P = got[:m]
        return np.clip(P, self.lo, self.hi)

    def _explore(self, B: int) -> None:
        """Expand the nodes nearest to B random points (one round of the thesis's RRT)."""
        tree, checker, cfg = self.tree, self.checker, self.config
        P = self._sample(B)
        near = tree.nearest(P)
        X = tree.nodes[near]  # (B, n, 2)
        if cfg.targets == "formation":
            T = P[:, None, :] + (X - X.mean(axis=1, keepdims=True))
        else:
            T = np.broadcast_to(P[:, None, :], X.shape)
        H = tree.heading[near]
        root = np.isnan(H)
        if root.any():
            to_target = np.arctan2(T[..., 1] - X[..., 1], T[..., 0] - X[..., 0])
            H = np.where(root, to_target, H)
        C, A = candidate_steps(X, H, cfg.step, self.offsets)
        k = self.offsets.size
        valid = checker.mav_motions_valid(np.repeat(X, k, axis=1).reshape(-1, 2), C.reshape(-1, 2)).reshape(B, self.n, k)
        score = np.linalg.norm(C - T[:, :, None, :], axis=-1)  # (B, n, k)
        order = np.argsort(np.linalg.norm(X - P[:, None, :], axis=-1), axis=1, kind="stable")
        rows = np.arange(B)

        def nearest_to_target(i, ok, Y):
            return best_of(score[rows, i], ok)

        Y, choice, alive = choose_steps(checker, X, C, valid, order, nearest_to_target)
        for b in np.flatnonzero(alive):
            alive[b] = tree.is_new_child(near[b], choice[b])
        idx = np.flatnonzero(alive)
        if idx.size:
            idx = idx[checker.is_valid_motions(X[idx], Y[idx])]
        if idx.size:
            heading = np.take_along_axis(A[idx], choice[idx][..., None], axis=2)[..., 0]
            self._record(tree.add(Y[idx], near[idx], heading))
        self.iterations += B

    # ------------------------------------------------------------------ coverage

    def _cover(self) -> PlanStatus:
        """Greedy coverage steps from the best node until ideal, deadlock, stall or budget."""
        tree, cfg = self.tree, self.config
        head = int(np.argmax(tree.value[: tree.size]))
        best = float(tree.value[head])
        fails = since_best = 0
        while self.iterations < cfg.iterations:
            if best >= self.cov.ideal - GAIN_EPS:
                return PlanStatus.IDEAL
            if cfg.stall and since_best >= cfg.stall:
                return PlanStatus.STALLED
            self.iterations += 1
            since_best += 1
            new = self._coverage_step(head)
            if new is None:
                fails += 1
                if fails >= cfg.patience:
                    return PlanStatus.DEADLOCK
                continue
            fails = 0
            head = new
            if tree.value[head] > best + GAIN_EPS:
                best, since_best = float(tree.value[head]), 0
        return PlanStatus.BUDGET

    def _coverage_step(self, head: int) -> int | None:
        """One joint coverage step from node ``head``: the new node, or None if none was feasible."""
        tree, checker, cov, cfg = self.tree, self.checker, self.cov, self.config
        n, k, R = self.n, self.offsets.size, cfg.coverage_proposals
        rows = np.arange(R)
        x, h = tree.nodes[head], tree.heading[head]
        A1 = h[:, None] + self.offsets  # (n, k)
        free = np.isnan(h)  # at the root, or stopped: it may leave in any direction
        if free.any():
            A1[free] = self.rng.uniform(-np.pi, np.pi, (int(free.sum()), 1)) + 2 * np.pi * np.arange(k) / k
        C1 = steps_at(x[:, None, :], A1, cfg.step)  # (n, k, 2)
        valid1 = checker.mav_motions_valid(np.repeat(x, k, axis=0), C1.reshape(-1, 2)).reshape(n, k)
        X = np.broadcast_to(x, (R, n, 2))
        C = np.broadcast_to(C1, (R, n, k, 2))
        valid = np.broadcast_to(valid1, (R, n, k))
        order = np.argsort(self.rng.random((R, n)), axis=1)
        noise = self.rng.random((R, n, k))
        dist = cov.goal_distance(C1)  # (n, k)
        not_self = ~np.eye(n, dtype=bool)

        def most_gain(i, ok, Y):
            here = np.concatenate([C[rows, i], X[rows, i][:, None]], axis=1)  # (R, k + 1, 2)
            g = cov.gains(here.reshape(-1, 2), np.repeat(Y, k + 1, axis=0), np.repeat(not_self[i], k + 1, axis=0))
            g = g.reshape(R, k + 1)
            delta = g[:, :k] - g[:, k:]  # change of the whole configuration's value
            raises = ok & (delta > GAIN_EPS)
            c_gain = np.argmax(np.where(raises, delta, -np.inf), axis=1)
            c_seek = best_of(dist[i], ok)  # no goal under its footprint: head for the goal
            c_rand = best_of(noise[rows, i], ok & (delta >= -GAIN_EPS))  # -1: none keeps the value, hover
            c = np.where(raises.any(axis=1), c_gain, np.where(g[:, k] <= 0, c_seek, c_rand))
            return np.where(ok.any(axis=1), c, -1)

        Y, choice, alive = choose_steps(checker, X, C, valid, order, most_gain, hover=True)
        alive &= (choice < k).any(axis=1)  # someone must move, or nothing happens
        idx = np.flatnonzero(alive)
        if idx.size:
            idx = idx[checker.is_valid_motions(X[idx], Y[idx])]
        if idx.size == 0:
            return None
        j = int(idx[np.argmax(cov.values(Y[idx]))])
        # A MAV that hovered has stopped: no heading (NaN), its next fan is the full circle.
        heading = np.concatenate([A1, np.full((n, 1), np.nan)], axis=1)[np.arange(n), choice[j]]
        new = tree.add(Y[j][None], np.array([head]), heading[None])
        self._record(new)
        return int(new[0])

    # ------------------------------------------------------------------ outcome

    def _result(self, status: PlanStatus) -> PlanResult:
        tree, cfg = self.tree, self.config
        end = int(np.argmax(tree.value[: tree.size]))
        if not tree.touches[end]:
            raise SwarmpathError(
                f"{self.scenario.name}: no goal area reached within planner.iterations={cfg.iterations}; raise it"
            )
        W = tree.path_to(end)
        # Every segment was accepted when its node joined the tree; asking again costs
        # one call and guards the bookkeeping (parents, copies) as well.
        if not self.checker.is_valid_path(W):  # pragma: no cover - would be a planner bug
            raise RuntimeError("planner bug: the traced path fails the feasibility checker")
        value = metrics.coverage_value(self.scenario, W[-1], goal=self.cov.goal)
        nodes, parent = tree.arrays()
        ideal = self.cov.ideal
        what = {PlanStatus.IDEAL: "ideal coverage reached", PlanStatus.BUDGET: "iteration budget spent",
                PlanStatus.DEADLOCK: "team deadlocked", PlanStatus.STALLED: "coverage stalled"}[status]
        message = (
            f"{what} after {self.iterations} iterations, {tree.size} nodes: coverage_value "
            f"{value:.3f} of ideal {ideal:.3f} m^2 ({value / ideal:.0%}), path of {len(W)} configurations"
        )
        return PlanResult(
            W=W,
            tree_nodes=nodes,
            tree_parent=parent,
            iterations=self.iterations,
            nodes=tree.size,
            checks=self.checker.n_motion_checks - self.checks0,
            time_s=time.perf_counter() - self.t0,
            coverage_value=value,
            ideal_value=ideal,
            reached_goal=value > 0,
            status=status,
            message=message,
        )
