"""The events file (FORMATS.md, swarmpath.events/1): loaded, validated with errors naming file and key."""

import pytest

from conftest import make_scenario
from swarmpath.errors import SwarmpathError
from swarmpath.missions.events import DEFAULT_WARNING, events_from_mapping, load_events, save_events

SCN = make_scenario(team={"start": [[1, 1], [2, 1], [1.5, 2]]})
FORMATS_EXAMPLE = {
    "format": "swarmpath.events/1",
    "events": [
        {"t": 6.0, "kind": "obstacle", "polygon": [[2, 7], [3, 7], [3, 8], [2, 8]], "warning": 2.0},
        {"t": 11.0, "kind": "lose", "mav": 2},
        {"t": 15.0, "kind": "goal", "goal_areas": [[[7, 1], [9, 1], [9, 3], [7, 3]]]},
        {"t": 3.0, "kind": "wind", "wind": [2.5, 0.0], "duration": 5.0},
    ],
}


def test_the_formats_example_loads_sorted_by_time(tmp_path):
    events = events_from_mapping(FORMATS_EXAMPLE, SCN)
    assert [e.kind for e in events] == ["wind", "obstacle", "lose", "goal"]
    wind, obstacle, lose, goal = events
    assert wind.wind == (2.5, 0.0) and wind.duration == 5.0
    assert obstacle.solid_from == 8.0 and obstacle.polygon.shape == (4, 2)
    assert lose.mav == 2 and len(goal.goal_areas) == 1
    for name in ("events.yaml", "events.json"):
        save_events(tmp_path / name, events)
        again = load_events(tmp_path / name, SCN)
        assert [e.to_dict() for e in again] == [e.to_dict() for e in events]


def test_the_warning_defaults_to_two_seconds():
    (e,) = events_from_mapping({"events": [{"t": 1, "kind": "obstacle", "polygon": [[2, 7], [3, 7], [3, 8]]}]}, SCN)
    assert e.warning == DEFAULT_WARNING == 2.0 and e.solid_from == 3.0


@pytest.mark.parametrize("events, key, text", [
    ([{"t": -1, "kind": "lose", "mav": 0}], "events[0].t", "must be >= 0"),
    ([{"t": "soon", "kind": "lose", "mav": 0}], "events[0].t", "must be a number"),
    ([{"t": 1, "kind": "storm"}], "events[0].kind", "must be one of obstacle, lose, goal, wind"),
    ([{"t": 1, "kind": "lose", "mav": 3}], "events[0].mav", "must be a MAV of the team, 0 to 2 (got 3)"),
    ([{"t": 1, "kind": "lose", "mav": 1}, {"t": 2, "kind": "lose", "mav": 1}], "events[1].mav", "lost twice"),
    ([{"t": 1, "kind": "lose", "mav": m} for m in range(3)], "events[2].mav", "loses the last MAV flying"),
    ([{"t": 1, "kind": "lose", "mav": 0, "where": 1}], "events[0].where", "is not a key of a lose event"),
    ([{"t": 1, "kind": "obstacle"}], "events[0].polygon", "is missing"),
    ([{"t": 1, "kind": "obstacle", "polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}], "events[0].polygon", "self-intersecting"),
    ([{"t": 1, "kind": "obstacle", "polygon": [[9, 9], [12, 9], [12, 12]]}], "events[0].polygon", "inside world.bounds"),
    ([{"t": 1, "kind": "obstacle", "polygon": [[2, 7], [3, 7], [3, 8]], "warning": -1}], "events[0].warning", ">= 0"),
    ([{"t": 1, "kind": "goal", "goal_areas": []}], "events[0].goal_areas", "at least one polygon"),
    ([{"t": 1, "kind": "wind", "wind": [12, 0], "duration": 1}], "events[0].wind", "at most 10 m/s"),
    ([{"t": 1, "kind": "wind", "wind": [1, 0], "duration": 0}], "events[0].duration", "must be > 0"),
    ([{"t": 1, "kind": "wind", "duration": 2}], "events[0].wind", "is missing"),
])
def test_bad_events_are_named(events, key, text):
    with pytest.raises(SwarmpathError) as info:
        events_from_mapping({"events": events}, SCN, label="e.yaml")
    message = str(info.value)
    assert message.startswith(f"e.yaml: {key} ") and text in message and "\n" not in message


@pytest.mark.parametrize("data, text", [
    ({"format": "swarmpath.events/2", "events": []}, "format must be 'swarmpath.events/1'"),
    ({"events": {"t": 1}}, "events must be a list"),
    ({"happenings": []}, "happenings is not a known key"),
])
def test_bad_files_are_named(data, text):
    with pytest.raises(SwarmpathError, match=text):
        events_from_mapping(data, SCN, label="e.yaml")
