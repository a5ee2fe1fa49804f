"""Safety margins from the vehicle's measured tracking envelope, and the success they predict.

A calibration (``calibration/envelope.json``, re-derived by ``benchmarks/bench_calibration.py``)
holds, per vehicle, controller and disturbance level, the distribution of the tracking
deviations that break rules, as a function of what the reference asks. This module reads
it and answers two questions without flying (it imports neither torch nor RotorPy):

- :func:`margins_for`: the obstacle, separation and range margins (m) for a scenario at a
  level, chosen so that the predicted success of a plan keeping them reaches a target;
- :func:`predicted_success`: the success a timed plan's own slacks and demands predict,
  with a confidence interval.

The model
---------
Let ``e_i(t)`` be MAV i's horizontal tracking error (flown minus reference). The rules'
slacks are 1-Lipschitz in the positions, so at every instant

- a MAV's clearance flown is at least its reference clearance minus ``|e_i|``;
- a pair's distance flown differs from the reference's by at most ``|e_i - e_j|``;
- the longest edge of the best localization edge set grows by at most the largest
  ``|e_i - e_j|`` over the reference's best edge set (those edges stay an edge set).

So a rule can break only where a deviation bound exceeds the reference's slack there. At
the instant a reference slack is least, it is stationary: a MAV moving with velocity v
has the obstacle's normal across v, and a pair's line is across their relative velocity.
To first order the slack lost there is the error's component across the (relative)
velocity: the deviation measured is ``|e x v| / |v|`` per MAV (``|e|`` while the reference
is slower than :data:`MOVING`) and the same of ``e_i - e_j`` and ``v_i - v_j`` per pair.
Missions are cut into windows of :data:`WINDOW_S`; per window and MAV (pair) the
calibration holds the largest deviation in the window, binned by the reference's largest
acceleration there (the demand: the ``snap`` profile's jerk and snap scale with it) and by
phase: each window of the first :data:`START_S` (the start errors and the integrators'
wind transient decay there), and the rest. Per bin, the exceedance ``P(A > x)`` is the empirical one in the body and an
exponential tail above the bin's :data:`TAIL_QUANTILE` quantile (peaks over a threshold,
shape 0), whose scale has a chi-square confidence interval (:data:`CONFIDENCE`); a bin
never predicts less than an easier one (lower demand, not at the start).

Assumptions, each making the prediction conservative or stated as a limit:

- windows, MAVs and pairs are treated as independent, success the product of each
  window's chance. Errors are positively correlated in time and across the team (one
  wind), so the true chance that no window fails is at least this product;
- for range, each of the best edge set's edges is counted at the set's slack (n - 1 edges
  for ``connected``, ``n k`` for ``nearest``, every pair for ``all``);
- what is not modelled: a sight line lost to tracking errors (line of sight), a loss of
  control (counted in the calibration's windows as large deviations only), vehicles,
  controllers, levels or demands beyond those calibrated (an error says so).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Mapping

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.scenario.model import SAFETY_KEYS
from swarmpath.simulation.disturbance import DEFAULT_LEVEL

#: The shipped calibration.
CALIBRATION = Path(__file__).resolve().parent / "calibration" / "envelope.json"
FORMAT = "swarmpath.envelope/1"
#: Window length, s: the unit of exposure.
WINDOW_S = 1.0
#: Windows that begin before this, s, are start windows (start errors, wind transients).
START_S = 4.0
#: Below this reference speed (of a MAV, or of a pair relative to each other), m/s, the
#: whole error counts (at rest the slack's gradient may point anywhere).
MOVING = 0.05
#: Phases of a window, the easiest first (a phase never predicts less than an easier one):
#: the windows after START_S, then each window of the start, the first last.
PHASES = ("running", "3-4 s", "2-3 s", "1-2 s", "0-1 s")
#: Bin edges of a window's demand, the reference's largest acceleration in it, m/s^2.
DEMAND_EDGES = (0.05, 0.5, 1.0, 1.5, 2.25)
#: The body's quantiles stored per bin; the exponential tail starts at the last one.
BODY_QUANTILES = (0.5, 0.75, 0.9)
TAIL_QUANTILE = BODY_QUANTILES[-1]
#: Confidence of the tail scale's interval (chi-square, two-sided).
CONFIDENCE = 0.95
#: A bin with fewer windows is not fitted (it takes the next harder fitted bin).
MIN_WINDOWS = 50
#: The margin per rule beyond the deviation it must absorb, m: the plan is timed keeping
#: the margins less this, so ``snap`` may cut corners by what its averaging pulls in
#: (about 1 cm) instead of stopping (as ``robust``'s allowance).
ALLOWANCE = 0.02
#: Rule -> the deviation kind that breaks it.
KIND = {"obstacle_margin": "mav", "separation_margin": "pair", "range_margin": "pair"}
DEFAULT_TARGET = 0.99


# ------------------------------------------------------------------ fitting (used by the benchmark)


def window_index(t: np.ndarray, window: float = WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
    """First sample of each window and the windows' start times, s, for samples t (m,) s."""
    k = np.floor(np.asarray(t, dtype=float) / window + 1e-9).astype(int)
    first = np.flatnonzero(np.r_[True, np.diff(k) > 0])
    return first, k[first] * window


def window_peaks(t: np.ndarray, values: np.ndarray, window: float = WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
    """Largest value of each series in each window: values (m, ...) -> (w, ...), and the
    windows' start times (w,) s."""
    first, starts = window_index(t, window)
    return np.maximum.reduceat(np.asarray(values), first, axis=0), starts


def window_lows(t: np.ndarray, values: np.ndarray, window: float = WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
    """Least value of each series in each window, as :func:`window_peaks`."""
    first, starts = window_index(t, window)
    return np.minimum.reduceat(np.asarray(values), first, axis=0), starts


def phase_of(starts: np.ndarray) -> np.ndarray:
    """Phase index (:data:`PHASES`) of windows beginning at ``starts`` s: the k-th window of
    the start has ``len(PHASES) - 1 - k``, the windows after START_S 0."""
    k = np.floor(np.asarray(starts, dtype=float) / WINDOW_S + 1e-9).astype(int)
    return np.where(k < len(PHASES) - 1, len(PHASES) - 1 - k, 0).astype(int)


def deviation(E: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The slack a tracking error can take at a stationary slack, per sample, m.

    E (..., 2) errors (a MAV's, or a pair's difference), m; V (..., 2) the reference's
    (relative) velocities, m/s. ``|E x V| / |V|`` where ``|V| > MOVING``, else ``|E|``.
    """
    E, V = np.asarray(E, dtype=float), np.asarray(V, dtype=float)
    speed = np.hypot(V[..., 0], V[..., 1])
    cross = np.abs(E[..., 0] * V[..., 1] - E[..., 1] * V[..., 0]) / np.maximum(speed, 1e-12)
    return np.where(speed > MOVING, cross, np.hypot(E[..., 0], E[..., 1]))


def demand_bin(demand: np.ndarray) -> np.ndarray:
    """Bin of each demand (largest reference acceleration in a window, m/s^2): 0 .. len(DEMAND_EDGES).

    Bins are closed above, so a plan at its acceleration limit (``snap`` reaches it at
    corners) falls in the bin that ends there.

    >>> demand_bin([0.0, 0.05, 0.5, 1.0, 1.01, 9.0]).tolist()
    [0, 0, 1, 2, 3, 5]
    """
    return np.searchsorted(DEMAND_EDGES, np.asarray(demand, dtype=float), side="left")


def fit_tail(A: np.ndarray, *, confidence: float = CONFIDENCE) -> dict:
    """The exceedance model of one bin's window deviations A (k,), m.

    Returns a plain dict: ``n`` windows, ``body`` (the :data:`BODY_QUANTILES` quantiles, m),
    ``u`` the threshold (the last of them), ``k`` windows above it, ``sigma`` the mean excess
    over u (the exponential tail's maximum-likelihood scale, m), ``sigma_low`` and
    ``sigma_high`` its ``confidence`` interval (``2 k sigma / sigma_true`` is chi-square
    with 2k degrees of freedom), ``max`` the largest deviation seen, m.

    >>> fit = fit_tail(np.random.default_rng(0).exponential(0.01, 20000))
    >>> round(fit["sigma"], 3), fit["sigma_low"] < fit["sigma"] < fit["sigma_high"]
    (0.01, True)
    """
    from scipy.stats import chi2

    A = np.sort(np.asarray(A, dtype=float))
    A = np.where(np.isfinite(A), A, 1e3)  # a lost MAV: beyond any margin
    n = int(A.size)
    if n < MIN_WINDOWS:
        return {"n": n}
    body = [float(np.quantile(A, q, method="higher")) for q in BODY_QUANTILES]
    u = body[-1]
    excess = A[A > u] - u
    k = int(excess.size)
    sigma = float(excess.mean()) if k else 0.0
    a = (1 - confidence) / 2
    low, high = ((2 * k * sigma / chi2.ppf(1 - a, 2 * k), 2 * k * sigma / chi2.ppf(a, 2 * k)) if k
                 else (0.0, 0.0))
    return {"n": n, "body": body, "u": u, "k": k, "sigma": sigma, "sigma_low": float(low), "sigma_high": float(high),
            "max": float(A[-1])}


def exceedance(fit: Mapping, x: np.ndarray, *, scale: str = "sigma") -> np.ndarray:
    """P(A > x) of one bin's fit (:func:`fit_tail`) at slacks x (m), with the tail's scale
    ``scale`` ('sigma', 'sigma_low' or 'sigma_high'). 1 at x < 0; in the body, the share
    above the largest stored quantile at or below x (a step, never below the empirical)."""
    x = np.asarray(x, dtype=float)
    body, u, k, n = fit["body"], fit["u"], fit["k"], fit["n"]
    p = np.ones_like(x)
    for q, b in zip(BODY_QUANTILES, body):
        p = np.where(x >= b, 1.0 - q, p)
    s = fit[scale]
    share = k / n
    tail = share * np.exp(-(x - u) / s) if s > 0 else np.where(x > u, 0.0, share)
    p = np.where(x >= u, np.minimum(tail, 1.0 - TAIL_QUANTILE), p)
    return np.where(x < 0, 1.0, p)


def fit_entry(mav: Mapping[str, np.ndarray], pair: Mapping[str, np.ndarray], **meta) -> dict:
    """One calibration entry from window records.

    Parameters
    ----------
    mav, pair : dicts of equal-length arrays: ``A`` the window's largest
        :func:`deviation`, m, ``demand`` the largest reference acceleration in the window,
        m/s^2 (of either MAV for a pair), ``phase`` its index in :data:`PHASES`.
    meta : stored with the entry (vehicle, controller, level, flights, ...)

    Returns
    -------
    dict: per kind ('mav', 'pair') and phase (:data:`PHASES`), one :func:`fit_tail`
    per demand bin (the start's phases one fit over every demand, repeated per bin); ``max_demand`` the largest demand seen, m/s^2; and ``meta``.
    """
    out = dict(meta)
    demands = []
    for kind, rec in (("mav", mav), ("pair", pair)):
        A, d, s = (np.asarray(rec[key]) for key in ("A", "demand", "phase"))
        demands.append(d.max(initial=0.0))
        bins = demand_bin(d)
        nb = len(DEMAND_EDGES) + 1
        # the start's windows are pooled over demand (their deviations are the start errors'), once per bin
        out[kind] = {phase: [fit_tail(A[(bins == b) & (s == i)]) for b in range(nb)] if i == 0
                     else [fit_tail(A[s == i])] * nb for i, phase in enumerate(PHASES)}
    out["max_demand"] = float(max(demands))
    return out


# ------------------------------------------------------------------ the shipped calibration


@lru_cache(maxsize=4)
def _read(path: str) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SwarmpathError(f"{path}: no calibration file (benchmarks/bench_calibration.py writes it)") from None
    except json.JSONDecodeError as exc:
        raise SwarmpathError(f"{path}: not a calibration file ({exc.msg} at line {exc.lineno})") from None
    if data.get("format") != FORMAT:
        raise SwarmpathError(f"{path}: format must be {FORMAT!r} (got {data.get('format')!r})")
    return data


def entry_key(vehicle: str, controller: str, level: str) -> str:
    return f"{vehicle}/{controller}/{level}"


def load_entry(vehicle: str = "crazyflie", controller: str = "integral", level: str = "light", *,
               path: str | Path | None = None) -> dict:
    """The calibration entry of one vehicle, controller and level.

    Raises
    ------
    SwarmpathError
        one line naming the file and the combination when it is not calibrated (and which are).
    """
    path = str(path or CALIBRATION)
    data = _read(path)
    key = entry_key(vehicle, controller, level)
    entries = data.get("entries", {})
    if key not in entries:
        known = sorted({tuple(k.split("/")) for k in entries})
        have = lambda i: ", ".join(sorted({k[i] for k in known}))  # noqa: E731
        raise SwarmpathError(f"{path}: no calibration for vehicle {vehicle!r}, controller {controller!r}, level "
                             f"{level!r} (calibrated vehicles: {have(0)}; controllers: {have(1)}; levels: {have(2)})")
    return entries[key]


@dataclass(frozen=True)
class Envelope:
    """One calibration entry, evaluated: P(window deviation > slack) per kind."""

    entry: Mapping

    def exceedance(self, kind: str, slack: np.ndarray, demand: np.ndarray, phase: np.ndarray, *,
                   scale: str = "sigma") -> np.ndarray:
        """P(A > slack) per window: kind 'mav' | 'pair', slack (k,) m, demand (k,) m/s^2,
        phase (k,) index in :data:`PHASES`.

        Monotone: a window takes the largest exceedance of its bin and of every easier
        fitted bin (lower demand, easier phase), and a bin without data the next harder
        fitted one of its phase.
        """
        slack, demand, phase = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (slack, demand, phase)))
        fits = self.entry[kind]
        nb = len(DEMAND_EDGES) + 1
        bins = demand_bin(demand)
        out = np.zeros(slack.shape)
        for i, name in enumerate(PHASES):
            fitted = [b for b in range(nb) if "body" in fits[name][b]]
            if not fitted and i == 0:
                raise SwarmpathError("the calibration has no fitted demand bin")
            for b in range(nb):
                sel = (bins == b) & (phase >= i)  # every window is at least as exposed as an easier phase's
                if not sel.any():
                    continue
                for c in [c for c in fitted if c <= b] or [c for c in fitted if c > b][:1]:
                    out[sel] = np.maximum(out[sel], exceedance(fits[name][c], slack[sel], scale=scale))
        return out


def envelope(vehicle: str = "crazyflie", controller: str = "integral", level: str = "light", *,
             path: str | Path | None = None) -> Envelope:
    return Envelope(load_entry(vehicle, controller, level, path=path))


# ------------------------------------------------------------------ what a plan asks


def range_edges(scenario) -> int:
    """Edges of the best localization edge set counted at its slack (see the module docstring)."""
    c, n = scenario.constraints, scenario.n
    if c.localization == "all":
        return n * (n - 1) // 2
    if c.localization == "nearest":
        return n * c.min_neighbors
    return max(n - 1, 0)


def _exposure(scenario, path, *, dt: float, window: float = WINDOW_S) -> dict:
    """Per rule, window records of the timed path: slack (k,) m, demand (k,) m/s^2, phase (k,), weight (k,)."""
    from swarmpath import metrics
    from swarmpath.geometry.primitives import pair_distances, pair_indices

    m = int(np.ceil(path.duration / dt - 1e-9)) + 1
    t = np.minimum(np.arange(m) * dt, path.duration)
    P = path.evaluate(t)
    acc = np.linalg.norm(path.evaluate(t, 2), axis=-1)  # (m, n)
    _, starts = window_index(t, window)
    start = phase_of(starts)
    out = {}
    clear, _ = window_lows(t, metrics.clearances_at(scenario, P))  # (w, n)
    dmav, _ = window_peaks(t, acc)
    w, n = clear.shape
    out["obstacle_margin"] = dict(slack=clear.ravel(), demand=dmav.ravel(), phase=np.repeat(start, n), weight=np.ones(w * n))
    if n > 1:
        I, J = pair_indices(n)
        sep, _ = window_lows(t, pair_distances(P) - scenario.constraints.min_separation)  # (w, pairs)
        dpair = np.maximum(dmav[:, I], dmav[:, J])
        out["separation_margin"] = dict(slack=sep.ravel(), demand=dpair.ravel(), phase=np.repeat(start, I.size),
                                        weight=np.ones(sep.size))
        rs, _ = window_lows(t, metrics.slacks_at(scenario, P)[:, 2])  # (w,)
        out["range_margin"] = dict(slack=rs, demand=dmav.max(axis=1), phase=start,
                                   weight=np.full(rs.shape, float(range_edges(scenario))))
    return out


def _success(env: Envelope, exposure: Mapping, scale: str) -> tuple[float, dict]:
    logs = {}
    for key, rec in exposure.items():
        p = env.exceedance(KIND[key], rec["slack"], rec["demand"], rec["phase"], scale=scale)
        with np.errstate(divide="ignore"):
            logs[key] = float(np.sum(rec["weight"] * np.log1p(-np.minimum(p, 1.0))))
    return float(math.exp(sum(logs.values()))), {k: math.exp(v) for k, v in logs.items()}


def _timed_path(scenario, plan):
    """The TimedPath of a timed plan, TimedPlan, TimingResult or TimedPath."""
    from swarmpath.timing.trajectory import TimedPath

    if isinstance(plan, TimedPath):
        return plan
    if hasattr(plan, "path") and isinstance(plan.path, TimedPath):  # TimingResult
        return plan.path
    if hasattr(plan, "timing") and hasattr(plan.timing, "path"):  # api.TimedPlan
        return plan.timing.path
    if getattr(plan, "pieces", None) is not None:  # a timed Plan
        from swarmpath.timing.schedule import plan_trajectory
        from swarmpath.geometry.feasibility import FeasibilityChecker

        return plan_trajectory(plan, FeasibilityChecker(scenario))[0]
    raise SwarmpathError("predicted_success needs a timed plan (times and pieces), a TimingResult or a TimedPath")


def predicted_success(scenario, plan, margins: Mapping | None = None, *, level: str, vehicle: str = "crazyflie",
                      controller: str = "integral", dt: float = 0.01, path: str | Path | None = None,
                      per_rule: bool = False):
    """The chance that a flight of ``plan`` at ``level`` keeps every rule, from the calibration.

    Parameters
    ----------
    scenario : Scenario, the rules as written (the flight is judged by them)
    plan : the timed plan flown: a Plan with pieces, an ``api.TimedPlan``, a TimingResult or
        a TimedPath (m, s)
    margins : the margins it was planned with (recorded only: the prediction reads the
        plan's own slacks, which are what its margins bought)
    level : 'calm' | 'light' | 'moderate' | 'strong'
    vehicle, controller : the calibration entry
    dt : s, sampling of the plan for its slacks and demands
    per_rule : also return each rule's share of the prediction

    Returns
    -------
    (p, low, high) : the predicted success per flight and its interval (the tails' scale at
        the ends of its confidence interval), each in [0, 1]; with ``per_rule``, a fourth
        item, {rule's margin key: its predicted chance}.

    Raises
    ------
    SwarmpathError
        for a combination not calibrated, or a plan that is not timed.
    """
    env = envelope(vehicle, controller, level, path=path)
    tp = _timed_path(scenario, plan)
    if tp.n != scenario.n:
        raise SwarmpathError(f"the timed plan is for {tp.n} MAVs but {scenario.source} has {scenario.n}")
    _check_demand(env, scenario, tp)
    exposure = _exposure(scenario, tp, dt=dt)
    p, rules = _success(env, exposure, "sigma")
    low, _ = _success(env, exposure, "sigma_high")
    high, _ = _success(env, exposure, "sigma_low")
    return (p, low, high, rules) if per_rule else (p, low, high)


def _check_demand(env: Envelope, scenario, tp=None) -> None:
    a = float(scenario.motion.max_acceleration)
    top = env.entry["max_demand"]
    if a > 1.05 * top:
        raise SwarmpathError(f"{scenario.source}: motion.max_acceleration {a:g} m/s^2 is beyond the calibration's "
                             f"{top:.2f} m/s^2 for {env.entry.get('vehicle')}/{env.entry.get('controller')}")


def mission_estimate(scenario) -> float:
    """A rough mission duration, s, for :func:`margins_for` before any plan exists: twice the
    farthest start-to-goal distance at max_speed plus a stop, at least 20 s."""
    v, a = scenario.motion.max_speed, scenario.motion.max_acceleration
    goals = np.concatenate([np.asarray(g) for g in scenario.world.goal_areas]) if scenario.world.goal_areas else \
        np.asarray(scenario.team.start)
    far = float(np.linalg.norm(np.asarray(scenario.team.start)[:, None] - goals[None], axis=-1).max())
    return max(20.0, 2.0 * far / v + 2.0 * v / a)


#: A window binds a rule when its reference slack is within this of the plan's least, m.
BINDING_WITHIN = 0.01


def binding_windows(scenario, plan, *, dt: float = 0.01) -> dict:
    """Per rule, the windows of a timed plan that bind it: their slack within
    :data:`BINDING_WITHIN` of the least (pair windows for separation; for range, windows
    times the edges counted), after the first; and the plan's MAV-seconds.

    The calibration stores the largest rate over its plans, binding windows per MAV and
    second, which :func:`margins_for` takes for a plan not made yet.
    """
    exposure = _exposure(scenario, _timed_path(scenario, plan), dt=dt)
    out = {}
    for key, rec in exposure.items():
        later = rec["phase"] != len(PHASES) - 1
        slack = rec["slack"][later]
        out[key] = float(rec["weight"][later][slack <= slack.min(initial=np.inf) + BINDING_WITHIN].sum())
    tp = _timed_path(scenario, plan)
    out["mav_seconds"] = float(scenario.n * tp.duration)
    return out


#: The ``snap`` profile's kernel (three 0.3 s boxes) delays a start from rest by half its
#: width, s, and spreads it by its variance, s^2.
SNAP_DELAY, SNAP_SPREAD = 0.45, 3 * 0.3**2 / 12


def start_reach(t: np.ndarray, a: float, v: float) -> np.ndarray:
    """How far, m, a MAV of a ``snap`` plan can be from its start at time t s (limits a m/s^2,
    v m/s): blend accelerates at most a from rest, and snap is blend averaged by its kernel,
    ``a ((t - delay)^2 + spread) / 2``, at most ``v t``."""
    t = np.asarray(t, dtype=float)
    return np.minimum(0.5 * a * (np.maximum(t - SNAP_DELAY, 0.0) ** 2 + SNAP_SPREAD), v * t)


def margins_for(scenario, *, level: str, vehicle: str = "crazyflie", controller: str = "integral",
                target: float = DEFAULT_TARGET, allowance: float = ALLOWANCE, duration: float | None = None,
                path: str | Path | None = None) -> dict:
    """Safety margins (m) for planning ``scenario`` to fly at ``level`` with success ``target``.

    Before a plan exists its exposure is taken from the calibration's plans: per rule, the
    largest rate of binding windows (:func:`binding_windows`) per MAV and second, spread
    evenly over the team and ``duration`` (default :func:`mission_estimate`), each at the
    margin less ``allowance`` (which the timing may use) and the scenario's largest
    acceleration; a binding window of the start (:data:`START_S`) has the start's larger
    deviations but a slack of at least the start configuration's less the distance flown
    (:func:`start_reach`, twice that for a pair: the slacks are 1-Lipschitz). The first
    window is judged at the start configuration's own slacks, every MAV and pair (no
    margin changes them). Each rule gets a
    third of the failures allowed; its margin is the least slack (mm) at which the
    predicted chance (the tails' upper scale: conservative) reaches its share, plus
    ``allowance``. Where the start alone already uses a rule's share (a start closer to a
    rule than its start errors), the margin takes the whole share for the other windows,
    and :func:`predicted_success` of the plan says what is left.

    Parameters
    ----------
    scenario : Scenario
    level : 'calm' | 'light' | 'moderate' | 'strong'
    vehicle, controller : the calibration entry (default crazyflie, integral)
    target : predicted success per flight, in (0, 1)
    allowance : m added to each margin; time the plan keeping the margins less it
        (:func:`timing_margins`)
    duration : s, the mission's expected duration (default :func:`mission_estimate`)

    Returns
    -------
    dict {obstacle_margin, separation_margin, range_margin}, m (0 for a rule a team of one
    cannot break).

    Raises
    ------
    SwarmpathError
        for a combination not calibrated, a demand beyond it, or a target out of (0, 1).
    """
    from swarmpath import metrics
    from swarmpath.geometry.primitives import pair_distances

    if not 0 < target < 1:
        raise SwarmpathError(f"target must be in (0, 1) (got {target:g})")
    env = envelope(vehicle, controller, level, path=path)
    _check_demand(env, scenario)
    rates = _read(str(path or CALIBRATION)).get("binding")
    if not rates:
        raise SwarmpathError(f"{path or CALIBRATION}: the calibration has no binding-window rates")
    T = float(duration if duration is not None else mission_estimate(scenario))
    n = scenario.n
    a = float(scenario.motion.max_acceleration)
    q = np.asarray(scenario.team.start, dtype=float)[None]
    start = {"obstacle_margin": (metrics.clearances_at(scenario, q).ravel(), 1.0, 1.0),
             "separation_margin": ((pair_distances(q) - scenario.constraints.min_separation).ravel(), 1.0, 2.0),
             "range_margin": (metrics.slacks_at(scenario, q)[:, 2], float(range_edges(scenario)), 2.0)}
    later = np.arange(1, len(PHASES) - 1)  # the start windows after the first
    reach = start_reach((later + 1) * WINDOW_S, a, scenario.motion.max_speed)
    begun = phase_of(later * WINDOW_S)
    share = math.log(target) / len(SAFETY_KEYS)
    grid = np.arange(0, 501) * 1e-3  # slacks, m
    first, running = len(PHASES) - 1, 0
    out = {}
    for key in SAFETY_KEYS:
        slack0, weight, stretch = start[key]
        if slack0.size == 0 or (key == "range_margin" and weight == 0):
            out[key] = 0.0
            continue
        kind = KIND[key]
        with np.errstate(divide="ignore"):
            log0 = float(weight * np.log1p(-np.minimum(env.exceedance(kind, slack0, a, first, scale="sigma_high"),
                                                       1.0)).sum())
            budget = share - log0 if log0 > share else share
            # the start windows: per MAV (pair), at the larger of the margin and the start's slack less the reach
            x = np.maximum(grid[:, None, None], slack0[None, None, :] - stretch * reach[None, :, None])
            p_start = env.exceedance(kind, x.ravel(), a, np.broadcast_to(begun[None, :, None], x.shape).ravel(),
                                     scale="sigma_high").reshape(x.shape)
            # binding windows spread over the mission: rate * n per window, the start's at their reach-bound slacks
            rate = rates[key] * n
            logs = rate * weight * np.log1p(-np.minimum(p_start, 1.0)).min(axis=2).sum(axis=1)
            logs = logs + rate * max(T - START_S, 0.0) * np.log1p(
                -np.minimum(env.exceedance(kind, grid, a, running, scale="sigma_high"), 1.0))
        ok = np.flatnonzero(logs >= budget)
        if not ok.size:
            raise SwarmpathError(f"{scenario.source}: no {key} up to 0.5 m reaches the predicted success {target:g} "
                                 f"at level {level!r}")
        out[key] = round(float(grid[ok[0]]) + allowance, 6)
    return out


def flight_margins(scenario, *, level: str = DEFAULT_LEVEL, margins: str = "auto",
                   vehicle: str = "crazyflie", controller: str = "integral") -> tuple:
    """The scenario with the safety margins it leaves out chosen for a flight at ``level``
    (docs/formats.md: "a margin left out is chosen by run"), and what was chosen.

    ``auto`` takes each missing margin from the tracking envelope
    (:func:`swarmpath.simulation.envelope.margins_for`: the margin at which the predicted
    success per flight reaches 0.99), at most the start configuration's own slack of that
    rule (the plan cannot keep more than its start does; the predicted success says what
    that costs); ``none`` sets them to 0. The timing may use ``allowance`` m of each chosen
    margin (``timing_margins``), so ``snap`` rounds the corners the margins wrap instead of
    stopping at them.

    Returns
    -------
    (Scenario, dict)
        the scenario to plan; ``{"level", "vehicle", "controller", "margins" (m),
        "source" (per margin: scenario, envelope, start or none), "timing_margins" (m),
        "allowance" (m)}``.
    """
    from swarmpath import metrics
    from swarmpath.scenario.io import with_safety
    from swarmpath.scenario.model import MARGIN_CHOICES
    from swarmpath.simulation.disturbance import LEVELS

    if level not in LEVELS:
        raise SwarmpathError(f"level must be one of {', '.join(LEVELS)} (got {level!r})", key="level")
    if margins not in MARGIN_CHOICES:
        raise SwarmpathError(f"margins must be one of {', '.join(MARGIN_CHOICES)} (got {margins!r})", key="margins")
    missing = [key for key in SAFETY_KEYS if key not in scenario.safety.given]
    source = {key: "scenario" for key in SAFETY_KEYS if key not in missing}
    chosen, allowance = {}, 0.0
    if missing and margins == "auto":
        allowance = ALLOWANCE
        wanted = margins_for(scenario, level=level, vehicle=vehicle, controller=controller, allowance=allowance)
        start = dict(zip(SAFETY_KEYS, metrics.slacks_at(scenario, scenario.team.start[None])[0]))
        for key in missing:
            room = np.floor(max(float(start[key]) - 1e-5, 0.0) * 1e4) / 1e4  # what the start keeps, to 0.1 mm
            chosen[key], source[key] = (wanted[key], "envelope") if wanted[key] <= room else (room, "start")
    elif missing:
        chosen, source = {key: 0.0 for key in missing}, source | {key: "none" for key in missing}
    solved = with_safety(scenario, chosen)
    kept = solved.safety.margins
    timing = {key: max(0.0, kept[key] - allowance) if source[key] in ("envelope", "start") else kept[key]
              for key in SAFETY_KEYS}
    return solved, {"level": level, "vehicle": vehicle, "controller": controller, "margins": kept,
                    "source": {key: source[key] for key in SAFETY_KEYS}, "timing_margins": timing,
                    "allowance": allowance}


def timing_margins(margins: Mapping, allowance: float = ALLOWANCE) -> dict:
    """The margins the timing keeps: each less the allowance, at least 0, m."""
    return {k: round(max(0.0, float(v) - allowance), 9) for k, v in margins.items()}
