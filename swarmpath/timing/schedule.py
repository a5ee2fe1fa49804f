"""Put a timing on a plan: fill ``times`` and ``samples`` (FORMATS.md) and record it in ``meta``."""

from __future__ import annotations

import dataclasses

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.scenario.io import MAX_SAMPLE_DT, Plan
from swarmpath.timing.parametrise import PROFILES, TimingResult, parametrise


def schedule(plan: Plan, checker, *, profile: str = "smooth", dt: float = MAX_SAMPLE_DT) -> tuple[Plan, TimingResult, dict]:
    """Time ``plan`` with ``profile``; returns the new plan, the timing, and all profiles' durations.

    The samples are checked by the feasibility checker (rules 1 to 4 at every sample)
    before they are written; a failure there is a bug, reported as an error.
    """
    if not 0 < dt <= MAX_SAMPLE_DT:
        raise SwarmpathError(f"--dt must be in (0, {MAX_SAMPLE_DT}] s (got {dt:g})")
    durations = {p: parametrise(plan.waypoints, checker, profile=p, sample_dt=dt).duration for p in PROFILES if p != profile}
    result = parametrise(plan.waypoints, checker, profile=profile, sample_dt=dt)
    durations[profile] = result.duration
    t, P = result.path.sample(dt)
    bad = checker.sample_violations(P)
    if bad:
        raise SwarmpathError(f"internal error: the {profile} timing breaks a rule at a sample: {bad[0]}")
    motion = checker.scenario.motion
    meta = dict(plan.meta)
    meta["timing"] = {
        "profile": profile,
        "duration": result.duration,
        "durations": {p: durations[p] for p in PROFILES},
        "max_speed": motion.max_speed,
        "max_acceleration": motion.max_acceleration,
        "blends_shrunk": result.n_blends_shrunk,
        "stops": result.n_stops,
        "time_s": result.time_s,
    }
    timed = dataclasses.replace(plan, times=np.asarray(result.times), samples_t=t, samples_positions=P, meta=meta)
    return timed, result, durations
