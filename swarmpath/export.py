"""Exports that put a timed plan on real vehicles: CSV, CTU MRS, Crazyswarm.

- ``csv``: per MAV, ``t,x,y,z,vx,vy,vz,ax,ay,az`` at a fixed dt.
- ``mrs``: the MRS UAV system's trajectory loader text, one ``x,y,z,heading`` line per
  sample at a fixed dt (the loader's default is 0.2 s), one file per MAV.
- ``crazyswarm``: Crazyswarm's ``uav_trajectory`` CSV, a header then one row per
  polynomial piece: ``Duration,x^0..x^7,y^0..y^7,z^0..z^7,yaw^0..yaw^7`` with ascending
  coefficients in time since the piece began; the firmware holds at most 31 pieces.
- ``mcap``: one ``SCENARIO.mcap`` for Foxglove and ROS 2 tools: map, goal areas, the
  planned (and, given a flight, the flown) team over time, footprints, localization edges
  and pair distances (:mod:`swarmpath.replay.mcap`).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.files import write_atomic

if TYPE_CHECKING:  # annotations only: the command line imports FORMATS at every start, without SciPy
    from swarmpath.timing.trajectory import TimedPath

FORMATS = ("csv", "mrs", "crazyswarm", "mcap")
DEFAULT_DT = {"csv": 0.05, "mrs": 0.2, "mcap": 0.05}
CRAZYSWARM_MAX_PIECES = 31
CRAZYSWARM_ORDER = 7


def export(path: TimedPath, fmt: str, out_dir: Path, *, altitude: float, dt: float | None = None,
           scenario=None, flight=None) -> list[Path]:
    """Write one file per MAV into ``out_dir`` (created), or for ``mcap`` one file of the
    whole team (needs ``scenario``; ``flight`` adds the flown team); returns the files written."""
    if fmt not in FORMATS:
        raise SwarmpathError(f"format must be one of {', '.join(FORMATS)} (got {fmt!r})", key="format")
    if dt is not None and not dt > 0:
        raise SwarmpathError(f"dt must be > 0 (got {dt:g})", key="dt")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if fmt != "mcap" and flight is not None:
        raise SwarmpathError("flight goes with format mcap only", key=("flight", "format"))
    if fmt == "mcap":
        from swarmpath.replay.frames import make_replay
        from swarmpath.replay.mcap import write_mcap

        replay = make_replay(scenario, path, flight=flight, dt=dt or DEFAULT_DT[fmt])
        return [write_mcap(replay, out_dir / f"{scenario.name}.mcap")]
    if fmt == "crazyswarm":
        tables = crazyswarm_tables(path, altitude)
        texts = [_table_text(t, "Duration," + ",".join(f"{a}^{k}" for a in ("x", "y", "z", "yaw") for k in range(8)))
                 for t in tables]
        names = [f"cf{i + 1}.csv" for i in range(path.n)]
    else:
        step = dt or DEFAULT_DT[fmt]
        m = max(int(np.ceil(path.duration / step - 1e-9)), 1)
        t = np.arange(m + 1) * step  # a fixed dt; past the end the team holds its place
        P, V, A = (path.evaluate(t, k) for k in range(3))
        z = np.full_like(t, altitude)
        texts, names = [], []
        for i in range(path.n):
            if fmt == "csv":
                zeros = np.zeros_like(t)
                cols = np.column_stack([t, P[:, i, 0], P[:, i, 1], z, V[:, i, 0], V[:, i, 1], zeros, A[:, i, 0], A[:, i, 1], zeros])
                texts.append(_table_text(cols, "t,x,y,z,vx,vy,vz,ax,ay,az"))
                names.append(f"mav{i}.csv")
            else:
                cols = np.column_stack([P[:, i, 0], P[:, i, 1], z, np.zeros_like(t)])
                texts.append(_table_text(cols, None))
                names.append(f"uav{i + 1}.txt")
    files = [out_dir / name for name in names]
    for f, text in zip(files, texts):
        write_atomic(f, text)
    return files


def crazyswarm_tables(path: TimedPath, altitude: float) -> list[np.ndarray]:
    """Per MAV, the (pieces, 33) table of durations and ascending 8-coefficient polynomials."""
    pieces = path.poly.c.shape[1]
    if pieces > CRAZYSWARM_MAX_PIECES:
        raise SwarmpathError(
            f"crazyswarm: the trajectory has {pieces} polynomial pieces, the firmware holds "
            f"{CRAZYSWARM_MAX_PIECES}; use --profile smooth (one piece per segment) or fewer configurations"
        )
    durations = np.diff(path.breaks)
    c = path.poly.c[::-1]  # ascending powers, (order + 1, pieces, n, 2)
    order = c.shape[0]
    tables = []
    for i in range(path.n):
        row = np.zeros((pieces, 1 + 4 * (CRAZYSWARM_ORDER + 1)))
        row[:, 0] = durations
        row[:, 1:1 + order] = c[:, :, i, 0].T
        row[:, 9:9 + order] = c[:, :, i, 1].T
        row[:, 17] = altitude
        tables.append(row)
    return tables


def _table_text(rows: np.ndarray, header: str | None) -> str:
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", fmt="%.9g", header=header or "", comments="")
    return buf.getvalue()
