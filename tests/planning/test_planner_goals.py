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


@pytest.mark.parametrize("name, seeds", [("plaza-20", (1, 2, 3)), ("fields-50", (1, 3))])
def test_large_teams_end_at_ideal_coverage(name, seeds):
    """Issue 13: fields-50 and plaza-20 stay at the ideal value. Seeds 1 and 3 of fields-50
    deadlocked at 20-31 % of it when the descent probes were scored half a step away."""
    scn = bundled(name)
    for seed in seeds:
        result = plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(seed))
        assert result.coverage_value >= result.ideal_value - 1e-6, (seed, result.message)
