"""Seed planning: a first feasible joint path that ends watching the goal areas.

>>> from swarmpath.planning import plan, PlannerConfig          # doctest: +SKIP
>>> result = plan(scenario, checker, rng=np.random.default_rng(0))  # doctest: +SKIP

* :func:`plan` / :class:`RRTPlanner` - the RRT of Hobza 2015, section 4.1 (:mod:`.rrt`);
* :class:`PlannerConfig` - its tunables, from the scenario's ``planner:`` mapping (:mod:`.config`);
* :class:`PlanResult`, :class:`PlanStatus`, :class:`Planner` - the contract (:mod:`.base`);
* :class:`CoverageModel` - exact, fast ``coverage_value`` and step gains (:mod:`.coverage`);
* :class:`DeployPlanner` (:func:`.deploy.deploy`) - a formation of ideal coverage, assigned and reached
  along shortest paths (:mod:`.deploy`).
"""

from swarmpath.planning.base import Planner, PlanResult, PlanStatus
from swarmpath.planning.config import PlannerConfig
from swarmpath.planning.coverage import CoverageModel
from swarmpath.planning.deploy import DeployPlanner
from swarmpath.planning.rrt import RRTPlanner, plan

__all__ = ["CoverageModel", "DeployPlanner", "Planner", "PlanResult", "PlanStatus", "PlannerConfig", "RRTPlanner", "plan"]
