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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarmpath",
        description="Feasible, synchronized trajectories for teams of cooperating MAVs.",
    )
    parser.add_argument("--version", action="version", version=f"swarmpath {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("verify", help="check a plan exactly against its scenario and print its metrics")
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("plan", help="plan file (JSON, swarmpath.plan/1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_verify)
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
