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


def load_flight(directory: str | Path) -> Flight:
    """Read a flight written by :func:`save_flight`."""
    directory = Path(directory)
    try:
        with np.load(directory / "flight.npz") as data:
            arrays = {k: data[k] for k in _ARRAYS}
        meta = json.loads((directory / "flight.json").read_text(encoding="utf-8")).get("meta", {})
    except FileNotFoundError as exc:
        raise SwarmpathError(f"{exc.filename}: no such file") from None
    except (KeyError, ValueError, OSError) as exc:
        raise SwarmpathError(f"{directory}: not a flight written by swarmpath ({exc})") from None
    return Flight(meta=meta, **arrays)
