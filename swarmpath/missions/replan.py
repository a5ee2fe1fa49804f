"""Re-planning in flight, fast because it reuses: keep, then repair, then plan afresh.

What the team knows at a trigger's time (the events so far) makes a world
(:class:`~swarmpath.missions.world.Timeline` cut at that time). From the reference's state
at the commit instant ``t_c``:

1. **keep**: the rest of the current reference, for the MAVs still flying, is certified
   against that world (an obstacle counts from its ``t + warning`` on, FORMATS.md: the
   pieces are cut where the world changes and each part is judged by the checker of its
   world) and its end still has the ideal coverage value of the flying team in the goal
   areas in force. Nothing changes but the team's columns (a lost MAV's leaves).
2. Otherwise the team **brakes** at ``t_c`` along the certified least-jerk quartic of a
   moving start (:mod:`swarmpath.timing.continuation`) and plans from where it comes to
   rest, ``q``, while it brakes:

   - **reuse**: ``q`` then the waypoints of the current plan still ahead, if the checker
     passes that path (a loss that keeps the graph, a drift, an obstacle off the route);
   - **detour**: where only a stretch of that path is refused (an obstacle across it),
     the team flies round it along shortest routes, coordinated as the deployment
     planner's (:func:`swarmpath.planning.deploy.coordinate`), from the last
     configuration before the stretch to the first after it;
   - **full**: the planner from ``q`` (:func:`swarmpath.pipeline.plan_stage`, ``auto``:
     the RRT for small teams, deploy for large), as before take-off; after a goal move
     the deployment planner first, on the world's route space made once;

   each path shortcut (:func:`swarmpath.smoothing.shortcut`) and timed with ``snap``
   (:func:`swarmpath.timing.schedule.schedule`), certified at every instant with the
   timing's rules before it is used. The new plan is the brake, a hover at ``q`` while the
   plan is not ready, then the path: a plan of the sub-team's moving start.

Planning keeps the mission's safety margins; the timing keeps them less an allowance (so
``snap`` may round the corners the margins leave, as ``robust`` does); the flight is judged
by the rules as written.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.missions.events import Event
from swarmpath.missions.reference import Reference
from swarmpath.missions.world import Timeline
from swarmpath.plans import Plan
from swarmpath.scenario.model import Safety, Scenario, frozen_array
from swarmpath.timing.continuation import brake, end_of
from swarmpath.timing.pieces import Piece, shifted

#: Strategies from rest, in the order tried, per trigger.
STRATEGIES = {
    "lose": ("reuse", "detour", "full"),
    "obstacle": ("reuse", "detour", "full"),
    "goal": ("full",),
    "wind": ("reuse", "full"),
    "drift": ("reuse", "detour", "full"),
    "split": ("full",),
}
#: After a loss the rest of the plan is first judged this far ahead only, s (a quick answer: the
#: team can keep flying while the rest is judged, and still brake inside the judged stretch).
KEEP_HORIZON = 4.0
#: ... and the rest is confirmed this long after.
CONFIRM_AFTER = 0.5
#: A re-used route may be joined from the brake's stop at one of its last REUSE_BEHIND waypoints
#: passed or its next REUSE_AHEAD ones.
REUSE_BEHIND = 1
REUSE_AHEAD = 3
#: ... or at points of the plan's reference this many seconds from the stop's time.
REUSE_SHIFTS = (-1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
#: Shares of the way from the free brake's stops towards the team's middle that a brake is steered.
PULLS = (0.0, 0.25, 0.5, 0.75)
#: Shortcut attempts on a re-planned path, per strategy: a planner's raw path needs a few hundred
#: (most of the gain, a fraction of the cost); a path along the old plan or along shortest
#: routes a few, for the corner where it leaves the brake's stop.
SHORTCUT_ITERATIONS = {"reuse": 20, "detour": 20, "full": 200}
#: Triggers whose plan from scratch tries the deployment planner first (with the ``auto``
#: planner): a team at rest far from a moved goal flies shortest routes to a formation there
#: (measured: 0.01-0.10 s CPU against the RRT's 0.02-0.24 s for 3-10 MAVs, fewer waypoints).
#: After a loss the rest re-arranges round the gap, which the RRT does faster (16 MAVs: 0.87 s
#: against deploy's 3.9 s; 9 MAVs: deploy refused the goal after 0.42 s).
DEPLOY_FIRST = ("goal",)
#: Teams of at most this many MAVs re-plan from scratch with the RRT first after other triggers
#: (a loss: 16 MAVs 0.87 s against deploy's 3.9 s); larger ones with deploy first (the RRT's
#: joint steps break a large team's links: fields-100 stalled at 28 % of the ideal coverage).
RRT_FIRST_UP_TO = 31


@dataclass(frozen=True)
class Policy:
    """How a mission plans: ``margins`` the planning stages keep (m), ``allowance`` m of each
    the timing may use, ``profile`` the timing profile, ``planner`` as ``run --planner``,
    ``minimise`` whether a re-plan from scratch also minimises its length (slower)."""

    margins: Safety = Safety()
    allowance: float = 0.02
    profile: str = "snap"
    planner: str = "auto"
    minimise: bool = False

    def timing_margins(self) -> Safety:
        m = self.margins
        return Safety(*(max(0.0, v - self.allowance) for v in (m.obstacle_margin, m.separation_margin, m.range_margin)))


@dataclass(frozen=True)
class Repair:
    """A path from rest at ``q``: W (r, k, 2) m, its timed plan, how it was made and what it
    cost (time_s, and ``steps``: seconds per step, path, shortcut, end, timing); ``short``,
    why its end falls short of the ideal coverage value (None: it does not)."""

    W: np.ndarray
    plan: Plan
    strategy: str
    tried: tuple[str, ...]
    time_s: float
    steps: dict | None = None
    short: str | None = None


class Replanner:
    """The checkers and strategies of one mission; see the module docstring.

    timeline: the whole mission (the replanner reads only what is known by each trigger's
    time); policy: the margins and profile; seed: the planners' seed.
    """

    def __init__(self, timeline: Timeline, policy: Policy, *, seed: int = 0):
        self.timeline, self.policy, self.seed = timeline, policy, seed
        self._checkers: dict = {}
        self._routes: dict = {}
        self._count = 0

    # ------------------------------------------------------------------ worlds and checkers

    def known(self, t_now: float) -> Timeline:
        """The timeline of the events known at ``t_now`` (the team knows no future)."""
        return Timeline(self.timeline.scenario, tuple(e for e in self.timeline.events if e.t <= t_now))

    def checker(self, scenario: Scenario, margins: Safety) -> FeasibilityChecker:
        """The checker of ``scenario``'s rules tightened by ``margins`` (cached by world and team)."""
        # The rules depend on the obstacles, the team's size and the margins only (every
        # scenario asked for here is at rest: a moving one would change the timing).
        assert not scenario.team.is_moving
        key = (tuple(p.tobytes() for p in scenario.world.obstacles), scenario.world.bounds, scenario.team.mav_radius,
               scenario.n, scenario.constraints, margins)
        if key not in self._checkers:
            self._checkers[key] = FeasibilityChecker(guarded(scenario, margins))
        return self._checkers[key]

    def route_space(self, checker: FeasibilityChecker):
        """The checker's shortest paths (:func:`~swarmpath.planning.deploy.route_space`: the
        visibility graph of its world), made once per checker."""
        from swarmpath.planning.deploy import route_space

        if id(checker) not in self._routes:
            self._routes[id(checker)] = route_space(checker)
        return self._routes[id(checker)]

    def timing_checker(self, scenario: Scenario) -> FeasibilityChecker:
        return self.checker(scenario, self.policy.timing_margins())

    def planning_checker(self, scenario: Scenario) -> FeasibilityChecker:
        return self.checker(scenario, self.policy.margins)

    def stop_checker(self, scenario: Scenario) -> FeasibilityChecker:
        """The planning checker for a path from the stop ``scenario.team.start``: the brake
        keeps the timing's rules (the margins less the allowance), so each margin is capped at
        the stop's own slack of that rule (to the mm below; as ``run`` caps margins at the
        start's), never below the timing's; the timing's rules where the stop's sight needs it."""
        q = np.asarray(scenario.team.start, dtype=float)
        slack = metrics.slacks_at(scenario, q[None])[0]
        m, floor = self.policy.margins, self.policy.timing_margins()
        capped = Safety(*(max(low, min(want, np.floor((float(room) - 1e-6) * 1e3) / 1e3))
                          for want, low, room in zip((m.obstacle_margin, m.separation_margin, m.range_margin),
                                                     (floor.obstacle_margin, floor.separation_margin,
                                                      floor.range_margin), slack)))
        checker = self.checker(scenario, capped)
        return checker if checker.is_valid_config(q) else self.timing_checker(scenario)

    # ------------------------------------------------------------------ certificates in time

    def violations(self, durations, coefs, t0: float, mavs, known: Timeline, *, first_only: bool = True,
                   relaxed: bool = False, rules: str = "all") -> list:
        """The timing checker's records of pieces flown from mission time t0 by ``mavs``, each
        part judged in the world then in force (obstacles known to ``known``, solid from their
        ``t + warning``); empty when certified. ``relaxed``: rules 1 to 3 only (a split team);
        ``rules="localization"``: rule 4 only (:func:`localization_only`)."""
        T = np.asarray(durations, dtype=float)
        C = np.asarray(coefs, dtype=float)
        if T.size == 0:
            return []
        starts = t0 + np.concatenate([[0.0], np.cumsum(T)])
        cuts = known.changes(starts[0], starts[-1])
        parts = _cut(T, C, starts, cuts)
        found = []
        for a, (PT, PC) in parts:
            scenario = known.scenario_at(a, known=False, mavs=tuple(mavs))
            if rules == "localization":
                scenario = localization_only(guarded(scenario, self.policy.timing_margins()))
                checker = self.checker(scenario, Safety())
            else:
                checker = self.timing_checker(relax(scenario) if relaxed else scenario)
            if first_only:
                ok = checker.is_valid_pieces(PT, PC)
                if ok.all():
                    continue
                j = int(np.argmin(ok))  # explain the first refused piece alone (explaining all costs more)
                found += checker.piece_violations(PT[j:j + 1], PC[j:j + 1]) or [_refused(PT, PC, j, a)]
                break
            found += checker.piece_violations(PT, PC)
        return found

    def end_ok(self, end: np.ndarray, mavs, known: Timeline, t: float, *, short: float = 0.0) -> str | None:
        """Why the team cannot hold ``end`` (k, 2) for ever in the world known at t, or None:
        a rule broken there with every known obstacle solid, or a coverage value below the
        flying team's ideal in the goal areas in force (less ``short`` m^2)."""
        broken, value, ideal = self.end_value(end, mavs, known, t)
        if broken:
            return broken
        if value < ideal * (1 - 1e-6) - short:
            return f"its end's coverage value is {value:.3f} of the ideal {ideal:.3f} m^2"
        return None

    def end_value(self, end: np.ndarray, mavs, known: Timeline, t: float) -> tuple[str | None, float, float]:
        """``(why end breaks a rule or None, its coverage value, the ideal)`` in the world known at t."""
        scenario = known.scenario_at(t, known=True, mavs=tuple(mavs))
        found = self.timing_checker(scenario).config_violations(end)
        broken = f"its end breaks a rule: {found[0].describe(with_index=False)}" if found else None
        return broken, metrics.coverage_value(scenario, end), ideal_value(scenario)

    # ------------------------------------------------------------------ the strategies

    def keep(self, reference: Reference, t_c: float, mavs, t_now: float, *, change: Event | None = None,
             certified: bool = True, until: float | None = None, short: float = 0.0) -> str | None:
        """Why the rest of the reference from t_c cannot be kept for ``mavs``, or None (keep it).

        ``short``: m^2 of the ideal coverage value the reference's end fell short of when it
        was planned (the best its planner found): its end is kept if it falls no further
        short (a loss never makes it: n - 1 footprints lose at most the lost one's share).

        ``until``: judge the pieces up to that time only (and not the end): a quick answer that
        the mission confirms for the rest soon after (:data:`KEEP_HORIZON`).

        ``certified``: the reference is certified in the world known before ``change`` (every
        plan spliced in was, and the last re-plan succeeded); then only what the change can
        break is judged again: after a loss, rule 4 of the rest (rules 1 to 3 of a subset of a
        certified team hold); after a new obstacle, the pieces whose team hull comes within
        reach of it (the hull holds every MAV and every sight segment); after a goal or a wind,
        no piece (the rules did not change). Otherwise every piece, every rule."""
        known = self.known(t_now)
        partial = until is not None and until < reference.end
        T, C = reference.pieces(t_c, until if partial else reference.end, mavs)
        rules = "all"
        if certified and change is not None:
            if change.kind in ("goal", "wind"):
                T, C = T[:0], C[:0]
            elif change.kind == "lose":
                rules = "localization"
            elif change.kind == "obstacle":
                near = _near(C, T, change.polygon, self.timeline.scenario.team.mav_radius + self.policy.margins.obstacle_margin)
                starts = t_c + np.concatenate([[0.0], np.cumsum(T)])
                found = []
                for j in np.flatnonzero(near):
                    found = self.violations(T[j:j + 1], C[j:j + 1], starts[j], mavs, known)
                    if found:
                        break
                T, C = T[:0], C[:0]
                if found:
                    return f"the rest of the plan breaks a rule: {found[0].describe(with_index=False)}"
        found = self.violations(T, C, t_c, mavs, known, rules=rules)
        if found:
            return f"the rest of the plan breaks a rule: {found[0].describe(with_index=False)}"
        return None if partial else self.end_ok(reference.end_configuration(mavs), mavs, known, t_now, short=short)

    def brake(self, reference: Reference, t_c: float, mavs, t_now: float, *,
              relaxed: bool = False) -> tuple[tuple[Piece, ...], np.ndarray]:
        """The certified brake from the reference's state at t_c, and where it stops.

        The free brake first; where it is refused, brakes steered the shares :data:`PULLS`
        of the way towards the team's middle. ``relaxed`` (a split team): rules 1 to 3 only,
        and the strongest pull first, to join the team again as fast as it can.

        Raises SwarmpathError when every brake is refused (the free brake's first violation)."""
        p, v, a = reference.state(t_c, mavs)
        if np.abs(v).max(initial=0.0) < 1e-9 and np.abs(a).max(initial=0.0) < 1e-9:
            return (), p
        motion = self.timeline.scenario.motion
        known = self.known(t_now)
        middle = p.mean(axis=0)
        first = None
        for pull in (PULLS[::-1] if relaxed else PULLS):
            try:
                pieces = brake(p, v, a, max_speed=motion.max_speed, max_acceleration=motion.max_acceleration,
                               toward=middle, pull=pull)
            except SwarmpathError as exc:
                first = first or str(exc)
                continue
            found = self.violations([x.duration for x in pieces], _stacked(pieces), t_c, mavs, known,
                                    relaxed=relaxed)
            if not found:
                return pieces, end_of(pieces)
            first = first or found[0].describe(with_index=False)
        raise SwarmpathError(f"the team cannot brake at t={t_c:.2f} s keeping the rules: {first}")

    def from_rest(self, q: np.ndarray, t: float, mavs, trigger: str, t_now: float,
                  route: np.ndarray | None) -> Repair:
        """A timed path from rest at q (k, 2) for ``mavs``, flown from mission time t on, by the
        first of the trigger's strategies that succeeds (see the module docstring).

        Where no strategy's path ends at the ideal coverage value, the path whose end keeps the
        rules with the best value is flown if that beats holding at q (``Repair.short`` says
        so): a stop short of the goal is never preferred to a way most of the way in.

        Raises SwarmpathError when none does (the last strategy's reason)."""
        started = time.perf_counter()
        known = self.known(t_now)
        scenario = known.scenario_at(max(t, t_now), known=True, start=q, mavs=tuple(mavs))
        checker = self.stop_checker(scenario)
        rng = np.random.default_rng([self.seed, self._count])
        self._count += 1
        tried, error = [], None
        short = None  # (value, W, strategy): the best end short of the ideal that keeps the rules
        steps = {"path": 0.0, "shortcut": 0.0, "end": 0.0, "timing": 0.0}
        clock = time.perf_counter()

        def lap(step):
            nonlocal clock
            now = time.perf_counter()
            steps[step] += now - clock
            clock = now

        for name in STRATEGIES[trigger]:
            tried.append(name)
            try:
                W = getattr(self, f"_{name}")(q, scenario, checker, route, rng, trigger)
            except SwarmpathError as exc:
                error = exc
                continue
            finally:
                lap("path")
            if W is None:
                continue
            W = _shortened(W, checker, rng, SHORTCUT_ITERATIONS[name])
            lap("shortcut")
            broken, value, ideal = self.end_value(W[-1], mavs, known, t_now)
            lap("end")
            if broken or value < ideal * (1 - 1e-6):
                why = broken or f"its end's coverage value is {value:.3f} of the ideal {ideal:.3f} m^2"
                error = SwarmpathError(f"{name}: {why}")
                if not broken and (short is None or value > short[0]):
                    short = (value, W, name)
                continue
            try:
                plan = self.timed(W, scenario)
            except SwarmpathError as exc:
                error = exc
                continue
            finally:
                lap("timing")
            return Repair(W, plan, name, tuple(tried), time.perf_counter() - started, steps)
        if short is not None and short[0] > self.end_value(q, mavs, known, t_now)[1] + 1e-9:
            value, W, name = short
            try:
                plan = self.timed(W, scenario)
            except SwarmpathError as exc:
                error = exc
            else:
                lap("timing")
                return Repair(W, plan, name, tuple(tried), time.perf_counter() - started, steps,
                              short=f"the best end found: coverage value {value:.3f} of the ideal {ideal_value(scenario):.3f} m^2")
        raise error or SwarmpathError(f"no strategy of {', '.join(tried)} found a path")

    def reconnect(self, q: np.ndarray, t: float, mavs, t_now: float) -> Repair:
        """A split team (rule 4 broken at q) joined again as fast as it can, then on to the goal.

        The MAVs fly shortest routes, coordinated (:func:`~swarmpath.planning.deploy.coordinate`,
        rules 1 to 3), to a compact connected formation round the MAV nearest the team's middle
        (:func:`~swarmpath.planning.deploy.formation_at`), as far as the first configuration
        where rule 4 holds with the margins; from there a plan from scratch. The joining part is
        timed and certified with rules 1 to 3 only: rule 4 is what the split broke."""

        from swarmpath.planning.deploy import FORMATION_SPACING, coordinate, formation_at

        started = time.perf_counter()
        known = self.known(t_now)
        scenario = known.scenario_at(max(t, t_now), known=True, start=q, mavs=tuple(mavs))
        checker = self.planning_checker(scenario)
        if self.stop_checker(scenario).is_valid_config(q):  # the brake, pulled together, joined the team
            rest = self.from_rest(q, t, mavs, "split", t_now, None)
            return replace(rest, strategy="reconnect", tried=("reconnect",) + rest.tried)
        loose = self.stop_checker(relax(scenario))
        paths = self.route_space(loose)
        rng = np.random.default_rng([self.seed, self._count])
        self._count += 1
        anchor = q[np.argmin(np.linalg.norm(q - q.mean(axis=0), axis=1))]
        cells = formation_at(anchor, len(mavs), FORMATION_SPACING * checker.min_separation, checker, [paths])
        if cells is None:
            raise SwarmpathError(f"no connected formation near ({anchor[0]:.2f}, {anchor[1]:.2f}) to join the team in")
        cols = joining_cells(paths.distances(q, cells) ** 2)
        routes = paths.routes(q, cells[cols])
        if any(r is None for r in routes):
            raise SwarmpathError("some MAV has no free path to join the team")
        W, _, _ = coordinate(list(routes), loose, paths, rng=rng)
        joined = checker.is_valid_configs(W)
        W = W[: int(np.argmax(joined)) + 1]
        from swarmpath.timing.schedule import schedule

        part, _, _ = schedule(Plan(scenario=scenario.name, waypoints=W), self.timing_checker(relax(scenario)),
                              profile=self.policy.profile, compare=(), sampled=False)
        rest = self.from_rest(W[-1], t + float(part.times[-1]), mavs, "split", t_now, None)
        offset = float(part.times[-1])
        plan = Plan(scenario=scenario.name, waypoints=np.concatenate([W, rest.W[1:]]),
                    times=np.concatenate([part.times, offset + np.asarray(rest.plan.times)[1:]]),
                    pieces=tuple(part.pieces) + tuple(rest.plan.pieces), meta=dict(rest.plan.meta))
        steps = {**(rest.steps or {}), "join": time.perf_counter() - started - rest.time_s}
        return Repair(plan.waypoints, plan, "reconnect", ("reconnect",) + rest.tried, time.perf_counter() - started,
                      steps)

    def timed(self, W: np.ndarray, scenario: Scenario) -> Plan:
        """W timed with the policy's profile, certified with the timing's rules (at rest at W[0])."""
        from swarmpath.timing.schedule import schedule

        plan, _, _ = schedule(Plan(scenario=scenario.name, waypoints=W), self.timing_checker(scenario),
                              profile=self.policy.profile, compare=(), sampled=False)
        return plan

    def _reuse(self, q, scenario, checker, route, rng, trigger):
        """q, then the first of the routes ahead (``MissionRun._routes_ahead``: the old plan's
        waypoints from one of its next few, or from a point of its reference a little behind or
        ahead of the stop) whose straight segment from q the checker passes, nearest first,
        and whose rest the checker passes too."""
        if route is None:
            return None
        routes = route if isinstance(route, list) else [route]
        heads = np.stack([r[0] for r in routes])
        reach = np.linalg.norm(heads - q[None], axis=-1).max(axis=-1)
        good = checker.is_valid_motions(np.broadcast_to(q, heads.shape), heads)
        for k in np.argsort(reach):
            if good[k]:
                W = np.concatenate([q[None], routes[k]])
                if checker.is_valid_path(W[1:]):
                    return W
        return None

    def _detour(self, q, scenario, checker, route, rng, trigger):
        from swarmpath.planning.deploy import coordinate

        if isinstance(route, list):
            route = route[0] if route else None
        if route is None:
            return None
        W = np.concatenate([q[None], route])
        good = checker.is_valid_configs(W)
        motions = checker.is_valid_motions(W[:-1], W[1:])
        if motions.all() or not good[-1]:
            return None
        bad = np.flatnonzero(~motions)
        a = int(bad[0])
        while not good[a]:
            a -= 1
        b = int(bad[-1]) + 1
        while not good[b]:
            b += 1
        paths = self.route_space(checker)
        routes = paths.routes(W[a], W[b])
        if any(r is None for r in routes):
            return None
        around, _, _ = coordinate(list(routes), checker, paths, rng=rng)
        out = np.concatenate([W[:a], around, W[b + 1:]])
        return out if checker.is_valid_path(out) else None

    def _full(self, q, scenario, checker, route, rng, trigger):
        """A path from scratch: the planner named, or with ``auto`` after a goal move the
        deployment planner first (:data:`DEPLOY_FIRST`, on the world's cached route space, and
        for teams above :data:`RRT_FIRST_UP_TO`), else the RRT first. With ``auto``, where the first end falls short of the ideal coverage value (the
        RRT's greedy steps stall a few cm from a tight goal) or the first refuses, the other
        planner's too (deploy assigns a formation of ideal value where the goals hold one), the
        better end kept."""
        from swarmpath.pipeline import PLANNERS, SmoothingConfig, choose_planner, plan_stage, smooth_stages
        from swarmpath.planning.deploy import deploy

        if self.policy.planner == "auto":  # deploy first after a goal move, else the RRT (faster from a stop)
            first = "deploy" if trigger in DEPLOY_FIRST or scenario.n > RRT_FIRST_UP_TO else "rrt"
            order = [first] + [p for p in PLANNERS if p != first]
        else:
            order = [choose_planner(self.policy.planner, 1, scenario.n)[0]]
        ideal = ideal_value(scenario)
        best, error = None, None
        for name in order:
            seed = int(rng.integers(2**31))
            try:
                if name == "deploy":
                    W = deploy(scenario, checker, rng=np.random.default_rng(seed), paths=self.route_space(checker)).W
                    if not checker.is_valid_path(W):
                        continue
                else:
                    W = plan_stage(scenario, checker, seed=seed, planner=name).W
            except SwarmpathError as exc:
                error = exc
                continue
            value = metrics.coverage_value(scenario, W[-1])
            if best is None or value > best[0] + 1e-9:
                best = (value, W)
            if value >= ideal * (1 - 1e-6):
                break
        if best is None:
            raise error or SwarmpathError(f"no planner of {', '.join(order)} found a path")
        W = best[1]
        if not self.policy.minimise:
            return W
        _, smoothed = smooth_stages(W, checker, seed=int(rng.integers(2**31)), config=SmoothingConfig())
        return smoothed.W


def joining_cells(cost: np.ndarray) -> np.ndarray:
    """The cell of each MAV (row) of least total ``cost`` (inf where a MAV has no free path to
    a cell). Raises SwarmpathError where no assignment has a finite cost."""
    from scipy.optimize import linear_sum_assignment

    reach = np.isfinite(cost)
    if reach.any(axis=1).all() and reach.any(axis=0).all():
        # unreachable pairs priced above any assignment of reachable ones (scipy refuses an
        # inf matrix with no finite assignment, and may not see that one exists)
        big = (cost[reach].max(initial=0.0) + 1.0) * cost.shape[0]
        _, cols = linear_sum_assignment(np.where(reach, cost, big))
        if reach[np.arange(cost.shape[0]), cols].all():
            return cols
    raise SwarmpathError("some MAV has no free path to join the team")


def guarded(scenario: Scenario, margins: Safety) -> Scenario:
    """The rules tightened by ``margins`` (``Scenario.with_margins``), and with line of sight a
    margin for sight too: the obstacles grown by the obstacle margin (mitred: a superset of
    the rounded growth, a vertex per corner) instead of the team's radius. Centres keep the
    same clearance either way; a sight segment then passes the obstacles at the margin, so a
    MAV that drifts a few centimetres does not lose its neighbour behind a corner the plan
    saw past (the range margin keeps distances, not sight)."""
    if not scenario.constraints.line_of_sight or not scenario.world.obstacles or margins.obstacle_margin <= 0:
        return replace(scenario, safety=margins).with_margins()
    import shapely

    grown = []
    for poly in scenario.world.obstacles:
        ring = shapely.Polygon(poly).buffer(margins.obstacle_margin, join_style="mitre", mitre_limit=10.0).exterior
        grown.append(frozen_array(np.asarray(ring.coords)[:-1]))
    sight = replace(scenario, world=replace(scenario.world, obstacles=tuple(grown)),
                    safety=replace(margins, obstacle_margin=0.0))
    return replace(sight.with_margins(), team=replace(sight.team, mav_radius=scenario.team.mav_radius))


def relax(scenario: Scenario) -> Scenario:
    """The scenario without rule 4 (a range no pair exceeds, no line of sight): what a split
    team keeps while it joins again."""
    c = scenario.constraints
    return replace(scenario, constraints=replace(c, max_range=1e9, line_of_sight=False, localization="connected"))


def localization_only(scenario: Scenario) -> Scenario:
    """The scenario whose checker judges rule 4 alone (as this scenario's): bounds far away, a
    separation no pair of a feasible team comes near (a micrometre), no radius; the obstacles
    only where they block sight."""
    c = scenario.constraints
    x0, y0, x1, y1 = scenario.world.bounds
    far = 1e3 + max(x1 - x0, y1 - y0)
    world = replace(scenario.world, bounds=(x0 - far, y0 - far, x1 + far, y1 + far),
                    obstacles=scenario.world.obstacles if c.line_of_sight else ())
    return replace(scenario, world=world, team=replace(scenario.team, mav_radius=0.0),
                   constraints=replace(c, min_separation=1e-6), safety=Safety())


def _near(C: np.ndarray, T: np.ndarray, polygon: np.ndarray, reach: float) -> np.ndarray:
    """(J,) bool: pieces whose control points' box (all MAVs) comes within ``reach`` of the polygon's box."""
    if C.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    from swarmpath.geometry.curves import bernstein

    B = bernstein(T, C)  # (J, d + 1, n, 2): the pieces lie in their control points' hull
    lo, hi = B.min(axis=(1, 2)), B.max(axis=(1, 2))
    plo, phi = polygon.min(axis=0) - reach - 1e-6, polygon.max(axis=0) + reach + 1e-6
    return np.all((hi >= plo) & (lo <= phi), axis=1)


def ideal_value(scenario: Scenario) -> float:
    """The ideal coverage value of the team: n disjoint footprints, m^2 (FORMATS.md)."""
    w, h = scenario.camera.footprint
    return scenario.n * w * h


def _refused(T, C, j, t0):
    """A record for piece j refused as a whole that explains nothing alone (a rounding case)."""
    from swarmpath.geometry.feasibility import Violation

    x, y = (float(v) for v in np.asarray(C[j][0]).mean(axis=0))
    return Violation("certificate", (), "piece", j, 0.0, (x, y), f"not certified (from t={t0 + T[:j].sum():.3f} s)")


def _stacked(pieces) -> np.ndarray:
    """Ascending coefficients of pieces of any degrees, padded to one (J, d + 1, n, 2) array."""
    rows = max(p.coef.shape[0] for p in pieces)
    out = np.zeros((len(pieces), rows) + pieces[0].coef.shape[1:])
    for j, p in enumerate(pieces):
        out[j, : p.coef.shape[0]] = p.coef
    return out


def _shortened(W: np.ndarray, checker, rng, iterations: int) -> np.ndarray:
    from swarmpath.smoothing import shortcut

    if W.shape[0] <= 2:
        return W
    return shortcut(W, checker, rng=rng, max_iters=iterations).W


def _cut(T: np.ndarray, C: np.ndarray, starts: np.ndarray, cuts: list[float]):
    """Pieces (T, C) starting at ``starts`` cut at the instants ``cuts``: [(start time, (T, C))]."""
    edges = [starts[0]] + list(cuts) + [starts[-1]]
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        keep = np.flatnonzero((starts[1:] > a + 1e-12) & (starts[:-1] < b - 1e-12))
        PT, PC = [], []
        for j in keep:
            lo, hi = max(starts[j], a), min(starts[j + 1], b)
            PT.append(hi - lo)
            PC.append(shifted(C[j], lo - starts[j]) if lo > starts[j] else C[j])
        if PT:
            out.append((a, (np.array(PT), np.stack(PC))))
    return out
