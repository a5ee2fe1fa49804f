"""What every planner promises: the :class:`Planner` protocol and its :class:`PlanResult`.

A planner turns a scenario into a first feasible joint path ``W`` (r, n, 2) that starts
at ``team.start`` and ends where the cameras watch the goal areas. It never decides
feasibility itself: every motion it keeps was accepted by the
:class:`~swarmpath.geometry.feasibility.FeasibilityChecker` it was given (OMPL's
``SpaceInformation`` pattern, STYLE.md).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - imports for annotations only
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.planning.config import PlannerConfig
    from swarmpath.scenario.model import Scenario


class PlanStatus(enum.Enum):
    """How the search ended once a goal area was reached."""

    #: every footprint lies inside the goal areas, none overlapping: nothing to gain.
    IDEAL = "ideal"
    #: the iteration budget was spent.
    BUDGET = "budget"
    #: the coverage phase found no feasible joint step ``patience`` times in a row.
    DEADLOCK = "deadlock"
    #: the best coverage value did not rise for ``stall`` coverage iterations.
    STALLED = "stalled"
    #: the deploy planner's formation where the goals hold fewer than n disjoint footprints.
    BEST_COVERAGE = "best coverage"


@dataclass(frozen=True)
class PlanResult:
    """Outcome of a planner run.

    Attributes
    ----------
    W : (r, n, 2) float array, m
        the raw joint path from ``team.start`` (``W[0]``) to the configuration of
        highest coverage value in the tree; every segment was accepted by the checker.
    tree_nodes : (N, n, 2) float array, m
        every configuration of the tree, the root (``team.start``) first.
    tree_parent : (N,) int array
        index of each node's parent, -1 for the root (the thesis's matrix columns i, j).
    iterations : int
        iterations spent (random samples, then coverage steps).
    nodes : int
        N, the size of the tree.
    checks : int
        synchronized segments the checker examined for this run (``n_motion_checks``).
    time_s : float
        wall-clock planning time, s.
    coverage_value : float
        ``metrics.coverage_value`` of ``W[-1]``, m^2.
    ideal_value : float
        n times the footprint area, m^2: the value of n disjoint footprints inside the
        goal areas, an upper bound of ``coverage_value``.
    reached_goal : bool
        whether a footprint of ``W[-1]`` overlaps a goal area.
    status : PlanStatus
        how the coverage phase ended.
    message : str
        one human-readable line about the outcome.
    planner : str
        which planner made the path (``rrt``, ``deploy``).
    """

    W: np.ndarray
    tree_nodes: np.ndarray
    tree_parent: np.ndarray
    iterations: int
    nodes: int
    checks: int
    time_s: float
    coverage_value: float
    ideal_value: float
    reached_goal: bool
    status: PlanStatus
    message: str
    planner: str = "rrt"

    @property
    def success(self) -> bool:
        """True when the path ends with a footprint on a goal area (always, if returned)."""
        return self.reached_goal

    @property
    def coverage_ratio(self) -> float:
        """``coverage_value / ideal_value``, in [0, 1]."""
        return self.coverage_value / self.ideal_value if self.ideal_value > 0 else 0.0


@runtime_checkable
class Planner(Protocol):
    """A seed planner: one method, like OMPL's ``Planner::solve``."""

    def plan(
        self,
        scenario: "Scenario",
        checker: "FeasibilityChecker",
        *,
        rng: np.random.Generator | None = None,
        config: "PlannerConfig | None" = None,
    ) -> PlanResult:
        """Plan a feasible joint path from ``team.start`` to a place watching the goals.

        Raises
        ------
        SwarmpathError
            when the start configuration is infeasible, or no goal area is reached
            within the budget.
        """
        ...  # pragma: no cover
