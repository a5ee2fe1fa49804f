"""Polynomial pieces of a joint trajectory, the one representation every timing profile builds.

Both :mod:`swarmpath.timing.parametrise` (rest-to-rest profiles, and the dispatcher) and the
through-waypoint profiles (:mod:`swarmpath.timing.blend`, :mod:`swarmpath.timing.snap`)
build on these, so none of them imports another in a circle.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from scipy.interpolate import PPoly

from swarmpath.timing.trajectory import TimedPath

#: Polynomial order of the rest-to-rest and blend pieces (quintic covers them all); the
#: ``snap`` profile's pieces are of higher degree.
ORDER = 5
#: A segment on which no MAV moves (a hover) lasts this long, s.
HOVER_S = 0.1


@dataclass(frozen=True)
class Piece:
    """A polynomial piece of the joint trajectory: ``p(tau) = sum_m coef[m] tau^m``.

    coef (d + 1, n, 2), ascending powers, tau from 0 to duration s.
    """

    duration: float
    coef: np.ndarray


def pieces_to_path(pieces: list[Piece]) -> TimedPath:
    """Join consecutive pieces into one :class:`TimedPath` (zero-length pieces dropped; a
    piece of lower degree is padded with zero terms).

    A piece too short to advance the clock (below its float resolution, 2e-15 s at 10 s)
    is dropped too: its break would repeat, and the plan file's durations must be > 0. The
    next piece starts where it would have ended, up to its speed times that resolution."""
    pieces = [p for p in pieces if p.duration > 0]
    breaks = np.concatenate([[0.0], np.cumsum([p.duration for p in pieces])])
    advances = np.diff(breaks) > 0
    pieces = [p for p, keep in zip(pieces, advances) if keep]
    breaks = breaks[np.concatenate([[True], advances])]
    rows = max(p.coef.shape[0] for p in pieces)
    c = np.zeros((rows, len(pieces)) + pieces[0].coef.shape[1:])
    for j, p in enumerate(pieces):
        c[rows - p.coef.shape[0]:, j] = p.coef[::-1]  # PPoly wants highest power first
    return TimedPath(PPoly(c, breaks, extrapolate=True))


def progress_piece(start: np.ndarray, delta: np.ndarray, duration: float, s_coef) -> Piece:
    """The piece ``start + delta * s(tau)`` for a polynomial progress ``s`` (ascending coefs)."""
    coef = np.zeros((ORDER + 1,) + start.shape)
    for m, a in enumerate(s_coef):
        coef[m] = a * delta
    coef[0] += start
    return Piece(duration, coef)


def segment_lengths(W: np.ndarray) -> np.ndarray:
    """Longest MAV displacement of every segment, (r - 1,) m."""
    return np.linalg.norm(np.diff(W, axis=0), axis=-1).max(axis=-1)


def shifted(coef: np.ndarray, delta: float) -> np.ndarray:
    """Ascending coefficients (d + 1, ...) of ``q(tau) = p(delta + tau)`` (a Taylor shift), exact
    up to rounding: a piece cut at ``delta`` of its local time."""
    coef = np.asarray(coef, dtype=float)
    out = np.zeros_like(coef)
    for m in range(coef.shape[0]):
        for j in range(m + 1):
            out[j] += comb(m, j) * delta ** (m - j) * coef[m]
    return out


def window(path: TimedPath, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of ``path`` between its times a and b (clipped to [0, duration]): durations
    (J,) s and ascending coefficients (J, d + 1, n, 2), the first and last cut at a and b."""
    x = path.poly.x
    C = np.moveaxis(path.poly.c[::-1], 0, 1)  # (J, d + 1, n, 2) ascending
    a, b = max(a, 0.0), min(b, path.duration)
    keep = np.flatnonzero((x[1:] > a) & (x[:-1] < b))
    lo = np.maximum(x[keep], a)
    hi = np.minimum(x[keep + 1], b)
    coefs = np.stack([shifted(C[j], l - x[j]) if l > x[j] else C[j] for j, l in zip(keep, lo)]) if keep.size \
        else np.zeros((0,) + C.shape[1:])
    good = hi > lo
    return (hi - lo)[good], coefs[good]
