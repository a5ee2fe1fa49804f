"""Independent readers of the Crazyflie trajectory formats (test oracles).

Written from the formats' descriptions, importing nothing from swarmpath:

- Crazyswarm's ``uav_trajectory`` CSV: a header line, then one row per polynomial piece:
  its duration (s), then eight coefficients each of x, y, z and yaw, ascending powers of the
  time since the piece began; lines starting with ``#`` are comments (numpy.loadtxt). A time
  t belongs to the first piece whose end is at or after it (``Trajectory.eval``).
- The firmware's trajectory memory (crazyflie-firmware ``pptraj.h``, ``struct poly4d``): per
  piece, little-endian float32, ``p[4][8]`` (x, y, z, yaw, each ascending) then ``duration``.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

POLY4D = struct.Struct("<33f")


def read_uav_trajectory(path: str | Path) -> np.ndarray:
    """(pieces, 33) rows of a uav_trajectory CSV: duration, x^0..x^7, y^0.., z^0.., yaw^0..yaw^7."""
    rows = []
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    for line in lines[1:]:
        if line.strip() and not line.lstrip().startswith("#"):
            rows.append([float(v) for v in line.split(",") if v.strip()])
    table = np.array(rows, dtype=float)
    assert table.ndim == 2 and table.shape[1] == 33, table.shape
    return table


def unpack_poly4d(data: bytes) -> np.ndarray:
    """(pieces, 33) rows in the CSV's order from packed struct poly4d pieces."""
    assert len(data) % POLY4D.size == 0, len(data)
    rows = []
    for k in range(len(data) // POLY4D.size):
        values = POLY4D.unpack_from(data, k * POLY4D.size)
        rows.append([values[32], *values[:32]])
    return np.array(rows, dtype=float)


def positions(table: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t), 3) x, y, z of a table at times t in [0, its duration], piece by piece."""
    t = np.asarray(t, dtype=float)
    ends = np.cumsum(table[:, 0])
    k = np.minimum(np.searchsorted(ends, t, side="left"), len(table) - 1)
    tau = t - (ends[k] - table[k, 0])
    powers = tau[:, None] ** np.arange(8)
    return np.stack([np.sum(table[k, 1 + 8 * a:9 + 8 * a] * powers, axis=1) for a in range(3)], axis=1)
