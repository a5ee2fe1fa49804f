"""A mission's replay: `swarmpath view` and `export --format mcap` of a mission folder show its
events and switches where they happen; a lost MAV draws no edge after its loss."""

import contextlib
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from swarmpath.cli import main
from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.files import write_mission
from swarmpath.missions.loop import MissionRun, fly_missions, initial_plan
from swarmpath.missions.replay import replay_of_folder
from swarmpath.scenario.io import scenario_from_mapping

from test_mission import OPTIONS, STRIP, events_of, strip  # noqa: F401 (the fixture)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "replay"))


@pytest.fixture(scope="module")
def folder(strip, tmp_path_factory):  # noqa: F811
    scenario, plan = strip
    d = tmp_path_factory.mktemp("mission")
    (d / "strip.json").write_text(json.dumps(STRIP))
    events = events_of(strip, "obstacle") + events_of(strip, "lose")
    run = MissionRun(scenario, events_from_mapping({"events": events}, scenario), options=OPTIONS, initial=plan)
    (result,) = fly_missions([run], engine="reference")
    write_mission(result, d / "out")
    return d, scenario, result


def test_the_replay_carries_the_events_and_the_switches(folder):
    d, scenario, result = folder
    replay = replay_of_folder(scenario, d / "out")
    assert [e["kind"] for e in replay.events] == ["obstacle", "lose"]
    commits = [p.meta["mission"]["t0"] for p in result.plans[1:]]
    assert [s["t"] for s in replay.switches] == pytest.approx(commits) and commits
    # the lost MAV 2 has no edge from its loss on, and rule 4 is the rest's
    lose = replay.events[1]["t"]
    I, J = replay.plan.pairs
    after = replay.plan.t >= lose
    with_2 = (I == 2) | (J == 2)
    assert not replay.plan.edges[np.ix_(after, with_2)].any()
    assert replay.plan.localized.all()
    # the reference is the plans spliced: at each switch, the new plan's start
    for p in result.plans[1:]:
        k = int(np.argmin(np.abs(replay.plan.t - p.meta["mission"]["t0"])))
        mavs = p.meta["mission"]["mavs"]
        assert np.abs(replay.plan.positions[k, mavs, :2] - np.asarray(p.pieces[0][1])[0]).max() < 0.05


def test_view_and_mcap_of_a_mission_folder(folder):
    d, scenario, result = folder
    page = d / "page.html"
    assert main(["view", str(d / "strip.json"), str(d / "out"), "--out", str(page)]) == 0
    data = json.loads(re.search(r'id="replay-0">(.*?)</script>', page.read_text(), re.S).group(1))
    assert [e["kind"] for e in data["events"]] == ["obstacle", "lose"] and data["switches"]
    assert data["events"][0]["solid_from"] == pytest.approx(3.5)
    mcap_reader = pytest.importorskip("mcap.reader")
    pytest.importorskip("foxglove")
    decoder = pytest.importorskip("mcap_protobuf.decoder")
    assert main(["export", str(d / "strip.json"), str(d / "out" / "mission.json"), "--format", "mcap",
                 "--out", str(d / "mcap")]) == 0
    with open(d / "mcap" / "strip.mcap", "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        logs = [(m.log_time / 1e9, x.message) for _, c, m, x in reader.iter_decoded_messages(topics=["/mission/events"])]
    times = [t for t, _ in logs]
    texts = [m for _, m in logs]
    assert times == sorted(times)
    assert any(m.startswith("event: obstacle at t=2.00 s") for m in texts)
    assert any(m.startswith("event: MAV 2 lost") for m in texts)
    switch = [t for t, m in logs if m.startswith("switch 1:")]
    assert switch == pytest.approx([result.plans[1].meta["mission"]["t0"]])
    assert main(["export", str(d / "strip.json"), str(d / "out"), "--format", "csv", "--out", str(d / "csv")]) == 2


@contextlib.contextmanager
def mission_page(scenario_file: Path, folder: Path, page: Path):
    """The mission folder's page (`swarmpath view`) open in headless chromium (skips without it)."""
    from browser import Browser, find_chromium

    exe = find_chromium()
    if exe is None:
        pytest.skip("headless chromium is not installed (apt-get install chromium)")
    assert main(["view", str(scenario_file), str(folder), "--out", str(page)]) == 0
    browser = Browser(exe)
    try:
        browser.open(page.as_uri())
        yield browser
    finally:
        browser.close()


def test_the_page_marks_what_has_happened_by_the_sliders_time(folder):
    d, scenario, result = folder
    with mission_page(d / "strip.json", d / "out", d / "page-browser.html") as browser:
        counts = []
        for t in (1.0, 2.1, result.plans[1].meta["mission"]["t0"] + 0.05, 3.0):
            browser.evaluate(f"window.swarmpath.viewers[0].setTime({t})")
            counts.append((browser.evaluate("document.querySelector('.sp-viewer').dataset.events"),
                           browser.evaluate("document.querySelector('.sp-viewer').dataset.switches")))
        assert counts[0] == ("0", "0") and counts[1] == ("1", "0") and counts[2][1] == "1"
        assert counts[3][0] == "2"
        assert "event: MAV 2 lost" in browser.evaluate("document.querySelector('.sp-status').textContent")
        assert browser.problems() == []


@pytest.fixture(scope="module")
def split_and_goal(strip, tmp_path_factory):  # noqa: F811
    """A mission whose loss splits the team (rule 4 broken until joined) and whose goal moves."""
    line = {**STRIP, "team": {"start": [[1, 4], [2.8, 4], [4.6, 4]]}}
    scenario = scenario_from_mapping(line, label="line.json")
    d = tmp_path_factory.mktemp("split")
    (d / "line.json").write_text(json.dumps(line))
    events = [{"t": 0.5, "kind": "lose", "mav": 1},
              {"t": 6.0, "kind": "goal", "goal_areas": [[[10, 5], [13, 5], [13, 7.5], [10, 7.5]]]}]
    run = MissionRun(scenario, events_from_mapping({"events": events}, scenario), options=OPTIONS,
                     initial=initial_plan(scenario, OPTIONS))
    (result,) = fly_missions([run], engine="reference")
    write_mission(result, d / "out", figures=False)
    return d, scenario, result


def test_the_flights_own_violations_are_marked(split_and_goal):
    d, scenario, result = split_and_goal
    broken = result.verdict.violations
    assert broken and all(v.rule == "localization" for v in broken)  # the split's, until joined
    replay = replay_of_folder(scenario, d / "out")
    assert [(m.rule, m.source, m.t, m.until) for m in replay.marks] == \
        [("localization", "flight", pytest.approx(v.time), pytest.approx(v.until)) for v in broken]
    page = d / "page.html"
    assert main(["view", str(d / "line.json"), str(d / "out"), "--out", str(page)]) == 0
    data = json.loads(re.search(r'id="replay-0">(.*?)</script>', page.read_text(), re.S).group(1))
    assert data["marks_total"] == len(broken) and {m["source"] for m in data["marks"]} == {"flight"}
    assert data["marks"][0]["text"] == str(broken[0])


def test_the_page_draws_the_goal_areas_in_force(split_and_goal):
    d, scenario, result = split_and_goal
    with mission_page(d / "line.json", d / "out", d / "page-goal.html") as browser:
        goals = []
        for t in (1.0, 5.9, 6.1, 20.0):
            browser.evaluate(f"window.swarmpath.viewers[0].setTime({t})")
            goals.append(browser.evaluate("document.querySelector('.sp-viewer').dataset.goal"))
            goals.append(browser.evaluate("window.swarmpath.viewers[0].goalsAt().replaced.length"))
        # the scenario's goal until the event, then the new one alone in force, the old one replaced
        assert goals == ["0", 0, "0", 0, "1", 1, "1", 1]
        assert "goal areas replaced" in browser.evaluate("document.querySelector('.sp-viewer').textContent")
        assert browser.problems() == []
