"""A mission flies the same in every engine: the compiled stepper (``auto``), RotorPy's per-MAV
stepper and its batched one end a small mission (light wind; an obstacle across the route, a
loss, a wind event) with the same re-plans and the same verdict, on flights that agree to
round-off."""

import numpy as np
import pytest

import swarmpath
from swarmpath.scenario.io import scenario_from_mapping
from test_mission import STRIP

pytest.importorskip("rotorpy")

#: m: compiled against per-MAV, the same discrete system but for summation order (measured
#: 4e-15 m on whole flights); the batched engine packs RotorPy's derivative in float32 (1e-6 m)
SAME = {"per-mav": 1e-9, "batched": 1e-5}
#: an obstacle across the route 4 m ahead of the team when it is solid (full re-plan), a loss
#: the rest can take (kept), a cross wind (kept)
EVENTS = [{"t": 2.0, "kind": "obstacle", "warning": 1.5,
           "polygon": [[8.42, 2.54], [9.62, 2.54], [9.62, 5.54], [8.42, 5.54]]},
          {"t": 2.5, "kind": "lose", "mav": 0},
          {"t": 3.0, "kind": "wind", "wind": [0.0, 1.5], "duration": 3.0}]


@pytest.mark.parametrize("engine, kind", [("auto", "CompiledStepper"), ("compiled", "CompiledStepper"),
                                          ("per-mav", "PerMAVStepper"), ("reference", "PerfectTracking")])
def test_auto_steps_a_mission_in_the_compiled_engine(engine, kind):
    from swarmpath.missions.loop import MissionOptions, stepper_for

    stepper = stepper_for(engine, MissionOptions(), np.zeros((4, 3)), np.ones(4))
    assert type(stepper).__name__ == kind and stepper.lost_at.shape == (4,)


def test_an_unknown_engine_is_named():
    from swarmpath.errors import SwarmpathError
    from swarmpath.missions.loop import MissionOptions, stepper_for

    with pytest.raises(SwarmpathError, match="engine must be one of"):
        stepper_for("warp", MissionOptions(), np.zeros((1, 3)), np.ones(1))


@pytest.mark.slow
def test_a_mission_ends_the_same_in_every_engine():
    from swarmpath.simulation.rotorpy_adapter import has_batched

    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    engines = ["auto", "per-mav"] + (["batched"] if has_batched() else [])
    results = {e: swarmpath.mission(scenario, {"events": EVENTS}, level="light", seed=3, latency=0.2, engine=e)
               for e in engines}
    compiled = results["auto"]
    assert compiled.success, compiled.verdict.reasons
    assert [r.outcome for r in compiled.replans][:2] == ["replanned", "kept"]
    assert compiled.flight.tracking_error.max() > 0.01  # the wind moved them
    for engine, result in results.items():
        assert result.verdict.success and result.verdict.reasons == compiled.verdict.reasons
        assert result.verdict.coverage_value == compiled.verdict.coverage_value
        assert [(r.trigger, r.t, r.outcome, r.strategy, r.commit) for r in result.replans] == \
            [(r.trigger, r.t, r.outcome, r.strategy, r.commit) for r in compiled.replans]
        if engine != "auto":
            assert result.flight.positions.shape == compiled.flight.positions.shape
            assert np.abs(result.flight.positions - compiled.flight.positions).max() < SAME[engine]
