"""The mission's front door: ``swarmpath.mission`` and ``swarmpath mission`` write the folder
whole, say what happens as it happens, and refuse bad input in one line naming it."""

import json

import pytest
import yaml

import swarmpath
from swarmpath.cli import main
from swarmpath.errors import SwarmpathError
from swarmpath.missions.verdict import MissionResult
from test_mission import OPTIONS, STRIP, events_of, strip  # noqa: F401 (the fixture)

FAST = {"margins": OPTIONS.margins, "latency": OPTIONS.latency, "engine": "reference"}


def test_the_api_writes_the_folder_whole_and_says_what_happens(strip, tmp_path):  # noqa: F811
    scenario, _ = strip
    events = {"events": events_of(strip, "obstacle") + events_of(strip, "lose")}
    lines = []
    result = swarmpath.mission(scenario, events, level="calm", out=tmp_path / "out", progress=lines.append, **FAST)
    assert isinstance(result, MissionResult) and result.success, result.verdict.reasons
    doc = json.loads((tmp_path / "out" / "mission.json").read_text())
    assert doc["verdict"]["success"] and len(doc["plans"]) == len(result.plans) >= 2
    assert all((tmp_path / "out" / p["file"]).is_file() for p in doc["plans"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the stage moved in, nothing left beside
    text = "\n".join(lines)
    assert lines[0].startswith("plan before take-off")
    assert "event: obstacle at t=2.00 s" in text and "event: MAV 2 lost at t=2.50 s" in text
    assert "re-plan (obstacle): replanned" in text and "switch at t=" in text
    assert "plans, each with its scenario" in text and "the flight" in text
    # written again into the same folder: the new mission's plans replace the old ones
    again = swarmpath.mission(scenario, {"events": events_of(strip, "wind")}, level="calm", out=tmp_path / "out",
                              figures=False, **FAST)
    plans = sorted(p.name for p in (tmp_path / "out" / "plans").iterdir())
    assert plans == [f"plan-{k:02d}{x}" for k in range(len(again.plans)) for x in (".json", ".scenario.json")]


@pytest.mark.parametrize("kwargs, key", [
    ({"lateny": 0.2}, "lateny"),
    ({"latency": -1.0}, "latency"),
    ({"level": "gale"}, "level"),
])
def test_bad_options_are_named(strip, tmp_path, kwargs, key):  # noqa: F811
    scenario, _ = strip
    with pytest.raises(SwarmpathError) as info:
        swarmpath.mission(scenario, {"events": events_of(strip, "wind")}, out=tmp_path / "out", **kwargs)
    assert key in info.value.keys
    assert not (tmp_path / "out").exists()


def test_an_unwritable_folder_is_refused_before_the_flight(strip, tmp_path):  # noqa: F811
    scenario, _ = strip
    (tmp_path / "file").write_text("")
    with pytest.raises(SwarmpathError, match="cannot create the output folder"):
        swarmpath.mission(scenario, {"events": events_of(strip, "wind")}, out=tmp_path / "file" / "out",
                          progress=pytest.fail, **FAST)  # no line: nothing flown


def test_the_command_prints_the_mission_and_names_bad_events(strip, tmp_path, capsys):  # noqa: F811
    pytest.importorskip("rotorpy")
    (tmp_path / "strip.json").write_text(json.dumps(STRIP))
    (tmp_path / "events.yaml").write_text(yaml.safe_dump({"events": events_of(strip, "wind")}))
    args = ["mission", str(tmp_path / "strip.json"), "--events", str(tmp_path / "events.yaml"),
            "--out", str(tmp_path / "out"), "--level", "light", "--latency", "0.2", "--no-figure"]
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 0, out + err
    assert "event: wind (0.00, 1.50) m/s from t=2.00 s" in err and "re-plan (wind): kept" in err
    assert "success: coverage value" in out and (tmp_path / "out" / "mission.json").is_file()
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({"events": [{"t": 1.0, "kind": "lose", "mav": 7}]}))
    assert main(args[:3] + [str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "none")] + args[6:]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"swarmpath: error: {tmp_path / 'bad.yaml'}: events[0].mav ") and err.count("\n") == 1
    assert not (tmp_path / "none").exists()
