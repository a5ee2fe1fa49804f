"""The mission loop: fly the plan, watch for events and drift, re-plan, splice, go on.

:class:`MissionRun` is one mission as a state machine that a flight engine drives chunk by
chunk (:func:`fly_missions` flies many at once, one engine for all their MAVs): between chunks it takes the events that have happened (the team learns of an event at
its time, never before), watches every flying MAV's distance from its reference, and
re-plans (:mod:`swarmpath.missions.replan`).

A re-plan is committed at ``t_c = t + latency estimate + allowance``: the new plan starts
from the reference's own state at ``t_c`` (a moving start), so the reference keeps its
position, velocity and acceleration across the switch, and the team flies the old plan until
then (it is safe until then: the old plan keeps everything known before the trigger, and an
obstacle counts only from ``t + warning``). A re-plan whose first stage (the keep test and the
brake) takes longer than its commit instant allows is committed again later, from the state
then. The plan from the brake's stop is computed while the team brakes; where it takes
longer, the team hovers at the stop until it is ready (the latency, measured in this warm
process, is mission time: the simulation waits while the re-plan runs). With
``latency=L`` every re-plan takes L s of mission time instead, for reproducible runs.

The team drifting beyond its margins makes it brake and hold: when the flown configuration's
least slack of a rule (``clearance``, ``separation_slack``, ``range_slack`` as written,
:func:`swarmpath.metrics.slacks_at`) falls below ``drift`` times that rule's margin. It goes
on from where it stopped once every slack is back above ``settle`` times its margin and every
MAV within a third of the least margin of its reference, for a second.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.missions.events import Event
from swarmpath.missions.reference import Reference, Segment
from swarmpath.missions.replan import (CONFIRM_AFTER, KEEP_HORIZON, REUSE_AHEAD, REUSE_BEHIND, REUSE_SHIFTS, Policy,
                                       Replanner, ideal_value)
from swarmpath.missions.world import Timeline
from swarmpath.plans import Plan
from swarmpath.scenario.model import Safety, Scenario
from swarmpath.simulation.disturbance import DEFAULT_LEVEL
from swarmpath.simulation.envelope import ALLOWANCE
from swarmpath.timing.pieces import Piece, pieces_to_path

#: A re-plan that found no certified brake is tried again this much later, s, up to MAX_RETRIES
#: times (the old plan flies on meanwhile: a brake from a state a little further on may pass).
RETRY_S = 0.3
MAX_RETRIES = 10
#: A mission's report says how far it has flown every this many seconds of mission time.
REPORT_S = 5.0


@dataclass(frozen=True)
class MissionOptions:
    """How a mission flies and re-plans.

    level: the disturbance level drawn for the flight (``calm``, ``light``, ``moderate``,
    ``strong``); margins: planning margins (default: chosen per scenario as the plain run
    chooses them, :func:`mission_margins`); allowance, profile, planner: the plans' (:class:`~swarmpath.missions.replan.Policy`);
    vehicle, controller, engine: the simulator's; dt s, the control step; chunk s, the time
    between decisions; commit_allowance s, added to the latency estimate at a commit;
    latency s, a fixed mission time per re-plan instead of the measured one (None);
    drift and settle, shares of each rule's margin (see the module docstring); t_extra s,
    the hover flown after the last plan's end; max_time s, when to give up (default three
    times the first plan's duration plus a minute).
    """

    level: str = DEFAULT_LEVEL
    margins: Safety | None = None
    allowance: float = ALLOWANCE
    profile: str = "snap"
    planner: str = "auto"
    vehicle: str = "crazyflie"
    controller: str = "integral"
    engine: str = "auto"
    dt: float = 0.01
    chunk: float = 0.1
    commit_allowance: float = 0.1
    latency: float | None = None
    clock: str = "wall"
    drift: float = 0.25
    settle: float = 0.5
    t_extra: float = 2.0
    max_time: float | None = None

    def __post_init__(self):
        from swarmpath.simulation.disturbance import LEVELS

        if self.level not in LEVELS:
            raise SwarmpathError(f"level must be one of {', '.join(LEVELS)} (got {self.level!r})", key="level")
        if not 0 < self.chunk <= 1:
            raise SwarmpathError(f"chunk must be in (0, 1] s (got {self.chunk:g})", key="chunk")
        if self.latency is not None and self.latency < 0:
            raise SwarmpathError(f"latency must be >= 0 s (got {self.latency:g})", key="latency")
        if self.clock not in ("wall", "cpu"):
            raise SwarmpathError(f"clock must be wall or cpu (got {self.clock!r})", key="clock")

    @property
    def safety(self) -> Safety:
        """The planning margins (once chosen for a scenario: :func:`mission_margins`)."""
        if self.margins is None:
            raise SwarmpathError("a mission's margins are chosen for its scenario first (mission_margins)",
                                 key="margins")
        return self.margins

    @property
    def policy(self) -> Policy:
        return Policy(margins=self.safety, allowance=self.allowance, profile=self.profile, planner=self.planner)


def mission_margins(scenario: Scenario, options: MissionOptions) -> tuple[MissionOptions, dict]:
    """The options with the planning margins chosen for ``scenario``, and the choice.

    Margins the options give are kept (source ``options``); otherwise each is chosen as the
    plain run chooses it (:func:`swarmpath.simulation.envelope.flight_margins`): the
    scenario's own where it gives one, else the tracking envelope's for the options' level,
    vehicle and controller, at most the start configuration's slack of that rule. The
    choice: ``{"margins" (m), "source" (per margin: options, scenario, envelope, start),
    "level", "vehicle", "controller"}``."""
    from swarmpath.scenario.model import SAFETY_KEYS
    from swarmpath.simulation.envelope import flight_margins

    choice = {"level": options.level, "vehicle": options.vehicle, "controller": options.controller}
    if options.margins is not None:
        return options, {"margins": options.margins.margins, "source": {k: "options" for k in SAFETY_KEYS}, **choice}
    _, flight = flight_margins(scenario, level=options.level, vehicle=options.vehicle, controller=options.controller)
    chosen = Safety(**flight["margins"])
    return replace(options, margins=chosen), {"margins": chosen.margins, "source": flight["source"], **choice}


@dataclass(frozen=True)
class Replan:
    """One re-plan: its trigger and what it did.

    trigger: the event's kind, ``drift``, ``settled``, ``confirm`` (the rest of a plan kept
    after a loss, judged beyond the first stretch) or ``retry`` (a re-plan that found no
    certified brake, tried again from a later state); t s, when the team learnt of it;
    event: its index in the events (None for drift); outcome: ``kept`` (the plan kept),
    ``replanned``, ``held`` (the team brakes and holds: drift, or no plan found),
    ``failed`` (not even a brake was certified: the old plan flies on); strategy: keep,
    reuse, detour, full, hold or reconnect; commit s, when the new plan takes over; start s,
    when its path starts after the brake (and the hover); reaction s, the wall time of the
    keep test and the brake; latency s, of the whole re-plan (reaction and the path's plan);
    missed, commits missed and made again; plan, the index of the plan it produced (None);
    detail, one line; steps, the path's plan's seconds per step (path, shortcut, end, timing);
    wall and cpu s, the whole re-plan's wall time and its thread's CPU time (``reaction`` and
    ``latency`` are in mission time: one of these by the ``clock`` option, or the fixed one).
    """

    trigger: str
    t: float
    event: int | None
    outcome: str
    strategy: str
    commit: float | None
    start: float | None
    reaction: float
    latency: float
    missed: int
    plan: int | None
    detail: str
    steps: dict | None = None
    cpu: float = 0.0
    wall: float = 0.0

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class MissionRun:
    """One mission as a state machine (module docstring): the engine flies it with
    :meth:`flat` and :meth:`wind`, reports with :meth:`observe`, and lets it :meth:`decide`.
    ``report(text)``, if given, hears one line per event, per re-plan and per 5 s flown."""

    def __init__(self, scenario: Scenario, events: Sequence[Event] = (), *, options: MissionOptions = MissionOptions(),
                 seed: int = 0, initial: Plan | None = None, report=None):
        from swarmpath.simulation.disturbance import Disturbance

        options, self.margins = mission_margins(scenario, options)
        self.scenario, self.options, self.seed = scenario, options, seed
        self.report = report or (lambda text: None)
        self.events = tuple(sorted(events, key=lambda e: e.t))
        self.timeline = Timeline(scenario, self.events)
        self.replanner = Replanner(self.timeline, options.policy, seed=seed)
        self.initial = initial if initial is not None else initial_plan(scenario, options, seed=seed)
        self.report(f"plan before take-off: {float(self.initial.times[-1]):.1f} s, "
                    f"{len(self.initial.waypoints)} configurations")
        n = scenario.n
        self.mavs = tuple(range(n))
        self.reference = Reference(n, scenario.motion.altitude)
        times = np.asarray(self.initial.times)
        self.reference.splice(Segment(0.0, self.mavs, _path(self.initial), plan=0,
                                      route=np.asarray(self.initial.waypoints), arrivals=times))
        self.plans: list[Plan] = [_with_mission_meta(self.initial, t0=0.0, mavs=self.mavs, trigger=None)]
        #: each plan's own scenario: its sub-team's start state, the world known at its commit,
        #: the margins its timing kept (``verify --with-margins`` judges what it was certified with)
        self.plan_scenarios: list[Scenario] = [replace(scenario, safety=options.policy.timing_margins())]
        self.replans: list[Replan] = []
        self.pending = list(range(len(self.events)))
        self.retries: dict = {}
        self.confirms: list[tuple[float, int, str]] = []  # (when, event, trigger): keep tests to finish, retries
        self.splits: list[dict] = []
        self.joining = False  # a split team flying to join again (the drift watch leaves rule 4 to it)
        rng = np.random.default_rng(seed)
        self.disturbance = Disturbance.draw_level(np.random.default_rng([seed, 1]), options.level)
        x0 = self.reference.flat(np.zeros(1))["x"][0]
        self.start = x0.copy()
        self.start[:, :2] += self.disturbance.start_offsets(n, rng)
        self.mass_factor = self.disturbance.mass_factors(n, rng)
        self.gust_phase = self.disturbance.gust_phases(n, rng)
        self.max_time = options.max_time or 3 * self.reference.end + 60.0
        self.holding: dict | None = None
        self._judge = None  # (key, scenario): the flying team's world now, for the drift watch
        #: the reference is certified in the world known so far (false after a re-plan found
        #: no certified brake and the old plan flew on): keep tests then judge everything
        self.certified = True
        #: m^2 the reference's end fell short of the ideal coverage value when it was planned
        #: (its planner's best; 0 for a hold: a hold is never kept as the goal)
        self.short = _shortfall(scenario, np.asarray(self.initial.waypoints[-1]))
        self.estimate = 0.05  # s, the first stage's latency expected at the next commit
        self._started = _now()
        self._t: list[np.ndarray] = [np.zeros(1)]
        self._X: list[np.ndarray] = [self.start[None]]
        self._V: list[np.ndarray] = [np.zeros((1, n, 3))]
        self._R: list[np.ndarray] = [x0[None]]
        self.t = 0.0
        self.finished_at: float | None = None
        self.out_of_control = np.full(n, np.inf)  # when a MAV left RotorPy's safe envelope
        self.wall = {"plan": 0.0, "replan": 0.0}

    # ------------------------------------------------------------------ what the engine asks

    @property
    def n(self) -> int:
        return self.scenario.n

    @property
    def done(self) -> bool:
        return self.finished_at is not None

    def next_event_time(self) -> float:
        """When the next event not yet handled happens, s (inf: none)."""
        return self.events[self.pending[0]].t if self.pending else math.inf

    def flat(self, t: np.ndarray) -> dict:
        return self.reference.flat(t)

    def wind(self, t: np.ndarray) -> np.ndarray:
        """The wind (m, n, 3) m/s over each step starting at times t: the level's and the events'."""
        from swarmpath.simulation.rotorpy_adapter import wind_series

        out = wind_series(self.disturbance, t, self.gust_phase)
        out[..., :2] += self.timeline.extra_wind(t)[:, None, :]
        return out

    def observe(self, t: np.ndarray, X: np.ndarray, V: np.ndarray, planned: np.ndarray) -> None:
        """The flown positions X and velocities V (m, n, 3) at times t, and the reference there."""
        self._t.append(t)
        self._X.append(X)
        self._V.append(V)
        self._R.append(planned)
        if int(t[-1] / REPORT_S) > int(self.t / REPORT_S):
            self.report(f"t={t[-1]:.1f} s flown, {len(self.flying(float(t[-1])))} MAVs flying, "
                        f"the plan ends at {self.reference.end:.1f} s")
        self.t = float(t[-1])

    # ------------------------------------------------------------------ decisions

    def flying(self, t: float) -> tuple[int, ...]:
        return self.timeline.flying(t)

    def decide(self, t: float) -> None:
        """Take what has happened by t: events, drift, a hold that has settled; then whether
        the mission is over."""
        while self.pending and self.events[self.pending[0]].t <= t + 1e-9:
            k = self.pending.pop(0)
            self._event(k, t)
        for due in [c for c in self.confirms if c[0] <= t + 1e-9]:
            self.confirms.remove(due)
            self._replan(due[2], t, due[1])
        share, rule = self._slack(t)
        if self.holding is None and share < self.options.drift:
            self._hold(t, f"the flown team kept {100 * share:.0f} % of its {rule} margin")
        elif self.holding is not None:
            self._settle(t, share)
        end = self.reference.end
        if self.holding is None and not self.pending and not self.confirms and t >= end + self.options.t_extra:
            self.finished_at = t
        elif t >= self.max_time:
            self.finished_at = t

    def _event(self, k: int, t: float) -> None:
        e = self.events[k]
        self.report(f"t={t:.2f} s event: {e.describe()}")
        if e.kind == "lose":
            where = self._X[-1][-1, e.mav]
            self.reference.land(e.mav, t, where)
            mavs = self.flying(t)
            p, _, _ = self.reference.state(t, mavs)
            from swarmpath.geometry.feasibility import FeasibilityChecker

            checker = FeasibilityChecker(self.timeline.scenario_at(t, known=False, mavs=mavs))
            if not checker.localization_valid(p[None], p[None])[0]:
                self.splits.append({"event": k, "t": t, "mav": e.mav, "instant": True})
                self.joining = True
                self._replan("split", t, k)
                return
        self._replan(e.kind, t, k)

    def _least_margin(self) -> float:
        m = self.options.safety
        return max(min(m.obstacle_margin, m.separation_margin, m.range_margin), 0.01)

    def _slack(self, t: float) -> tuple[float, str]:
        """The least share of its margin that a rule keeps in the flown configuration of the
        MAVs flying (rules as written, the obstacles solid now), and that rule's name."""
        from swarmpath import metrics

        mavs = tuple(self.flying(t))
        if len(mavs) < 1:
            return np.inf, "none"
        key = (mavs, len(self.timeline.obstacles(t)))
        if self._judge is None or self._judge[0] != key:
            self._judge = (key, self.timeline.scenario_at(t, known=False, mavs=mavs))
        slacks = metrics.slacks_at(self._judge[1], self._X[-1][-1:, list(mavs), :2])[0]
        m = self.options.safety
        shares = [s / g if g > 0 else np.inf for s, g in zip(slacks, (m.obstacle_margin, m.separation_margin,
                                                                       m.range_margin))]
        if self.joining:  # a split team flies to join again: rule 4 is what it is mending, not a drift
            self.joining = slacks[2] < 0
            shares[2] = np.inf if self.joining else shares[2]
        k = int(np.argmin(shares))
        return float(shares[k]), metrics.SLACK_NAMES[k]

    def _deviation(self) -> float:
        mavs = list(self.flying(self.t))
        if not mavs:
            return 0.0
        d = self._X[-1][-1, mavs, :2] - self._R[-1][-1, mavs, :2]
        return float(np.linalg.norm(d, axis=-1).max())

    def _clock(self, started: tuple[float, float]) -> float:
        """Mission time a stage took since ``started`` (:func:`_now`): measured by the ``clock``
        option, or the fixed ``latency``."""
        if self.options.latency is not None:
            return self.options.latency
        wall, cpu = _now()
        return wall - started[0] if self.options.clock == "wall" else cpu - started[1]

    def _quantised(self, t: float) -> float:
        dt = self.options.dt
        return math.ceil(t / dt - 1e-9) * dt

    def _replan(self, trigger: str, t: float, event: int | None) -> None:
        started = self._started = _now()
        mavs = self.flying(t)
        allowance = self.options.commit_allowance
        t_c = self._quantised(t + self.estimate + allowance)
        change = self.events[event] if event is not None else None
        # After a loss the next stretch is judged first, the rest confirmed soon after: the
        # team reacts in the time a few seconds of plan take to judge, whatever its length.
        until = t_c + KEEP_HORIZON if trigger == "lose" else None
        why = "the team is split" if trigger == "split" else \
            self.replanner.keep(self.reference, t_c, mavs, t, change=change, certified=self.certified, until=until,
                                short=self.short)
        if why is None:
            reaction = self._clock(started)
            partial = until is not None and until < self.reference.end
            self._record(trigger, t, event, "kept", "keep", t_c, None, reaction, reaction, 0, None,
                         f"the plan keeps the rules until t={until:.2f} s; the rest is judged next" if partial
                         else "the rest of the plan still keeps the rules and the goal")
            if partial:
                self.confirms.append((t + reaction + CONFIRM_AFTER, event, "confirm"))
            return
        if trigger in ("confirm", "retry"):
            trigger = self.events[event].kind if event is not None else "drift"
        missed = 0
        while True:
            try:
                brake, q = self.replanner.brake(self.reference, t_c, mavs, t, relaxed=trigger == "split")
            except SwarmpathError as exc:
                # the rest, whose plan breaks rule 4, cannot brake keeping it: a split in all but the
                # instant (a plan kept but for its end's coverage flies on and is re-planned later)
                if trigger == "lose" and "coverage value" not in why:
                    self.splits.append({"event": event, "t": t, "mav": self.events[event].mav, "instant": False})
                    self.joining = True
                    trigger, why = "split", f"the rest cannot stay joined ({exc})"
                    continue
                self.certified = False
                self._record(trigger, t, event, "failed", "brake", None, None, self._clock(started), 0.0, missed, None,
                             str(exc))
                if trigger != "split" and self.retries.get(event, 0) < MAX_RETRIES:  # from a later state
                    self.retries[event] = self.retries.get(event, 0) + 1
                    self.confirms.append((t + RETRY_S, event, "retry"))
                return
            reaction = self._clock(started)
            if t + reaction <= t_c or missed >= 3:
                break
            missed += 1
            t_c = self._quantised(t + reaction + allowance)
        self.estimate = max(0.5 * self.estimate, reaction)
        t_q = t_c + _duration(brake)
        route = self._routes_ahead(t_c, t_q, mavs)
        kind = "split" if trigger == "split" else ("drift" if trigger == "settled" else trigger)
        try:
            if trigger == "split":
                repair = self.replanner.reconnect(q, t_q, mavs, t)
            else:
                repair = self.replanner.from_rest(q, t_q, mavs, kind, t, route)
        except SwarmpathError as exc:
            index = self._splice(t_c, mavs, q, brake, None, trigger, "hold")
            self._record(trigger, t, event, "held", "hold", t_c, None, reaction, self._clock(started), missed, index,
                         f"{why or trigger}; no path from the stop: {exc}")
            return
        latency = self._clock(started)
        t_start = max(t_q, self._quantised(t + latency + allowance))
        index = self._splice(t_c, mavs, q, brake, repair, trigger, repair.strategy, t_start=t_start)
        self.holding = None
        self.certified = True
        self._record(trigger, t, event, "replanned", repair.strategy, t_c, t_start, reaction, latency, missed, index,
                     "; ".join(x for x in (why or trigger, repair.short) if x), repair.steps)

    def _routes_ahead(self, t_c: float, t_q: float, mavs) -> list[np.ndarray] | None:
        """Ways back onto the plan the brake at t_c leaves (stopping at t_q), for the ``reuse``
        strategy: its waypoints from the last one passed or the next few, or from a point of its
        reference (a configuration of a certified plan) some way behind or ahead of the stop,
        then its waypoints after that point. None where the plan has no route (a hold)."""
        seg = self.reference.segment_at(t_c)
        if seg.route is None:
            return None
        cols = [seg.mavs.index(i) for i in mavs]
        ahead = np.flatnonzero(seg.arrivals > t_q + 1e-9)
        if not ahead.size:
            return None
        nxt = int(ahead[0])  # the route from the next waypoint first (the detour's)
        starts = [nxt] + [k for k in range(max(nxt - REUSE_BEHIND, 0), min(nxt + REUSE_AHEAD, len(seg.route))) if k != nxt]
        out = [seg.route[k:][:, cols] for k in starts]
        for tau in t_q + np.array(REUSE_SHIFTS):
            if t_c <= tau < seg.end:
                rest = np.flatnonzero(seg.arrivals > tau + 1e-6)
                if rest.size:
                    p = self.reference.state(tau, mavs)[0]
                    out.append(np.concatenate([p[None], seg.route[rest][:, cols]]))
        return out

    def _hold(self, t: float, why: str) -> None:
        started = self._started = _now()
        mavs = self.flying(t)
        t_c = self._quantised(t + self.estimate + self.options.commit_allowance)
        try:
            brake, q = self.replanner.brake(self.reference, t_c, mavs, t)
        except SwarmpathError as exc:
            self.certified = False
            self._record("drift", t, None, "failed", "brake", None, None, self._clock(started), 0.0, 0, None, str(exc))
            return
        reaction = self._clock(started)
        route = self._routes_ahead(t_c, t_c + _duration(brake), mavs)
        index = self._splice(t_c, mavs, q, brake, None, "drift", "hold")
        self.holding = {"since": t_c + _duration(brake), "q": q, "route": route, "calm": None}
        self._record("drift", t, None, "held", "hold", t_c, None, reaction, reaction, 0, index, why)

    def _settle(self, t: float, share: float) -> None:
        h = self.holding
        if t < h["since"] or share < self.options.settle or self._deviation() > self._least_margin() / 3:
            h["calm"] = None
            return
        h["calm"] = h["calm"] if h["calm"] is not None else t
        if t - h["calm"] < 1.0:
            return
        started = self._started = _now()
        mavs = self.flying(t)
        try:
            repair = self.replanner.from_rest(h["q"], t, mavs, "drift", t, h["route"])
        except SwarmpathError as exc:
            h["calm"] = None
            self._record("settled", t, None, "held", "hold", None, None, 0.0, self._clock(started), 0, None,
                         f"no path from the hold: {exc}")
            return
        latency = self._clock(started)
        t_start = self._quantised(t + latency + self.options.commit_allowance)
        index = self._splice(t_start, mavs, h["q"], (), repair, "settled", repair.strategy, t_start=t_start)
        self.holding = None
        self._record("settled", t, None, "replanned", repair.strategy, t_start, t_start, 0.0, latency, 0, index,
                     "; ".join(x for x in ("every MAV back near its reference", repair.short) if x), repair.steps)

    def _splice(self, t_c: float, mavs, q, brake, repair, trigger: str, strategy: str, *,
                t_start: float | None = None) -> int:
        """Fly from t_c: the brake (its pieces), a hover at q until t_start, then the repair's path (or hold)."""
        pieces = list(brake)
        t_q = t_c + _duration(brake)
        wait = 0.0 if t_start is None else max(0.0, t_start - t_q)
        if repair is None or wait > 1e-9:
            pieces.append(Piece(max(wait, self.options.dt) if repair is not None else self.options.dt,
                                np.asarray(q, dtype=float)[None]))
        waypoints = [self.reference.state(t_c, mavs)[0]] if brake else []
        waypoints.append(np.asarray(q, dtype=float))
        times = [0.0] if brake else []
        times.append(t_q - t_c)
        if repair is not None:
            rest = repair.plan
            offset = sum(p.duration for p in pieces)
            pieces += [Piece(float(T), np.asarray(C)) for T, C in rest.pieces]
            waypoints += list(np.asarray(rest.waypoints)[1:])
            times += list(offset + np.asarray(rest.times)[1:])
        path = pieces_to_path(pieces)
        W = np.stack(waypoints)
        times = np.asarray(times)
        p, v, a = self.reference.state(t_c, mavs)
        sub = self.timeline.scenario_at(t_c, known=True, start=p, velocity=v, acceleration=a, mavs=mavs)
        durations, coefs = path.pieces()
        plan = Plan(scenario=sub.name, waypoints=W, times=times if np.all(np.diff(times) > 0) else None,
                    pieces=tuple(zip(durations.tolist(), coefs)),
                    meta={"timing": {"profile": self.options.profile, "duration": path.duration}})
        index = len(self.plans)
        self.short = 0.0 if repair is None else _shortfall(sub, W[-1])
        self.plan_scenarios.append(replace(sub, safety=self.options.policy.timing_margins()))
        self.plans.append(_with_mission_meta(plan, t0=t_c, mavs=mavs, trigger=trigger, strategy=strategy,
                                             obstacles=sub.world.obstacles, goal_areas=sub.world.goal_areas))
        self.reference.splice(Segment(t_c, tuple(mavs), path, plan=index, route=W, arrivals=t_c + times))
        return index

    def _record(self, trigger, t, event, outcome, strategy, commit, start, reaction, latency, missed, plan, detail,
                steps=None):
        wall, cpu = _now()
        self.replans.append(Replan(trigger, float(t), event, outcome, strategy, commit, start, float(reaction),
                                   float(latency), missed, plan, detail, steps, cpu - self._started[1],
                                   wall - self._started[0]))
        self.wall["replan"] += latency
        switch = f", switch at t={commit:.2f} s" if commit is not None and outcome in ("replanned", "held") else ""
        self.report(f"t={t:.2f} s re-plan ({trigger}): {outcome}, {strategy}, {latency:.3f} s{switch}")

    # ------------------------------------------------------------------ the outcome

    def flight(self):
        """The flight so far as a :class:`~swarmpath.simulation.Flight` (all n MAVs)."""
        from swarmpath.simulation.flight import Flight

        t = np.concatenate(self._t)
        lost = np.full(self.n, np.inf)
        for e in self.events:
            if e.kind == "lose" and e.t <= self.t:
                lost[e.mav] = e.t
        meta = {"vehicle": self.options.vehicle, "controller": self.options.controller, "dt": self.options.dt,
                "altitude": self.scenario.motion.altitude, "disturbance": self.disturbance.to_dict(),
                "level": self.options.level, "seed": self.seed, "mass_factor": self.mass_factor.tolist(),
                "gust_phase": self.gust_phase.tolist(), "left_at": [None if not np.isfinite(x) else float(x) for x in lost]}
        return Flight(t=t, positions=np.concatenate(self._X), planned=np.concatenate(self._R),
                      velocities=np.concatenate(self._V), lost_at=self.out_of_control.copy(), meta=meta)

    def result(self, *, flight_wall_s: float = 0.0):
        from swarmpath.missions.verdict import MissionResult, judge_mission

        flight = self.flight()
        verdict = judge_mission(self, flight)
        return MissionResult(scenario=self.scenario, events=self.events, options=self.options, seed=self.seed,
                             plans=tuple(self.plans), plan_scenarios=tuple(self.plan_scenarios),
                             replans=tuple(self.replans), flight=flight, verdict=verdict,
                             undisturbed_duration=float(self.initial.times[-1]), margins=self.margins,
                             wall={**self.wall, "flight": flight_wall_s})


def initial_plan(scenario: Scenario, options: MissionOptions, *, seed: int = 0) -> Plan:
    """The plan before take-off: ``run`` (one route) with the mission's margins (and with line
    of sight, sight kept at the obstacle margin: :func:`~swarmpath.missions.replan.guarded`),
    timed with its profile keeping the margins less the allowance; certified."""
    from swarmpath.pipeline import planning_checker, run
    from swarmpath.timing.schedule import schedule

    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.missions.replan import guarded

    policy = mission_margins(scenario, options)[0].policy
    planned = replace(scenario, safety=policy.margins)
    checker = planning_checker(planned)
    if scenario.constraints.line_of_sight:  # sight kept at the obstacle margin too (replan.guarded)
        checker = FeasibilityChecker(guarded(scenario, policy.margins))
    result = run(planned, seed=seed, checker=checker, planner=policy.planner, routes=1)
    timing = FeasibilityChecker(guarded(scenario, policy.timing_margins()))
    plan, _, _ = schedule(Plan(scenario=scenario.name, waypoints=result.final.W,
                               meta={"safety": policy.margins.margins, "seed": seed}),
                          timing, profile=policy.profile, compare=())
    return plan


def fly_missions(runs: Sequence[MissionRun], *, engine: str | None = None, threads: int | None = None,
                 progress=None, judged: bool = True) -> list:
    """Fly missions together, chunk by chunk, in one engine for all their MAVs; their results.

    engine: ``auto`` (the compiled engine), ``compiled``, ``per-mav``, ``batched``, or
    ``reference`` (no simulation: every MAV flies its reference exactly)
    (default: the first run's option); progress: a callable of (done, total); judged: return
    the :class:`~swarmpath.missions.verdict.MissionResult` of each (else None, the runs alone).
    """
    from swarmpath.simulation import rotorpy_adapter as adapter

    runs = list(runs)
    first = runs[0].options
    dt = first.dt
    start = np.concatenate([r.start for r in runs])
    masses = np.concatenate([r.mass_factor for r in runs])
    chosen = engine or first.engine
    stepper = stepper_for(chosen, first, start, masses, threads=threads)
    cols = np.cumsum([0] + [r.n for r in runs])
    step = max(1, int(round(first.chunk / dt)))
    k = 0
    wall = np.zeros(len(runs))
    while not all(r.done for r in runs):
        ahead = [r.next_event_time() for r in runs if not r.done]
        k_next = k + step
        soonest = min(ahead)
        if math.isfinite(soonest):
            k_next = max(k + 1, min(k_next, int(math.ceil(soonest / dt - 1e-9))))
        t = np.arange(k, k_next + 1) * dt
        started = time.perf_counter()
        flats = [r.flat(t) if not r.done else _hold(r, t) for r in runs]
        flat = {key: np.concatenate([f[key] for f in flats], axis=1) for key in adapter.FLAT_KEYS}
        wind = None if chosen == "reference" else np.concatenate([r.wind(t[:-1]) for r in runs], axis=1)
        X, V = stepper.advance(t, flat, wind)
        wall += (time.perf_counter() - started) / len(runs)
        for j, r in enumerate(runs):
            if r.done:
                continue
            c = slice(cols[j], cols[j + 1])
            r.observe(t[1:], X[:, c], V[:, c], flat["x"][1:, c])
            r.out_of_control = stepper.lost_at[c].copy()
            r.decide(float(t[-1]))
        if progress is not None:
            progress(sum(r.done for r in runs), len(runs))
        k = k_next
    return [r.result(flight_wall_s=float(w)) if judged else None for r, w in zip(runs, wall)]


class PerfectTracking:
    """An engine that flies the reference exactly (``engine="reference"``): a dry run, for the
    re-plans alone (the event generator's forecasts, tests, latency benchmarks)."""

    def __init__(self, B: int):
        self.lost_at = np.full(B, np.inf)

    def advance(self, t, flat, wind):
        return flat["x"][1:].copy(), flat["x_dot"][1:].copy()


def _hold(run: MissionRun, t: np.ndarray) -> dict:
    """A finished mission's MAVs hold their last reference (still simulated, no longer recorded)."""
    last = run.flat(np.array([run.t]))
    return {k: np.repeat(v, t.size, axis=0) for k, v in last.items()}


def _shortfall(scenario: Scenario, end: np.ndarray) -> float:
    """How far ``end``'s coverage value falls short of the team's ideal in ``scenario``'s goals, m^2 (>= 0)."""
    from swarmpath import metrics

    return max(0.0, ideal_value(scenario) - metrics.coverage_value(scenario, end))


def _now() -> tuple[float, float]:
    """Wall time and this thread's CPU time, s."""
    return time.perf_counter(), time.thread_time()


def _duration(pieces) -> float:
    return float(sum(p.duration for p in pieces))


def _path(plan: Plan):
    return pieces_to_path([Piece(float(T), np.asarray(C, dtype=float)) for T, C in plan.pieces])


def _with_mission_meta(plan: Plan, **mission) -> Plan:
    meta = dict(plan.meta)
    meta["mission"] = {k: (list(v) if isinstance(v, tuple) and k == "mavs" else v) for k, v in mission.items()}
    return replace(plan, meta=meta)


def forecast(scenario: Scenario, options: MissionOptions, *, initial: Plan, seed: int = 0,
             latency: float = 0.3, dt: float = 0.1):
    """The event generator's ``trace`` (:func:`swarmpath.missions.generate.random_events`): a
    function of a list of event mappings that dry-runs the mission's own re-planning with them
    (every MAV flying its reference exactly, every re-plan taking ``latency`` s) and returns
    where the team will be, ``(t (m,) s, positions (m, n, 2) m)`` every ``dt`` s, or None when
    a re-plan cannot take the events (no brake, no path, a split)."""
    from swarmpath.missions.events import events_from_mapping

    dry = replace(options, latency=latency, engine="reference")

    def trace(events):
        run = MissionRun(scenario, events_from_mapping({"events": list(events)}, scenario), options=dry, seed=seed,
                         initial=initial)
        fly_missions([run], engine="reference", judged=False)
        if run.splits or any(r.outcome in ("failed", "held") for r in run.replans) or run.holding is not None:
            return None
        t = np.arange(int(np.ceil(run.reference.end / dt)) + 1) * dt
        return t, run.reference.flat(t)["x"][..., :2]

    return trace


def stepper_for(engine: str, options: MissionOptions, start: np.ndarray, masses: np.ndarray, *,
                threads: int | None = None):
    """The resumable engine that flies B MAV-flights from start (B, 3) m with true masses
    masses (B,) (over nominal): ``auto`` and ``compiled``, the compiled engine; ``per-mav``,
    ``batched`` (torch ``threads``), RotorPy's; ``reference``, :class:`PerfectTracking`."""
    from swarmpath.simulation import rotorpy_adapter as adapter

    if engine == "reference":
        return PerfectTracking(len(start))
    make = {"compiled": adapter.CompiledStepper, "per-mav": adapter.PerMAVStepper,
            "batched": adapter.BatchedStepper}[adapter.choose_engine(engine)]
    extra = {"threads": threads} if make is adapter.BatchedStepper else {}
    return make(options.vehicle, options.controller, start, masses, dt=options.dt, **extra)
