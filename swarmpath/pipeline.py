"""The whole job: plan, shortcut, minimise (and time), one stage after the other.

Each stage is a pure function of the path before it and its own seed; every stage's
output is certified by the one feasibility checker before it is passed on, so a bug in
a stage surfaces here as an error rather than as an infeasible plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.visibility import ShortestPaths, shortest_paths
from swarmpath.scenario.model import SAFETY_KEYS, Scenario


#: Rounds of moving the free end and minimising again, at most (each usually gains less).
FREE_END_ROUNDS = 3
#: The minimiser's rounds after each move of the free end, at most: it starts from a
#: minimised path (fields-100's minimise stage with 12: 331.8 CPU s, 1.0130 x the lower
#: bound; with 4: 244.3 s, 1.0143; fields-50's took 2-5 rounds anyway).
FREE_END_MINIMISER_ROUNDS = 4


@dataclass(frozen=True)
class SmoothingConfig:
    """Options of the shortcut and minimise stages (Hobza 2015, sections 4.2 and 4.3).

    min_points, the thesis's NumPoints: shortcutting stops at this many configurations;
    shortcut_iterations, its attempt budget; optimizer, 'fast' or 'nelder-mead';
    fixed_end, the thesis's minimiser that keeps the planner's final configuration (else
    the end moves back as far as its coverage value and the rules allow,
    :mod:`swarmpath.optimisation.free_end`, and the minimiser runs again).
    """

    min_points: int = 3
    shortcut_iterations: int = 1000
    optimizer: str = "fast"
    fixed_end: bool = False

    def __post_init__(self):
        if self.min_points < 2:
            raise SwarmpathError(f"min_points must be >= 2 (got {self.min_points})", key="min_points")
        if self.shortcut_iterations < 0:
            raise SwarmpathError(f"shortcut_iterations must be >= 0 (got {self.shortcut_iterations})",
                                 key="shortcut_iterations")
        if self.optimizer not in ("fast", "nelder-mead"):
            raise SwarmpathError(f"optimizer must be fast or nelder-mead (got {self.optimizer!r})", key="optimizer")


@dataclass(frozen=True)
class Stage:
    """One stage's path and figures: name, W (r, n, 2), length m, time_s."""

    name: str
    W: np.ndarray
    length: float
    time_s: float
    info: dict = field(default_factory=dict)

    @property
    def configurations(self) -> int:
        return int(self.W.shape[0])


@dataclass(frozen=True)
class RunResult:
    """All stages of one run, the lower bounds of the final path, and the planner's tree.

    ``scenario`` is the problem the stages solved: its safety margins are the ones every
    stage kept (the timing keeps them too); ``options`` what the run was asked (seed,
    planner options, smoothing), recorded in the plan file's ``meta``.
    """

    stages: tuple[Stage, ...]
    lower_bound: float
    tree: tuple[np.ndarray, np.ndarray]
    lower_bound_ideal_end: float | None = None
    scenario: Scenario | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def final(self) -> Stage:
        return self.stages[-1]

    def stage(self, name: str) -> Stage:
        return next(s for s in self.stages if s.name == name)

    def meta(self) -> dict[str, Any]:
        """The plan file's ``meta`` of this run: options, each stage's figures, the bounds,
        the coverage of the end, the raw and shortcut paths (docs/formats.md leaves ``meta`` free)."""
        from swarmpath import __version__

        final = self.final.W
        scenario = self.scenario
        return {
            "swarmpath": __version__,
            **self.options,
            "stages": {s.name: {"configurations": s.configurations, "length": s.length, "time_s": s.time_s, **s.info}
                       for s in self.stages},
            "safety": {k: getattr(scenario.safety, k) for k in SAFETY_KEYS},
            "lower_bound": self.lower_bound,
            "lower_bound_ideal_end": self.lower_bound_ideal_end,
            "coverage": metrics.coverage(scenario, final[-1]),
            "coverage_value": metrics.coverage_value(scenario, final[-1]),
            "raw_path": self.stage("raw").W,
            "shortcut_path": self.stage("shortcut").W,
        }


PLANNERS = ("rrt", "deploy")
#: ``auto`` (the command line's default) plans the deploy planner's route first and a further
#: one (an RRT path) only while the best so far can still lose by much: it ends short of the
#: ideal coverage value, or its length exceeds this multiple of the ideal-end bound (issue
#: 13's plan-quality target for teams of 10 and more). No plan that ends at the ideal value
#: is shorter than the bound; an RRT route costs most of a run from about 16 MAVs on (26
#: MAVs among scattered boxes: 89.7 s, where deploy's stages took 1.8 s and came within
#: 1.093 of the bound, the RRT's within 1.098) and breaks a large team's links (fields-100:
#: 28 % of the ideal coverage value).
ROUTE_WORTH = 1.10
#: Candidate routes ``auto`` may plan (each after the first only where it can still win).
AUTO_ROUTES = 2


def choose_planner(planner: str, routes: int | None, n: int) -> tuple[str, int]:
    """``(first planner, routes)``: ``auto`` plans ``deploy`` first (its later routes only where
    they can still win, :data:`ROUTE_WORTH`), up to :data:`AUTO_ROUTES` routes when
    ``routes=None``; a planner named plans its ``routes`` (default 1) every one. ``n``, the
    team's size, decides nothing: what the planners measure does (:func:`run`)."""
    if planner == "auto":
        return "deploy", AUTO_ROUTES if routes is None else routes
    if planner not in PLANNERS:
        raise SwarmpathError(f"planner_name must be auto or one of {', '.join(PLANNERS)} (got {planner!r})",
                             key="planner_name")
    return planner, 1 if routes is None else routes


def plan_stage(scenario: Scenario, checker: FeasibilityChecker, *, seed: int, planner_options: dict | None = None,
               planner: str = "rrt"):
    """The raw path (a :class:`~swarmpath.planning.PlanResult`) of ``planner``: ``rrt`` (the
    thesis's RRT) or ``deploy`` (:mod:`swarmpath.planning.deploy`); where the deploy planner
    finds no path the RRT plans instead (its result says so: ``planner`` and ``message``)."""
    from swarmpath.planning import PlannerConfig, plan
    from swarmpath.planning.deploy import deploy

    if planner not in PLANNERS:
        raise SwarmpathError(f"planner_name must be one of {', '.join(PLANNERS)} (got {planner!r})", key="planner_name")
    config = PlannerConfig.from_scenario(scenario, **(planner_options or {}))
    result = None
    if planner == "deploy":
        try:
            result = deploy(scenario, checker, rng=np.random.default_rng(seed))
        except SwarmpathError as exc:
            refused = str(exc)
    if result is None:
        result = plan(scenario, checker, rng=np.random.default_rng(seed), config=config)
        if planner == "deploy":
            result = replace(result, message=f"deploy refused ({refused}); rrt: {result.message}")
    _certify(checker, result.W, "planner")
    return result


#: Called with each stage as it ends and the index of its candidate route (``run(progress=)``).
Progress = Callable[[Stage, int], None]


def smooth_stages(W: np.ndarray, checker: FeasibilityChecker, *, seed: int, config: SmoothingConfig,
                  progress: Callable[[Stage], None] | None = None,
                  trim: FeasibilityChecker | None = None) -> tuple[Stage, ...]:
    """Shortcut then minimise the raw path W; both results certified (``progress`` hears of each).

    With ``trim`` (the rules the timing keeps, looser than ``checker``'s), a third stage,
    ``trimmed``, shortcuts the minimised path under them: where the margins wrap a corner in
    several short segments, the timing's own rules often take one straight segment, which
    the profiles fly through instead of slowing at each bend.
    """
    from swarmpath.optimisation import optimise_length
    from swarmpath.optimisation.fast import warm_up
    from swarmpath.optimisation.free_end import relax_end

    if config.optimizer == "fast":
        warm_up()  # once per process: the stage's time is the method's, not the kernels' loading
    shortcut_stage = _shortcut_stage("shortcut", W, checker, np.random.default_rng(seed), config, progress)
    best = optimise_length(shortcut_stage.W, checker, method=config.optimizer)
    _certify(checker, best.W, "minimise")
    spent, moves, newton = best.time_s, 0, best.n_newton
    for _ in range(0 if config.fixed_end else FREE_END_ROUNDS):
        t0 = time.perf_counter()
        free = relax_end(best.W, checker)
        moved = metrics.length(free) <= metrics.length(best.W) - 1e-6
        if moved:
            _certify(checker, free, "free end")
            options = {"max_rounds": FREE_END_MINIMISER_ROUNDS} if config.optimizer == "fast" else {}
            best = optimise_length(free, checker, method=config.optimizer, **options)
            _certify(checker, best.W, "minimise")
            moves += 1
            newton += best.n_newton
        spent += time.perf_counter() - t0
        if not moved:
            break
    best = replace(best, time_s=spent)  # the free end's tries count, moved or not
    minimised = Stage("minimised", best.W, metrics.length(best.W), best.time_s,
                      {"optimizer": config.optimizer, "status": best.status.name, "iterations": best.n_iter,
                       "checks": best.n_motion_checks, "end_moves": moves, "newton": newton})
    if progress:
        progress(minimised)
    if trim is None:
        return shortcut_stage, minimised
    trimmed = _shortcut_stage("trimmed", best.W, trim, np.random.default_rng([seed, 2]), config, progress, what="trim")
    return shortcut_stage, minimised, trimmed


def _shortcut_stage(name: str, W: np.ndarray, checker: FeasibilityChecker, rng, config: SmoothingConfig,
                    progress: Callable[[Stage], None] | None, *, what: str | None = None) -> Stage:
    """A shortcut of W under ``checker``'s rules, certified, as the stage ``name``."""
    from swarmpath.smoothing import shortcut

    short = shortcut(W, checker, rng=rng, min_points=config.min_points, max_iters=config.shortcut_iterations)
    _certify(checker, short.W, what or name)
    stage = Stage(name, short.W, metrics.length(short.W), short.time_s,
                  {"accepted": short.n_accepted, "permuted": short.n_permuted, "checks": short.n_motion_checks})
    if progress:
        progress(stage)
    return stage


def check_start(scenario: Scenario) -> Scenario:
    """The scenario, once the checker has found its start configuration feasible under the
    rules as written (docs/formats.md: an infeasible start is an input error naming ``team.start``)."""
    found = FeasibilityChecker(scenario).config_violations(scenario.team.start)
    if found:
        raise SwarmpathError(f"{scenario.source}: team.start is infeasible: {found[0].describe(with_index=False)}")
    return scenario


def planning_checker(scenario: Scenario) -> FeasibilityChecker:
    """The checker of the rules tightened by the scenario's ``safety`` margins, which every
    planning stage keeps; a start that does not keep them is an input error."""
    checker = FeasibilityChecker(scenario.with_margins())
    if scenario.safety.any:
        found = checker.config_violations(scenario.team.start)
        if found:
            raise SwarmpathError(f"{scenario.source}: team.start does not keep the safety margins: "
                                 f"{found[0].describe(with_index=False)}")
    return checker


def run(scenario: Scenario, *, seed: int = 0, planner_options: dict | None = None,
        smoothing: SmoothingConfig = SmoothingConfig(), checker: FeasibilityChecker | None = None,
        planner: str = "rrt", routes: int | None = 1, progress: Progress | None = None,
        trim: FeasibilityChecker | None = None) -> RunResult:
    """Plan, shortcut and minimise ``routes`` candidate routes; keep the best certified one.

    Candidate 0 is ``planner`` with ``seed`` (the shortcut stage draws from ``seed + 1``);
    the others are RRT paths from the seeds :func:`candidates` derives, so they may
    take other ways round the obstacles (homotopies) than the first. The kept route has
    the highest coverage value, then the least length (each candidate certified as every
    run is). ``planner="auto"`` (:func:`choose_planner`) plans the deploy planner's route
    first (the RRT's where deploy finds none) and a further one only while the best so far
    ends short of the ideal coverage value or is longer than :data:`ROUTE_WORTH` times the
    ideal-end bound; a planner named plans all ``routes``. A candidate whose planner fails
    is skipped; if all fail, the first error is raised. Every stage keeps the rules
    tightened by the safety margins (:func:`planning_checker`, unless a checker is given);
    the lower bounds are of the rules as written. ``progress`` is called with each stage as
    it ends and its route's index; ``trim`` adds the ``trimmed`` stage (:func:`smooth_stages`).
    """
    auto = planner == "auto"
    planner, routes = choose_planner(planner, routes, scenario.n)
    if routes < 1:
        raise SwarmpathError(f"routes must be >= 1 (got {routes})", key="routes")
    checker = checker or planning_checker(scenario)
    if scenario.team.is_moving:  # the API plans a moving start from where its brake stops (timing)
        raise SwarmpathError(f"{scenario.source}: team.start_velocity: the plan stages start at rest; "
                             "plan a moving start with swarmpath.run", key="start_velocity")
    bounds = _IdealBound(scenario)
    best, error, trials, settled = None, None, [], None
    for k, (name, plan_seed) in enumerate(candidates(planner, seed, routes)):
        if auto and best is not None:
            settled = bounds.settled(best[1][-1].W)
            if settled:
                break
        try:
            planned = plan_stage(scenario, checker, seed=plan_seed, planner_options=planner_options, planner=name)
        except SwarmpathError as exc:
            error = error or exc
            continue
        raw = Stage("raw", planned.W, metrics.length(planned.W), planned.time_s,
                    {"iterations": planned.iterations, "nodes": planned.nodes, "checks": planned.checks,
                     "status": planned.status.name, "planner": planned.planner, "seed": plan_seed,
                     "message": planned.message})
        if progress:
            progress(raw, k)
        if best is not None and -best[0][0] > planned.coverage_value + 1e-6:  # (the key rounds to 1e-6)
            # A route whose end is short of the kept route's coverage value is not smoothed: the
            # shortcut and the minimiser keep the end, and the free end only moves it back where
            # the value does not drop (it could rise; rarely past another route's end, never
            # past the ideal). At 100 MAVs an RRT route's smoothing takes minutes.
            trials.append({"planner": planned.planner, "seed": plan_seed, "length": raw.length,
                           "coverage_value": planned.coverage_value, "time_s": raw.time_s, "smoothed": False})
            continue
        stages = (raw, *smooth_stages(planned.W, checker, seed=plan_seed + 1, config=smoothing,
                                      progress=progress and (lambda stage, k=k: progress(stage, k)), trim=trim))
        value = metrics.coverage_value(scenario, stages[-1].W[-1])
        key = (-round(value, 6), stages[-1].length)
        if best is None or key < best[0]:
            best = (key, stages, planned, len(trials))
        trials.append({"planner": planned.planner, "seed": plan_seed, "length": stages[-1].length,
                       "coverage_value": value, "time_s": sum(s.time_s for s in stages)})
    if best is None:
        raise error
    _, stages, planned, kept = best
    stages[0].info.update(routes_tried=len(trials), route_kept=kept, trials=trials)
    if settled:
        stages[0].info["routes_settled"] = settled
    bound = metrics.lower_bound(scenario, stages[-1].W, paths=bounds.paths)
    options = {"seed": seed, "planner": {k: v for k, v in (planner_options or {}).items() if v is not None},
               "smoothing": {"min_points": smoothing.min_points, "shortcut_iterations": smoothing.shortcut_iterations,
                             "optimizer": smoothing.optimizer, "fixed_end": smoothing.fixed_end}}
    return RunResult(stages, bound, (planned.tree_nodes, planned.tree_parent), bounds.of(stages[-1].W),
                     scenario=scenario, options=options)


class _IdealBound:
    """The ideal-end bound of a run's paths, computed once (it depends on the start alone,
    for every path that ends with the ideal coverage value), and whether it settles the
    route choice."""

    def __init__(self, scenario: Scenario):
        self.scenario, self._paths, self._value, self._known = scenario, None, None, False

    @property
    def paths(self) -> ShortestPaths:
        """The rules-1-2 shortest paths of the rules as written, made on first use (one graph per map and radius)."""
        if self._paths is None:
            self._paths = shortest_paths(self.scenario)
        return self._paths

    def of(self, W: np.ndarray) -> float | None:
        """``metrics.lower_bound_ideal_end`` of W."""
        if not metrics.is_ideal_end(self.scenario, np.asarray(W)[-1]):
            return None
        if not self._known:
            self._value, self._known = metrics.lower_bound_ideal_end(self.scenario, W, paths=self.paths), True
        return self._value

    def settled(self, W: np.ndarray) -> str | None:
        """Why no other route can beat the final path W by more than :data:`ROUTE_WORTH`
        (it ends at the ideal coverage value within that multiple of the bound), or None."""
        bound = self.of(W)
        if bound is None or not bound > 0:
            return None
        ratio = metrics.length(W) / bound
        return f"{ratio:.3f} x the ideal-end bound" if ratio <= ROUTE_WORTH else None


def candidates(planner: str, seed: int, routes: int) -> list[tuple[str, int]]:
    """(planner, seed) of each candidate route: ``planner`` with ``seed`` first, then RRT seeds
    derived from ``seed`` and the candidate's index (``numpy.random.SeedSequence``)."""
    extra = [int(np.random.SeedSequence([seed, k]).generate_state(1)[0] % 2**31) for k in range(1, routes)]
    return [(planner, seed)] + [("rrt", s) for s in extra]


def _certify(checker: FeasibilityChecker, W: np.ndarray, stage: str) -> None:
    # The fast yes/no first; the records only to explain a failure.
    if not checker.is_valid_path(W):
        raise SwarmpathError(f"internal error: the {stage} stage returned an infeasible path: {checker.violations(W)[0]}")


def summary_table(result: RunResult) -> str:
    """Stage, configurations, length, ratios to raw and to both lower bounds, time.

    ``/ bound`` judges the path to the final path's own end, ``/ ideal`` (the ideal-end
    bound, docs/formats.md) the choice of end and route too; ``-`` where a bound is undefined.
    """
    raw = result.stages[0].length
    lb, ideal = result.lower_bound, result.lower_bound_ideal_end

    def ratio(length: float, bound: float | None) -> str:
        return f"{length / bound:8.3f}" if bound is not None and np.isfinite(bound) and bound > 0 else f"{'-':>8s}"

    lines = [f"{'stage':10s} {'configs':>7s} {'length m':>10s} {'/ raw':>7s} {'/ bound':>8s} {'/ ideal':>8s} {'time s':>8s}"]
    for s in result.stages:
        lines.append(f"{s.name:10s} {s.configurations:7d} {s.length:10.2f} {s.length / raw:7.3f} "
                     f"{ratio(s.length, lb)} {ratio(s.length, ideal)} {s.time_s:8.3f}")
    lines.append(f"{'bound':10s} {'':7s} {lb:10.2f}")
    lines.append(f"{'ideal end':10s} {'':7s} " + (f"{ideal:10.2f}" if ideal is not None else f"{'none':>10s}"))
    raw_info = result.stages[0].info
    if "routes_tried" in raw_info:
        kept = raw_info["trials"][raw_info["route_kept"]]
        rough = sum(1 for t in raw_info["trials"] if t.get("smoothed") is False)
        lines.append(f"routes: {raw_info['routes_tried']} tried, kept {raw_info['route_kept'] + 1} "
                     f"({kept['planner']}, seed {kept['seed']})"
                     + (f"; {rough} not smoothed (ends short of the kept route's coverage value)" if rough else "")
                     + (f"; no other planned: the kept one is {raw_info['routes_settled']}"
                        if "routes_settled" in raw_info else ""))
        if raw_info.get("message", "").startswith("deploy refused"):
            lines.append(raw_info["message"].split("; rrt:")[0])
    return "\n".join(lines)
