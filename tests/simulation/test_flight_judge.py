"""judge() on synthetic flights with known answers, and the flight files. No RotorPy needed."""

import functools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.simulation import Flight, judge, load_flight, save_flight

DT = 0.01


def head_on(offset=0.3, lost_at=(np.inf, np.inf)):
    """MAV 0 flies x = 1 + t, MAV 1 x = 9 - t, y apart by ``offset``, for 8 s at 2 m altitude."""
    t = np.arange(801) * DT
    P = np.zeros((t.size, 2, 3))
    P[:, 0, 0], P[:, 1, 0] = 1 + t, 9 - t
    P[:, 0, 1], P[:, 1, 1] = 2.0, 2.0 + offset
    P[..., 2] = 2.0
    planned = P.copy()
    planned[:, :, 1] += np.array([-0.1, 0.1])  # the plan kept them 0.2 m further apart
    return Flight(t=t, positions=P, planned=planned, velocities=np.zeros_like(P), lost_at=np.array(lost_at),
                  meta={"vehicle": "crazyflie"})


@pytest.fixture
def open_field():
    return make_scenario(world={"bounds": [0, 0, 10, 10], "obstacles": [[[4, 6], [6, 6], [6, 8], [4, 8]]]},
                         team={"start": [[1, 2], [4, 2.3]]}, constraints={"min_separation": 0.5, "max_range": 4.0})


def test_separation_episode_has_the_right_pair_and_time(open_field):
    flight = head_on()
    report = judge(flight, FeasibilityChecker(open_field))
    assert not report.feasible
    sep = [v for v in report.violations if v.rule == "separation"]
    # |8 - 2t|^2 + 0.09 < 0.25  <=>  t in (3.8, 4.2)
    assert len(sep) == 1 and sep[0].mavs == (0, 1)
    assert sep[0].time == pytest.approx(3.81, abs=1e-9) and sep[0].until == pytest.approx(4.19, abs=1e-9)
    assert sep[0].samples == 39
    assert report.min_separation == pytest.approx(0.3) and report.min_separation_time == pytest.approx(4.0)
    assert report.min_separation_pair == (0, 1)
    assert report.planned_min_separation == pytest.approx(0.5)
    # in range (4 m) while |8 - 2t| <= sqrt(16 - 0.09): the rest is rule 4 broken
    inside = np.abs(8 - 2 * flight.t) <= np.sqrt(16 - 0.09) + 1e-6
    assert report.localized_share == pytest.approx(inside.mean())
    loc = [v for v in report.violations if v.rule == "localization"]
    assert loc and loc[0].time == 0.0
    assert report.max_tracking_error == pytest.approx((0.1, 0.1))
    assert report.max_altitude_error == 0.0


def test_clearance_is_the_distance_to_the_obstacle_union(open_field):
    report = judge(head_on(), FeasibilityChecker(open_field))
    # MAV 1 at y = 2.3 passes under the obstacle (y >= 6): 3.7 m below it
    assert report.min_clearance == pytest.approx(3.7)
    assert report.min_clearance_mav == 1


def test_a_lost_mav_is_a_violation_and_the_dict_is_json(open_field, tmp_path):
    flight = head_on(offset=1.0, lost_at=(np.inf, 6.0))
    report = judge(flight, FeasibilityChecker(open_field))
    assert report.lost == (1,)
    control = [v for v in report.violations if v.rule == "control"]
    assert control and control[0].mavs == (1,) and control[0].time == 6.0
    out = report.to_dict()
    text = json.dumps(out, allow_nan=False)
    assert '"feasible": false' in text and out["n_violations"] == len(report.violations)
    save_flight(tmp_path, flight, out)
    again = load_flight(tmp_path)
    assert np.array_equal(again.positions, flight.positions) and np.array_equal(again.lost_at, flight.lost_at)
    doc = json.loads((tmp_path / "flight.json").read_text())
    assert doc["format"] == "swarmpath.flight/1" and doc["summary"]["lost"] == [1]
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


@functools.cache
def _forest():
    from conftest import ROOT
    from swarmpath.scenario.io import load_scenario

    return load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.001, 0.5))
def test_judged_against_a_reference_equals_judged_alone(seed, spread):
    """A Reference measured once gives every flight of the plan the same report, and the
    least clearance measured where it may be least is the least over every centre."""
    from swarmpath import metrics
    from swarmpath.simulation import reference

    scenario = _forest()
    checker = FeasibilityChecker(scenario)
    rng = np.random.default_rng(seed)
    t = np.arange(600) * DT
    xmin, ymin, xmax, ymax = scenario.world.bounds
    a, b = rng.uniform([xmin, ymin], [xmax, ymax], (2, scenario.n, 2))
    planned = np.zeros((t.size, scenario.n, 3))
    planned[..., :2] = a + (b - a) * (t / t[-1])[:, None, None]
    planned[..., 2] = 2.0
    wobble = spread * np.sin(rng.uniform(0.5, 3.0, (1, scenario.n, 2)) * t[:, None, None] + rng.uniform(0, 6, (scenario.n, 2)))
    flight = Flight(t=t, positions=planned + np.concatenate([wobble, np.zeros((t.size, scenario.n, 1))], axis=2),
                    planned=planned, velocities=np.zeros_like(planned), lost_at=np.full(scenario.n, np.inf))
    alone = judge(flight, checker)
    assert judge(flight, checker, against=reference(planned, checker, scenario)) == alone
    P = flight.positions[..., :2]
    assert alone.localized_share == checker.localization_valid(P, P).mean()
    assert alone.feasible == bool(checker.is_valid_configs(P).all())
    every = metrics.signed_distance(checker.union, P.reshape(-1, 2))
    assert alone.min_clearance == every.min()
    k, i = np.unravel_index(int(np.argmin(every)), P.shape[:2])
    assert (alone.min_clearance_time, alone.min_clearance_mav) == (t[k], i)
    want = metrics.slacks_at(scenario, P).min(axis=0)
    assert [alone.slacks[name] for name in metrics.SLACK_NAMES] == pytest.approx(want, abs=1e-12)
    assert [alone.planned_slacks[name] for name in metrics.SLACK_NAMES] == pytest.approx(
        metrics.slacks_at(scenario, planned[..., :2]).min(axis=0), abs=1e-12)
