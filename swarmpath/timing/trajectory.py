"""Timed joint trajectories: piecewise polynomials in time, and RotorPy-style per-MAV views."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly


@dataclass(frozen=True)
class TimedPath:
    """The whole team's planar trajectory, a piecewise polynomial of time.

    Parameters
    ----------
    poly : scipy.interpolate.PPoly
        breakpoints ``poly.x`` (J + 1,) in s from 0 to the duration, coefficients
        ``poly.c`` (order + 1, J, n, 2), highest power first, positions in m.

    Before 0 the team is at its start, after the duration at its end, at rest.
    """

    poly: PPoly

    @property
    def duration(self) -> float:
        """Mission duration, s."""
        return float(self.poly.x[-1])

    @property
    def n(self) -> int:
        return int(self.poly.c.shape[2])

    @property
    def breaks(self) -> np.ndarray:
        """Times where the polynomial pieces meet, s (switching times of the profile)."""
        return self.poly.x

    def derivative(self, order: int) -> "TimedPath":
        return TimedPath(self.poly.derivative(order) if order else self.poly)

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """Positions (order 0, m), velocities (1, m/s), ... of every MAV at times t.

        Returns (..., n, 2) for t of shape (...); held constant outside [0, duration].
        """
        t = np.asarray(t, dtype=float)
        inside = (t >= 0) & (t <= self.duration)
        clamped = np.clip(np.nan_to_num(t, posinf=self.duration, neginf=0.0), 0.0, self.duration)
        out = (self.poly.derivative(order) if order else self.poly)(clamped)
        if order:
            out = np.where(inside[..., None, None], out, 0.0)
        return out

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """Durations (J,) s and coefficients (J, order + 1, n, 2), ascending powers of the
        local time, m: the plan file's ``pieces`` (docs/formats.md)."""
        return np.diff(self.poly.x), np.moveaxis(self.poly.c[::-1], 0, 1)

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The multiples of ``dt`` before the duration, then the duration; positions there."""
        t = np.arange(int(np.ceil(self.duration / dt - 1e-9))) * dt
        t = np.append(t, self.duration)
        return t, self.evaluate(t)

    def for_mav(self, i: int, altitude: float) -> "MAVTrajectory":
        """MAV ``i``'s trajectory with RotorPy's interface, flying at ``altitude`` m."""
        return MAVTrajectory(self, i, altitude)


class MAVTrajectory:
    """One MAV's flat outputs for RotorPy controllers (``update(t) -> dict``).

    Keys, as RotorPy's trajectories: x (3,) position m, x_dot m/s, x_ddot m/s^2,
    x_dddot m/s^3, x_ddddot m/s^4, yaw rad, yaw_dot rad/s, yaw_ddot rad/s^2. Yaw is
    held at 0 (cameras look down; footprints are axis-aligned).
    """

    def __init__(self, path: TimedPath, i: int, altitude: float):
        self.path, self.i, self.altitude = path, i, float(altitude)
        self._derivatives = [path.poly] + [path.poly.derivative(k) for k in range(1, 5)]

    def update(self, t: float) -> dict:
        duration = self.path.duration
        inside = 0.0 <= t <= duration
        tc = min(max(t, 0.0), duration) if np.isfinite(t) else (duration if t > 0 else 0.0)
        out = {}
        for k, key in enumerate(("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")):
            xy = self._derivatives[k](tc)[self.i] if (k == 0 or inside) else np.zeros(2)
            out[key] = np.array([xy[0], xy[1], self.altitude if k == 0 else 0.0])
        out.update(yaw=0.0, yaw_dot=0.0, yaw_ddot=0.0)
        return out
