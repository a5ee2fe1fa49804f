"""Synchronized parabolic blends: the team flies through waypoints without stopping.

Linear segments with parabolic blends (LSPB) in the joint space of all MAVs, the
time-optimal shape under velocity and acceleration bounds that Hauser and
Ng-Thow-Hing (ICRA 2010) build on. Segment k is flown at the constant joint velocity
``V_k = (W[k+1] - W[k]) / T_k``; around waypoint k the velocity changes linearly from
``V_{k-1}`` to ``V_k`` during ``tau_k = max_i |V_k,i - V_{k-1},i| / a`` (the acceleration
limit per MAV), centred on the waypoint's time. Start and end blends accelerate from
and to rest along the first and last segment. Speeds during a blend interpolate
linearly between two allowed velocities, so they stay within ``max_speed``.

The straight parts are sub-segments of the certified segments, flown with one shared
progress: feasible by the path's certificate. The blends leave the segments, so each is
checked by the feasibility checker on samples at most ``CHECK_STEP / max_speed`` s apart
(no MAV moves more than ``CHECK_STEP`` m between samples, so a pairwise distance or
obstacle clearance changes by at most ``2 * CHECK_STEP`` m between them). A blend that
fails is shrunk (the segments beside it slowed, which shrinks the corner's cut) and, after
``MAX_SHRINK`` halvings, replaced by a stop at that waypoint. The result is never
infeasible at the checked samples, and never slower than stopping everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.timing.parametrise import ORDER, Piece, pieces_to_path, segment_lengths
from swarmpath.timing.trajectory import TimedPath

#: Largest MAV displacement between two checked samples of a blend, m.
CHECK_STEP = 0.01
#: Halvings of a corner's speed before it becomes a stop.
MAX_SHRINK = 4


@dataclass(frozen=True)
class BlendResult:
    path: TimedPath
    times: np.ndarray
    n_shrunk: int
    n_stops: int


def _durations(D: np.ndarray, L: np.ndarray, v: float, a: float, stops: np.ndarray, cap: np.ndarray):
    """Segment times T (r - 1,) and the blends' shares of them, h_in and h_out (r,).

    A waypoint's blend takes ``h_in[k]`` from the end of the segment before it and
    ``h_out[k]`` from the start of the one after it (half of each one-sided ramp at a
    stop, half of the blend elsewhere). ``stops[k]`` makes the team rest at waypoint k;
    ``cap[k]`` (<= 1) caps the speed of the segments beside waypoint k. Segments are
    slowed until each holds the shares of the blends at its two ends.
    """
    T = np.maximum(L / (v * np.minimum(cap[:-1], cap[1:])), 1e-9)
    for _ in range(200):
        V = D / T[:, None, None]  # (r - 1, n, 2)
        v_in = np.concatenate([np.zeros_like(V[:1]), V])  # velocity arriving at waypoint k
        v_out = np.concatenate([V, np.zeros_like(V[:1])])
        ramp_in = np.linalg.norm(v_in, axis=-1).max(axis=-1) / a
        ramp_out = np.linalg.norm(v_out, axis=-1).max(axis=-1) / a
        turn = np.linalg.norm(v_out - v_in, axis=-1).max(axis=-1) / a
        h_in = np.where(stops, ramp_in, turn) / 2
        h_out = np.where(stops, ramp_out, turn) / 2
        ratio = (h_out[:-1] + h_in[1:]) / T
        if np.all(ratio <= 1 + 1e-12):
            break
        T = np.where(ratio > 1, T * np.sqrt(ratio) * (1 + 1e-12), T)
    return T, h_in, h_out


def _pieces(W, D, T, h_in, h_out, stops):
    """Pieces of the blended trajectory, and the time the team is at each waypoint."""
    r = W.shape[0]
    V = D / T[:, None, None]
    zero = np.zeros_like(W[0])
    pieces: list[Piece] = []
    times = np.zeros(r)
    clock = 0.0
    for k in range(r):
        v_in = V[k - 1] if k > 0 else zero
        v_out = V[k] if k < r - 1 else zero
        if stops[k]:
            if k > 0:  # decelerate onto W[k] ...
                pieces.append(_parabola(W[k] - v_in * h_in[k], v_in, -v_in / (2 * h_in[k]), 2 * h_in[k]))
                clock += 2 * h_in[k]
            times[k] = clock
            if k < r - 1:  # ... and accelerate away from it
                pieces.append(_parabola(W[k], zero, v_out / (2 * h_out[k]), 2 * h_out[k]))
                clock += 2 * h_out[k]
        else:
            tau = h_in[k] + h_out[k]
            pieces.append(_parabola(W[k] - v_in * h_in[k], v_in, (v_out - v_in) / tau, tau))
            times[k] = clock + h_in[k]
            clock += tau
        if k < r - 1:
            cruise = T[k] - h_out[k] - h_in[k + 1]
            if cruise > 1e-12:
                pieces.append(_parabola(W[k] + V[k] * h_out[k], V[k], zero, cruise))
                clock += cruise
    return pieces, times


def _parabola(p0, v0, acc, duration) -> Piece:
    coef = np.zeros((ORDER + 1,) + p0.shape)
    coef[0], coef[1], coef[2] = p0, v0, 0.5 * acc
    return Piece(float(duration), coef)


def blend(W: np.ndarray, checker, *, v: float, a: float) -> BlendResult:
    """Blend the corners of the certified path W (r, n, 2); see the module docstring."""
    r = W.shape[0]
    D = np.diff(W, axis=0)
    L = np.maximum(segment_lengths(W), 1e-12)
    stops = np.zeros(r, dtype=bool)
    stops[[0, -1]] = True
    stops[1:-1] = segment_lengths(W)[:-1] * segment_lengths(W)[1:] == 0  # hovers stop
    cap = np.ones(r)
    shrinks = np.zeros(r, dtype=int)
    while True:
        T, h_in, h_out = _durations(D, L, v, a, stops, cap)
        pieces, times = _pieces(W, D, T, h_in, h_out, stops)
        path = pieces_to_path(pieces)
        failing = [
            k for k in range(1, r - 1)
            if not stops[k] and not _blend_ok(path, checker, times[k] - h_in[k], times[k] + h_out[k], v)
        ]
        if not failing:
            return BlendResult(path, times, int((shrinks > 0).sum()), int(stops[1:-1].sum()))
        for k in failing:
            shrinks[k] += 1
            if shrinks[k] > MAX_SHRINK:
                stops[k] = True
            else:
                cap[k] *= 0.5


def _blend_ok(path: TimedPath, checker, t0: float, t1: float, v: float) -> bool:
    m = max(int(np.ceil((t1 - t0) * v / CHECK_STEP)), 1)
    return bool(checker.is_valid_configs(path.evaluate(np.linspace(t0, t1, m + 1))).all())
