"""The engines fly on chunk by chunk (a mission re-plans between chunks) as they fly in one go."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from swarmpath.simulation import rotorpy_adapter as adapter  # noqa: E402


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
    flat["x"][..., 2] = 2.0
    flat["x"][:, 1, 0] -= 1.0  # start the circle at (3, 0)
    return flat


@pytest.mark.parametrize("engine", ["per-mav", "batched"])
def test_flying_in_chunks_is_flying_at_once(engine):
    if engine == "batched" and not adapter.has_batched():
        pytest.skip("torch not installed")
    t = np.arange(301) * 0.01
    flat = reference(t)
    wind = np.zeros((300, 2, 3))
    wind[150:, :, 1] = 2.0  # a wind step half-way
    start = flat["x"][0].copy()
    start[:, :2] += [[0.03, -0.02], [0.0, 0.04]]
    make = adapter.PerMAVStepper if engine == "per-mav" else adapter.BatchedStepper
    whole = make("crazyflie", "integral", start, np.array([1.05, 0.97]), dt=0.01)
    X, V = whole.advance(t, flat, wind)
    parts = make("crazyflie", "integral", start, np.array([1.05, 0.97]), dt=0.01)
    out = []
    for a, b in ((0, 7), (7, 150), (150, 151), (151, 300)):
        out.append(parts.advance(t[a:b + 1], {k: v[a:b + 1] for k, v in flat.items()}, wind[a:b]))
    assert np.array_equal(np.concatenate([o[0] for o in out]), X)
    assert np.array_equal(np.concatenate([o[1] for o in out]), V)
    assert np.abs(X[-1, :, :2] - flat["x"][-1, :, :2]).max() < 0.2  # and it flew the reference
