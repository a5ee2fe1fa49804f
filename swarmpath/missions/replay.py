"""A mission's replay (the HTML page, the MCAP file): the spliced reference and the flight, with
the events and the switches where they happen.

The reference is rebuilt from the mission's plans (each from its commit instant, for its
sub-team; a lost MAV landing where it was); at every frame the edges, rule 4 and the pair
distances are those of the MAVs still flying, judged by the checker of the world then in
force (:class:`~swarmpath.missions.world.Timeline`), so a lost MAV draws no edge and a new
obstacle blocks sight from when it is solid. The verdict's episodes of rules the flying MAVs
broke are the replay's marks (the flight's), as on a single flight's page; the page draws the
goal areas in force at each instant, those a goal event replaced faded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import pair_indices
from swarmpath.missions.reference import Reference, Segment
from swarmpath.missions.world import Timeline
from swarmpath.replay.frames import DEFAULT_DT, Replay, Track, track
from swarmpath.replay.marks import Mark
from swarmpath.timing.pieces import Piece, pieces_to_path


def mission_replay(scenario, events, plans, flight, *, dt: float = DEFAULT_DT, meta: dict | None = None,
                   violations=()) -> Replay:
    """The :class:`~swarmpath.replay.frames.Replay` of a mission.

    scenario: the mission's; events: its :class:`~swarmpath.missions.events.Event` tuple;
    plans: its plans in order (``meta.mission``: t0, mavs, trigger, strategy); flight: the
    :class:`~swarmpath.simulation.Flight` (all n MAVs); dt s, frame spacing; violations, the
    verdict's episodes of rules the flying MAVs broke (``FlightViolation`` or their
    ``mission.json`` mappings), marked as the flight's.
    """
    timeline = Timeline(scenario, tuple(events))
    reference = Reference(scenario.n, scenario.motion.altitude)
    for k, plan in enumerate(plans):
        m = plan.meta["mission"]
        path = pieces_to_path([Piece(float(T), np.asarray(C, dtype=float)) for T, C in plan.pieces])
        reference.splice(Segment(float(m["t0"]), tuple(int(i) for i in m["mavs"]), path, plan=k))
    for e in events:
        if e.kind == "lose":
            k = min(int(np.searchsorted(flight.t, e.t - 1e-9)), len(flight.t) - 1)
            reference.land(e.mav, e.t, flight.positions[k, e.mav])
    end = float(flight.t[-1])
    t = np.append(np.arange(int(np.ceil(end / dt - 1e-9))) * dt, end)
    plan = _track("plan", t, reference.flat(t)["x"], timeline)
    idx = np.clip(np.searchsorted(flight.t, t - 1e-9), 0, len(flight.t) - 1)
    flown = _track("flight", flight.t[idx], flight.positions[idx], timeline)
    marks = []
    for e in events:
        d = {"t": float(e.t), "kind": e.kind, "label": e.describe()}
        if e.kind == "obstacle":
            d.update(polygon=np.asarray(e.polygon).tolist(), solid_from=float(e.solid_from))
        elif e.kind == "goal":
            d["goal_areas"] = [np.asarray(g).tolist() for g in e.goal_areas]
        elif e.kind == "lose":
            d["mav"] = int(e.mav)
        marks.append(d)
    switches = [{"t": float(p.meta["mission"]["t0"]),
                 "label": f"{p.meta['mission'].get('trigger')}: {p.meta['mission'].get('strategy')}"} for p in plans[1:]]
    return Replay(scenario=scenario, plan=plan, flight=flown, meta={"profile": "mission", **(meta or {})},
                  marks=tuple(sorted((_flight_mark(v) for v in violations), key=lambda k: k.t)),
                  events=tuple(marks), switches=tuple(switches))


def _flight_mark(v) -> Mark:
    """A verdict's episode (a ``FlightViolation`` or its mapping in ``mission.json``) as a mark."""
    get = v.get if isinstance(v, dict) else (lambda key: getattr(v, key))
    text = get("text") if isinstance(v, dict) else str(v)
    return Mark(str(get("rule")), tuple(int(i) for i in get("mavs")), float(get("time")), float(get("until")),
                tuple(float(x) for x in get("place")), "flight", str(text))


def replay_of_folder(scenario, folder, *, dt: float = DEFAULT_DT) -> Replay:
    """The replay of a mission written by ``swarmpath mission --out DIR`` (or its ``mission.json``)."""
    from swarmpath.missions.files import load_mission
    from swarmpath.plans import load_plan
    from swarmpath.scenario.io import load_scenario
    from swarmpath.simulation.flight import load_flight

    doc = load_mission(folder, scenario)
    root = Path(doc["dir"])
    plans = []
    for entry in doc["plans"]:
        file = root / entry["file"]
        plans.append(load_plan(file, load_scenario(file.with_name(file.stem + ".scenario.json"))))
    flight = load_flight(root)
    return mission_replay(scenario, doc["events"], plans, flight, dt=dt,
                          meta={"vehicle": flight.meta.get("vehicle"), "level": flight.meta.get("level")},
                          violations=doc.get("verdict", {}).get("violations", ()))


def _track(label: str, t: np.ndarray, positions: np.ndarray, timeline: Timeline) -> Track:
    """A :class:`Track` whose edges, rule 4, distances and clearances are those of the MAVs
    flying at each frame, in the world then in force (:func:`swarmpath.replay.frames.track` of
    each stretch between changes, its columns put back in the team's)."""
    t = np.asarray(t, dtype=float)
    positions = np.asarray(positions, dtype=float)
    m, n = positions.shape[:2]
    I, J = pair_indices(n)
    full = {(i, j): p for p, (i, j) in enumerate(zip(I.tolist(), J.tolist()))}
    edges = np.zeros((m, I.size), dtype=bool)
    localized = np.ones(m, dtype=bool)
    closest, closest_pair = np.zeros(m), np.zeros(m, dtype=int)
    nearest = np.zeros((m, n))
    clearance, clearance_mav, clearance_to = np.zeros(m), np.zeros(m, dtype=int), positions[:, 0, :2].copy()
    cuts = [0.0] + timeline.changes(0.0, float(t[-1]) + 1.0) + [np.inf]
    for a, b in zip(cuts[:-1], cuts[1:]):
        rows = np.flatnonzero((t >= a - 1e-9) & (t < b - 1e-9))
        mavs = list(timeline.flying(a))
        if rows.size == 0 or len(mavs) < 2:
            continue
        checker = FeasibilityChecker(timeline.scenario_at(a, known=False, mavs=tuple(mavs)))
        sub = track(label, t[rows], positions[rows][:, mavs], checker)
        sub_I, sub_J = pair_indices(len(mavs))
        cols = np.array([full[(mavs[i], mavs[j])] for i, j in zip(sub_I.tolist(), sub_J.tolist())])
        edges[rows[:, None], cols] = sub.edges
        localized[rows] = sub.localized
        closest[rows], closest_pair[rows] = sub.closest, cols[sub.closest_pair]
        nearest[rows[:, None], mavs] = sub.nearest
        clearance[rows], clearance_mav[rows] = sub.clearance, np.asarray(mavs)[sub.clearance_mav]
        clearance_to[rows] = sub.clearance_to
    return Track(label=label, t=t, positions=positions, edges=edges, localized=localized, closest=closest,
                 closest_pair=closest_pair, nearest=nearest, clearance=clearance, clearance_mav=clearance_mav,
                 clearance_to=clearance_to)