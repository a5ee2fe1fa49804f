"""Fuzz campaign: generated maps nobody tuned for, through the stages of ``swarmpath run``.

Every case is a scenario from :mod:`swarmpath.scenario.generate` (its family and seed
give it back), planned, shortcut and minimised once with the pipeline's stages
(``plan_stage``, ``smooth_stages``), then timed with every profile (``schedule``, as
``swarmpath run --profile``) and certified as ``swarmpath verify`` certifies a plan
(waypoints exactly, samples, pieces). Each (case, profile) ends in one outcome:

* ``certified``: the timed plan is feasible, and it ends watching a goal;
* ``error: REASON``: a clean one-line ``SwarmpathError`` (REASON from its text, e.g.
  ``budget`` for the planner's iteration budget);
* ``internal error``: a ``SwarmpathError`` saying ``internal error`` (a stage certified
  a path or samples that broke a rule);
* ``infeasible``: the certification found a violation in what the pipeline returned;
* ``traceback``: any other exception; ``timeout``: the case ran out of ``--timeout`` (CPU seconds).

``--planner deploy`` plans with the deployment planner (``run --planner deploy``); a case
where it found no path and the RRT planned instead counts as ``fallback`` (certified by
the RRT's path; with ``--plan-only``: the RRT reached), so the table shows how often the
planner itself arrives.

``--full`` runs ``pipeline.run`` and ``verification.report`` instead, lower bounds included:
their visibility graph grows with the square of the obstacle corners, minutes on maps of
many small obstacles, so the default leaves them out. ``--plan-only`` measures the
planner alone (its reach rate), ``--scenario`` runs seeds of given scenario files.

Every map promises passages at least ``2 * (min_separation + mav_radius)`` wide from
every start to a goal, so ``error: budget`` counts as an unreached goal. Run from the
project root::

    .venv/bin/python benchmarks/bench_fuzz.py                 # 300 cases, 100 per family
    .venv/bin/python benchmarks/bench_fuzz.py --cases 30 --family warehouse --workers 2
    .venv/bin/python benchmarks/bench_fuzz.py --plan-only --family warehouse --bounds 40 25
    .venv/bin/python benchmarks/bench_fuzz.py --planner deploy --cases 30
    .venv/bin/python benchmarks/bench_fuzz.py --dump out/fuzz # failing scenarios as YAML

It prints a Markdown table of outcome counts per family and profile with the median
times (planning and smoothing per case; timing and certification per profile), and one
line per failure with its reproducer (``swarmpath run FILE --seed S --profile P``).
"""

from __future__ import annotations

import argparse
import collections
import os
import platform
import re
import signal
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from swarmpath import __version__
from swarmpath.errors import SwarmpathError
from swarmpath.scenario.generate import FAMILIES, random_scenario
from swarmpath.timing.parametrise import PROFILES as TIMING_PROFILES

PROFILES = TIMING_PROFILES  # every profile `swarmpath run --profile` takes
#: (reason, pattern) for clean errors, first match wins.
REASONS = (
    ("budget", r"planner\.iterations"),
    ("start", r"team\.start"),
    ("scenario", r"world\.|constraints\.|camera\.|team\."),
)


@dataclass
class Outcome:
    """What one profile of one case came to: ``kind`` (see the module), message, times, s."""

    family: str
    seed: int
    profile: str
    kind: str
    message: str = ""
    plan_s: float = 0.0
    time_s: float = 0.0


class _Timeout(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - only when a case overruns
    raise _Timeout()


def case_mapping(family: str, seed: int, *, size=(20.0, 40.0), mavs=(2, 12), bounds=None) -> dict:
    """The scenario mapping of one case: ``family`` drawn with ``default_rng(seed)``."""
    return random_scenario(np.random.default_rng(seed), family=family, size=size, mavs=mavs,
                           bounds=bounds and (0.0, 0.0, *bounds), name=f"{family}-{seed}")


def classify(exc: BaseException) -> tuple[str, str]:
    """(kind, one-line message) of an exception raised by a stage."""
    if isinstance(exc, _Timeout) or isinstance(exc.__context__, _Timeout):
        # The timer's signal may land while compiled code calls into Python (Numba then
        # returns with the _Timeout set: a SystemError whose context is the timeout).
        return "timeout", "timeout"
    if isinstance(exc, SwarmpathError):
        text = str(exc)
        if "internal error" in text:
            return "internal error", text
        reason = next((name for name, pattern in REASONS if re.search(pattern, text)), "other")
        return f"error: {reason}", text
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return "traceback", f"{type(exc).__name__}: {exc}{where}".replace("\n", " ")


def certify(plan, checker) -> list[str]:
    """What ``swarmpath verify`` finds infeasible in a timed plan: waypoints (exact),
    samples, and pieces where the plan has them; empty when feasible. verify's
    metrics (lower bounds on the visibility graph) are left out: see ``--full``."""
    found = checker.violations(plan.waypoints)
    if plan.samples_positions is not None:
        found += checker.sample_violations(plan.samples_positions)
    pieces = getattr(plan, "pieces", None)
    if pieces is not None:
        found += checker.piece_violations([T for T, _ in pieces], [C for _, C in pieces])
    return [str(v) for v in found]


def run_case(mapping: dict, seed: int, *, profiles=PROFILES, timeout_s: float = 0.0, full: bool = False,
             plan_only: bool = False, planner: str = "rrt") -> list[Outcome]:
    """Plan, shortcut, minimise ``mapping`` with ``seed``, then time and certify each profile.

    The stages are the pipeline's (``plan_stage``, ``smooth_stages``, ``schedule``); with
    ``full``, ``pipeline.run`` (which adds the lower bound) and ``verification.report`` instead;
    with ``plan_only`` the planner alone (one outcome, profile ``plan``). ``planner`` as
    ``run --planner``; certified cases where ``deploy`` fell back to the RRT are ``fallback``.
    """
    from swarmpath import metrics
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath import api
    from swarmpath.pipeline import SmoothingConfig, check_start, plan_stage, smooth_stages
    from swarmpath.plans import Plan
    from swarmpath.scenario.io import scenario_from_mapping
    from swarmpath.timing.schedule import schedule
    from swarmpath.verification import report

    family = mapping["name"].rsplit("-", 1)[0]
    out = lambda profile, kind, message="", **kw: Outcome(family, seed, profile, kind, message, **kw)  # noqa: E731
    if timeout_s:
        signal.signal(signal.SIGPROF, _alarm)
        signal.setitimer(signal.ITIMER_PROF, timeout_s)  # CPU time: load elsewhere does not time a case out
    try:
        t0 = time.perf_counter()
        try:
            scenario = check_start(scenario_from_mapping(mapping, label=f"{mapping['name']}.yaml"))
            checker = FeasibilityChecker(scenario)
            if plan_only:
                planned = plan_stage(scenario, checker, seed=seed, planner=planner)
                kind = _arrived(planned.planner, planner)
                return [out("plan", kind, planned.message if kind == "fallback" else "", plan_s=time.perf_counter() - t0)]
            if full:
                result = api.run(scenario, seed=seed, planner_name=planner, margins="none")  # the bare rules
                W, used = result.final.W, result.stage("raw").info.get("planner", planner)
            else:
                planned = plan_stage(scenario, checker, seed=seed, planner=planner)
                W, used = smooth_stages(planned.W, checker, seed=seed + 1, config=SmoothingConfig())[-1].W, planned.planner
        except Exception as exc:  # noqa: BLE001 - classifying every failure is the point
            kind, message = classify(exc)
            return [out(p, kind, message, plan_s=time.perf_counter() - t0) for p in (["plan"] if plan_only else profiles)]
        plan_s = time.perf_counter() - t0
        results = []
        for profile in profiles:
            t1 = time.perf_counter()
            try:
                timed, _, _ = schedule(Plan(scenario=scenario.name, waypoints=W), checker, profile=profile)
                found = report(scenario, timed)["violations"] if full else certify(timed, checker)
                if found:
                    kind, message = "infeasible", found[0]
                elif metrics.coverage_value(scenario, W[-1]) <= 0:
                    kind, message = "infeasible", "the plan ends with no footprint on a goal area"
                else:
                    kind, message = _arrived(used, planner), ""
            except Exception as exc:  # noqa: BLE001
                kind, message = classify(exc)
            results.append(out(profile, kind, message, plan_s=plan_s, time_s=time.perf_counter() - t1))
        return results
    except _Timeout:
        return [out(p, "timeout", f"over {timeout_s:g} s") for p in (["plan"] if plan_only else profiles)]
    finally:
        if timeout_s:
            signal.setitimer(signal.ITIMER_PROF, 0)


def _arrived(used: str, planner: str) -> str:
    """``certified``, or ``fallback`` when the RRT planned in place of ``planner``."""
    return "certified" if used == planner else "fallback"


def _task(args) -> list[Outcome]:
    source, seed, shape, options = args
    return run_case(_mapping(source, seed, shape), seed, **options)


def _mapping(source: str, seed: int, shape: dict) -> dict:
    """A generated case (``source`` a family; ``shape`` its size, mavs, bounds) or, for a
    ``source`` of the form ``file:SCENARIO``, that scenario's mapping named ``NAME.yaml-SEED``."""
    if not source.startswith("file:"):
        return case_mapping(source, seed, **shape)
    source = source[len("file:"):]
    from swarmpath.scenario.io import resolve_scenario
    from swarmpath.files import read_mapping

    path = resolve_scenario(source)
    data = dict(read_mapping(path))
    data["name"] = f"{data.get('name', path.stem)}.yaml-{seed}"
    return data


def table(outcomes: list[Outcome]) -> str:
    """Markdown: per family and profile, the count of each outcome and the median times."""
    kinds = sorted({o.kind for o in outcomes}, key=lambda k: (k != "certified", k))
    head = "| family | profile | cases | " + " | ".join(kinds) + " | stages s (median) | timing + certify s (median) |"
    lines = [head, "|---|---|" + "---:|" * (len(kinds) + 3)]
    groups = collections.defaultdict(list)
    for o in outcomes:
        groups[(o.family, o.profile)].append(o)
        groups[("all", o.profile)].append(o)
    for (family, profile), rows in sorted(groups.items(), key=lambda kv: (kv[0][0] == "all", kv[0])):
        count = collections.Counter(o.kind for o in rows)
        done = [o for o in rows if o.kind == "certified"]
        plan_s = np.median([o.plan_s for o in rows])
        time_s = np.median([o.time_s for o in done]) if done else float("nan")
        lines.append(f"| {family} | {profile} | {len(rows)} | " + " | ".join(str(count.get(k, 0)) for k in kinds)
                     + f" | {plan_s:.2f} | {time_s:.3f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100, help="cases per family (seeds first .. first + N - 1)")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--family", nargs="+", choices=FAMILIES, default=list(FAMILIES))
    parser.add_argument("--size", type=float, nargs=2, default=(20.0, 40.0), help="map side range, m")
    parser.add_argument("--bounds", type=float, nargs=2, metavar=("W", "H"), help="every map W x H m instead")
    parser.add_argument("--mavs", type=int, nargs=2, default=(2, 12), help="team size range")
    parser.add_argument("--workers", type=int, default=1, help="processes (1: inline)")
    parser.add_argument("--timeout", type=float, default=300.0, help="CPU seconds per case (0: none)")
    parser.add_argument("--dump", metavar="DIR", help="write the scenario of every failing case here")
    parser.add_argument("--scenario", nargs="+", metavar="SCENARIO",
                        help="instead of generated maps: these scenario files or bundled names, --cases seeds each")
    parser.add_argument("--plan-only", action="store_true", help="the planner alone: its reach rate")
    parser.add_argument("--planner", choices=("rrt", "deploy"), default="rrt",
                        help="as run --planner; deploy's falls back to the RRT count as 'fallback'")
    parser.add_argument("--full", action="store_true",
                        help="pipeline.run and verify.report (lower bounds too: slow on maps with many obstacles)")
    args = parser.parse_args(argv)
    options = {"timeout_s": args.timeout, "full": args.full, "plan_only": args.plan_only, "planner": args.planner}
    shape = {"size": tuple(args.size), "mavs": tuple(args.mavs), "bounds": args.bounds and tuple(args.bounds)}
    tasks = [(f, s, shape, options)
             for s in range(args.first, args.first + args.cases)
             for f in ([f"file:{name}" for name in args.scenario or ()] or args.family)]
    outcomes: list[Outcome] = []
    t0 = time.perf_counter()
    with tqdm(total=len(tasks), unit="case", dynamic_ncols=True, file=sys.stderr) as bar:
        if args.workers > 1:
            with ProcessPoolExecutor(args.workers) as pool:
                for rows in pool.map(_task, tasks):
                    outcomes += rows
                    bar.update()
        else:
            for task in tasks:
                outcomes += _task(task)
                bar.update()
    wall = time.perf_counter() - t0
    print(f"swarmpath {__version__} fuzz campaign - Python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs; {args.cases} cases per family (seeds {args.first}..{args.first + args.cases - 1}), "
          + (f"maps {args.bounds[0]:g} x {args.bounds[1]:g} m" if args.bounds else
             f"map sides {args.size[0]:g}-{args.size[1]:g} m") + f", {args.mavs[0]}-{args.mavs[1]} MAVs, planner {args.planner}; "
          f"{wall:.0f} s wall on {args.workers} worker(s)\n")
    print(table(outcomes))
    fallbacks = [o for o in outcomes if o.kind == "fallback" and o.message]
    if fallbacks:
        print(f"\n{args.planner} fell back to the RRT:")
        for o in fallbacks:
            print(f"- {o.family}-{o.seed} seed {o.seed}: {o.message.split('; rrt:')[0]}")
    failures = [o for o in outcomes if o.kind not in ("certified", "fallback")]
    if failures:
        print("\nfailures (reproduce: swarmpath run FILE --seed S --profile P, FILE from --dump):")
        for o in failures:
            print(f"- {o.family}-{o.seed} seed {o.seed} {o.profile}: {o.kind}: {o.message}")
    if args.dump and failures:
        folder = Path(args.dump)
        folder.mkdir(parents=True, exist_ok=True)
        for family, seed in sorted({(o.family, o.seed) for o in failures}):
            if family not in FAMILIES:
                continue  # a scenario file: the file itself reproduces it
            text = yaml.safe_dump(case_mapping(family, seed, **shape), default_flow_style=None, sort_keys=False,
                                  width=120)
            (folder / f"{family}-{seed}.yaml").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
