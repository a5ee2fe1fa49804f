"""Tunables of the seed planner, read from a scenario's ``planner:`` mapping.

Every key of :class:`PlannerConfig` may be given in the scenario file::

    planner:
      step: 1.0            # m, d in the thesis
      branching: 5         # k, candidate steps per MAV (BF)
      iterations: 4000

and overridden by the caller (the command line) through
:meth:`PlannerConfig.from_scenario`. Values are validated here, once, with one-line
errors that name the file and the key, e.g.
``forest.yaml: planner.step must be > 0 (got -1)``.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

from swarmpath.errors import SwarmpathError

TARGET_MODES = ("formation", "point")


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of the RRT seed planner (Hobza 2015, section 4.1).

    Attributes
    ----------
    step : float
        d, the length of every MAV's step between two tree configurations, m.
        1 m is a quarter of the bundled ``max_range`` and the size of the bundled
        camera footprints: short enough to pass 3 m doors with a team of three, long
        enough to cross an 80 m map in about a hundred configurations.
    branching : int
        k, the branching factor BF: candidate steps per MAV (thesis default 5).
    heading_spread : float
        Half the fan of candidate headings around a MAV's present heading, rad; the k
        headings span ``[-heading_spread, heading_spread]`` (thesis eqs 3-4: pi/4).
    iterations : int
        Budget of the whole search: random samples drawn in the exploration phase
        plus joint steps tried in the coverage phase. 6000 is twice what the slowest
        bundled case (fields-50, 80 m to cross) needed to reach its goal in 10 seeds;
        the search usually stops long before (ideal coverage, stall or deadlock).
    coverage_start : int
        The coverage phase begins at the first iteration at or after this one at
        which some tree configuration has a footprint on a goal area (the thesis's
        "set number of iterations"). Default 0: start as soon as a goal area is seen.
        The coverage phase draws the rest of the team in by itself, and on the bundled
        scenarios a later start gave no better coverage, only longer runs; raise it to
        let the tree explore longer first (with ``goal_bias``, inside the goal areas).
    seed : int
        Seed of the random generator used when :func:`~swarmpath.planning.plan` is not
        given one (``np.random.default_rng(seed)``).
    goal_bias : float
        Probability, in [0, 1], that a random point is drawn inside the goal areas
        instead of the whole map (the usual RRT goal bias). Default 0, as the thesis:
        the map alone is sampled. Measured, 0.1 brought the first goal contact forward
        by a fifth on forest-10 and not at all on fields-50.
    batch : int
        Random points expanded per feasibility-checker call in the exploration phase;
        the nearest nodes of one batch are searched in the tree as it was before it.
        16 was the fastest of 1, 4, 8, 16, 32 on the bundled scenarios (3x faster than 1).
    coverage_proposals : int
        Joint steps proposed (with different MAV orders) and checked in one checker
        call at each coverage iteration; the feasible one of highest coverage value wins.
    patience : int
        Consecutive coverage iterations without any feasible joint step after which
        the team is deadlocked and the search ends.
    stall : int
        Coverage iterations without a better coverage value after which the search
        ends (0: never). Once the footprints are spread, the remaining steps are
        random moves that keep the value; this bounds the time they take.
    guide : float
        Share, in [0, 1], of the exploration rounds that are *descent* steps instead of
        a batch of random points: from the tree node nearest to a goal area along the
        free space (:mod:`swarmpath.planning.guide`), every MAV takes the candidate step
        that brings it nearest to that goal, or hovers (:mod:`swarmpath.planning.rrt`).
        0 is the thesis's RRT alone. Measured on generated warehouses (40 x 25 m, 2-12
        MAVs, 100 seeds), 0.5 raised the share of seeds that reach a goal within the
        default budget from 62 % (0) to 99 %, and cut the median planning time from 7.3
        to 3.1 s.
    targets : str
        ``formation`` (default): MAV i steps towards ``P + (x_i - centroid)``, so that the
        team moves towards P keeping its shape; ``point``: every MAV steps towards P
        itself, as the thesis writes it (the team then contracts onto P; see
        :mod:`swarmpath.planning.rrt` for the measurements behind the default).
    """

    step: float = 1.0
    branching: int = 5
    heading_spread: float = math.pi / 4
    iterations: int = 6000
    coverage_start: int = 0
    seed: int = 0
    goal_bias: float = 0.0
    batch: int = 16
    coverage_proposals: int = 8
    patience: int = 25
    stall: int = 200
    guide: float = 0.5
    targets: str = "formation"

    def __post_init__(self) -> None:
        _validate(asdict(self), "PlannerConfig")

    @classmethod
    def from_scenario(cls, scenario, **overrides: Any) -> "PlannerConfig":
        """The scenario's ``planner:`` options, then ``overrides``, over the defaults.

        Parameters
        ----------
        scenario : Scenario
            its ``planner`` mapping is read and ``source`` labels the errors.
        **overrides
            any field of :class:`PlannerConfig`; ``None`` values are ignored, so a
            command line may pass every option it has, given or not.

        Raises
        ------
        SwarmpathError
            one line naming the file and the key: unknown key, wrong type, out of range.
        """
        label = getattr(scenario, "source", "<scenario>")
        values = dict(getattr(scenario, "planner", None) or {})
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**_validate(values, label))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values, for plan files and experiment stores."""
        return asdict(self)


_INTS = {"branching": 1, "iterations": 1, "coverage_start": 0, "seed": 0, "batch": 1, "coverage_proposals": 1, "patience": 1, "stall": 0}


def _validate(values: Mapping[str, Any], label: str) -> dict[str, Any]:
    """Check types and ranges; return the values with floats as float."""
    known = [f.name for f in fields(PlannerConfig)]

    def fail(key: str, problem: str) -> SwarmpathError:
        return SwarmpathError(f"{label}: planner.{key} {problem}")

    out: dict[str, Any] = {}
    for key, value in values.items():
        if key not in known:
            hint = difflib.get_close_matches(str(key), known, n=1)
            more = f"; did you mean '{hint[0]}'?" if hint else f"; known keys: {', '.join(sorted(known))}"
            raise fail(str(key), f"is not a known key{more}")
        if key == "targets":
            if value not in TARGET_MODES:
                raise fail(key, f"must be one of {', '.join(TARGET_MODES)} (got {value!r})")
            out[key] = value
        elif key in _INTS:
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail(key, f"must be a whole number (got {value!r})")
            if value < _INTS[key]:
                raise fail(key, f"must be >= {_INTS[key]} (got {value})")
            out[key] = int(value)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise fail(key, f"must be a number (got {value!r})")
            if not math.isfinite(value):
                raise fail(key, f"must be finite (got {value!r})")
            value = float(value)
            if key == "step" and value <= 0:
                raise fail(key, f"must be > 0 (got {value:g})")
            if key == "heading_spread" and not 0 <= value <= math.pi:
                raise fail(key, f"must be in [0, pi] rad (got {value:g})")
            if key in ("goal_bias", "guide") and not 0 <= value <= 1:
                raise fail(key, f"must be in [0, 1] (got {value:g})")
            out[key] = value
    return out
