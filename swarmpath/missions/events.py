"""Mission events (FORMATS.md, swarmpath.events/1): what happens in flight that the plan did not know.

An events file is YAML or JSON::

    format: swarmpath.events/1
    events:
      - {t: 6.0, kind: obstacle, polygon: [[12, 4], [13, 4], [13, 6], [12, 6]], warning: 2.0}
      - {t: 11.0, kind: lose, mav: 2}
      - {t: 15.0, kind: goal, goal_areas: [[[20, 2], [24, 2], [24, 6], [20, 6]]]}
      - {t: 3.0, kind: wind, wind: [2.5, 0.0], duration: 5.0}

Times are seconds of mission time. ``obstacle``: known at t, solid from ``t + warning``
(default 2 s); ``lose``: MAV ``mav`` leaves the flight plane at t (lands where it is);
``goal``: the goal areas are replaced at t; ``wind``: a constant wind (m/s) added for
``duration`` s, on top of the disturbance level. Every error names the file and the key
(``events[2].mav``); events come back sorted by time (ties in the file's order).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import shapely

from swarmpath.errors import SwarmpathError
from swarmpath.files import read_mapping, write_atomic
from swarmpath.scenario.fields import Fields
from swarmpath.scenario.model import Scenario, frozen_array

EVENTS_FORMAT = "swarmpath.events/1"
KINDS = ("obstacle", "lose", "goal", "wind")
#: An obstacle is solid this long after it is known unless ``warning`` says otherwise, s.
DEFAULT_WARNING = 2.0
#: Strongest event wind, m/s (the simulator's own limit on a constant wind).
MAX_EVENT_WIND = 10.0
_KEYS = {
    "obstacle": {"t", "kind", "polygon", "warning"},
    "lose": {"t", "kind", "mav"},
    "goal": {"t", "kind", "goal_areas"},
    "wind": {"t", "kind", "wind", "duration"},
}


@dataclass(frozen=True)
class Event:
    """One event: ``t`` s and ``kind``, and the fields of its kind (module docstring).

    polygon (v, 2) m and warning s (obstacle); mav (lose); goal_areas, polygons (v, 2) m
    (goal); wind (wx, wy) m/s and duration s (wind).
    """

    t: float
    kind: str
    polygon: np.ndarray | None = None
    warning: float = DEFAULT_WARNING
    mav: int | None = None
    goal_areas: tuple[np.ndarray, ...] | None = None
    wind: tuple[float, float] | None = None
    duration: float | None = None

    @property
    def solid_from(self) -> float:
        """When an obstacle starts to count for rules 2 and 4, s."""
        return self.t + self.warning

    def describe(self) -> str:
        """One line: what happens, and when."""
        if self.kind == "obstacle":
            return f"obstacle at t={self.t:.2f} s, solid from {self.solid_from:.2f} s"
        if self.kind == "lose":
            return f"MAV {self.mav} lost at t={self.t:.2f} s"
        if self.kind == "goal":
            k = len(self.goal_areas)
            return f"goal areas replaced at t={self.t:.2f} s ({k} area{'' if k == 1 else 's'})"
        return f"wind ({self.wind[0]:.2f}, {self.wind[1]:.2f}) m/s from t={self.t:.2f} s for {self.duration:.2f} s"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"t": self.t, "kind": self.kind}
        if self.kind == "obstacle":
            out.update(polygon=np.asarray(self.polygon).tolist(), warning=self.warning)
        elif self.kind == "lose":
            out["mav"] = self.mav
        elif self.kind == "goal":
            out["goal_areas"] = [np.asarray(g).tolist() for g in self.goal_areas]
        else:
            out.update(wind=list(self.wind), duration=self.duration)
        return out


def load_events(path: str | os.PathLike, scenario: Scenario) -> tuple[Event, ...]:
    """Read and validate an events file for ``scenario``; see :func:`events_from_mapping`."""
    return events_from_mapping(read_mapping(path), scenario, label=str(path))


def events_from_mapping(data: Any, scenario: Scenario, *, label: str = "<events>") -> tuple[Event, ...]:
    """Validate an events mapping against its scenario; the events sorted by time.

    Raises
    ------
    SwarmpathError
        naming the file and key: a wrong format, an unknown kind or key, a time that is not
        a finite number >= 0, a polygon that is not simple or leaves ``world.bounds``, a MAV
        that is not the team's or is lost twice, a loss of the last MAV flying, a wind
        stronger than 10 m/s or a duration that is not > 0.
    """
    f = Fields(label)
    if not isinstance(data, Mapping):
        raise f.fail("", "must hold a mapping at the top level")
    for key in data:
        if key not in ("format", "events"):
            raise f.fail(str(key), "is not a known key; known keys: events, format")
    if "format" in data and data["format"] != EVENTS_FORMAT:
        raise f.fail("format", f"must be '{EVENTS_FORMAT}' (got {data['format']!r})")
    items = data.get("events")
    if not isinstance(items, list):
        raise f.fail("events", "must be a list of events")
    box = shapely.box(*scenario.world.bounds)
    events, lost = [], set()
    for i, item in enumerate(items):
        key = f"events[{i}]"
        if not isinstance(item, Mapping):
            raise f.fail(key, "must be a mapping with t and kind")
        kind = item.get("kind")
        if kind not in KINDS:
            raise f.fail(f"{key}.kind", f"must be one of {', '.join(KINDS)} (got {kind!r})")
        for name in item:
            if name not in _KEYS[kind]:
                raise f.fail(f"{key}.{name}", f"is not a key of a {kind} event; known keys: "
                             f"{', '.join(sorted(_KEYS[kind]))}")
        t = f.number(_scoped(item, key), f"{key}.t")
        if t < 0:
            raise f.fail(f"{key}.t", f"must be >= 0 (got {t:g})")
        fields = _scoped(item, key)
        if kind == "obstacle":
            if "polygon" not in item:
                raise f.fail(f"{key}.polygon", "is missing")
            polygon = f.polygon(item["polygon"], f"{key}.polygon")
            if not box.covers(shapely.Polygon(polygon)):
                raise f.fail(f"{key}.polygon", f"must lie inside world.bounds {list(scenario.world.bounds)}")
            warning = f.number(fields, f"{key}.warning", DEFAULT_WARNING)
            if warning < 0:
                raise f.fail(f"{key}.warning", f"must be >= 0 (got {warning:g})")
            events.append(Event(t, kind, polygon=frozen_array(polygon), warning=warning))
        elif kind == "lose":
            mav = item.get("mav")
            if isinstance(mav, bool) or not isinstance(mav, int) or not 0 <= mav < scenario.n:
                raise f.fail(f"{key}.mav", f"must be a MAV of the team, 0 to {scenario.n - 1} (got {mav!r})")
            if mav in lost:
                raise f.fail(f"{key}.mav", f"MAV {mav} is lost twice")
            lost.add(mav)
            if len(lost) == scenario.n:
                raise f.fail(f"{key}.mav", "loses the last MAV flying")
            events.append(Event(t, kind, mav=int(mav)))
        elif kind == "goal":
            areas = f.polygons(item, "goal_areas", f"{key}.goal_areas", required=True)
            events.append(Event(t, kind, goal_areas=areas))
        else:
            if "wind" not in item:
                raise f.fail(f"{key}.wind", "is missing")
            (wx, wy), = f.points([item["wind"]], f"{key}.wind")
            if math.hypot(wx, wy) > MAX_EVENT_WIND:
                raise f.fail(f"{key}.wind", f"must be at most {MAX_EVENT_WIND:g} m/s (got {math.hypot(wx, wy):g})")
            duration = f.positive(fields, f"{key}.duration")
            events.append(Event(t, kind, wind=(float(wx), float(wy)), duration=duration))
    return tuple(sorted(events, key=lambda e: e.t))


def events_to_mapping(events) -> dict[str, Any]:
    """The mapping of an events file."""
    return {"format": EVENTS_FORMAT, "events": [e.to_dict() for e in events]}


def save_events(path: str | os.PathLike, events) -> None:
    """Write an events file (JSON if the name ends in .json, else YAML), atomically."""
    data = events_to_mapping(events)
    if str(path).endswith(".json"):
        text = json.dumps(data, indent=1) + "\n"
    else:
        import yaml

        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    write_atomic(Path(path), text)


def _scoped(item: Mapping, key: str) -> dict[str, Any]:
    return {f"{key}.{k}": v for k, v in item.items()}
