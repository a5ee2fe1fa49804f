"""A mission's files: ``mission.json``, every plan (with its own scenario), the flight, the figures.

``DIR/mission.json`` (format ``swarmpath.missions/1``) holds the events, each re-plan with its
trigger, latencies and the plan it produced, the verdict and the figures of the run;
``DIR/events.yaml`` the events flown; ``DIR/plans/plan-K.json`` each plan (the first, then
each re-plan's) beside ``plan-K.scenario.json``, the scenario it was certified for (its
sub-team's moving start, the world known at its commit, the margins its timing kept), so
``swarmpath verify plans/plan-K.scenario.json plans/plan-K.json --with-margins`` checks it;
``DIR/flight.npz`` and ``flight.json`` the flight (all n MAVs; ``meta.left_at`` when each
lost MAV left); ``mission-paths.png`` and ``mission-timeline.png`` the figures. The folder is written
atomically (staged beside it and moved in).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from swarmpath.errors import SwarmpathError
from swarmpath.files import jsonable, read_text, staged_folder, write_atomic
from swarmpath.missions.events import events_from_mapping, save_events
from swarmpath.plans import save_plan
from swarmpath.scenario.io import scenario_to_mapping

MISSION_FORMAT = "swarmpath.missions/1"


def write_mission(result, out, *, figures: bool = True, progress=None) -> list[Path]:
    """Write a :class:`~swarmpath.missions.verdict.MissionResult` into the folder ``out``; the
    files (in ``out``). Everything is written into a folder beside ``out`` first and moved in
    at the end (:func:`swarmpath.files.staged_folder`): an error leaves nothing half-written,
    and the plans of a mission written there before give way to these only then.
    ``progress(text)`` hears of each kind of file as it is written."""
    from swarmpath.simulation.flight import save_flight

    out = Path(out)
    say = progress or (lambda text: None)
    names = []
    with staged_folder(out) as stage:
        (stage / "plans").mkdir()
        for k, (plan, scenario) in enumerate(zip(result.plans, result.plan_scenarios)):
            save_plan(stage / "plans" / f"plan-{k:02d}.json", plan)
            write_atomic(stage / "plans" / f"plan-{k:02d}.scenario.json",
                         json.dumps(jsonable(scenario_to_mapping(scenario))) + "\n")
            names += [f"plans/plan-{k:02d}.json", f"plans/plan-{k:02d}.scenario.json"]
        say(f"{len(result.plans)} plans, each with its scenario")
        save_events(stage / "events.yaml", result.events)
        names.append("events.yaml")
        names += [p.name for p in save_flight(stage, result.flight, {"success": result.success})]
        say("the flight")
        doc = result.to_dict()
        if figures:
            from swarmpath.plots.mission import mission_figures

            figs = mission_figures(result.scenario, result.flight, doc["events"], doc["replans"], stage)
            doc["figures"] = [f.name for f in figs]
            names += [f.name for f in figs]
            say(f"{len(figs)} figures")
        write_atomic(stage / "mission.json", json.dumps(jsonable(doc), indent=1) + "\n")
        names.append("mission.json")
        if (out / "plans").is_dir():  # a mission written here before: its plans give way to these
            shutil.rmtree(out / "plans")
    return [out / name for name in names]


def load_mission(path, scenario) -> dict:
    """A mission's ``mission.json`` (or its folder) read back: the mapping, with ``events``
    validated against ``scenario`` (:class:`~swarmpath.missions.events.Event` tuples) and the
    folder under ``dir``.

    Raises
    ------
    SwarmpathError
        naming the file: missing, not JSON, not a mission, or of another scenario.
    """
    path = Path(path)
    file = path / "mission.json" if path.is_dir() else path
    try:
        doc = json.loads(read_text(file))
    except json.JSONDecodeError as exc:
        raise SwarmpathError(f"{file}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != MISSION_FORMAT:
        raise SwarmpathError(f"{file}: format must be '{MISSION_FORMAT}' (a mission written by swarmpath mission)")
    if doc.get("scenario") != scenario.name:
        raise SwarmpathError(f"{file}: scenario names '{doc.get('scenario')}' but the scenario is '{scenario.name}'")
    doc["events"] = events_from_mapping({"events": doc.get("events", [])}, scenario, label=str(file))
    doc["dir"] = file.parent
    return doc


def is_mission_file(path) -> bool:
    """Whether ``path`` is a mission folder or a ``mission.json`` (by its format, not its name)."""
    path = Path(path)
    file = path / "mission.json" if path.is_dir() else path
    if not file.is_file():
        return False
    try:
        return json.loads(file.read_text(encoding="utf-8")).get("format") == MISSION_FORMAT
    except (OSError, ValueError, AttributeError):
        return False
