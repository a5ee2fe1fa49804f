"""A flown mission as plain arrays, and its files ``flight.npz`` and ``flight.json``."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.files import jsonable, write_atomic

FLIGHT_FORMAT = "swarmpath.flight/1"
_ARRAYS = ("t", "positions", "planned", "velocities", "lost_at")


@dataclass(frozen=True)
class Flight:
    """One team's flight through a timed plan, sampled every ``dt``.

    Parameters
    ----------
    t : (m,) s, from 0 to the plan's duration plus the extra hover time
    positions : (m, n, 3) m, flown centres (RotorPy's vehicle state ``x``)
    planned : (m, n, 3) m, the timed plan at the same times (at the flight altitude)
    velocities : (m, n, 3) m/s, flown velocities
    lost_at : (n,) s, when each MAV left RotorPy's safe envelope (over 100 m/s or 20 m off
        its trajectory, or a non-finite state); inf when it never did. A lost MAV's
        state is held at its last good sample.
    meta : vehicle, engine, dt, disturbance (dict), seed, plan duration, wall time...
    """

    t: np.ndarray
    positions: np.ndarray
    planned: np.ndarray
    velocities: np.ndarray
    lost_at: np.ndarray
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.positions.shape[1])

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def tracking_error(self) -> np.ndarray:
        """Horizontal distance flown - planned, (m, n), m."""
        return np.linalg.norm(self.positions[..., :2] - self.planned[..., :2], axis=-1)


def save_flight(directory: str | Path, flight: Flight, summary: Mapping[str, Any] | None = None) -> list[Path]:
    """Write ``DIR/flight.npz`` (arrays) and ``DIR/flight.json`` (meta + summary), atomically.

    Each file goes through a temporary file in DIR and ``os.replace``, so a reader never
    sees half a file. Returns the two paths.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(getattr(flight, k)) for k in _ARRAYS})
    npz = directory / "flight.npz"
    write_atomic(npz, buffer.getvalue())
    doc = {"format": FLIGHT_FORMAT, "meta": jsonable(dict(flight.meta)), "summary": jsonable(dict(summary or {}))}
    js = directory / "flight.json"
    write_atomic(js, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return [npz, js]


def load_flight(directory: str | Path, scenario=None) -> Flight:
    """Read a flight written by :func:`save_flight`; with ``scenario``, refuse a flight of
    another scenario or team (:func:`check_flight_of`, naming the file)."""
    directory = Path(directory)
    try:
        with np.load(directory / "flight.npz") as data:
            arrays = {k: data[k] for k in _ARRAYS}
        doc = json.loads((directory / "flight.json").read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise SwarmpathError(f"{exc.filename}: no such file") from None
    except (KeyError, ValueError, OSError) as exc:
        raise SwarmpathError(f"{directory}: not a flight written by swarmpath ({exc})") from None
    flight = Flight(meta=doc.get("meta", {}), **arrays)
    if scenario is not None:
        name = (doc.get("summary") or {}).get("scenario")
        if name is not None and name != scenario.name:
            raise SwarmpathError(f"{directory / 'flight.json'}: a flight of scenario '{name}', "
                                 f"not of {scenario.source} ('{scenario.name}')")
        check_flight_of(flight, scenario, label=str(directory / "flight.npz"))
    return flight


#: A flight of a scenario's team starts its planned trajectory at ``team.start``, within this, m.
START_TOL = 1e-6


def check_flight_of(flight: Flight, scenario, *, label: str = "the flight") -> None:
    """Refuse a flight of another team: its size, or its planned start, is not the scenario's.

    A flight's planned trajectory begins at the ``team.start`` of the scenario it was
    flown in (FORMATS.md), so a flight of another map or team is told apart before it is
    drawn through this one's obstacles (:func:`load_flight` also compares the scenario
    name that ``swarmpath simulate`` records).

    Raises
    ------
    SwarmpathError
        naming ``label``.
    """
    if flight.n != scenario.n:
        raise SwarmpathError(f"{label}: a flight of {flight.n} MAVs, but {scenario.source} has {scenario.n}")
    gap = float(np.abs(np.asarray(flight.planned)[0, :, :2] - scenario.team.start).max())
    if not gap <= START_TOL:
        raise SwarmpathError(f"{label}: a flight of another team: its planned start is {gap:.3g} m from "
                             f"team.start of {scenario.source}")
