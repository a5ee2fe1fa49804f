"""Plan, time, verify and replay a mission from Python (docs/api.md).

    python examples/plan_corridor.py [OUT_DIR] [--simulate]

Writes OUT_DIR/plan.json, OUT_DIR/page.html (open it in a browser) and
OUT_DIR/corridor.mcap (open it in Foxglove); with --simulate (needs RotorPy) it also
flies the plan in a steady 1.5 m/s wind and prints how the flight went.
"""

import sys
from pathlib import Path

import swarmpath


def main(out: Path, fly: bool) -> int:
    scenario = swarmpath.load_scenario("corridor")  # a bundled name, a file, or a mapping
    result = swarmpath.run(scenario, seed=1)
    for stage in result.stages:
        print(f"{stage.name:10s} {stage.configurations:3d} configurations, {stage.length:7.2f} m")

    timed = swarmpath.time(scenario, result, profile="blend")
    print(f"blend timing: {timed.timing.duration:.2f} s (stop would take {timed.durations['stop']:.2f} s)")
    # timed.timing.path is the trajectory: positions of every MAV at any time
    print("team at t = 5 s:", timed.timing.path.evaluate(5.0).round(2).tolist())

    report = swarmpath.verify(scenario, timed)
    print(f"feasible: {report['feasible']}, length / lower bound {report['length'] / report['lower_bound']:.3f}, "
          f"coverage {report['coverage']:.3f}")
    if not report["feasible"]:
        return 1

    out.mkdir(parents=True, exist_ok=True)
    swarmpath.save_plan(out / "plan.json", timed.plan)
    flight = None
    if fly:
        sim = swarmpath.simulate(scenario, timed, disturbance=swarmpath.Disturbance(wind=(1.5, 0.0)), seed=0)
        flight = sim.flight
        print(f"flown: feasible {sim.report.feasible}, min separation {sim.report.min_separation:.3f} m, "
              f"worst tracking error {max(sim.report.max_tracking_error):.3f} m")
    print("wrote", swarmpath.view(scenario, timed, out / "page.html", flight=flight))
    try:
        files = swarmpath.export_plan(scenario, timed, out, format="mcap", flight=flight)
        print("wrote", *files)
    except swarmpath.SwarmpathError as exc:  # foxglove-sdk not installed
        print(exc)
    return 0


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    sys.exit(main(Path(args[0] if args else "out/api-example"), "--simulate" in sys.argv))
