"""Put a timing on a plan: fill ``times``, ``pieces`` and ``samples`` (docs/formats.md) and record it in ``meta``."""

from __future__ import annotations

import dataclasses

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.plans import MAX_SAMPLE_DT, Plan
from swarmpath.timing.parametrise import PROFILES, Piece, TimingResult, parametrise, pieces_to_path
from swarmpath.timing.trajectory import TimedPath

#: The profiles ``swarmpath run`` states its timing against (``snap``'s certification costs
#: as much as the timing itself: half of a 50-MAV run's timing stage when compared too).
RUN_COMPARED = ("stop", "blend")


def schedule(plan: Plan, checker, *, profile: str = "snap", dt: float = MAX_SAMPLE_DT,
             compare: tuple[str, ...] = PROFILES, sampled: bool = True) -> tuple[Plan, TimingResult, dict]:
    """Time ``plan`` with ``profile``; returns the new plan, the timing, and the durations of
    ``profile`` and the profiles in ``compare`` (every profile by default).

    The pieces are certified at every instant (``checker.is_valid_pieces``) and the
    samples checked before they are written. ``sampled=False``: pieces only, no samples (a
    mission splices the pieces of a re-plan; for 50 MAVs checking the samples cost eight
    times what certifying the pieces did). A profile whose result does not pass falls
    back to ``stop``, which stays on the certified segments (``meta.timing.fallback``).

    Raises
    ------
    SwarmpathError
        for a bad ``dt``, or a waypoint path that is itself infeasible.
    """
    if not 0 < dt <= MAX_SAMPLE_DT:
        raise SwarmpathError(f"dt must be in (0, {MAX_SAMPLE_DT}] s (got {dt:g})", key="dt")
    durations = {p: parametrise(plan.waypoints, checker, profile=p).duration for p in PROFILES
                 if p in compare and p != profile}
    result = parametrise(plan.waypoints, checker, profile=profile)
    fallback = None
    ok, (t, P) = _certified(result, checker, dt, sampled)
    if not ok and profile != "stop":
        fallback = "stop"
        result = parametrise(plan.waypoints, checker, profile="stop")
        ok, (t, P) = _certified(result, checker, dt, sampled)
    if not ok:
        found = checker.violations(plan.waypoints)
        why = f" ({found[0]})" if found else ""
        raise SwarmpathError(f"the waypoint path is infeasible{why}; nothing timed")
    durations[profile] = result.duration
    motion = checker.scenario.motion
    meta = dict(plan.meta)
    meta["timing"] = {
        "profile": profile,
        "duration": result.duration,
        "durations": {p: durations[p] for p in PROFILES if p in durations},
        "max_speed": motion.max_speed,
        "max_acceleration": motion.max_acceleration,
        "blends_shrunk": result.n_blends_shrunk,
        "stops": result.n_stops,
        "time_s": result.time_s,
    }
    if fallback:
        meta["timing"]["fallback"] = fallback
    durations_s, coefs = result.path.pieces()
    pieces = tuple(zip(durations_s.tolist(), coefs))
    timed = dataclasses.replace(plan, times=np.asarray(result.times), samples_t=t, samples_positions=P,
                                pieces=pieces, meta=meta)
    return timed, result, durations


def _certified(result: TimingResult, checker, dt: float, sampled: bool = True):
    """Whether a timing's pieces (and its samples, if ``sampled``) pass, and the samples
    ``(t, P)`` (``(None, None)`` unsampled or refused)."""
    if not checker.is_valid_pieces(*result.path.pieces()).all():
        return False, (None, None)
    if not sampled:
        return True, (None, None)
    t, P = result.path.sample(dt)
    return (True, (t, P)) if checker.is_valid_samples(P) else (False, (None, None))


def plan_trajectory(plan, checker, *, profile: str | None = None) -> tuple[TimedPath, str]:
    """The timed trajectory of a plan and its profile's name.

    Without ``profile``, the plan's own ``pieces`` (what ``verify`` certified) where it has
    them; else the waypoints timed with ``profile`` (default: the plan's meta.timing
    profile, else snap).
    """
    timing = plan.meta.get("timing", {})
    if profile is None and plan.pieces:
        path = pieces_to_path([Piece(float(T), np.asarray(C, dtype=float)) for T, C in plan.pieces])
        return path, timing.get("fallback") or timing.get("profile", "pieces")
    profile = profile or timing.get("profile", "snap")
    return parametrise(plan.waypoints, checker, profile=profile).path, profile
