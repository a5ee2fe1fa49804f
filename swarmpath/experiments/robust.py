"""Safety margins from flown deviations, confirmed by fresh Monte Carlo flights (``swarmpath robust``).

Round r plans with margins M_r (round 0 with none: the baseline for the costs), times the
plan keeping M_r less a timing allowance (so the smooth ``snap`` reference may cut a corner
by the centimetre its averaging pulls in, instead of stopping there), and flies it under
random disturbances of one level, judged by the rules as written. Each flight gives, per
rule, its deviation: the least slack of the timed reference minus the least slack flown
(``clearance``, ``separation_slack``, ``range_slack``, :func:`swarmpath.metrics.slacks_at`).
A flight keeps a rule exactly when that deviation is at most the reference's least slack,
so margins of a high quantile of the deviations keep the rules in that share of flights.

Stopping rule, per round, on its flights in draw order (each judged as it lands; a
resumed run replays the same decisions from the stored flights, a prefix of the draws):

- **confirmed** as soon as the successes put the Wilson lower bound at the target
  (:class:`swarmpath.stats.Confirmation`: the bound's level is raised from 95 % until the
  rule, looking after every flight, confirms a plan whose success rate is only the target
  with probability at most ``alpha``, exactly; at 0.99 within 600 flights and alpha 5 %
  the 95 % bound keeps it: 381 flights without a failure, 563 with one, and a second
  failure puts the target out of reach); the round's flights are the
  confirmation, all drawn afresh after its margins were fixed (the margins come from
  earlier rounds' flights only);
- **out of reach** as soon as the failures leave no number of flights up to
  ``max_flights`` at which the bound could reach the target, once ``calibration``
  flights have measured the deviations: the margins grow to ``factor`` times the
  deviations' quantile ``1 - (1 - target) / 3`` (a third of the allowed failures per rule)
  over this round's flights plus the allowance, never shrinking, and by at least the
  allowance for a rule that broke; the next round re-plans with them.
- It stops without confirmation, saying why, when the margins no longer fit the map
  (the start or the limits refuse them, or the planner finds no path), the length cost
  exceeds ``max_length_cost``, or ``rounds`` rounds have flown.

Flights fly in tasks of ``chunk`` draws, as many at once as the executor runs and one
more waiting, never beyond the flights at which the rule could next decide; flights that
land after the decision are dropped, unstored.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.experiments.executors import Executor
from swarmpath.experiments.reliability import final_path_task, flight_rows, flight_task
from swarmpath.experiments.store import Store
from swarmpath.metrics import SLACK_NAMES
from swarmpath.scenario.model import SAFETY_KEYS
from swarmpath.simulation.disturbance import DEFAULT_LEVEL
from swarmpath.stats import Confirmation, wilson

#: The margin that keeps each slack (metrics.SLACK_NAMES -> scenario safety key).
MARGIN_OF = dict(zip(SLACK_NAMES, SAFETY_KEYS))
#: The rule a flight's first violation names -> the margin that keeps it.
RULE_MARGIN = {"bounds": "obstacle_margin", "obstacles": "obstacle_margin", "separation": "separation_margin",
               "localization": "range_margin"}


@dataclass(frozen=True)
class Robust:
    """One map's robust run: margins grown from flown deviations until a batch confirms them."""

    label: str
    scenario_text: str
    level: str = DEFAULT_LEVEL
    target: float = 0.99
    vehicle: str = "crazyflie"
    controller: str = "integral"
    profile: str = "snap"
    seed: int = 0
    calibration: int = 60
    max_flights: int = 600
    #: the largest probability of confirming a plan whose success rate is only the target
    alpha: float = 0.05
    rounds: int = 5
    factor: float = 1.25
    allowance: float = 0.02
    max_length_cost: float = 0.25
    chunk: int = 1
    planner_options: dict = field(default_factory=dict)

    def __post_init__(self):
        checks = (("target", 0 < self.target < 1, "in (0, 1)"), ("calibration", self.calibration >= 1, ">= 1"),
                  ("max_flights", self.max_flights >= self.calibration, ">= calibration"),
                  ("alpha", 0 < self.alpha < 0.5, "in (0, 0.5)"),
                  ("rounds", self.rounds >= 1, ">= 1"), ("factor", self.factor >= 1, ">= 1"),
                  ("allowance", 0 <= self.allowance <= 0.5, "in [0, 0.5] m"),
                  ("max_length_cost", self.max_length_cost > 0, "> 0"), ("chunk", self.chunk >= 1, ">= 1"))
        for name, ok, rule in checks:
            if not ok:
                raise SwarmpathError(f"{name} must be {rule} (got {getattr(self, name)})",
                                     key=(name, "calibration") if name == "max_flights" else name)

    @property
    def config(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k not in ("label", "scenario_text", "chunk")}

    @property
    def key(self) -> str:
        blob = json.dumps({"kind": "robust", "scenario": self.scenario_text, **self.config}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    @property
    def quantile(self) -> float:
        """The deviations' quantile the margins are set from: a third of the allowed failures per rule."""
        return 1.0 - (1.0 - self.target) / len(SAFETY_KEYS)

    def sim_seed(self, r: int, j: int) -> int:
        """Draw j of round r: fresh in every round (never a draw an earlier round flew)."""
        return int(np.random.SeedSequence([self.seed, r, j, 13]).generate_state(1)[0])

    def timing_margins(self, margins: dict) -> dict:
        return {k: round(max(0.0, v - self.allowance), 9) for k, v in margins.items()}

    @functools.cached_property
    def rule(self) -> Confirmation:
        """The sequential rule a round flies by (:class:`swarmpath.stats.Confirmation`)."""
        return Confirmation.design(self.target, self.max_flights, self.alpha)


def deviations(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per margin, each flight's deviation: the reference's least slack minus the flown one, m."""
    return {MARGIN_OF[name]: np.array([r[f"planned_{name}"] - r[name] for r in rows], dtype=float)
            for name in SLACK_NAMES}


def next_margins(b: Robust, margins: dict, rows: list[dict]) -> dict:
    """The margins after a round that did not confirm (see the module docstring), rounded up to a mm."""
    dev = deviations(rows)
    broke = {RULE_MARGIN.get(str(r["first_violation"]).split(":")[0]) for r in rows if not r["success"]}
    out = {}
    for key in SAFETY_KEYS:
        d = dev[key][np.isfinite(dev[key])]
        want = b.factor * float(np.quantile(d, b.quantile)) + b.allowance if d.size else margins[key]
        grown = max(margins[key], want)
        if key in broke or None in broke:  # a loss of control ('control') grows every margin
            grown = max(grown, margins[key] + b.allowance)
        out[key] = math.ceil(round(grown, 9) * 1000) / 1000
    return out


def decide(b: Robust, rows: list[dict]) -> tuple[str, int]:
    """('confirmed' | 'grow', n) where the stopping rule decides on the round's flights
    ``rows`` in draw order, or ('fly', N): fly on, N the least flights at which it may."""
    return b.rule.decide([bool(r["success"]) for r in rows], b.calibration)


def _duration(scenario, W: np.ndarray, margins: dict, profile: str) -> dict:
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import with_safety
    from swarmpath.timing.parametrise import parametrise

    checker = planning_checker(with_safety(scenario, margins))
    return {p: parametrise(W, checker, profile=p).duration for p in dict.fromkeys((profile, "blend"))}


def run_robust(b: Robust, store: Store, executor: Executor, *, progress: bool = True) -> dict:
    """Rounds of plan, fly, measure and grow until a batch confirms the margins; the summary
    written to robust.json (its ``rounds`` list each round's margins, flights and deviations)."""
    from tqdm import tqdm

    from swarmpath import metrics
    from swarmpath.scenario.io import scenario_from_text, with_safety

    scenario = scenario_from_text(b.scenario_text, b.label)
    started = time.perf_counter()
    eid = store.experiment(key=b.key, kind="robust", scenario=Path(b.label).stem, scenario_text=b.scenario_text,
                           config=b.config)
    plans = {r["trajectory"]: dict(r) for r in store.rows(
        "SELECT trajectory, status, message, final_path, margins FROM trajectories WHERE experiment_id = ?", (eid,))}
    flown: dict[tuple[int, int], dict] = {(r["trajectory"], r["repeat"]): dict(r) for r in store.rows(
        "SELECT * FROM flights WHERE experiment_id = ?", (eid,))}
    bar = tqdm(total=0, unit="flight", disable=not progress, dynamic_ncols=True, smoothing=0.1)
    margins = {k: 0.0 for k in SAFETY_KEYS}
    rounds, reason, baseline, confirmed = [], None, None, False
    try:
        for r in range(b.rounds):
            if r not in plans:
                row = executor.submit(final_path_task, b.scenario_text, b.label, b.seed, b.planner_options, margins).result()
                row = {**row, "margins": json.dumps(margins)}
                store.insert("trajectories", {"experiment_id": eid, "trajectory": r, "plan_seed": b.seed, **row})
                plans[r] = row
            plan = plans[r]
            if json.loads(plan["margins"]) != margins:
                raise SwarmpathError(f"{store.path}: round {r} was planned with other margins than this run derives "
                                     "(a database from another version?)")
            if plan["status"] != "ok":
                reason = f"the margins no longer fit the map: {plan['message']}"
                break
            W = np.array(json.loads(plan["final_path"]), dtype=float)
            length = metrics.length(W)
            durations = _duration(scenario, W, b.timing_margins(margins), b.profile)
            if baseline is None:
                baseline = {"length": length, "durations": durations}
            summary = {"round": r, "margins": dict(margins), "length": length, "duration": durations[b.profile],
                       "durations": durations, "length_cost": length / baseline["length"] - 1,
                       "duration_cost": durations[b.profile] / baseline["durations"][b.profile] - 1}
            if summary["length_cost"] > b.max_length_cost:
                rounds.append(summary)
                reason = (f"length cost {100 * summary['length_cost']:.1f} % exceeds max_length_cost "
                          f"{100 * b.max_length_cost:g} % at margins {_margins_text(margins)}")
                break
            bar.set_description(f"round {r}")
            rows, verdict = _fly_round(b, store, executor, eid, r, plan["final_path"], margins, flown, bar)
            s = sum(int(x["success"]) for x in rows)
            low, high = wilson(s, len(rows))
            dev = deviations(rows)
            summary.update(flights=len(rows), successes=s, success=s / len(rows), wilson_low=low, wilson_high=high,
                           decision=verdict, seeds=[b.sim_seed(r, 0), b.sim_seed(r, len(rows) - 1)],
                           deviation={k: {"median": float(np.median(v)), "quantile": float(np.quantile(v, b.quantile)),
                                          "max": float(v.max())} for k, v in dev.items()},
                           deviations={k: np.round(np.sort(v), 5).tolist() for k, v in dev.items()},
                           first_violations=_rule_counts(rows))
            rounds.append(summary)
            if verdict == "confirmed":
                confirmed = True
                break
            grown = next_margins(b, margins, rows)
            try:
                with_safety(scenario, grown)
            except SwarmpathError as exc:
                reason = f"the margins no longer fit the map: {exc}"
                break
            margins = grown
        else:
            reason = f"no round of {b.rounds} confirmed the target {b.target}"
    finally:
        bar.close()
    final = next((x for x in reversed(rounds) if "flights" in x), rounds[-1] if rounds else None)
    if final is None:
        raise SwarmpathError(f"{b.label}: {reason}")
    result = {
        "scenario": scenario.name, "level": b.level, "vehicle": b.vehicle, "controller": b.controller,
        "profile": b.profile, "target": b.target, "confidence": 0.95, "reached": confirmed,
        "rule": {"alpha": b.alpha, "error": b.rule.error, "z": b.rule.z, "confidence": b.rule.confidence,
                 "boundary": list(b.rule.boundary), "calibration": b.calibration, "max_flights": b.max_flights},
        "reason": None if confirmed else reason,
        "success": final.get("success"), "flights": final.get("flights"), "successes": final.get("successes"),
        "wilson_low": final.get("wilson_low"), "wilson_high": final.get("wilson_high"),
        "margins": final["margins"], "timing_margins": b.timing_margins(final["margins"]),
        "length": final["length"], "duration": final["duration"],
        "length_cost": final["length_cost"], "duration_cost": final["duration_cost"],
        "duration_cost_blend": final["duration"] / baseline["durations"]["blend"] - 1,
        "baseline": baseline, "round": final["round"], "rounds": rounds,
        "total_flights": sum(x.get("flights", 0) for x in rounds),
        "wall_time_s": time.perf_counter() - started,
        # the flights' own wall time as stored (the same whether the run was resumed or not)
        "flight_wall_time_s": sum(float(x["wall_time"] or 0.0) for (t, _), x in flown.items() if t <= final["round"]),
        "experiment_key": b.key, "config": b.config,
    }
    result["final_path"] = plans[final["round"]]["final_path"]
    return result


def _fly_round(b: Robust, store: Store, executor: Executor, eid: int, r: int, final_path: str, margins: dict,
               flown: dict, bar) -> tuple[list[dict], str]:
    """Fly round r's draws in order until the rule decides; (the round's rows in draw order, verdict).

    Tasks of ``b.chunk`` draws run ``slots + 1`` at a time (the executor's parallel slots,
    and one waiting), never beyond the flights at which the rule may next decide. Results
    land in any order; each extends the prefix the rule judges, and only that prefix is
    stored (a killed run resumes from it), so the round's rows are exactly draws 0 to n - 1.
    The bar counts the prefix against the flights the rule may still ask for.
    """
    timing = b.timing_margins(margins)
    base = bar.n
    rows = []
    while (r, len(rows)) in flown:
        rows.append(flown[(r, len(rows))])
    verdict, n = decide(b, rows)
    landed: dict[int, dict] = {}  # draws beyond the prefix, waiting for the ones before them
    futures: dict = {}
    nxt = len(rows)
    room = getattr(executor, "slots", 1) + 1
    try:
        while True:
            if verdict != "fly":
                del rows[n:]
            ok = sum(int(x["success"]) for x in rows)
            bar.total = base + (n if verdict == "fly" else len(rows))
            bar.set_postfix_str(f"{ok}/{len(rows)} succeeded", refresh=False)
            bar.update(base + len(rows) - bar.n)
            if verdict != "fly":
                break
            while len(futures) < room and nxt < n:
                part = list(range(nxt, min(nxt + b.chunk, n)))
                futures[executor.submit(flight_task, b.scenario_text, b.label, final_path, b.profile, b.vehicle,
                                        b.level, [b.sim_seed(r, j) for j in part], b.controller, timing)] = part
                nxt = part[-1] + 1
            if not futures:
                raise RuntimeError(f"round {r}: the rule waits for flights {len(rows)}..{n} that were never asked for")
            for f in executor.wait_any(list(futures)):
                part = futures.pop(f)
                for row in flight_rows(eid, r, b.profile, b.seed, part, [b.sim_seed(r, j) for j in part], f.result()):
                    landed[row["repeat"]] = row
            start = len(rows)
            while len(rows) in landed:
                rows.append(landed.pop(len(rows)))
            verdict, n = decide(b, rows)
            new = rows[start:n]
            store.insert_many("flights", new)
            flown.update({(r, row["repeat"]): row for row in new})
    finally:
        for f in futures:  # after the decision, or on an error: what has not started never will
            f.cancel()
    return rows, verdict


def _rule_counts(rows: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            rule = str(r["first_violation"]).split(":")[0]
            out[rule] = out.get(rule, 0) + 1
    return out


def _margins_text(margins: dict) -> str:
    return ", ".join(f"{k} {v:.3f} m" for k, v in margins.items())


def write_outputs(b: Robust, result: dict, out: Path, *, figures: bool = True) -> list[Path]:
    """DIR/plan.json (the final round's plan, timed, margins and confirmation in ``meta``),
    DIR/robust.json and the figures; the files written."""
    from swarmpath import __version__
    from swarmpath.pipeline import planning_checker
    from swarmpath.files import write_atomic
    from swarmpath.plans import Plan, save_plan
    from swarmpath.scenario.io import scenario_from_text, with_safety
    from swarmpath.timing.schedule import schedule

    scenario = scenario_from_text(b.scenario_text, b.label)
    W = np.array(json.loads(result.pop("final_path")), dtype=float)
    checker = planning_checker(with_safety(scenario, result["timing_margins"]))
    confirmation = {k: result[k] for k in ("reached", "reason", "level", "vehicle", "controller", "target", "flights",
                                           "successes", "success", "wilson_low", "wilson_high", "round")}
    meta = {"swarmpath": __version__, "seed": b.seed, "planner": b.planner_options, "safety": result["margins"],
            "timing_margins": result["timing_margins"], "robust": confirmation}
    plan, _, _ = schedule(Plan(scenario=scenario.name, waypoints=W, meta=meta), checker, profile=b.profile)
    files = [out / "plan.json", out / "robust.json"]
    save_plan(files[0], plan)
    write_atomic(files[1], (json.dumps(result, indent=2) + "\n").encode())
    if figures:
        from swarmpath.plots.robust import robust_figures

        files += robust_figures(result["rounds"], out, title=f"{scenario.name}, {b.level}", allowance=b.allowance)
    return files
