"""The ``snap`` profile: blend's trajectory mollified, so snap is continuous everywhere.

A quadrotor turns its thrust to accelerate, so a reference whose acceleration jumps (``stop``,
``blend``: piecewise-parabolic) asks for an instant change of attitude, which its motors
(72 ms lag on the crazyflie) cannot give; a controller can only be handed finite jerk and
snap as feed-forward where they exist. Here the ``blend`` trajectory ``p`` (continuous
velocity, through or round the corners) is convolved with a smoothing kernel ``K``, the
uniform B-spline of degree ``BOXES - 1`` (``BOXES`` boxes of width ``w`` convolved; support
``BOXES * w``): ``p_w = p * K``. Each box raises the continuity by one, so ``p_w`` has
continuous snap (crackle jumps), and it is piecewise polynomial of degree 6, exactly: the
convolution is computed piece by piece as repeated moving averages
``(F(t + w/2) - F(t - w/2)) / w`` of antiderivatives (no sampling).

Why it keeps the limits: ``K`` is a probability density, so ``p_w' = p' * K`` and
``p_w'' = p'' * K`` are averages of velocities and accelerations that ``p`` had, and the
norms are convex (Jensen): every MAV's speed and acceleration stay within ``max_speed`` and
``max_acceleration``. The jerk is at most ``1.5 a / w``, the snap ``4 a / w^2``
(``int |K'| = 1.5 / w``, ``int |K''| = 4 / w^2``). Motion at constant velocity is unchanged
(K is symmetric), so straight parts stay on their segments.

Why it is split at stops: an average of positions either side of a stop corner cuts the
corner. The blend trajectory is cut at each stop (and held still before its start and after
its end), each part mollified on its own: it then leaves and reaches its stop at rest with
every derivative zero, exactly at the waypoint, after ``BOXES * w / 2`` more seconds at
either end, and the parts join with continuous snap. A part that flies one segment only is
an average of points of that segment: certified with the segment.

What it does not keep by construction is the clearance of curved corners: averaging pulls a
turn inwards by about ``w^2 a / 8`` (the kernel's variance ``BOXES w^2 / 12`` times half the
acceleration). So every piece is certified at every instant (the checker's ``piece_violations``),
and a corner whose pieces are refused first narrows the kernel of its part (the stretch
between two stops): ``w`` halves, up to ``MAX_NARROW`` times, pulling turns 4x less each
time, at twice the jerk bound. A corner still refused is made a stop of ``blend`` (its
neighbourhood is then two separately mollified parts), until all pass; with every corner a
stop the profile is ``stop`` mollified segment by segment, which the segment certificates
accept. Narrowing before stopping is what keeps the profile near ``blend``'s duration on
plans with safety margins, timed against the rules as written: on the bundled maps'
2 cm-margin plans 1.01-1.04 x blend, where stopping at once gave up to 1.19 x (forest-10),
and on 1 cm margins 1.02 x, where it gave 1.18-1.32 x. Without margins a corner the minimiser
wrapped at zero clearance cannot be averaged at any width and stays a stop.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import comb

import numpy as np

from swarmpath.timing.blend import BlendResult, blend
from swarmpath.timing.pieces import Piece, pieces_to_path
from swarmpath.timing.trajectory import TimedPath

#: Width w of each box of the smoothing kernel, s.
WIDTH_S = 0.3
#: Boxes convolved: blend's C^1 trajectory becomes C^(1 + BOXES); 3 gives continuous snap.
BOXES = 3
#: Halvings of a part's kernel width (its turns pulled in 4x less each) before a refused
#: corner becomes a stop.
MAX_NARROW = 2
#: Breakpoints of the mollified pieces closer than this are merged, s.
MERGE_S = 1e-9


@dataclass(frozen=True)
class SnapResult:
    """The mollified trajectory; times (r,) at (or round) each waypoint, s; blend's corner
    counts; n_forced, corners made stops because their mollified turn was refused; certified,
    whether every piece passed (false only when the waypoint path itself is refused)."""

    path: TimedPath
    times: np.ndarray
    n_shrunk: int
    n_stops: int
    n_through: int
    n_forced: int
    certified: bool = True


def snap(W: np.ndarray, checker, *, v: float, a: float, width: float = WIDTH_S,
         max_narrow: int = MAX_NARROW) -> SnapResult:
    """Time the certified path W (r, n, 2) with continuous snap; see the module docstring.

    v, a: per-MAV speed and acceleration limits (m/s, m/s^2); width: w, s; max_narrow:
    halvings of a part's w before a refused corner in it becomes a stop.
    """
    stops: set[int] = set()
    narrow = np.zeros(W.shape[0], dtype=int)  # halvings of the kernel width asked by each corner
    blended: dict[frozenset[int], BlendResult] = {}  # per set of stops; narrowing keeps the set
    judged: dict = {}  # (stops, part, width) -> the part's refused pieces' records (index in the part)
    while True:
        key = frozenset(stops)
        if key not in blended:
            blended[key] = blend(W, checker, v=v, a=a, stops=stops)
        out = blended[key]
        corners = _part_corners(out)
        widths = [width * 0.5 ** (narrow[c].max() if c.size else 0) for c in corners]
        parts, times = _mollified_parts(out, widths)
        pieces = [p for part in parts for p in part]
        owners = [k for k, part in zip(corners, parts) for _ in part]
        found = _judged(checker, parts, [(key, j, w) for j, w in enumerate(widths)], judged)
        failing = _corners_to_stop(found, pieces, owners, times, stops)
        # Without a new corner to stop at, a refusal is the waypoint path's own: the result
        # is returned as it is and the caller's certificate refuses it (schedule falls back).
        if not failing:
            return SnapResult(pieces_to_path(pieces), times, out.n_shrunk, out.n_stops, out.n_through, len(stops),
                              certified=not found)
        for k in failing:
            if narrow[k] < max_narrow:
                narrow[k] += 1
            else:
                stops.add(k)


def _judged(checker, parts: list[list[Piece]], keys: list, judged: dict) -> list:
    """The checker's records of the refused pieces of every part (index among all the parts'
    pieces); parts judged in an earlier round (the same stops and width: the same pieces)
    are not judged again, the others in one call. A piece's verdict is its own."""
    new = [j for j, k in enumerate(keys) if k not in judged]
    if new:
        batch = [p for j in new for p in parts[j]]
        records = checker.piece_violations([p.duration for p in batch], [p.coef for p in batch])
        ends = np.cumsum([len(parts[j]) for j in new])
        for j in new:
            judged[keys[j]] = []
        for rec in records:
            m = int(np.searchsorted(ends, rec.index, side="right"))
            judged[keys[new[m]]].append(replace(rec, index=rec.index - (ends[m - 1] if m else 0)))
    found, offset = [], 0
    for part, k in zip(parts, keys):
        found += [replace(rec, index=rec.index + offset) for rec in judged[k]]
        offset += len(part)
    return found


def _stop_corners(out) -> np.ndarray:
    """Indices of the configurations blend stops at (the ends included)."""
    return np.flatnonzero(out.speeds <= 0)


def _part_corners(out) -> list[np.ndarray]:
    """Per part (between consecutive stops), the interior corners it flies through."""
    s = _stop_corners(out)
    return [np.arange(a + 1, b) for a, b in zip(s[:-1], s[1:])]


def _mollified_parts(out, widths: list[float]) -> tuple[list[list[Piece]], np.ndarray]:
    """The mollified pieces of each part between stops (part j's kernel boxes ``widths[j]``
    wide), and every waypoint's new time."""
    durations, coefs = out.path.pieces()
    breaks = np.concatenate([[0.0], np.cumsum(durations)])
    stops = _stop_corners(out)
    parts, times = [], np.zeros(out.times.shape[0])
    clock = 0.0
    for (a, b), width in zip(zip(stops[:-1], stops[1:]), widths):
        grow = BOXES * width
        t0, t1 = out.times[a], out.times[b]
        inside = (breaks[:-1] >= t0 - MERGE_S) & (breaks[1:] <= t1 + MERGE_S)
        T, C = mollify(durations[inside], coefs[inside], width)
        parts.append([Piece(float(d), c) for d, c in zip(T, C)])
        times[a + 1:b] = clock + out.times[a + 1:b] - t0 + grow / 2
        clock += t1 - t0 + grow
        times[b] = clock
    return parts, times


def _corners_to_stop(found, pieces, owners, times, stops) -> set[int]:
    """The corners whose mollified neighbourhood holds a refused piece: each the nearest
    (in time) corner flown through in the refused piece's part."""
    if not found:
        return set()
    starts = np.concatenate([[0.0], np.cumsum([p.duration for p in pieces])])
    out = set()
    for rec in found:
        corners = owners[rec.index]
        if corners.size == 0:  # a straight part cannot fail; stop everything to be safe
            return set(range(1, len(times) - 1))
        t = starts[rec.index] + rec.s * pieces[rec.index].duration
        out.add(int(corners[np.argmin(np.abs(times[corners] - t))]))
    return out - set(stops)


# ---------------------------------------------------------------------------------------
# Convolution of piecewise polynomials


def mollify(durations, coefs, width: float, boxes: int = BOXES) -> tuple[np.ndarray, np.ndarray]:
    """Convolve a piecewise polynomial, held at its end values outside, with ``boxes`` boxes.

    Parameters
    ----------
    durations : (J,) s, consecutive pieces; coefs (J, d + 1, ...) ascending powers of local time
    width : w, s, each box's width

    Returns the pieces (durations, coefs of degree d + boxes) of the convolution over
    ``[-boxes w / 2, sum(durations) + boxes w / 2]`` (shifted to start at 0). The input must be
    at rest at both ends (the constant extension is then as smooth as the pieces).
    """
    T = np.asarray(durations, dtype=float)
    C = np.asarray(coefs, dtype=float)
    C = C[:, : _degree(C) + 1]
    pad = boxes * width
    x = np.concatenate([[-pad], np.concatenate([[0.0], np.cumsum(T)]), [T.sum() + pad]])
    hold = np.zeros((2,) + C.shape[1:])
    hold[0, 0] = C[0, 0]
    hold[1, 0] = _end_value(T[-1], C[-1])
    C = np.concatenate([hold[:1], C, hold[1:]])
    for _ in range(boxes):
        x, C = _moving_average(x, C, width)
    keep = (x[:-1] >= -boxes * width / 2 - MERGE_S) & (x[1:] <= T.sum() + boxes * width / 2 + MERGE_S)
    return np.diff(x)[keep], C[keep]


def _degree(C: np.ndarray) -> int:
    nonzero = np.flatnonzero(np.abs(C).reshape(C.shape[0], C.shape[1], -1).max(axis=(0, 2)) > 0)
    return int(nonzero.max()) if nonzero.size else 0


def _end_value(T: float, c: np.ndarray) -> np.ndarray:
    return np.tensordot(T ** np.arange(c.shape[0]), c, axes=1)


def _moving_average(x: np.ndarray, C: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F(t + w/2) - F(t - w/2)) / w`` of the pieces (x, C), F their antiderivative, exactly,
    on ``[x[0] + w/2, x[-1] - w/2]``; the degree grows by one."""
    h = width / 2
    T = np.diff(x)
    d = C.shape[1] - 1
    A = np.zeros((C.shape[0], d + 2) + C.shape[2:])  # antiderivative, local coefficients
    A[:, 1:] = C / np.arange(1, d + 2).reshape((-1,) + (1,) * (C.ndim - 2))
    rise = np.einsum("jm,jm...->j...", T[:, None] ** np.arange(1, d + 2), A[:, 1:])
    A[:, 0] = np.concatenate([np.zeros((1,) + rise.shape[1:]), np.cumsum(rise, axis=0)[:-1]])
    b = np.sort(np.concatenate([x - h, x + h]))
    b = b[(b >= x[0] + h - MERGE_S) & (b <= x[-1] - h + MERGE_S)]
    b = b[np.concatenate([[True], np.diff(b) > MERGE_S])]
    b[0], b[-1] = x[0] + h, x[-1] - h
    mid = (b[:-1] + b[1:]) / 2
    out = np.zeros((mid.size, d + 2) + C.shape[2:])
    for sign in (1.0, -1.0):
        j = np.clip(np.searchsorted(x, mid + sign * h, side="right") - 1, 0, T.size - 1)
        out += sign * _taylor_shift(A[j], b[:-1] + sign * h - x[j])
    return b, out / width


def _taylor_shift(A: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Coefficients of ``q(tau) = p(delta + tau)`` from those of p, (K, d + 1, ...) ascending."""
    d = A.shape[1] - 1
    binom = np.array([[comb(m, k) if m >= k else 0 for m in range(d + 1)] for k in range(d + 1)], dtype=float)
    power = np.arange(d + 1)[None, :] - np.arange(d + 1)[:, None]  # m - k
    S = binom[None] * np.where(power >= 0, delta[:, None, None] ** np.maximum(power, 0), 0.0)
    return np.einsum("ikm,im...->ik...", S, A)
