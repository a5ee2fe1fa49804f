"""Sampled exports: the trajectory at a fixed dt, for trackers that take setpoints (csv, mrs)."""

from __future__ import annotations

import io

import numpy as np

from swarmpath.timing.trajectory import TimedPath


def sampled_files(path: TimedPath, fmt: str, *, altitude: float, dt: float) -> dict[str, str]:
    """File name -> text, one file per MAV: ``csv`` (``t,x,y,z,vx,vy,vz,ax,ay,az``) or ``mrs``
    (``x,y,z,heading`` lines, the MRS UAV system's trajectory loader), every ``dt`` s from 0
    until the duration is reached (past it the team holds its place)."""
    m = max(int(np.ceil(path.duration / dt - 1e-9)), 1)
    t = np.arange(m + 1) * dt
    P, V, A = (path.evaluate(t, k) for k in range(3))
    z = np.full_like(t, altitude)
    zeros = np.zeros_like(t)
    files = {}
    for i in range(path.n):
        if fmt == "csv":
            cols = np.column_stack([t, P[:, i, 0], P[:, i, 1], z, V[:, i, 0], V[:, i, 1], zeros, A[:, i, 0], A[:, i, 1], zeros])
            files[f"mav{i}.csv"] = table_text(cols, "t,x,y,z,vx,vy,vz,ax,ay,az")
        else:
            files[f"uav{i + 1}.txt"] = table_text(np.column_stack([P[:, i, 0], P[:, i, 1], z, zeros]), None)
    return files


def table_text(rows: np.ndarray, header: str | None, *, fmt: str = "%.9g") -> str:
    """Comma-separated rows under an optional header line."""
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", fmt=fmt, header=header or "", comments="")
    return buf.getvalue()
