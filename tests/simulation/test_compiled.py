"""The compiled engine against RotorPy's own code (the per-MAV engine): the same flights to
round-off, for both vehicles and every controller, with wind, gusts, start and mass errors;
draws flown together equal each flown alone; a MAV out of control is held as RotorPy's is."""

import numpy as np
import pytest

from conftest import make_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.simulation import Disturbance, simulate_team, simulate_teams
from swarmpath.simulation.options import CONTROLLERS, VEHICLES
from swarmpath.timing.parametrise import parametrise

pytest.importorskip("rotorpy")

#: m; measured 4e-15 (the same floating-point operations but for summation order)
SAME = 1e-9
DRAW = Disturbance(wind=(2.5, -1.5), gust=(0.8, 0.6), gust_frequency=0.7, gust_spread=0.5, start_offset=0.05,
                   mass_error=0.08, mass_spread=0.04)


def turn():
    """Two MAVs along a corner, timed with minimum jerk (jerk and snap for the feed-forward)."""
    scenario = make_scenario(world={"bounds": [0, 0, 12, 8], "obstacles": []}, team={"start": [[1, 2], [1, 4]]},
                             constraints={"min_separation": 0.5, "max_range": 4.0})
    W = np.array([[[1, 2], [1, 4]], [[4, 2], [4, 4]], [[4, 5], [2, 6]]], float)
    return scenario, parametrise(W, FeasibilityChecker(scenario), profile="smooth").path


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_compiled_flies_what_rotorpy_flies(vehicle, controller):
    scenario, path = turn()
    fly = [simulate_team(scenario, path, vehicle=vehicle, controller=controller, disturbance=DRAW,
                         rng=np.random.default_rng(7), engine=engine, t_extra=0.3) for engine in ("compiled", "per-mav")]
    compiled, rotorpy = fly
    assert compiled.meta["engine"] == "compiled" and rotorpy.meta["engine"] == "per-mav"
    assert np.abs(compiled.positions - rotorpy.positions).max() < SAME
    assert np.abs(compiled.velocities - rotorpy.velocities).max() < SAME
    assert np.array_equal(compiled.lost_at, rotorpy.lost_at)
    assert compiled.tracking_error.max() > 0.01  # the draw moved them: the comparison is not of two hovers


def test_auto_is_the_compiled_engine_and_draws_fly_apart():
    scenario, path = turn()
    draws = [DRAW, Disturbance(wind=(-1.0, 2.0), start_offset=0.1, mass_spread=0.1)]
    together = simulate_teams(scenario, path, draws, rngs=[np.random.default_rng(s) for s in (3, 4)], t_extra=0.3)
    for d, seed, flight in zip(draws, (3, 4), together):
        alone = simulate_team(scenario, path, disturbance=d, rng=np.random.default_rng(seed), t_extra=0.3)
        assert flight.meta["engine"] == alone.meta["engine"] == "compiled"
        assert np.array_equal(alone.positions, flight.positions)


@pytest.mark.slow
def test_a_mav_out_of_control_is_held_as_rotorpy_holds_it():
    from swarmpath.simulation import rotorpy_adapter as adapter
    from swarmpath.simulation.run import flat_outputs, sample_times

    scenario, path = turn()
    t = sample_times(path.duration, t_extra=0.3)
    flat = flat_outputs(path, t, 2.0)
    start = flat["x"][0] + np.array([[0.0, 0.0, 0.0], [0.0, -19.9, 0.0]])  # MAV 1 falls behind past 20 m
    mission = adapter.Mission(t=t, flat=flat, start=start, mass_factor=np.array([1.0, 0.7]),
                              wind=np.zeros((t.size, 2, 3)), vehicle="crazyflie")
    compiled, rotorpy = adapter.fly_compiled(mission), adapter.fly_per_mav(mission)
    assert np.isinf(compiled.lost_at[0]) and np.isfinite(compiled.lost_at[1])
    assert np.array_equal(compiled.lost_at, rotorpy.lost_at)
    assert np.abs(compiled.positions - rotorpy.positions).max() < SAME
    k = int(np.searchsorted(t, compiled.lost_at[1]))
    assert np.all(compiled.positions[k:, 1] == compiled.positions[k - 1, 1]) and np.all(compiled.velocities[k:, 1] == 0)


def test_the_batched_engine_agrees_with_the_compiled_one():
    pytest.importorskip("torch")
    pytest.importorskip("torchdiffeq")
    pytest.importorskip("roma")
    scenario, path = turn()
    a, b = (simulate_team(scenario, path, disturbance=DRAW, rng=np.random.default_rng(2), engine=engine, t_extra=0.3)
            for engine in ("compiled", "batched"))
    assert np.abs(a.positions - b.positions).max() < 1e-6  # torch's derivative is packed in float32 by RotorPy
