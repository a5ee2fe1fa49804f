"""A mission judged (FORMATS.md, Mission events): did the MAVs still flying keep rules 1 to 4 at
every instant, and end at rest with the ideal coverage value of the remaining team?

The flight is cut where the world changes (a MAV lost, an obstacle solid); in each part the
flown centres of the MAVs flying then are judged at every simulation sample by the checker
of that part's world, with the rules as written (the episodes, closest approach and
clearance of :func:`swarmpath.simulation.judge`). A loss that splits the team at its instant is named as the event's,
with how long rule 4 stayed broken until the team was joined again.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.missions.replan import ideal_value
from swarmpath.scenario.model import Safety
from swarmpath.simulation.flight import Flight
from swarmpath.simulation.verdict import FlightViolation, _clearance, _closest, _episodes

#: At the end the flying MAVs are at rest: slower than this, m/s, and this near their end, m.
REST_SPEED = 0.1
REST_DISTANCE = 0.15
#: s over which the speed at rest is averaged (the net displacement over the flight's last
#: REST_WINDOW s): a MAV holding its place in gusts sways at about REST_SPEED from sample to
#: sample while it stays put.
REST_WINDOW = 1.0


@dataclass(frozen=True)
class MissionVerdict:
    """success; reasons, one line each, why not; violations, episodes of broken rules by the
    flying MAVs (original MAV indices); coverage_value and ideal_value m^2, of the last plan's
    end in the goal areas in force at the end; at_rest; end_time s, when the last plan comes
    to rest (None if the mission did not get there); splits, losses that split the team
    (event, t, MAV, until: rule 4 joined again or None); min_separation m, min_clearance m,
    least over the flying MAVs and the flight (None without obstacles); best_reported, the end
    falls short of the ideal coverage value by no more than its plan reported as the planners'
    best (FORMATS.md: where the ideal is not reachable, the best value the run reports, flagged
    as such)."""

    success: bool
    reasons: tuple[str, ...]
    violations: tuple[FlightViolation, ...]
    coverage_value: float
    ideal_value: float
    at_rest: bool
    end_time: float | None
    splits: tuple[dict, ...]
    min_separation: float
    min_clearance: float | None
    best_reported: bool = False

    @property
    def rules_broken(self) -> bool:
        return any(v.rule != "control" for v in self.violations)

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["violations"] = [dict(asdict(v), text=str(v)) for v in self.violations[:100]]
        out["n_violations"] = len(self.violations)
        out["rules_broken"] = self.rules_broken
        return out


@dataclass(frozen=True)
class MissionResult:
    """What :func:`swarmpath.mission` (and :func:`~swarmpath.missions.loop.fly_missions`) return: the mission's scenario, events and options,
    every plan flown (the first, then each re-plan's: plan files of the sub-team's moving start,
    ``meta.mission`` saying when and for which MAVs) and each plan's scenario (that start, the
    world known at its commit, the margins its timing kept), the re-plans, the flight, the verdict,
    the undisturbed plan's duration s, wall times s and the margins' choice
    (:func:`~swarmpath.missions.loop.mission_margins`)."""

    scenario: Any
    events: tuple
    options: Any
    seed: int
    plans: tuple
    plan_scenarios: tuple
    replans: tuple
    flight: Flight
    verdict: MissionVerdict
    undisturbed_duration: float
    wall: dict
    margins: dict | None = None

    @property
    def success(self) -> bool:
        return self.verdict.success

    @property
    def extra_time(self) -> float | None:
        """Mission time beyond the undisturbed plan's, s."""
        end = self.verdict.end_time
        return None if end is None else end - self.undisturbed_duration

    def latencies(self) -> np.ndarray:
        """The wall time of every re-plan that had to plan (not kept), s."""
        return np.array([r.latency for r in self.replans])

    def to_dict(self) -> dict[str, Any]:
        """The content of ``mission.json``."""
        o = self.options
        return {
            "format": "swarmpath.missions/1",
            "scenario": self.scenario.name,
            "mavs": self.scenario.n,
            "seed": self.seed,
            "options": {k: _plain(v) for k, v in o.__dict__.items()},
            "margins": o.safety.margins,
            "margins_source": (self.margins or {}).get("source"),
            "events": [e.to_dict() for e in self.events],
            "replans": [r.to_dict() for r in self.replans],
            "plans": [{"file": f"plans/plan-{k:02d}.json", **dict(p.meta.get("mission", {}))}
                      for k, p in enumerate(self.plans)],
            "verdict": self.verdict.to_dict(),
            "undisturbed_duration": self.undisturbed_duration,
            "extra_time": self.extra_time,
            "flown": float(self.flight.t[-1]),
            "wall_time_s": self.wall,
        }


def judge_mission(run, flight: Flight) -> MissionVerdict:
    """Judge a :class:`~swarmpath.missions.loop.MissionRun`'s flight (module docstring)."""
    timeline = run.timeline
    t = flight.t
    end = float(t[-1])
    edges = [0.0] + timeline.changes(0.0, end) + [np.inf]
    violations: list[FlightViolation] = []
    least_sep, least_clear = np.inf, None
    for a, b in zip(edges[:-1], edges[1:]):
        rows = np.flatnonzero((t >= a - 1e-9) & (t < b - 1e-9))
        mavs = list(timeline.flying(a))
        if rows.size == 0 or not mavs:
            continue
        scenario = timeline.scenario_at(a, known=False, mavs=tuple(mavs))
        checker = FeasibilityChecker(scenario)
        part = Flight(t=t[rows], positions=flight.positions[rows][:, mavs], planned=flight.planned[rows][:, mavs],
                      velocities=flight.velocities[rows][:, mavs], lost_at=np.full(len(mavs), np.inf))
        if len(mavs) >= 2:
            # The flight judge's own episodes and measures (not its slacks and tracking
            # figures, which cost more than the rules at every sample of a campaign).
            P = np.ascontiguousarray(part.positions[..., :2])
            least_sep = min(least_sep, _closest(P)[0])
            clear = _clearance(checker, P, part.t)[0]
            if clear is not None:
                least_clear = clear if least_clear is None else min(least_clear, clear)
            violations += [replace(v, mavs=tuple(mavs[i] for i in v.mavs)) for v in _episodes(checker, P, part.t)]
        else:
            bad = np.flatnonzero(~checker.is_valid_configs(part.positions[..., :2]))
            if bad.size:
                v = checker.sample_violations(part.positions[bad[:1], :, :2])[0]
                violations.append(FlightViolation(v.rule, (mavs[0],), float(part.t[bad[0]]), float(part.t[bad[-1]]),
                                                  v.place, v.detail, int(bad.size)))
    for i in np.flatnonzero(np.isfinite(flight.lost_at)):
        if timeline.lost_at(int(i)) > flight.lost_at[i]:
            k = int(np.searchsorted(t, flight.lost_at[i]))
            x, y = flight.positions[min(k, len(t) - 1), i, :2]
            violations.append(FlightViolation("control", (int(i),), float(flight.lost_at[i]), end, (float(x), float(y)),
                                              "left RotorPy's safe envelope", len(t) - k))
    violations.sort(key=lambda v: (v.time, v.rule, v.mavs))

    reasons = []
    splits = []
    for s in run.splits:
        since, until = _broken(timeline, flight, s["t"])
        splits.append({**s, "since": since, "until": until})
        how = "without rule 4" if s.get("instant") else "unable to keep rule 4 (no brake kept it)"
        if since is None:
            span = "but the team kept it"
        else:
            span = f"broken from t={since:.2f} s " + (f"until t={until:.2f} s ({until - since:.2f} s), when the "
                                                      "team was joined again" if until is not None else "to the end")
        reasons.append(f"split by the event: the loss of MAV {s['mav']} at t={s['t']:.2f} s left the rest {how}; "
                       f"rule 4 {span}")
    broken = [v for v in violations if v.rule != "control" and not _of_split(v, splits)]
    if broken:
        reasons.append(f"{len(broken)} rule violations by the flying MAVs, first: {broken[0]}")
    if any(v.rule == "control" for v in violations):
        reasons.append("a MAV left RotorPy's safe envelope")

    mavs = list(timeline.flying(end))
    final = timeline.scenario_at(end, known=True, mavs=tuple(mavs))
    last = run.reference.end_configuration(mavs)
    value, ideal = metrics.coverage_value(final, last), ideal_value(final)
    # Short of the ideal by no more than the last plan reported as its planners' best (the
    # plan before take-off: the run's routes; a re-plan: both planners asked): the contract's
    # "best value the run reports", flagged. A hold reports no shortfall.
    below = value < ideal * (1 - 1e-6)
    best_reported = bool(below and value >= ideal * (1 - 1e-6) - run.short - 1e-9)
    if below and not best_reported:
        reasons.append(f"the last plan ends with coverage value {value:.3f} of the ideal {ideal:.3f} m^2")
    speed = _rest_speed(flight, mavs)
    off = np.linalg.norm(flight.positions[-1, mavs, :2] - last, axis=-1).max()
    at_rest = bool(speed < REST_SPEED and off < REST_DISTANCE)
    finished = run.holding is None and end >= run.reference.end
    if not finished:
        last_try = next((r for r in reversed(run.replans) if r.outcome in ("held", "failed")), None)
        why = f": {last_try.detail}" if last_try is not None else ""
        reasons.append(f"the team did not finish its mission by t={end:.1f} s{why}")
    elif not at_rest:
        reasons.append(f"the team is not at rest at its end (mean speed over the last {REST_WINDOW:g} s "
                       f"{speed:.2f} m/s, {off:.2f} m off)")
    failed = [r for r in run.replans if r.outcome == "failed"]
    if failed:
        reasons.append(f"{len(failed)} re-plans found no certified brake, first: {failed[0].detail}")
    return MissionVerdict(success=not reasons, reasons=tuple(reasons), violations=tuple(violations),
                          coverage_value=float(value), ideal_value=float(ideal), at_rest=at_rest,
                          end_time=float(run.reference.end) if finished else None, splits=tuple(splits),
                          min_separation=float(least_sep), min_clearance=least_clear, best_reported=best_reported)


def _rest_speed(flight: Flight, mavs) -> float:
    """The flying MAVs' largest mean horizontal speed over the flight's last
    :data:`REST_WINDOW` s (net displacement over the time), m/s."""
    k = int(np.searchsorted(flight.t, flight.t[-1] - REST_WINDOW, side="right")) - 1
    k = max(0, min(k, flight.t.size - 2))
    moved = flight.positions[-1, mavs, :2] - flight.positions[k, mavs, :2]
    return float(np.linalg.norm(moved, axis=-1).max() / (flight.t[-1] - flight.t[k]))


def _broken(timeline, flight: Flight, t0: float) -> tuple[float | None, float | None]:
    """When rule 4 (as written) first breaks for the MAVs flying after t0, and the first sample
    after that where it holds again (None where it never breaks, or never holds again)."""
    rows = np.flatnonzero(flight.t >= t0)
    mavs = list(timeline.flying(t0))
    checker = FeasibilityChecker(timeline.scenario_at(t0, known=False, mavs=tuple(mavs)))
    P = flight.positions[rows][:, mavs, :2]
    ok = checker.localization_valid(P, P)
    if ok.all():
        return None, None
    k = int(np.argmin(ok))
    again = np.flatnonzero(ok[k:])
    return float(flight.t[rows[k]]), (float(flight.t[rows[k + again[0]]]) if again.size else None)


def _of_split(v: FlightViolation, splits) -> bool:
    """A rule-4 episode that a split caused (it starts at the split and ends by the join)."""
    return v.rule == "localization" and any(
        s["since"] is not None and s["since"] - 1e-9 <= v.time and (s["until"] is None or v.until <= s["until"] + 1e-9)
        for s in splits)


def _plain(value: Any) -> Any:
    """An option as JSON values: a dataclass as its fields, safety margins as their metres."""
    if isinstance(value, Safety):
        return value.margins
    if hasattr(value, "__dataclass_fields__"):
        return {f: _plain(getattr(value, f)) for f in value.__dataclass_fields__}
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    return value
