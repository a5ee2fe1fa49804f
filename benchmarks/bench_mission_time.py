"""Mission time of the plain run's plan against blend, on the bundled maps (issue 22).

Run from the project root::

    .venv/bin/python benchmarks/bench_mission_time.py [MAP ...] [--seed N]

For each map: ``api.run`` with no options (snap, the envelope's margins for light, the
trimmed stage) and ``api.time`` of it with ``blend`` compared on the same path (what
``swarmpath run MAP --profile blend`` flies: the same margins, the same path); and, beside
it, ``blend`` of the plan made with ``margins="none"`` (what the margins cost). Prints a
Markdown table: configurations, mission seconds, both ratios, the timing's fallback and
the predicted success per flight at light.
"""

from __future__ import annotations

import argparse
import time

import swarmpath

BUNDLED = ("corridor", "forest", "rooms", "forest-10", "plaza-20", "fields-50")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", default=list(BUNDLED))
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print("| map | configurations (no margins) | snap s | blend, same path s | snap / blend | blend, no margins s "
          "| snap / that | fallback | predicted success | run + time s |")
    print("|---|---|---:|---:|---:|---:|---:|---|---:|---:|")
    for name in args.maps:
        scenario = swarmpath.load_scenario(name)
        started = time.perf_counter()
        result = swarmpath.run(scenario, seed=args.seed)
        timed = swarmpath.time(scenario, result, compare=("blend",))
        wall = time.perf_counter() - started
        bare = swarmpath.run(scenario, seed=args.seed, margins="none")
        bare_blend = swarmpath.time(scenario, bare, profile="blend", compare=()).timing.duration
        snap, blend = timed.timing.duration, timed.durations["blend"]
        flight = timed.plan.meta["flight"]
        print(f"| {name} | {result.final.configurations} ({bare.final.configurations}) | {snap:.2f} | {blend:.2f} "
              f"| {snap / blend:.3f} | {bare_blend:.2f} | {snap / bare_blend:.3f} "
              f"| {timed.plan.meta['timing'].get('fallback') or '-'} | {flight['predicted_success']['p']:.4f} "
              f"| {wall:.1f} |", flush=True)


if __name__ == "__main__":
    main()
