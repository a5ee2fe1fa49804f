"""The goal is reached and watched well (issue 3 targets), on the bundled scenarios.

With up to 10 MAVs: at least 9 seeds of 10 end with a footprint on a goal area, and the
median final coverage_value is at least 80 % of the ideal n * footprint area (every
bundled goal area can hold the footprints apart).
"""

import numpy as np
import pytest

from planning_cases import SMALL, bundled
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning import plan


@pytest.mark.parametrize("name", SMALL)
def test_reaches_and_watches_the_goal(name):
    scn = bundled(name)
    ratios = []
    for seed in range(10):
        try:
            result = plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(100 + seed))
        except SwarmpathError:
            ratios.append(0.0)
            continue
        ratios.append(result.coverage_value / result.ideal_value if result.reached_goal else 0.0)
    ratios = np.array(ratios)
    assert (ratios > 0).sum() >= 9, ratios
    assert np.median(ratios) >= 0.8, ratios
