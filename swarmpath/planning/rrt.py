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

    *Descent* (``guide``, default 0.5; 0 is the thesis's RRT alone): random points
    find a door a little wider than the team only by chance, and a team steered in
    formation does not fit through it. So a share of the rounds are descent steps
    instead: a navigation function (:mod:`swarmpath.planning.guide`, the free-space
    distance to each goal area) picks the node with the least mean distance to go
    (plus one step for every earlier descent from it that gained nothing, so a node
    that is stuck gives way to the next best), and from it every MAV, nearest to the
    goal first, takes the compatible step that brings it nearest to that node's goal,
    with its fan of headings turned down the guide, or hovers. The team files into a
    passage one after another and waits for its last members; the several proposals,
    the waits and the shorter steps of the coverage phase (below) apply. On generated
    warehouses (40 x 25 m, 2-12 MAVs, 100 seeds) the share of seeds that reach a goal
    within the default budget rose from 62 % (the thesis's RRT) to 99 %. The MAVs
    descend the guide's *route* (the shortest path from the start, see
    :meth:`~swarmpath.planning.guide.Guide.along`), not each its own shortest path: in
    a warehouse they would spread over parallel aisles, shelves between them. With
    several goal areas, each node heads for the one nearest to the team (the
    least mean distance), not every MAV for its own.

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
      go to the checker in one call, and the feasible one of highest value is kept;
    * *waiting*: in proposal r each MAV waits (hovers) with probability r / 2R, so that
      a team strung out through a door can keep its localization links (with everyone
      moving, a file of six deadlocked at the far side of a door, every proposal
      breaking the chain);
    * *down the guide*: a MAV whose footprint sees no goal turns its fan of headings
      towards the guide's best direction and heads for the goal along free space, not
      straight at it through a wall;
    * *shorter steps*: a MAV none of whose steps is clear of the walls tries half and a
      quarter of the step (a door barely wider than two MAVs is otherwise entered only
      from exactly in front of it).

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
from swarmpath.planning.guide import Guide
from swarmpath.planning.steps import best_of, candidate_steps, choose_steps, heading_offsets, steps_at
from swarmpath.planning.tree import Tree

#: A step "raises" the coverage value when it adds more than this, m^2 (float noise below).
GAIN_EPS = 1e-9
#: Directions probed around a MAV for the heading of its descent fan.
PROBES = 16
#: Times a MAV with no step clear of the walls halves its step (coverage and descent).
SHORTER = 2
#: Step lengths, as shares of the step, of the proposals of a joint step, in turn.
STRIDES = (1.0, 0.5)
#: Why an expansion was refused, for the message when no goal is reached.
CAUSES = ("localization", "bounds or obstacles", "separation")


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
        self.refused = dict.fromkeys(CAUSES, 0)
        self.closest = (np.inf, 0, 0)  # distance to the goal region, m; node; MAV
        self.guide = None
        if config.guide > 0:
            # Half the separation off the walls: the guide keeps to the middle of the
            # passages a team can use two abreast (docs/formats.md's narrowest promise).
            self.guide = Guide(scenario, clearance=scenario.constraints.min_separation / 2, start=start.mean(axis=0))
        self._record(np.array([0]))

    # ------------------------------------------------------------------ driver

    def run(self) -> PlanResult:
        cfg = self.config
        while self.iterations < cfg.iterations:
            if self.iterations >= cfg.coverage_start and self.tree.touches[: self.tree.size].any():
                break
            if self.guide is not None and self.rng.random() < cfg.guide and self._descend():
                continue
            self._explore(min(cfg.batch, cfg.iterations - self.iterations))
        status = PlanStatus.BUDGET
        if self.tree.touches[: self.tree.size].any():
            status = self._cover()
        return self._result(status)

    def _record(self, idx: np.ndarray) -> None:
        """Whether new nodes see a goal area, the coverage value of those that do, the
        nearest approach to the goals so far, and each node's distance along the guide."""
        tree = self.tree
        Q = tree.nodes[idx]
        t = self.cov.touches(Q)
        tree.touches[idx] = t
        if t.any():
            tree.value[idx[t]] = self.cov.values(Q[t])
        d = self.cov.goal_distance(Q)  # (B, n)
        b, i = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[b, i] < self.closest[0]:
            self.closest = (float(d[b, i]), int(idx[b]), int(i))
        if self.guide is not None:
            G = self.guide.n_goals
            team = self.guide.along(np.repeat(Q[None], G, axis=0), np.arange(G)[:, None, None]).mean(axis=-1)
            tree.goal[idx] = np.argmin(team, axis=0)
            tree.potential[idx] = team.min(axis=0)

    def _refuse(self, cause: str, count: int = 1) -> None:
        self.refused[cause] += int(count)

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
        # Without hovering, a MAV with no candidate clear of walls dooms its proposal;
        # where each has one, a dead proposal ran out of separation.
        walled = ~valid.any(axis=-1).all(axis=-1)
        self._refuse("bounds or obstacles", (~alive & walled).sum())
        self._refuse("separation", (~alive & ~walled).sum())
        for b in np.flatnonzero(alive):
            alive[b] = tree.is_new_child(near[b], Y[b])
        idx = np.flatnonzero(alive)
        if idx.size:
            ok = checker.is_valid_motions(X[idx], Y[idx])
            self._refuse("localization", (~ok).sum())  # rules 1-3 were kept step by step
            idx = idx[ok]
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
        tree, cov, cfg = self.tree, self.cov, self.config
        n, k, R = self.n, self.offsets.size, cfg.coverage_proposals
        rows = np.arange(R)
        x, h = tree.nodes[head], tree.heading[head]
        A1 = h[:, None] + self.offsets  # (n, k)
        free = np.isnan(h)  # at the root, or stopped: it may leave in any direction
        if free.any():
            A1[free] = self.rng.uniform(-np.pi, np.pi, (int(free.sum()), 1)) + 2 * np.pi * np.arange(k) / k
        if self.guide is not None:  # a MAV that sees no goal area turns its fan down the guide
            seek = cov.footprint_areas(x) <= 0
            if seek.any():
                A1[seek] = self._downhill(x[seek])[:, None] + self.offsets
        C, valid = self._fans(x, A1, R)
        X = np.broadcast_to(x, (R, n, 2))
        order = np.argsort(self.rng.random((R, n)), axis=1)
        noise = self.rng.random((R, n, k))
        wait = self._waits(R)
        dist = self._goal_distance(C)  # (R, n, k)
        not_self = ~np.eye(n, dtype=bool)

        def most_gain(i, ok, Y):
            here = np.concatenate([C[rows, i], X[rows, i][:, None]], axis=1)  # (R, k + 1, 2)
            g = cov.gains(here.reshape(-1, 2), np.repeat(Y, k + 1, axis=0), np.repeat(not_self[i], k + 1, axis=0))
            g = g.reshape(R, k + 1)
            delta = g[:, :k] - g[:, k:]  # change of the whole configuration's value
            raises = ok & (delta > GAIN_EPS)
            c_gain = np.argmax(np.where(raises, delta, -np.inf), axis=1)
            c_seek = best_of(dist[rows, i], ok)  # no goal under its footprint: head for the goal
            c_rand = best_of(noise[rows, i], ok & (delta >= -GAIN_EPS))  # -1: none keeps the value, hover
            c = np.where(raises.any(axis=1), c_gain, np.where(g[:, k] <= 0, c_seek, c_rand))
            return np.where(ok.any(axis=1) & ~wait[rows, i], c, -1)

        return self._joint_step(head, A1, C, valid, order, most_gain, cov.values)

    # ------------------------------------------------------------------ descent

    def _descend(self) -> bool:
        """One descent step from the node with the least distance to go (plus one step per
        earlier descent from it that gained nothing); False once the guide is of no use."""
        tree, cfg = self.tree, self.config
        key = tree.potential[: tree.size] + cfg.step * tree.fails[: tree.size]
        head = int(np.argmin(key))
        if not np.isfinite(key[head]):  # no node has a free path to a goal on the grid
            self.guide = None
            return False
        self.iterations += min(cfg.coverage_proposals, cfg.iterations - self.iterations)
        new = self._descent_step(head)
        if new is None or tree.potential[new] >= tree.potential[head] - GAIN_EPS:
            tree.fails[head] += 1
        return True

    def _descent_step(self, head: int) -> int | None:
        """Joint step from ``head`` down the guide towards the node's goal area.

        Each MAV's fan of k candidates is centred on the best of ``PROBES`` directions
        (one step away, by the guide), not on its old heading: the way round a shelf
        may be behind it. It takes the compatible candidate that brings it nearest to the
        goal, or hovers if none brings it nearer; the MAVs nearest to the goal choose
        first, so a team queues into a narrow passage one after another instead of
        jamming it. Proposal 0 is exactly that; the others add noise to the order and
        the scores, and let each MAV wait with a rising probability (a leader that has
        run out of range waits for the team). The feasible proposal with the least mean
        distance to go wins.
        """
        tree, cfg, guide = self.tree, self.config, self.guide
        n, k, R = self.n, self.offsets.size, cfg.coverage_proposals
        rows = np.arange(R)
        x, g = tree.nodes[head], int(tree.goal[head])
        to_go = guide.along(x, g)  # (n,)
        A1 = self._downhill(x, g)[:, None] + self.offsets  # (n, k)
        C, valid = self._fans(x, A1, R, lambda C, rows: guide.along(C, g) < to_go[rows, None] - GAIN_EPS)
        after = guide.along(C, g)  # (R, n, k)
        noisy = (rows > 0)[:, None]
        order = np.argsort(to_go[None] + noisy * self.rng.random((R, n)) * cfg.step, axis=1)
        noise = noisy[..., None] * self.rng.random((R, n, k)) * (cfg.step / 2)
        wait = self._waits(R)

        def downhill(i, ok, Y):
            nearer = ok & (after[rows, i] < to_go[i][:, None] - GAIN_EPS)
            return np.where(wait[rows, i], -1, best_of(after[rows, i] + noise[rows, i], nearer))

        def closer(Y):
            return -guide.along(Y, g).mean(axis=-1)

        return self._joint_step(head, A1, C, valid, order, downhill, closer, dedupe=True)

    # ------------------------------------------------------------------ joint steps

    def _downhill(self, x: np.ndarray, goal: int | None = None) -> np.ndarray:
        """Heading, rad, of the best of ``PROBES`` directions from each point x (m, 2), by the
        distance to go along the route to ``goal`` (None: to the nearest goal area) a step
        away; directions whose half step breaks rules 1-2 come last. A MAV beside a door
        jamb must first step sideways: the way straight into the door is shut. (Scored half
        a step away as well, fields-50's team deadlocked at 20-31 % of the ideal coverage
        on seeds 1 and 3 of 1-6; scored a step away, all six reach it.)"""
        m = x.shape[0]
        probes = 2 * np.pi * np.arange(PROBES) / PROBES
        ends = steps_at(x[:, None, :], probes[None, :], self.config.step)  # (m, PROBES, 2)
        ahead = self.guide.distance(ends) if goal is None else self.guide.along(ends, goal)
        halfway = (x[:, None, :] + ends) / 2
        clear = self.checker.mav_motions_valid(np.repeat(x, PROBES, axis=0), halfway.reshape(-1, 2)).reshape(m, PROBES)
        score = np.where(np.isfinite(ahead), ahead, 1e9) + np.where(clear, 0.0, 1e12)
        return probes[np.argmin(score, axis=1)]

    def _waits(self, R: int) -> np.ndarray:
        """(R, n) bool: which MAVs wait in each of R proposals; in proposal r each with
        probability r / 2R, so the first keeps everyone moving and the last half waits.
        A team strung out in a file keeps its links only if some wait for the others."""
        return self.rng.random((R, self.n)) < (np.arange(R) / (2 * R))[:, None]

    def _fans(self, x: np.ndarray, A1: np.ndarray, R: int, nearer=None) -> tuple[np.ndarray, np.ndarray]:
        """Candidates (R, n, k, 2) and their rules 1-2 (R, n, k) for R proposals: proposal r
        steps ``STRIDES[r % len(STRIDES)]`` of the step (see :meth:`_fan`). Where
        ``max_range`` leaves little slack over the spacing, a team keeps its links only in
        steps shorter than the step."""
        fans = [self._fan(x, A1, nearer, scale=scale) for scale in STRIDES]
        pick = np.arange(R) % len(STRIDES)
        return np.stack([fans[p][0] for p in pick]), np.stack([fans[p][1] for p in pick])

    def _fan(self, x: np.ndarray, A1: np.ndarray, nearer=None, *, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Candidates C1 (n, k, 2) from x (n, 2) at headings A1 (n, k), and rules 1-2 of each.

        Steps are ``scale * step`` long, except for a MAV none of whose steps is clear of the
        walls (and, given ``nearer(C, rows) -> (m, k) bool``, brings it nearer): it tries
        half, then a quarter of it. A door a little wider than the team is otherwise
        entered only from exactly in front of it, and a MAV a step from it cannot move.
        """
        n, k = A1.shape
        d = np.full((n, 1, 1), scale * self.config.step)
        C1 = steps_at(x[:, None, :], A1, d)
        valid = self.checker.mav_motions_valid(np.repeat(x, k, axis=0), C1.reshape(-1, 2)).reshape(n, k)
        rows = np.arange(n)
        for _ in range(SHORTER):
            useful = valid[rows] if nearer is None else valid[rows] & nearer(C1[rows], rows)
            rows = rows[~useful.any(axis=1)]
            if rows.size == 0:
                break
            d[rows] /= 2
            C1[rows] = steps_at(x[rows, None, :], A1[rows], d[rows])
            valid[rows] = self.checker.mav_motions_valid(np.repeat(x[rows], k, axis=0),
                                                         C1[rows].reshape(-1, 2)).reshape(-1, k)
        return C1, valid

    def _goal_distance(self, P: np.ndarray) -> np.ndarray:
        """Distance to go, m: along free space where the guide knows it, else (after all
        those) straight."""
        straight = self.cov.goal_distance(P)
        if self.guide is None:
            return straight
        d = self.guide.distance(P)
        return np.where(np.isfinite(d), d, 1e6 + straight)

    def _joint_step(self, head, A1, C, valid, order, pick, score, *, dedupe: bool = False) -> int | None:
        """Proposals from node ``head`` (one per row of ``order``, candidates C (R, n, k, 2),
        their rules 1-2 ``valid``), every MAV choosing by ``pick`` or hovering; the
        feasible one of highest ``score(Y)`` joins the tree.

        With ``dedupe``, proposals the node already has as a child (or saw refused) are
        not asked again. Returns the new node, or None when no proposal was feasible.
        """
        tree, checker = self.tree, self.checker
        n, k = A1.shape
        R = order.shape[0]
        X = np.broadcast_to(tree.nodes[head], (R, n, 2))
        Y, choice, alive = choose_steps(checker, X, C, valid, order, pick, hover=True)
        alive &= (choice < k).any(axis=1)  # someone must move, or nothing happens
        if dedupe:
            for b in np.flatnonzero(alive):
                alive[b] = tree.is_new_child(head, Y[b], record=False)
        idx = np.flatnonzero(alive)
        if idx.size:
            ok = checker.is_valid_motions(X[idx], Y[idx])
            self._refuse("localization", (~ok).sum())  # hovering keeps rules 1-3 step by step
            if dedupe:
                for b in idx[~ok]:
                    tree.is_new_child(head, Y[b])
            idx = idx[ok]
        if idx.size == 0:
            return None
        j = int(idx[np.argmax(score(Y[idx]))])
        if dedupe:
            tree.is_new_child(head, Y[j])
        # A MAV that hovered has stopped: no heading (NaN), its next fan is the full circle.
        heading = np.concatenate([A1, np.full((n, 1), np.nan)], axis=1)[np.arange(n), choice[j]]
        new = tree.add(Y[j][None], np.array([head]), heading[None])
        self._record(new)
        return int(new[0])

    # ------------------------------------------------------------------ outcome

    def _why_not(self) -> str:
        """What kept the team from the goals: nearest approach, and the rules that refused most."""
        d, node, i = self.closest
        x, y = self.tree.nodes[node, i]
        parts = [f"nearest approach: MAV {i} at ({x:.2f}, {y:.2f}), {d:.2f} m from a goal area"]
        if self.config.guide > 0 and not np.isfinite(self.tree.potential[0]):
            parts.append("the guide found no free path from team.start to a goal area")
        total = sum(self.refused.values())
        if total:
            share = sorted(self.refused.items(), key=lambda kv: -kv[1])
            parts.append("steps refused by " + ", ".join(f"{c} {100 * v / total:.0f} %" for c, v in share
                                                          if 100 * v >= total / 2))
        return "; ".join(parts)

    def _result(self, status: PlanStatus) -> PlanResult:
        tree, cfg = self.tree, self.config
        end = int(np.argmax(tree.value[: tree.size]))
        if not tree.touches[end]:
            raise SwarmpathError(
                f"{self.scenario.name}: no goal area reached within planner.iterations={cfg.iterations}; "
                f"raise it ({self._why_not()})"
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
