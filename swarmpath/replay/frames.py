"""What a replay shows, as plain arrays: the team's positions on a time grid, the
localization edges the checker finds there, the pair distances beside their limits, each
instant's closest pair and least clearance, and the violations the checker found
(:mod:`swarmpath.replay.marks`).

The MCAP file (:mod:`swarmpath.replay.mcap`) and the HTML page
(:mod:`swarmpath.replay.html`) both draw this, so they show the same thing. Edges come
from the one checker (``FeasibilityChecker.edges_throughout`` of a zero-length segment is
the edge set at that instant, range and line of sight), never from a distance rule here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import pair_distances, pair_indices
from swarmpath.replay.marks import Mark
from swarmpath.scenario.model import Scenario
from swarmpath.simulation.flight import check_flight_of

#: Replay frames are this far apart by default, s (a plan's samples are at most 0.05 s apart).
DEFAULT_DT = 0.05
#: Configurations judged per call of the checker: bounds the (chunk, n, n) adjacency arrays.
_CHUNK = 512


@dataclass(frozen=True)
class Track:
    """The team on a time grid: planned or flown.

    Parameters
    ----------
    label : 'plan' | 'flight'
    t : (m,) s, from 0
    positions : (m, n, 3) m, centres (z: the flight altitude for a plan, flown z for a flight)
    edges : (m, P) bool, localization edges of :func:`~swarmpath.geometry.primitives.pair_indices`
        (in range and, with line of sight, in sight), as the checker judges them
    localized : (m,) bool, rule 4 holds
    closest : (m,) m, the least pair distance (against ``min_separation``)
    closest_pair : (m,) int, which pair (an index into ``pairs``)
    nearest : (m, n) m, each MAV's nearest-neighbour distance; its maximum over MAVs is the
        least range at which no MAV is left without an edge (against ``max_range``)
    clearance : (m,) m, the least clearance of a MAV (:func:`swarmpath.metrics.clearances_at`,
        negative inside an obstacle or outside the bounds)
    clearance_mav : (m,) int, whose
    clearance_to : (m, 2) m, the point of the bounds or an obstacle it is measured to
    """

    label: str
    t: np.ndarray
    positions: np.ndarray
    edges: np.ndarray
    localized: np.ndarray
    closest: np.ndarray
    closest_pair: np.ndarray
    nearest: np.ndarray
    clearance: np.ndarray
    clearance_mav: np.ndarray
    clearance_to: np.ndarray

    @property
    def n(self) -> int:
        return int(self.positions.shape[1])

    @property
    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        return pair_indices(self.n)

    def distances(self) -> np.ndarray:
        """Every pair's distance, (m, P) m (horizontal, as the rules measure it)."""
        return pair_distances(self.positions[..., :2])


@dataclass(frozen=True)
class Replay:
    """A scenario, its planned track and, optionally, a flown one; ``marks``, the
    violations the checker found (of the plan and the flight); ``meta`` is free (profile, ...).

    A mission's replay also has its ``events`` (dicts: t s, kind, label; an obstacle's
    polygon and solid_from s, a goal's goal_areas, a loss's mav) and its ``switches`` (dicts:
    t s, when a new plan took over, and label), to be marked where they happen.
    """

    scenario: Scenario
    plan: Track
    flight: Track | None = None
    meta: dict | None = None
    marks: tuple[Mark, ...] = ()
    events: tuple = ()
    switches: tuple = ()

    @property
    def tracks(self) -> tuple[Track, ...]:
        return (self.plan,) if self.flight is None else (self.plan, self.flight)


def track(label: str, t: np.ndarray, positions: np.ndarray, checker: FeasibilityChecker) -> Track:
    """A :class:`Track` of positions (m, n, 3) at times t (m,), judged by ``checker``."""
    positions = np.asarray(positions, dtype=float)
    t = np.asarray(t, dtype=float)
    m, n, _ = positions.shape
    if n != checker.n:
        raise SwarmpathError(f"the {label} has {n} MAVs but the scenario has {checker.n}")
    P = positions[..., :2]
    edges = np.zeros((m, len(pair_indices(n)[0])), dtype=bool)
    localized = np.zeros(m, dtype=bool)
    for s in range(0, m, _CHUNK):
        Q = P[s:s + _CHUNK]
        edges[s:s + _CHUNK] = checker.edges_throughout(Q, Q)
        localized[s:s + _CHUNK] = checker.localization_valid(Q, Q)
    d = pair_distances(P)
    I, J = pair_indices(n)
    square = np.full((m, n, n), np.inf)
    square[:, I, J] = d
    square[:, J, I] = d
    clear = metrics.clearances_at(checker.scenario, P)
    who = clear.argmin(axis=1)
    frames = np.arange(m)
    return Track(label=label, t=t, positions=positions, edges=edges, localized=localized,
                 closest=d.min(axis=1), closest_pair=d.argmin(axis=1), nearest=square.min(axis=2),
                 clearance=clear[frames, who], clearance_mav=who,
                 clearance_to=metrics.clearance_points(checker.scenario, P[frames, who]))


def make_replay(scenario: Scenario, path, *, flight=None, dt: float = DEFAULT_DT, meta: dict | None = None,
                marks=(), events=(), switches=()) -> Replay:
    """The replay of a timed plan and, optionally, of a flight of it.

    Parameters
    ----------
    scenario : Scenario
    path : TimedPath, the timed plan (e.g. ``parametrise(W, checker).path``)
    flight : Flight (``swarmpath.simulation.load_flight``), optional; resampled to ``dt``
    dt : s, frame spacing (default 0.05); the last frame is at the end of the plan (flight)
    marks : the checker's violations (:mod:`swarmpath.replay.marks`), optional

    Raises
    ------
    SwarmpathError
        for ``dt <= 0``, a plan for another team size, or a flight of another team
        (:func:`swarmpath.simulation.flight.check_flight_of`).
    """
    if not dt > 0:
        raise SwarmpathError(f"dt must be > 0 (got {dt:g})", key="dt")
    checker = FeasibilityChecker(scenario)
    if path.n != scenario.n:
        raise SwarmpathError(f"the plan has {path.n} MAVs but {scenario.source} has {scenario.n}")
    t, P = path.sample(dt)
    positions = np.concatenate([P, np.full(P.shape[:-1] + (1,), scenario.motion.altitude)], axis=-1)
    plan = track("plan", t, positions, checker)
    flown = None
    if flight is not None:
        check_flight_of(flight, scenario)
        end = float(flight.t[-1])
        grid = np.append(np.arange(int(np.ceil(end / dt - 1e-9))) * dt, end)
        idx = np.clip(np.searchsorted(flight.t, grid - 1e-9), 0, len(flight.t) - 1)
        flown = track("flight", flight.t[idx], flight.positions[idx], checker)
    return Replay(scenario=scenario, plan=plan, flight=flown, meta=dict(meta or {}),
                  marks=tuple(sorted(marks, key=lambda k: (k.t, k.source))), events=tuple(events),
                  switches=tuple(switches))


def edge_intervals(edges: np.ndarray) -> np.ndarray:
    """Runs of each edge: (K, 3) int rows ``pair, first frame, last frame + 1``, by pair.

    Edges change far less often than frames go by, so a page carries these runs instead
    of an edge set per frame.
    """
    m, p = edges.shape
    padded = np.zeros((m + 2, p), dtype=np.int8)
    padded[1:-1] = edges
    change = np.diff(padded, axis=0)  # +1 where a run starts, -1 one past where it ends
    starts = np.argwhere(change.T == 1)  # (pair, frame), sorted by pair then frame
    stops = np.argwhere(change.T == -1)
    return np.column_stack([starts[:, 0], starts[:, 1], stops[:, 1]]).astype(np.int64)


#: matplotlib's tab10, so small teams have the colours of the PNG figures.
_TAB10 = ("1f77b4", "ff7f0e", "2ca02c", "d62728", "9467bd", "8c564b", "e377c2", "7f7f7f", "bcbd22", "17becf")


def palette(n: int) -> np.ndarray:
    """One colour per MAV, (n, 3) RGB in [0, 1]: tab10 up to 10 MAVs, else hues a golden
    angle apart in three shades, so MAVs of neighbouring ids never look alike."""
    if n <= len(_TAB10):
        return np.array([[int(h[k:k + 2], 16) / 255 for k in (0, 2, 4)] for h in _TAB10[:n]])
    import colorsys

    shades = ((0.85, 0.95), (0.95, 0.65), (0.55, 0.8))  # (saturation, value)
    return np.array([colorsys.hsv_to_rgb((i * 0.381966) % 1.0, *shades[i % 3]) for i in range(n)])
