"""The engines fly on chunk by chunk (a mission re-plans between chunks) as they fly in one go,
and the compiled stepper flies what RotorPy's per-MAV stepper flies, chunk by chunk, losses too."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from swarmpath.simulation import rotorpy_adapter as adapter  # noqa: E402
from swarmpath.simulation.options import CONTROLLERS  # noqa: E402

#: m, m/s: the compiled engine against RotorPy's per-MAV code, the same discrete system (RK4 on
#: RotorPy's equations) in the same floating-point operations but for summation order; measured
#: 4e-15 m (tests/simulation/test_compiled.py flies whole flights to the same bound)
SAME = 1e-9
CHUNKS = ((0, 7), (7, 150), (150, 151), (151, 300))  # a one-step chunk, a chunk across the wind step


def reference(t):
    """Two MAVs: one accelerating along x, one circling, at 2 m altitude; (m, 2, 3) per key."""
    flat = {key: np.zeros((t.size, 2, 3)) for key in adapter.FLAT_KEYS}
    flat["x"][:, 0, 0] = 0.2 * t ** 2
    flat["x_dot"][:, 0, 0] = 0.4 * t
    flat["x_ddot"][:, 0, 0] = 0.4
    w = 0.5
    flat["x"][:, 1, :2] = np.stack([np.cos(w * t), np.sin(w * t)], -1) + [3.0, 0.0]
    flat["x_dot"][:, 1, :2] = w * np.stack([-np.sin(w * t), np.cos(w * t)], -1)
    flat["x_ddot"][:, 1, :2] = -w ** 2 * np.stack([np.cos(w * t), np.sin(w * t)], -1)
    flat["x_dddot"][:, 1, :2] = w ** 3 * np.stack([np.sin(w * t), -np.cos(w * t)], -1)
    flat["x_ddddot"][:, 1, :2] = w ** 4 * np.stack([np.cos(w * t), np.sin(w * t)], -1)
    flat["x"][..., 2] = 2.0
    flat["x"][:, 1, 0] -= 1.0  # start the circle at (3, 0)
    return flat


def windy(m):
    """A gusting wind (m - 1, 2, 3) m/s, stepping up half-way (a mission's wind event)."""
    s = np.arange(m - 1) * 0.01
    wind = np.zeros((m - 1, 2, 3))
    wind[:, 0, 0] = 0.8 * np.sin(2.0 * s)
    wind[:, 1, 1] = -0.5 + 0.4 * np.cos(3.0 * s + 1.0)
    wind[150:, :, 1] += 2.0
    return wind


def fly(make, controller, start, masses, t, flat, wind, chunks):
    stepper = make("crazyflie", controller, start, masses, dt=0.01)
    out = [stepper.advance(t[a:b + 1], {k: v[a:b + 1] for k, v in flat.items()}, wind[a:b]) for a, b in chunks]
    return np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out]), stepper.lost_at


def setup():
    t = np.arange(301) * 0.01
    flat = reference(t)
    start = flat["x"][0].copy()
    start[:, :2] += [[0.03, -0.02], [0.0, 0.04]]
    return t, flat, windy(t.size), start, np.array([1.05, 0.97])


@pytest.mark.parametrize("engine", ["compiled", "per-mav", "batched"])
def test_flying_in_chunks_is_flying_at_once(engine):
    if engine == "batched" and not adapter.has_batched():
        pytest.skip("torch not installed")
    t, flat, wind, start, masses = setup()
    make = {"compiled": adapter.CompiledStepper, "per-mav": adapter.PerMAVStepper,
            "batched": adapter.BatchedStepper}[engine]
    X, V, _ = fly(make, "integral", start, masses, t, flat, wind, ((0, 300),))
    Xc, Vc, lost = fly(make, "integral", start, masses, t, flat, wind, CHUNKS)
    assert np.array_equal(Xc, X) and np.array_equal(Vc, V)  # bitwise: the state carried is the whole state
    assert np.all(np.isinf(lost))
    assert np.abs(X[-1, :, :2] - flat["x"][-1, :, :2]).max() < 0.2  # and it flew the reference


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_compiled_stepper_flies_what_rotorpy_flies_chunk_by_chunk(controller):
    t, flat, wind, start, masses = setup()
    X, V, lost = fly(adapter.CompiledStepper, controller, start, masses, t, flat, wind, CHUNKS)
    Xr, Vr, lost_r = fly(adapter.PerMAVStepper, controller, start, masses, t, flat, wind, CHUNKS)
    assert np.abs(X - Xr).max() < SAME and np.abs(V - Vr).max() < SAME
    assert np.all(np.isinf(lost)) and np.all(np.isinf(lost_r))
    calm = fly(adapter.CompiledStepper, controller, start, masses, t, flat, np.zeros_like(wind), CHUNKS)[0]
    assert np.abs(calm - X).max() > 0.01  # the wind moved them: the comparison is not of two calm flights


def test_a_mav_lost_in_a_chunk_is_held_as_rotorpy_holds_it():
    t, flat, wind, start, _ = setup()
    start[1, 1] -= 19.9  # MAV 1 starts 19.9 m off its circle and overshoots past 20 m
    masses = np.array([1.0, 0.7])
    chunks = CHUNKS[:3] + ((151, 200), (200, 260), (260, 300))
    X, V, lost = fly(adapter.CompiledStepper, "integral", start, masses, t, flat, wind, chunks)
    Xr, Vr, lost_r = fly(adapter.PerMAVStepper, "integral", start, masses, t, flat, wind, chunks)
    assert np.isinf(lost[0]) and np.isfinite(lost[1]) and np.array_equal(lost, lost_r)
    k = int(np.searchsorted(t, lost[1])) - 1  # the first sample (of t[1:]) out of control
    assert any(a + 1 < k + 1 < b for a, b in chunks[:-1])  # lost inside a chunk, held over the chunks after it
    assert np.abs(X - Xr).max() < SAME and np.abs(V - Vr).max() < SAME
    assert np.all(X[k:, 1] == X[k - 1, 1]) and np.all(V[k:, 1] == 0.0)
    assert np.abs(X[k - 1, 1] - flat["x"][k, 1]).max() <= adapter.MAX_POSITION_ERROR  # held where it was in control
