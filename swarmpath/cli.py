"""Command line: argparse -> config objects -> stages -> output.

Exit codes: 0 success (``verify``: feasible), 1 ``verify`` found the plan infeasible,
2 bad input or an outcome the user must act on (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarmpath import __version__
from swarmpath.errors import SwarmpathError

BUNDLED = Path(__file__).parent / "scenarios"


def resolve_scenario(arg: str) -> Path:
    """A scenario file path, or the name of a bundled scenario (``corridor``, ``forest``...)."""
    path = Path(arg)
    if path.exists() or path.suffix in (".yaml", ".yml", ".json"):
        return path
    bundled = BUNDLED / f"{arg}.yaml"
    if bundled.exists():
        return bundled
    names = ", ".join(sorted(p.stem for p in BUNDLED.glob("*.yaml")))
    raise SwarmpathError(f"{arg}: no such scenario file or bundled scenario (bundled: {names})")


def _verify(args: argparse.Namespace) -> int:
    from swarmpath.verify import verify_plan

    report = verify_plan(resolve_scenario(args.scenario), Path(args.plan))
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return 0 if report["feasible"] else 1


def _time(args: argparse.Namespace) -> int:
    from swarmpath.scenario.io import save_plan
    from swarmpath.timing.schedule import schedule

    scenario, plan, checker = _load_feasible(args)
    timed, result, durations = schedule(plan, checker, profile=args.profile, dt=args.dt)
    out = Path(args.out or args.plan)
    save_plan(out, timed)
    print(format_durations(scenario.name, durations, args.profile))
    print(f"wrote {out} ({len(timed.samples_t)} samples, {args.dt:g} s apart)")
    if args.figures:
        from swarmpath.plots.timing import timing_figures

        Path(args.figures).mkdir(parents=True, exist_ok=True)
        for f in timing_figures(result.path, scenario, Path(args.figures), label=args.profile):
            print(f"wrote {f}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from swarmpath.export import export
    from swarmpath.timing.parametrise import parametrise

    scenario, plan, checker = _load_feasible(args)
    profile = args.profile or plan.meta.get("timing", {}).get("profile", "smooth")
    result = parametrise(plan.waypoints, checker, profile=profile)
    files = export(result.path, args.format, Path(args.out), altitude=scenario.motion.altitude, dt=args.dt)
    print(f"{scenario.name}: {profile} profile, {result.duration:.2f} s; wrote {len(files)} {args.format} files to {args.out}")
    return 0


def _load_feasible(args: argparse.Namespace):
    """Scenario, plan and checker from ``args.scenario`` and ``args.plan``; the plan must be feasible."""
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.scenario.io import load_plan, load_scenario

    scenario = load_scenario(resolve_scenario(args.scenario))
    plan = load_plan(args.plan, scenario)
    checker = FeasibilityChecker(scenario)
    found = checker.violations(plan.waypoints)
    if found:
        raise SwarmpathError(f"{args.plan}: the waypoint path is infeasible ({found[0]}); nothing timed")
    return scenario, plan, checker


def format_durations(name: str, durations: dict, chosen: str) -> str:
    """Mission duration per profile, with the ratio to ``stop``."""
    stop = durations["stop"]
    lines = [f"{name}: mission duration by profile (ratio to stop)"]
    for p, d in durations.items():
        mark = "  <- written" if p == chosen else ""
        lines.append(f"  {p:9s} {d:9.2f} s  {d / stop:6.3f}{mark}")
    return "\n".join(lines)


def format_report(report: dict) -> str:
    """A short human-readable verification summary."""
    bound = report["lower_bound"]
    bound_text = "unreachable" if bound is None else f"{bound:10.3f} m"
    ratio = report["length"] / bound if bound else float("nan")
    state = "feasible" if report["feasible"] else f"INFEASIBLE ({len(report['violations'])} violations)"
    lines = [
        f"{report['scenario']}: {state} - {report['mavs']} MAVs, {report['configurations']} configurations"
        + (f", {report['samples']} samples" if report.get("samples") else ""),
        f"  length          {report['length']:10.3f} m",
        f"  lower bound     {bound_text}   (length / lower bound {ratio:.3f})",
        f"  coverage        {report['coverage']:10.3f}",
        f"  coverage value  {report['coverage_value']:10.3f} m^2",
    ]
    if report.get("duration") is not None:
        lines.append(f"  duration        {report['duration']:10.3f} s")
    shown = report["violations"][:20]
    lines += [f"  - {v}" for v in shown]
    if len(report["violations"]) > len(shown):
        lines.append(f"  ... and {len(report['violations']) - len(shown)} more")
    return "\n".join(lines)


def _scenario_and_plan(p: argparse.ArgumentParser, plan_help: str) -> None:
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("plan", help=plan_help)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarmpath",
        description="Feasible, synchronized trajectories for teams of cooperating MAVs.",
    )
    parser.add_argument("--version", action="version", version=f"swarmpath {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("verify", help="check a plan exactly against its scenario and print its metrics")
    _scenario_and_plan(p, "plan file (JSON, swarmpath.plan/1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_verify)

    from swarmpath.timing.parametrise import PROFILES

    p = sub.add_parser("time", help="time a plan: fill its times and samples (FORMATS.md)")
    _scenario_and_plan(p, "plan file; rewritten in place unless --out is given")
    p.add_argument("--profile", choices=PROFILES, default="smooth",
                   help="constant (thesis baseline), stop (time-optimal rest to rest), smooth "
                        "(minimum-jerk rest to rest, default), blend (through waypoints)")
    p.add_argument("--dt", type=float, default=0.05, help="sample spacing, s (at most 0.05)")
    p.add_argument("--out", help="write the timed plan here instead")
    p.add_argument("--figures", metavar="DIR", help="also draw speed/acceleration and pair distances")
    p.set_defaults(func=_time)

    from swarmpath.export import FORMATS

    p = sub.add_parser("export", help="export a timed plan for real fleets (csv, mrs, crazyswarm)")
    _scenario_and_plan(p, "plan file")
    p.add_argument("--format", required=True, choices=FORMATS)
    p.add_argument("--out", required=True, metavar="DIR", help="folder for one file per MAV")
    p.add_argument("--profile", choices=PROFILES, help="default: the plan's own (meta.timing), else smooth")
    p.add_argument("--dt", type=float, help="sample spacing for csv (0.05 s) and mrs (0.2 s)")
    p.set_defaults(func=_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SwarmpathError as exc:
        print(f"swarmpath: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarmpath: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
