"""Maps nobody tuned for (issue 11): generated scenarios, and what the pipeline makes of them.

Every generated map promises passages at least ``2 * (min_separation + mav_radius)`` wide
from each start to a goal area; the generator's own promise is checked here
independently, and small generated cases go through the pipeline's stages (plan,
shortcut, minimise, timing with one profile each) and verify's checks. Each must end as
a certified plan or a clean one-line error naming its reason, never as an internal error,
an infeasible plan or a traceback. Fixed seeds; small maps and teams keep it to about a
minute.
"""

import json
import sys

import numpy as np
import pytest
import shapely
import yaml

from conftest import ROOT
from swarmpath.scenario.generate import (
    FAMILIES,
    is_passable,
    passage_scenario,
    random_scenario,
    required_width,
    warehouse_scenario,
)
from swarmpath.pipeline import check_start
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_fuzz import PROFILES, case_mapping, run_case  # noqa: E402

#: small enough for a test: maps 10-16 m, 2-5 MAVs
SMALL = {"size": (10.0, 16.0), "mavs": (2, 5)}


@pytest.mark.parametrize("family", FAMILIES)
def test_generated_maps_load_and_keep_their_promise(family):
    seen_los, seen_radius0, seen_flush = set(), False, False
    for seed in range(12):
        m = random_scenario(np.random.default_rng(seed), family=family, mavs=(2, 12))
        scn = check_start(scenario_from_mapping(m))  # the start is feasible, or this raises
        assert 2 <= scn.n <= 12 and 0 <= scn.team.mav_radius <= 0.3
        assert is_passable(m)
        goals = scn.world.goal_areas
        assert 1 <= len(goals) <= 3
        fw, fh = scn.camera.footprint
        assert all(shapely.Polygon(g).area >= scn.n * fw * fh - 1e-9 for g in goals)
        seen_los.add(scn.constraints.line_of_sight)
        seen_radius0 |= scn.team.mav_radius == 0
        box = shapely.box(*scn.world.bounds).boundary
        seen_flush |= any(shapely.Polygon(o).intersects(box) for o in scn.world.obstacles)
    assert seen_los == {True, False} and seen_radius0 and seen_flush


def test_same_seed_same_map_and_families_differ():
    a = random_scenario(np.random.default_rng(7))
    assert a == random_scenario(np.random.default_rng(7))
    assert a != random_scenario(np.random.default_rng(8))


def test_polygon_maps_have_every_kind_of_obstacle():
    """Non-convex, touching or overlapping pairs, and obstacles flush with the bounds."""
    concave = touching = flush = 0
    for seed in range(6):
        m = random_scenario(np.random.default_rng(seed), family="polygons")
        polys = [shapely.Polygon(o) for o in m["world"]["obstacles"]]
        box = shapely.box(*m["world"]["bounds"]).boundary
        concave += sum(p.convex_hull.area > p.area + 1e-6 for p in polys)
        flush += sum(p.intersects(box) for p in polys)
        tree = shapely.STRtree(polys)
        touching += sum(len(tree.query(p, predicate="intersects")) > 1 for p in polys)
    assert concave and touching and flush


def test_is_passable_sees_a_closed_door():
    team = {"n": 4, "mav_radius": 0.1, "min_separation": 0.5, "max_range": 3.0, "line_of_sight": True,
            "footprint": [1.0, 1.0]}
    m = passage_scenario(np.random.default_rng(3), team=team, bounds=(0, 0, 20, 12), walls=1, goals=1)
    assert is_passable(m)
    assert not is_passable(m, width=3 * required_width(0.5, 0.1))  # doors are only a little wider
    xs = [p[0] for o in m["world"]["obstacles"] for p in o]
    closed = dict(m, world=dict(m["world"], obstacles=m["world"]["obstacles"] + [
        [[min(xs), 0.0], [max(xs), 0.0], [max(xs), 12.0], [min(xs), 12.0]]]))
    assert not is_passable(closed)


def test_warehouse_aisles_are_a_little_wider_than_the_team_needs():
    team = {"n": 6, "mav_radius": 0.15, "min_separation": 0.5, "max_range": 4.0, "line_of_sight": True,
            "footprint": [1.0, 1.0]}
    m = warehouse_scenario(np.random.default_rng(0), team=team, aisle=1.5)
    width = required_width(0.5, 0.15)
    assert is_passable(m, width) and not is_passable(m, 1.5 + 0.01)
    with pytest.raises(ValueError, match="narrower than the required width"):
        warehouse_scenario(np.random.default_rng(0), team=team, aisle=1.2)


def test_warehouse_scenario_file():
    path = ROOT / "benchmarks" / "scenarios" / "warehouse.yaml"
    scn = load_scenario(path)
    assert scn.world.bounds == (0.0, 0.0, 40.0, 25.0) and scn.n == 6 and scn.team.mav_radius == 0.15
    assert scn.constraints.line_of_sight and len(scn.world.goal_areas) == 2 and len(scn.world.obstacles) >= 12
    assert is_passable(yaml.safe_load(path.read_text()))


def _clean(outcome) -> bool:
    """A certified plan, or one line naming its reason (the budget: planner.iterations)."""
    if outcome.kind == "certified":
        return True
    return outcome.kind.startswith("error: ") and "\n" not in outcome.message and (
        outcome.kind != "error: budget" or "planner.iterations=" in outcome.message)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("family", FAMILIES)
def test_pipeline_on_generated_maps(family, seed):
    profile = PROFILES[(seed + FAMILIES.index(family)) % len(PROFILES)]
    (outcome,) = run_case(case_mapping(family, seed, **SMALL), seed, profiles=(profile,))
    assert _clean(outcome), (outcome.kind, outcome.message)
    assert outcome.kind == "certified", outcome.message  # passages are wide enough: the goal is reached


def test_cli_run_on_a_generated_file(tmp_path, cli):
    """The command line on a generated scenario file: a verified plan, exit 0."""
    path = tmp_path / "warehouse-1.yaml"
    path.write_text(yaml.safe_dump(case_mapping("warehouse", 1, **SMALL), default_flow_style=None))
    out = cli("run", path, "--out", tmp_path, "--seed", "1", "--profile", "blend", "--no-figure")
    assert out.returncode == 0, out.stderr
    check = cli("verify", path, tmp_path / "plan.json", "--json")
    assert check.returncode == 0 and json.loads(check.stdout)["feasible"], check.stdout[-500:]


def test_a_timeout_landing_in_compiled_code_counts_as_a_timeout():
    # The CPU timer's handler raises while Numba calls into Python: it returns a
    # SystemError whose context is the timeout (passages maps of 32-40 MAVs did).
    import bench_fuzz

    try:
        try:
            raise bench_fuzz._Timeout()
        except bench_fuzz._Timeout:
            raise SystemError("CPUDispatcher(<function solve>) returned a result with an exception set")
    except SystemError as exc:
        assert bench_fuzz.classify(exc) == ("timeout", "timeout")
    assert bench_fuzz.classify(SystemError("other"))[0] == "traceback"
