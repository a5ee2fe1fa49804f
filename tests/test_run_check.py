"""``run --check N`` / ``api.run(..., check=N)``: N draws of the run's level flown through the
timed plan once it is made, counted in ``meta.flight.check`` and the summary's flight line;
the same count as the saved plan's draws flown again by ``api.check``; none by default."""

import json

import pytest
import yaml

import swarmpath
from conftest import scenario_dict
from swarmpath.cli import main
from swarmpath.stats import wilson

pytest.importorskip("rotorpy")


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    path = tmp_path_factory.mktemp("box") / "box.yaml"
    path.write_text(yaml.safe_dump(scenario_dict()))
    return path


@pytest.mark.slow
def test_run_check_counts_the_draws_of_the_level_the_plan_flies(box, tmp_path, capsys):
    out = tmp_path / "checked"
    assert main(["run", str(box), "--out", str(out), "--no-figure", "--level", "moderate", "--check", "4",
                 "--seed", "3"]) == 0
    line = next(row for row in capsys.readouterr().out.splitlines() if row.startswith("flight:"))
    flight = json.loads((out / "plan.json").read_text())["meta"]["flight"]
    check = flight["check"]
    assert flight["level"] == "moderate" and check["flights"] == 4 and check["seed"] == 3
    assert (check["wilson_low"], check["wilson_high"]) == pytest.approx(wilson(check["successes"], 4))
    assert f"checked: {check['successes']}/4 flights succeeded (95 % Wilson interval " in line and "seed 3)" in line
    # the saved plan's own pieces, flown again with the same draws: the same count
    scenario = swarmpath.load_scenario(str(box))
    again = swarmpath.check(scenario, swarmpath.load_plan(out / "plan.json", scenario), level="moderate", flights=4,
                            seed=3)
    assert again.successes == check["successes"]


@pytest.mark.slow
def test_the_api_flies_the_check_when_it_times_the_run(box):
    scenario = swarmpath.load_scenario(str(box))
    seen = []
    timed = swarmpath.time(scenario, swarmpath.run(scenario, level="calm", check=2),
                           progress=lambda done, ok: seen.append((done, ok)))
    check = timed.plan.meta["flight"]["check"]
    assert (check["flights"], check["successes"], check["seed"]) == (2, 2, 0) and seen == [(1, 1), (2, 2)]


def test_no_check_by_default_and_bad_counts(box, tmp_path, capsys):
    assert main(["run", str(box), "--out", str(tmp_path / "plain"), "--no-figure"]) == 0
    assert "checked:" not in capsys.readouterr().out
    assert "check" not in json.loads((tmp_path / "plain" / "plan.json").read_text())["meta"]["flight"]
    scenario = swarmpath.load_scenario(str(box))
    for bad in (-1, 1.5, True):
        with pytest.raises(swarmpath.SwarmpathError, match="^check must be a whole number") as info:
            swarmpath.run(scenario, check=bad)
        assert info.value.keys == ("check",)
    assert main(["run", str(box), "--out", str(tmp_path / "bad"), "--check", "-2"]) == 2
    assert "--check must be a whole number of flights >= 0 (got -2)" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
