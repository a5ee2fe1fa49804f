"""Timed pieces: written by schedule, round-tripped through plan files, certified by verify."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import ROOT, make_scenario, seg
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import Plan, load_plan, plan_from_mapping, plan_to_mapping, save_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing import blend as B
from swarmpath.timing.schedule import schedule
from swarmpath.verification import report

EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"


@pytest.fixture(scope="module")
def corridor():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    return scn, FeasibilityChecker(scn), load_plan(EXAMPLE, scn)


@pytest.fixture(scope="module")
def timed(corridor):
    scn, checker, plan = corridor
    return schedule(plan, checker, profile="blend")


def test_schedule_writes_pieces_that_match_the_samples(timed):
    plan, result, _ = timed
    T = np.array([d for d, _ in plan.pieces])
    C = np.stack([c for _, c in plan.pieces])
    assert C.shape[1:] == (6, 3, 2) and np.all(T > 0)
    assert T.sum() == pytest.approx(plan.times[-1], abs=1e-9)
    starts = np.concatenate([[0.0], np.cumsum(T)])
    j = np.clip(np.searchsorted(starts, plan.samples_t, side="right") - 1, 0, len(T) - 1)
    tau = plan.samples_t - starts[j]
    P = np.einsum("sk,sknc->snc", tau[:, None] ** np.arange(6), C[j])
    assert np.abs(P - plan.samples_positions).max() < 1e-9
    assert "fallback" not in plan.meta["timing"]


def test_pieces_round_trip_through_plan_files(timed, corridor, tmp_path):
    scn = corridor[0]
    plan = timed[0]
    save_plan(tmp_path / "plan.json", plan)
    back = load_plan(tmp_path / "plan.json", scn)
    assert len(back.pieces) == len(plan.pieces)
    for (t0, c0), (t1, c1) in zip(plan.pieces, back.pieces):
        assert t0 == t1 and np.array_equal(c0, c1)
    data = json.loads((tmp_path / "plan.json").read_text())
    assert set(data["pieces"][0]) == {"duration", "coef"}


@pytest.mark.parametrize("pieces, key, problem", [
    ([{"duration": 0.0, "coef": [[[1, 1], [2, 1], [1.5, 2]]]}], "pieces[0].duration", "> 0"),
    ([{"duration": 1.0, "coef": [[[1, 1], [2, 1], [1.5, 2]]]}, {"duration": 1.0, "coef": [[[1, 1], [2, 1]]]}],
     "pieces[1].coef", "shape (d + 1, n, 2)"),
    ([{"duration": 1.0}], "pieces[0]", "'duration' and 'coef'"),
    ({"duration": 1.0}, "pieces", "must be a list"),
    ([{"duration": "1", "coef": [[[1, 1], [2, 1], [1.5, 2]]]}], "pieces[0].duration", "number"),
])
def test_bad_pieces_name_the_file_and_key(corridor, pieces, key, problem):
    scn, _, plan = corridor
    data = plan_to_mapping(plan)
    data["pieces"] = pieces
    with pytest.raises(SwarmpathError) as err:
        plan_from_mapping(data, scn, label="plan.json")
    message = str(err.value)
    assert message.startswith(f"plan.json: {key} ") and problem in message and "\n" not in message


def test_verify_certifies_pieces(timed, corridor):
    scn, checker, _ = corridor
    out = report(scn, timed[0], checker)
    assert out["feasible"], out["violations"]


def test_verify_rejects_infeasible_pieces_of_a_feasible_path(timed, corridor):
    scn, checker, _ = corridor
    plan = timed[0]
    # Bend the longest piece: MAV 0 swerves 6 m sideways mid-piece (96 u^2 (1 - u)^2) and back.
    j = max(range(len(plan.pieces)), key=lambda k: plan.pieces[k][0])
    T, C = plan.pieces[j]
    C = C.copy()
    C[2:5, 0, 1] += 96.0 * np.array([1.0, -2.0, 1.0]) / T ** np.arange(2, 5)
    pieces = plan.pieces[:j] + ((T, C),) + plan.pieces[j + 1:]
    bent = dataclasses.replace(plan, pieces=pieces, samples_t=None, samples_positions=None)
    assert checker.is_valid_path(bent.waypoints)
    out = report(scn, bent, checker)
    assert not out["feasible"]
    assert out["violation_records"] and all(v["kind"] == "piece" and v["index"] == j for v in out["violation_records"])
    assert "piece" in out["violations"][0]


def test_schedule_falls_back_to_stop_when_a_blend_cannot_be_certified(monkeypatch):
    # Corner windows left unchecked cut MAV 0's corner into the obstacle: the final
    # certificate catches it and the plan is timed with stops instead, quietly.
    scn = make_scenario(team={"start": [[1, 6.05], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6.05], [1, 7]], [[6.05, 6.05], [7, 7]], [[6.05, 1.0], [7, 1.0]])
    monkeypatch.setattr(B, "_window_offenders", lambda pieces, owner, checker: {})
    plan, result, durations = schedule(Plan(scenario=scn.name, waypoints=W), checker, profile="blend")
    assert plan.meta["timing"]["fallback"] == "stop"
    assert plan.meta["timing"]["duration"] == pytest.approx(durations["stop"])
    assert checker.is_valid_pieces([t for t, _ in plan.pieces], [c for _, c in plan.pieces]).all()
    assert report(scn, plan, checker)["feasible"]


def test_unsampled_schedule_has_the_sampled_pieces_and_falls_back_the_same(corridor, monkeypatch):
    scn, checker, plan = corridor
    sampled, _, _ = schedule(plan, checker, profile="snap", compare=())
    bare, _, _ = schedule(plan, checker, profile="snap", compare=(), sampled=False)
    assert bare.samples_t is None and bare.samples_positions is None
    assert len(bare.pieces) == len(sampled.pieces)
    assert all(a == b and np.array_equal(c, d) for (a, c), (b, d) in zip(bare.pieces, sampled.pieces))
    # the certificate still decides: a blend left unchecked at its corners falls back to stop
    scn = make_scenario(team={"start": [[1, 6.05], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6.05], [1, 7]], [[6.05, 6.05], [7, 7]], [[6.05, 1.0], [7, 1.0]])
    monkeypatch.setattr(B, "_window_offenders", lambda pieces, owner, checker: {})
    plan, _, _ = schedule(Plan(scenario=scn.name, waypoints=W), checker, profile="blend", sampled=False)
    assert plan.meta["timing"]["fallback"] == "stop"
    assert checker.is_valid_pieces([t for t, _ in plan.pieces], [c for _, c in plan.pieces]).all()


def test_schedule_of_an_infeasible_path_is_a_one_line_error():
    scn = make_scenario()
    checker = FeasibilityChecker(scn)
    W = seg([[1, 1], [2, 1]], [[8, 8], [9, 8]])  # straight through the obstacle
    with pytest.raises(SwarmpathError) as err:
        schedule(Plan(scenario=scn.name, waypoints=W), checker, profile="blend")
    assert "infeasible" in str(err.value) and "\n" not in str(err.value)


def test_blend_plans_of_the_bundled_scenarios_certified_piece_by_piece(bundled_path, tmp_path):
    from swarmpath.pipeline import run
    from swarmpath.timing.parametrise import parametrise

    scn = load_scenario(bundled_path)
    if scn.n > 10:
        pytest.skip("planning 20 and 50 MAVs takes minutes; the timing benchmark covers them")
    checker = FeasibilityChecker(scn)
    W = run(scn, seed=1, checker=checker).final.W
    result = parametrise(W, checker, profile="blend")
    T, C = result.path.pieces()
    assert checker.piece_violations(T, C) == []
    t, P = result.path.sample(0.01)
    assert checker.is_valid_samples(P)


def test_a_piece_shorter_than_the_clock_resolution_is_dropped_not_written_as_zero():
    # A corridor plan's blend once had a piece of about 1e-16 s after 10 s: its break
    # repeated, the plan file got a duration of 0.0 and could not be read back.
    from swarmpath.timing.pieces import Piece, pieces_to_path

    def line(duration, start, velocity):
        coef = np.zeros((2, 1, 2))
        coef[0, 0], coef[1, 0] = start, velocity
        return Piece(duration, coef)

    pieces = [line(10.0, (0, 0), (1, 0)), line(1e-17, (10, 0), (1, 0)), line(0.0, (10, 0), (0, 0)),
              line(2.0, (10, 0), (0, 1))]
    path = pieces_to_path(pieces)
    durations, _ = path.pieces()
    assert durations.tolist() == [10.0, 2.0]
    np.testing.assert_allclose(path.evaluate(np.array([5.0, 11.0])), [[[5, 0]], [[10, 1]]])
