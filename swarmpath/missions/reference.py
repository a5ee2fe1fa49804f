"""The reference a mission's controllers track: plans spliced one after another in mission time.

Each :class:`Segment` flies a timed plan from its start time ``t0`` on, for the MAVs of its
columns; a later segment replaces what an earlier one would still have flown (the switch).
A plan starts from the reference's own state at its start time (a moving start, FORMATS.md),
so the reference keeps its position, velocity and acceleration across every switch. A lost
MAV leaves the segments' columns: from its loss on it lands where it is, held in the plane
while it descends (it no longer counts for rules 1 to 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PPoly

from swarmpath.timing.pieces import window
from swarmpath.timing.trajectory import TimedPath

#: A lost MAV descends to this height, m, over LANDING_S s.
LANDED_Z = 0.3
LANDING_S = 4.0
#: Derivatives the controllers are fed (RotorPy's flat outputs x .. x_ddddot).
ORDERS = 5


@dataclass(frozen=True)
class Segment:
    """A plan flown from mission time ``t0`` s by MAVs ``mavs`` (its columns, original ids).

    path, its trajectory in local time from 0 (held at its end after); plan, the index of the
    plan record it flies (-1: none, a brake and hold); route (r, k, 2) m and arrivals (r,) s,
    the waypoints it goes through and the mission times it reaches them (what a re-plan may
    reuse), or None.
    """

    t0: float
    mavs: tuple[int, ...]
    path: TimedPath
    plan: int = -1
    route: np.ndarray | None = None
    arrivals: np.ndarray | None = None

    def __post_init__(self):
        # The derivatives the controllers are fed, made once (each chunk evaluates them all).
        polys = [self.path.poly] + [self.path.poly.derivative(k) for k in range(1, ORDERS)]
        object.__setattr__(self, "_polys", polys)

    @property
    def end(self) -> float:
        """Mission time the segment's trajectory comes to its end, s."""
        return self.t0 + self.path.duration

    def evaluate(self, local: np.ndarray, order: int) -> np.ndarray:
        """As ``path.evaluate(local, order)`` (held at the ends), from the derivatives made once."""
        duration = self.path.duration
        inside = (local >= 0) & (local <= duration)
        out = self._polys[order](np.clip(local, 0.0, duration))
        if order:
            out = np.where(inside[..., None, None], out, 0.0)
        return out


def columns(path: TimedPath, cols) -> TimedPath:
    """The trajectory of some of the team's columns."""
    return TimedPath(PPoly(path.poly.c[:, :, list(cols)], path.poly.x, extrapolate=True))


@dataclass
class Reference:
    """The spliced reference of a team of n MAVs flying at ``altitude`` m."""

    n: int
    altitude: float
    segments: list[Segment] = field(default_factory=list)
    landed: dict[int, tuple[float, np.ndarray]] = field(default_factory=dict)

    def splice(self, segment: Segment) -> None:
        """Fly ``segment`` from its t0 on: segments that would start later are dropped."""
        self.segments = [s for s in self.segments if s.t0 < segment.t0] + [segment]

    def land(self, mav: int, t: float, where: np.ndarray) -> None:
        """MAV ``mav`` leaves the flight at t and lands at ``where`` (x, y) m."""
        self.landed[mav] = (float(t), np.asarray(where, dtype=float)[:2].copy())

    def segment_at(self, t: float) -> Segment:
        """The segment in force at t (the last that started by t)."""
        for s in reversed(self.segments):
            if s.t0 <= t + 1e-12:
                return s
        return self.segments[0]

    @property
    def end(self) -> float:
        """When the last segment comes to rest, s."""
        return self.segments[-1].end

    def state(self, t: float, mavs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position m, velocity m/s and acceleration m/s^2 (len(mavs), 2) of the reference at t."""
        s = self.segment_at(t)
        cols = [s.mavs.index(i) for i in mavs]
        local = np.asarray(t - s.t0, dtype=float)
        return tuple(s.evaluate(local, k)[cols] for k in range(3))

    def flat(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """RotorPy's flat outputs x .. x_ddddot (m, n, 3) of all n MAVs at times t (m,) s."""
        t = np.asarray(t, dtype=float)
        out = {key: np.zeros((t.size, self.n, 3)) for key in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")}
        out["x"][..., 2] = self.altitude
        keys = list(out)
        starts = [s.t0 for s in self.segments] + [np.inf]
        for s, nxt in zip(self.segments, starts[1:]):
            rows = np.flatnonzero((t >= s.t0 - 1e-12) & (t < nxt - 1e-12))
            if rows.size == 0:
                continue
            local = t[rows] - s.t0
            for k, key in enumerate(keys):
                out[key][rows[:, None], list(s.mavs), :2] = s.evaluate(local, k)
        for mav, (t_lost, xy) in self.landed.items():
            rows = t >= t_lost
            if not rows.any():
                continue
            z, dz, ddz = _descent(t[rows] - t_lost, self.altitude)
            for key in keys:
                out[key][rows, mav] = 0.0
            out["x"][rows, mav, :2] = xy
            out["x"][rows, mav, 2], out["x_dot"][rows, mav, 2], out["x_ddot"][rows, mav, 2] = z, dz, ddz
        return out

    def pieces(self, a: float, b: float, mavs) -> tuple[np.ndarray, np.ndarray]:
        """The reference's pieces of MAVs ``mavs`` from mission time a to b (durations (J,) s,
        ascending coefficients (J, d + 1, len(mavs), 2)); b may be beyond the last segment's
        end, where the team holds its end (no piece)."""
        starts = [s.t0 for s in self.segments] + [np.inf]
        durations, coefs = [], []
        for s, nxt in zip(self.segments, starts[1:]):
            lo, hi = max(a, s.t0), min(b, nxt, s.end)
            if hi <= lo:
                continue
            cols = [s.mavs.index(i) for i in mavs]
            T, C = window(columns(s.path, cols), lo - s.t0, hi - s.t0)
            durations.append(T)
            coefs.append(C)
        if not durations:
            return np.zeros(0), np.zeros((0, 1, len(mavs), 2))
        rows = max(C.shape[1] for C in coefs)
        coefs = [np.concatenate([C, np.zeros((C.shape[0], rows - C.shape[1]) + C.shape[2:])], axis=1) for C in coefs]
        return np.concatenate(durations), np.concatenate(coefs)

    def end_configuration(self, mavs) -> np.ndarray:
        """Where MAVs ``mavs`` hold after the last segment, (len(mavs), 2) m."""
        s = self.segments[-1]
        return s.path.evaluate(s.path.duration)[[s.mavs.index(i) for i in mavs]]


def _descent(tau: np.ndarray, altitude: float):
    """Height, vertical speed and acceleration of a lost MAV tau s after its loss (a quintic)."""
    u = np.clip(tau / LANDING_S, 0.0, 1.0)
    drop = altitude - LANDED_Z
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / LANDING_S
    dds = (60 * u - 180 * u**2 + 120 * u**3) / LANDING_S**2
    inside = tau < LANDING_S
    return altitude - drop * s, np.where(inside, -drop * ds, 0.0), np.where(inside, -drop * dds, 0.0)
