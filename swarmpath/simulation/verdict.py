"""A flown mission judged by the feasibility checker, at every simulation sample.

The checker alone decides feasibility (rules 1 to 4 of docs/formats.md, with the plan's own
``min_separation`` and ``max_range``); the figures beside it (closest approach, share
of time localized, obstacle clearance, tracking errors) are measurements for the
reader and for the reliability statistics, not a second opinion. The rules are planar:
the flown centres are projected onto the plane, altitude errors are reported apart.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.primitives import pair_indices
from swarmpath.simulation.flight import Flight

#: At most this many violation records go into :meth:`FlightReport.to_dict`.
MAX_RECORDS = 100


@dataclass(frozen=True)
class FlightViolation:
    """One episode of a broken rule: consecutive samples with the same rule and MAVs.

    rule, 'bounds' | 'obstacles' | 'separation' | 'localization' (the checker's), or
    'control' (a MAV left RotorPy's safe envelope); mavs, the MAVs involved; time and
    until, first and last sample of the episode, s; place (x, y) m and detail, the
    checker's at the first sample; samples, how many samples the episode spans.
    """

    rule: str
    mavs: tuple[int, ...]
    time: float
    until: float
    place: tuple[float, float]
    detail: str
    samples: int

    def __str__(self) -> str:
        who = f"MAV {self.mavs[0]}" if len(self.mavs) == 1 else "MAVs " + ", ".join(map(str, self.mavs))
        x, y = self.place
        span = f"t={self.time:.2f} s" if self.until == self.time else f"t={self.time:.2f}-{self.until:.2f} s"
        return f"{self.rule}: {who} at {span} near ({x:.2f}, {y:.2f}): {self.detail}"


@dataclass(frozen=True)
class FlightReport:
    """Outcome of one flight.

    feasible, no rule broken at any sample and no MAV lost; violations, the episodes;
    min_separation m, at min_separation_time s between min_separation_pair (the flown
    closest approach; planned_min_separation, the timed plan's at the same samples);
    localized_share, fraction of samples where rule 4 held; min_clearance m, least
    distance from a flown centre to the obstacle union (negative: depth inside), at
    min_clearance_time by min_clearance_mav, None without obstacles; max_tracking_error
    and rms_tracking_error (n,) m, horizontal |flown - planned| per MAV;
    max_altitude_error m; lost, MAVs that left RotorPy's safe envelope; duration s and
    samples, the simulated span; slacks and planned_slacks, the least ``clearance``,
    ``separation_slack`` and ``range_slack`` over the samples flown and planned
    (:func:`swarmpath.metrics.slacks_at`, signed: negative where a rule broke), m.
    """

    feasible: bool
    violations: tuple[FlightViolation, ...]
    min_separation: float
    min_separation_time: float
    min_separation_pair: tuple[int, int]
    planned_min_separation: float
    localized_share: float
    min_clearance: float | None
    min_clearance_time: float | None
    min_clearance_mav: int | None
    max_tracking_error: tuple[float, ...]
    rms_tracking_error: tuple[float, ...]
    max_altitude_error: float
    lost: tuple[int, ...]
    duration: float
    samples: int
    slacks: dict
    planned_slacks: dict

    def to_dict(self) -> dict:
        """Plain JSON-able values; at most MAX_RECORDS violations, all counted in n_violations."""
        out = asdict(self)
        out["violations"] = [dict(asdict(v), text=str(v)) for v in self.violations[:MAX_RECORDS]]
        out["n_violations"] = len(self.violations)
        out["violated_rules"] = sorted({v.rule for v in self.violations})
        out["min_separation_pair"] = list(self.min_separation_pair)
        out["max_tracking_error"] = list(self.max_tracking_error)
        out["rms_tracking_error"] = list(self.rms_tracking_error)
        out["worst_tracking_error"] = max(self.max_tracking_error)
        out["lost"] = list(self.lost)
        return out


@dataclass(frozen=True)
class Reference:
    """A timed plan at the samples of its flights, measured once for all of them.

    planned (m, n, 3) m, the plan's centres; min_separation m, their closest approach;
    slacks, their least ``clearance``, ``separation_slack`` and ``range_slack``
    (:func:`swarmpath.metrics.least_slacks`); distances (m, n) m, each centre's signed
    distance to the obstacle union (None without obstacles), which bounds a flown centre's
    from both sides by its tracking error.
    """

    planned: np.ndarray
    min_separation: float
    slacks: dict
    distances: np.ndarray | None


def reference(planned: np.ndarray, checker, scenario=None) -> Reference:
    """The :class:`Reference` of a timed plan sampled at a flight's times, planned (m, n, 3) m."""
    scenario = scenario or checker.scenario
    Q = np.ascontiguousarray(planned[..., :2])
    distances = None
    if checker.union is not None:
        distances = metrics.signed_distance(checker.union, Q.reshape(-1, 2)).reshape(Q.shape[:2])
    least = metrics.least_slacks(scenario, Q, checker=checker,
                                 least_distance=None if distances is None else float(distances.min()))
    return Reference(planned=planned, min_separation=_closest(Q)[0], slacks=_slack_dict(least), distances=distances)


def judge(flight: Flight, checker, scenario=None, *, against: Reference | None = None) -> FlightReport:
    """Judge a flight with the feasibility checker at every simulation sample.

    Parameters
    ----------
    flight : the flown mission (positions (m, n, 3), m)
    checker : FeasibilityChecker of the plan's scenario (its min_separation, max_range)
    scenario : defaults to ``checker.scenario``
    against : the :class:`Reference` of ``flight.planned`` (:func:`reference`), when many
        flights of one plan are judged; made here when None

    Returns
    -------
    FlightReport
    """
    scenario = scenario or checker.scenario
    ref = against if against is not None else reference(flight.planned, checker, scenario)
    t = flight.t
    P = np.ascontiguousarray(flight.positions[..., :2])
    valid = _chunked(checker.is_valid_configs, P)  # fast yes/no first, records only where needed
    violations = _episodes(checker, P, t, valid) + _lost(flight)
    violations.sort(key=lambda v: (v.time, v.rule, v.mavs))

    d_min, k_min, p_min = _closest(P)
    I, J = pair_indices(flight.n)
    localized = valid.copy()  # a sample that keeps every rule keeps rule 4: ask only of the others
    if not valid.all():
        localized[~valid] = _chunked(lambda Q: checker.localization_valid(Q, Q), P[~valid])
    err = flight.tracking_error
    clearance, c_time, c_mav = _clearance(checker, P, t, ref.distances, err)
    return FlightReport(
        feasible=not violations,
        violations=tuple(violations),
        min_separation=d_min,
        min_separation_time=float(t[k_min]),
        min_separation_pair=(int(I[p_min]), int(J[p_min])),
        planned_min_separation=ref.min_separation,
        localized_share=float(localized.mean()),
        min_clearance=clearance,
        min_clearance_time=c_time,
        min_clearance_mav=c_mav,
        max_tracking_error=tuple(float(e) for e in err.max(axis=0)),
        rms_tracking_error=tuple(float(e) for e in np.sqrt((err**2).mean(axis=0))),
        max_altitude_error=float(np.abs(flight.positions[..., 2] - flight.planned[..., 2]).max()),
        lost=tuple(int(i) for i in np.flatnonzero(np.isfinite(flight.lost_at))),
        duration=float(t[-1]),
        samples=int(t.shape[0]),
        slacks=_slack_dict(metrics.least_slacks(scenario, P, checker=checker, least_distance=clearance)),
        planned_slacks=dict(ref.slacks),
    )


def _slack_dict(least: np.ndarray) -> dict:
    return {name: float(v) for name, v in zip(metrics.SLACK_NAMES, least)}


def _episodes(checker, P: np.ndarray, t: np.ndarray, valid: np.ndarray | None = None) -> list[FlightViolation]:
    """The checker's sample violations, merged over consecutive samples (``valid``, its verdicts (m,) when known)."""
    if valid is None:
        valid = _chunked(checker.is_valid_configs, P)  # fast yes/no first, records only where needed
    bad = np.flatnonzero(~valid)
    if bad.size == 0:
        return []
    open_: dict[tuple, list] = {}  # (rule, mavs) -> [first k, last k, record]
    done: list[FlightViolation] = []
    for v in checker.sample_violations(P[bad]):
        k = int(bad[v.index])
        key = (v.rule, v.mavs)
        ep = open_.get(key)
        if ep is not None and ep[1] == k - 1:
            ep[1] = k
            ep[3] += 1
            continue
        if ep is not None:
            done.append(_record(key, ep, t))
        open_[key] = [k, k, v, 1]
    done += [_record(key, ep, t) for key, ep in open_.items()]
    return done


def _chunked(fn, P: np.ndarray, pairs_per_chunk: int = 2_000_000) -> np.ndarray:
    """fn over samples in chunks, so that all-pairs arrays stay small for big teams."""
    n = P.shape[1]
    size = max(1, pairs_per_chunk // max(1, n * (n - 1) // 2))
    return np.concatenate([fn(P[k:k + size]) for k in range(0, P.shape[0], size)])


def _record(key, ep, t) -> FlightViolation:
    first, last, v, count = ep
    return FlightViolation(key[0], key[1], float(t[first]), float(t[last]), v.place, v.detail, count)


def _lost(flight: Flight) -> list[FlightViolation]:
    out = []
    for i in np.flatnonzero(np.isfinite(flight.lost_at)):
        k = int(np.searchsorted(flight.t, flight.lost_at[i]))
        x, y = flight.positions[min(k, len(flight.t) - 1), i, :2]
        out.append(FlightViolation("control", (int(i),), float(flight.lost_at[i]), float(flight.t[-1]),
                                   (float(x), float(y)), "left RotorPy's safe envelope (over 100 m/s, "
                                   "20 m off its trajectory or a non-finite state)", len(flight.t) - k))
    return out


def _closest(P: np.ndarray, chunk: int = 512) -> tuple[float, int, int]:
    """Least pairwise distance over all samples: (distance m, sample, pair index)."""
    I, J = pair_indices(P.shape[1])
    best = (np.inf, 0, 0)
    for k0 in range(0, P.shape[0], chunk):
        D = P[k0:k0 + chunk, I] - P[k0:k0 + chunk, J]
        d2 = np.einsum("mpk,mpk->mp", D, D)
        k, p = np.unravel_index(np.argmin(d2), d2.shape)
        if d2[k, p] < best[0] ** 2 or not np.isfinite(best[0]):
            best = (float(np.sqrt(d2[k, p])), int(k0 + k), int(p))
    return best


def _clearance(checker, P: np.ndarray, t: np.ndarray, planned: np.ndarray | None = None, err: np.ndarray | None = None):
    """Least signed distance from any centre to the obstacle union (negative inside): (m, s, MAV).

    A signed distance to a set changes by at most the distance moved, so a flown centre's
    lies within its tracking error ``err`` (m, n) of the planned centre's (``planned``
    (m, n); None: every centre is measured); only centres whose lower bound is within
    reach of the least upper bound can hold the least, and only theirs are measured
    (exactly, with GEOS).
    """
    union = checker.union
    if union is None:
        return None, None, None
    flat = P.reshape(-1, 2)
    if planned is None:
        idx = np.arange(flat.shape[0])
    else:
        lower, upper = (planned - err).ravel(), (planned + err).ravel()
        idx = np.flatnonzero(lower <= upper.min() + 1e-9)  # 1e-9 m for the rounding of the bounds
    d = metrics.signed_distance(union, flat[idx])
    best = int(np.argmin(d))
    k, i = np.unravel_index(int(idx[best]), P.shape[:2])
    return float(d[best]), float(t[k]), int(i)
