"""Typed values read out of parsed file mappings; every failure names the file and the key."""

from __future__ import annotations

import difflib
import math
from typing import Any, Mapping

import numpy as np
import shapely

from swarmpath.errors import SwarmpathError
from swarmpath.scenario.model import frozen_array


class Fields:
    """Reads typed values out of nested mappings; every failure names file and key.

    ``sections`` maps a section's dotted key (``""`` for the top level) to its known keys,
    for :meth:`no_unknown_keys`.
    """

    def __init__(self, label: str, sections: Mapping[str, set] | None = None):
        self.label = label
        self.sections = sections or {}

    def fail(self, name: str, problem: str, *, key: str | None = None) -> SwarmpathError:
        """The error of ``name`` (a dotted file key); ``key``, an API argument it stands for."""
        where = f"{name} " if name else ""
        return SwarmpathError(f"{self.label}: {where}{problem}", key=key)

    def section(self, data: Any, key: str, *, required: bool) -> Mapping[str, Any]:
        value = get_dotted(data, key)
        if value is None:
            if required:
                raise self.fail(key, "is missing")
            return {}
        if not isinstance(value, Mapping):
            raise self.fail(key, f"must be a mapping (got {type(value).__name__})")
        self.no_unknown_keys(value, key)
        return value

    def no_unknown_keys(self, mapping: Mapping[str, Any], key: str) -> None:
        known = self.sections[key]
        for name in mapping:
            if name not in known:
                hint = difflib.get_close_matches(str(name), sorted(known), n=1)
                suggestion = f"; did you mean '{hint[0]}'?" if hint else f"; known keys: {', '.join(sorted(known))}"
                raise self.fail(join_key(key, str(name)), f"is not a known key{suggestion}")

    def number(self, section: Mapping, key: str, default: float | None = None) -> float:
        if key not in section:
            if default is None:
                raise self.fail(key, "is missing")
            return float(default)
        value = section[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number (got {value!r})")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite (got {value!r})")
        return float(value)

    def positive(self, section: Mapping, key: str, default: float | None = None) -> float:
        value = self.number(section, key, default)
        if value <= 0:
            raise self.fail(key, f"must be > 0 (got {value:g})")
        return value

    def points(self, value: Any, key: str, *, min_count: int = 1) -> np.ndarray:
        """A list of [x, y] pairs as an (m, 2) float array."""
        if not isinstance(value, (list, tuple)):
            raise self.fail(key, f"must be a list of [x, y] points (got {type(value).__name__})")
        if len(value) < min_count:
            raise self.fail(key, f"must have at least {min_count} points (got {len(value)})")
        for i, p in enumerate(value):
            if (
                not isinstance(p, (list, tuple))
                or len(p) != 2
                or any(isinstance(c, bool) or not isinstance(c, (int, float)) for c in p)
            ):
                raise self.fail(f"{key}[{i}]", f"must be a pair of numbers [x, y] (got {p!r})")
            if not all(math.isfinite(c) for c in p):
                raise self.fail(f"{key}[{i}]", f"must be finite (got {p!r})")
        return np.array(value, dtype=float)

    def polygon(self, value: Any, key: str) -> np.ndarray:
        pts = self.points(value, key, min_count=3)
        if len(pts) > 3 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]  # an explicitly closed ring
        if len(pts) < 3:
            raise self.fail(key, "must have at least 3 distinct vertices")
        poly = shapely.Polygon(pts)
        if not shapely.LinearRing(pts).is_simple:
            raise self.fail(key, "is self-intersecting (must be a simple polygon)")
        if not poly.is_valid or poly.area <= 0:
            raise self.fail(key, f"is not a valid simple polygon ({shapely.is_valid_reason(poly)})")
        return pts

    def polygons(self, section: Mapping, key: str, full_key: str, *, required: bool) -> tuple[np.ndarray, ...]:
        value = section.get(key)
        if value is None:
            if required:
                raise self.fail(full_key, "is missing")
            return ()
        if not isinstance(value, (list, tuple)):
            raise self.fail(full_key, f"must be a list of polygons (got {type(value).__name__})")
        if required and not value:
            raise self.fail(full_key, "must hold at least one polygon")
        return tuple(frozen_array(self.polygon(p, f"{full_key}[{i}]")) for i, p in enumerate(value))


def get_dotted(data: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, Mapping):
            return None
        data = data.get(part)
    return data


def join_key(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key
