"""benchmarks/bench_defaults.py, the acceptance of the defaults (issue 22): its sums, its
resume, and that what it runs is what the plain ``swarmpath run`` runs.

The flights themselves are the simulation's (tested there); here the small parts whose
mistakes would misreport the acceptance: a failed run counted as failed flights, the
Wilson intervals, the seeds skipped on a restart, and the options ``run`` passes.
"""

import inspect
import json
import sys

import pytest

from conftest import ROOT
from swarmpath import api, cli
from swarmpath.pipeline import SmoothingConfig
from swarmpath.scenario.generate import FAMILIES
from swarmpath.timing.schedule import RUN_COMPARED

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_defaults as bench  # noqa: E402


def record(seed, *, status="ok", calm=True, ok=8, flights=8, snap=11.0, blend=10.0, predicted=0.99, run_s=5.0,
           radius=0.1, los=True, mavs=3):
    rec = {"seed": seed, "map": f"{FAMILIES[seed % 3]}-{seed}", "family": FAMILIES[seed % 3], "mavs": mavs,
           "radius": radius, "line_of_sight": los, "level": "light", "status": status}
    if status != "ok":
        return {**rec, "stage": "run", "error": "SwarmpathError: no path"}
    first = [] if calm else [{"rule": "obstacles", "mavs": [1], "t": 2.0, "until": 2.1, "place": [1.0, 2.0],
                              "detail": "inside obstacle 0"}]
    failed = [{"seed": j, "violations": 1, "rules": ["separation"],
               "first": [{"rule": "separation", "mavs": [0, 1], "t": 3.0, "until": 3.0, "place": [0.0, 0.0],
                          "detail": "0.49 m apart"}], "slacks": {"separation_slack": -0.01}}
              for j in range(flights - ok)]
    return {**rec, "run_s": run_s, "snap_s": snap, "blend_s": blend, "predicted": predicted,
            "calm": {"feasible": calm, "violations": len(first), "rules": sorted({v["rule"] for v in first}),
                     "first": first, "slacks": {"clearance": 0.05 if calm else -0.002}},
            "batch": {"flights": flights, "ok": ok, "failed": failed}}


def test_summary_counts_a_failed_run_as_an_unclean_map_and_failed_flights():
    recs = [record(0), record(1, calm=False, ok=6), record(2, status="error")]
    s = bench.summarise(recs)
    assert (s["maps"], s["planned"], s["calm_clean"]) == (3, 2, 1)
    assert s["flights"] == 24 and s["successes"] == 14  # the failed map's 8 flights count as failures
    assert s["success"] == pytest.approx(14 / 24)
    assert s["interval"] == pytest.approx(bench.wilson(14, 24))
    assert s["calm_interval"] == pytest.approx(bench.wilson(1, 3))
    assert s["measured_on_predicted"] == pytest.approx(14 / 16)  # over the maps that had a prediction
    assert (s["failed_flights"], s["failed_maps"], s["failed_at_start"]) == (2, 1, 0)
    recs[1]["batch"]["failed"][0]["first"][0]["t"] = 0.0  # broke the rule from the start only
    assert bench.summarise(recs)["failed_at_start"] == 1


def test_summary_ratios_times_and_coverage():
    recs = [record(0, snap=10.5, blend=10.0, run_s=3.0, radius=0.0, los=False, mavs=2),
            record(1, snap=12.0, blend=10.0, run_s=9.0, radius=0.3, mavs=12),
            record(2, snap=10.0, blend=10.0, run_s=4.0, predicted=None)]
    s = bench.summarise(recs)
    assert s["ratio_median"] == pytest.approx(1.05) and s["ratio_max"] == pytest.approx(1.2)
    assert s["run_s_median"] == 4.0 and s["run_s_max"] == 9.0
    assert s["predicted_mean"] == pytest.approx(0.99) and s["predicted_maps"] == 2
    assert s["families"] == {f: 1 for f in FAMILIES}
    assert s["mavs"] == [2, 12] and s["radius"] == [0.0, 0.3] and s["radius_zero"] == 1
    assert s["line_of_sight"] == [2, 1]


def test_failures_name_each_failing_map_flight_and_rule(tmp_path):
    recs = [record(0), record(1, calm=False, ok=7), record(2, status="error")]
    lines = bench.failures(recs, tmp_path, start=lambda seed: {"separation_slack": 0.0123})
    assert len(lines) == 3  # map 1: calm air and one flight; map 2: its run
    assert "seed 1" in lines[0] and "calm air 1 violations (obstacles)" in lines[0] and "clearance -2.0 mm" in lines[0]
    assert "light flight seed 0" in lines[1] and "separation_slack -10.0 mm" in lines[1]
    assert "--level light --seed 0" in lines[1] and "the start's least separation_slack 12.3 mm" in lines[1]
    assert "error in run" in lines[2] and "seed 2" in lines[2]
    text = bench.report(recs, tmp_path, "light", start=lambda seed: {"separation_slack": 0.0})
    assert text.count("\n- ") == 3 and "| 3 | 1 (33.3 %)" in text


def test_resume_skips_the_maps_done_and_a_torn_line(tmp_path):
    file = tmp_path / "results.jsonl"
    bench.append_result(file, record(26000))
    bench.append_result(file, record(26002, status="error"))
    with open(file, "a") as f:
        f.write('{"seed": 26001, "map": "pol')  # a run killed while writing
    done = bench.load_results(file)
    assert sorted(done) == [26000, 26002]
    assert bench.todo(26000, 4, done) == [26001, 26003]
    bench.append_result(file, record(26002))  # a map run again: the last record wins
    assert bench.load_results(file)[26002]["status"] == "ok"
    assert all(json.loads(line)["seed"] for line in file.read_text().splitlines()[:2])


def test_start_slacks_are_the_start_formations():
    from swarmpath import metrics
    from swarmpath.scenario.io import scenario_from_mapping

    got = bench.start_slacks(26001)
    scenario = scenario_from_mapping(bench.map_mapping(26001))
    assert got["separation_slack"] == pytest.approx(
        metrics.slacks_at(scenario, scenario.team.start[None])[0][1])
    assert set(got) == set(metrics.SLACK_NAMES)


def test_maps_are_drawn_from_their_seed_every_family():
    a, b = bench.map_mapping(26000), bench.map_mapping(26000)
    assert a == b and a["name"] == f"{FAMILIES[26000 % 3]}-26000"
    assert {bench.map_mapping(s)["name"].rsplit("-", 1)[0] for s in range(26000, 26003)} == set(FAMILIES)


def test_plain_run_passes_api_run_its_defaults(monkeypatch, tmp_path):
    """The bench calls api.run(scenario) and api.time(profile snap, compare RUN_COMPARED):
    that is what ``swarmpath run MAP --out DIR`` does with no flags."""
    defaults = {k: p.default for k, p in inspect.signature(api.run).parameters.items()
                if p.default is not inspect.Parameter.empty}
    seen = {}

    class Stop(Exception):
        pass

    def fake_run(scenario, **kwargs):
        seen["run"] = kwargs
        return "result"

    def fake_time(scenario, result, **kwargs):
        seen["time"] = kwargs
        raise Stop

    monkeypatch.setattr(api, "run", fake_run)
    monkeypatch.setattr(api, "time", fake_time)
    with pytest.raises(Stop):
        cli.main(["run", "corridor", "--out", str(tmp_path / "out")])
    for key, value in seen["run"].items():
        if key == "progress":
            continue
        if key == "planner":
            assert not value and defaults[key] is None
        elif key == "smoothing":
            assert value == SmoothingConfig() == defaults[key]
        else:
            assert value == defaults[key], key
    assert seen["time"] == {"profile": "snap", "compare": RUN_COMPARED, "progress": False}  # no --check: no bar

