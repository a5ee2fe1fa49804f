"""Contract test: trajectory objects have RotorPy's interface (as its tests/test_trajectories.py)."""

import inspect

import numpy as np
import pytest

from conftest import seg
from swarmpath.timing.parametrise import PROFILES, parametrise

EXPECTED_UPDATE_SIGNATURE = ["self", "t"]
KEYS = {"x": (3,), "x_dot": (3,), "x_ddot": (3,), "x_dddot": (3,), "x_ddddot": (3,), "yaw": (), "yaw_dot": (), "yaw_ddot": ()}


@pytest.mark.parametrize("profile", [p for p in PROFILES if p not in ("blend", "snap")])  # these need a checker
def test_mav_trajectory_has_rotorpy_interface(profile):
    W = seg([[0, 0], [1, 0]], [[4, 3], [5, 3]], [[8, 3], [9, 3]])
    path = parametrise(W, profile=profile, max_speed=2, max_acceleration=1).path
    traj = path.for_mav(1, altitude=2.5)
    assert list(inspect.signature(type(traj).update).parameters) == EXPECTED_UPDATE_SIGNATURE
    for t in (0.0, 0.5 * path.duration, path.duration, path.duration + 10, np.inf, -1.0):
        out = traj.update(t)
        assert set(out) == set(KEYS)
        for key, shape in KEYS.items():
            assert np.shape(out[key]) == shape and np.all(np.isfinite(out[key])), (key, t)
    assert np.allclose(traj.update(0.0)["x"], [1, 0, 2.5])
    assert np.allclose(traj.update(np.inf)["x"], [9, 3, 2.5])
    assert np.allclose(traj.update(path.duration + 5)["x_dot"], 0)
    mid = traj.update(0.5 * path.duration)
    assert mid["x"][2] == 2.5 and mid["x_dot"][2] == 0.0
