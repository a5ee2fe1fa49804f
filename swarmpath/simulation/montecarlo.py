"""A plan's success rate from flights: N random draws of a disturbance level, flown and counted.

:func:`check` is what ``swarmpath run --check N`` reports: each draw (its seed derived
from ``seed`` and its index, :func:`draw_seed`) flies the timed plan with the compiled
engine, the checker judges it at every 0.01 s sample against the plan's
:class:`~swarmpath.simulation.verdict.Reference` (measured once), and the successes give
the rate's 95 % Wilson interval. One process: a 3-MAV flight of 30 s costs a few tenths
of a second on this machine, judging included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.metrics import SLACK_NAMES
from swarmpath.simulation.disturbance import DEFAULT_LEVEL, LEVELS, Disturbance
from swarmpath.stats import wilson


@dataclass(frozen=True)
class CheckResult:
    """What :func:`check` returns.

    successes and flights; wilson_low and wilson_high, the 95 % Wilson interval of the
    success rate; level, the disturbance level flown; first_violations, how many flights
    broke each rule first (``obstacles``, ``separation``, ``localization``, ``bounds``,
    ``control``); least_slacks, per slack of :data:`swarmpath.metrics.SLACK_NAMES` the
    least over each flight, (flights,) m (negative where the flight broke the rule);
    seeds, each draw's seed (:func:`draw_seed`).
    """

    successes: int
    flights: int
    wilson_low: float
    wilson_high: float
    level: str
    first_violations: Mapping[str, int]
    least_slacks: Mapping[str, np.ndarray]
    seeds: tuple[int, ...]

    @property
    def success(self) -> float:
        """The share of flights that broke no rule."""
        return self.successes / self.flights


def draw_seed(seed: int, j: int) -> int:
    """The seed of draw j of a check seeded by ``seed`` (its disturbance, start and mass errors)."""
    return int(np.random.SeedSequence([seed, j, 23]).generate_state(1)[0])


def check(scenario, timed_path, *, level: str = DEFAULT_LEVEL, flights: int = 100, vehicle: str = "crazyflie",
          controller: str = "integral", seed: int = 0,
          progress: bool | Callable[[int, int], None] = False) -> CheckResult:
    """Fly ``flights`` draws of ``level`` through a timed plan and count the successes.

    Parameters
    ----------
    scenario : Scenario; its rules as written judge the flights
    timed_path : TimedPath, e.g. ``parametrise(W, checker, profile="snap").path``
    level : 'calm' | 'light' | 'moderate' | 'strong' (:data:`~swarmpath.simulation.disturbance.LEVELS`)
    flights : how many draws to fly, >= 1
    vehicle, controller : as :func:`~swarmpath.simulation.simulate_team`
    seed : base of the draws' seeds (:func:`draw_seed`)
    progress : True for a progress bar, or a callable given (flights done, successes so
        far) after each flight

    Raises
    ------
    SwarmpathError
        for a level that is not one of LEVELS, flights < 1, or what
        :func:`~swarmpath.simulation.simulate_teams` refuses.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.simulation.run import fly_timed, reference_of, samples_of

    if level not in LEVELS:
        raise SwarmpathError(f"level must be one of {', '.join(LEVELS)} (got {level!r})", key="level")
    if flights < 1:
        raise SwarmpathError(f"flights must be >= 1 (got {flights})", key="flights")
    checker = FeasibilityChecker(scenario)
    samples = samples_of(timed_path, scenario.motion.altitude)
    against = reference_of(scenario, samples, checker)
    seeds = [draw_seed(seed, j) for j in range(flights)]
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=flights, unit="flight", dynamic_ncols=True, desc=f"{level} check")
    successes, rules = 0, {}
    least = {name: np.empty(flights) for name in SLACK_NAMES}
    try:
        for j, s in enumerate(seeds):
            draw = Disturbance.draw_level(np.random.default_rng(s), level)
            (result,), _ = fly_timed(scenario, timed_path, [draw], [s], vehicle=vehicle, controller=controller,
                                     checker=checker, samples=samples, against=against)
            successes += bool(result["feasible"])
            if result["violations"]:
                rule = result["violations"][0]["rule"]
                rules[rule] = rules.get(rule, 0) + 1
            for name in SLACK_NAMES:
                least[name][j] = result["slacks"][name]
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"{successes}/{j + 1} succeeded", refresh=False)
            elif callable(progress):
                progress(j + 1, successes)
    finally:
        if bar is not None:
            bar.close()
    low, high = wilson(successes, flights)
    return CheckResult(successes=successes, flights=flights, wilson_low=low, wilson_high=high, level=level,
                       first_violations=rules, least_slacks=least, seeds=tuple(seeds))
