"""The tracking controller: RotorPy's SE3Control fed the whole reference, and integral action."""

import numpy as np
import pytest

from conftest import make_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.simulation import Disturbance, simulate_team
from swarmpath.timing.parametrise import parametrise

pytest.importorskip("rotorpy")

from swarmpath.simulation.control import Integral, TrackingControl, thrust_rates  # noqa: E402


def hover():
    """Two MAVs holding still for 12 s (a 5 cm move, then a hover)."""
    scenario = make_scenario(world={"bounds": [0, 0, 6, 6], "obstacles": []}, team={"start": [[2, 2], [2, 4]]})
    W = np.array([[[2, 2], [2, 4]], [[2.05, 2], [2.05, 4]]], float)
    return scenario, parametrise(W, FeasibilityChecker(scenario), profile="snap").path


def test_thrust_rates_match_finite_differences_of_the_thrust_direction():
    t = np.linspace(0, 2, 2001)
    acc = np.stack([np.sin(3 * t), 0.5 * np.cos(2 * t), 0.2 * t], axis=-1)
    jerk = np.stack([3 * np.cos(3 * t), -np.sin(2 * t), 0.2 + 0 * t], axis=-1)
    snap = np.stack([-9 * np.sin(3 * t), -2 * np.cos(2 * t), 0 * t], axis=-1)
    w, alpha = thrust_rates(acc, jerk, snap)
    a = acc + [0, 0, 9.81]
    z = a / np.linalg.norm(a, axis=-1, keepdims=True)
    dz = np.gradient(z, t, axis=0)
    assert np.allclose(np.cross(w, z)[5:-5], dz[5:-5], atol=1e-5)  # z' = w x z
    assert np.allclose(np.gradient(w, t, axis=0)[5:-5], alpha[5:-5], atol=1e-4)


def test_integral_term_removes_a_constant_wind_offset():
    scenario, path = hover()
    wind = Disturbance(wind=(3.0, 0.0))
    tail = slice(-100, None)  # the last second of 12
    plain = simulate_team(scenario, path, disturbance=wind, controller="plain", engine="per-mav", t_extra=12.0)
    integral = simulate_team(scenario, path, disturbance=wind, controller="integral", engine="per-mav", t_extra=12.0)
    # RotorPy's controller: a steady offset of about 3.7 cm per m/s, downwind
    offset = plain.tracking_error[tail].mean()
    assert 0.09 < offset < 0.13
    assert (plain.positions[tail, :, 0] - plain.planned[tail, :, 0]).min() > 0
    assert integral.tracking_error[tail].max() < 0.005


def test_integral_is_clamped_and_paused_far_from_the_reference():
    from swarmpath.simulation.rotorpy_adapter import vehicle_params

    c = TrackingControl(vehicle_params("crazyflie"), integral=Integral(ki=(2.0, 2.0, 2.0), limit=1.0, window=0.5))
    ref = {"x": np.zeros(3), "x_dot": np.zeros(3), "x_ddot": np.zeros(3), "x_dddot": np.zeros(3),
           "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0}
    state = {"x": np.array([0.3, 0.0, 0.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
             "rotor_speeds": np.full(4, 1800.0)}
    for k in range(1000):  # 10 s at 0.3 m: 2 * 0.3 * 10 = 6 m/s^2 unclamped
        c.update(0.01 * k, state, ref)
    assert np.allclose(2.0 * c._sum, [1.0, 0, 0])  # clamped at the limit
    far = dict(state, x=np.array([-0.8, 0.0, 0.0]))
    c.update(10.0, far, ref)
    assert np.allclose(2.0 * c._sum, [1.0, 0, 0])  # not integrated beyond the window
