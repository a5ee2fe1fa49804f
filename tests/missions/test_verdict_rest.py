"""At rest at the end: a MAV holding its place in gusts sways, one drifting away moves."""

import numpy as np

from swarmpath.missions.verdict import REST_SPEED, REST_WINDOW, _rest_speed
from swarmpath.simulation.flight import Flight


def flight_of(x):
    """A flight of two MAVs at 100 Hz, positions x(t) (m, 2, 3) from t."""
    t = np.arange(x.shape[0]) * 0.01
    v = np.gradient(x, t, axis=0)
    return Flight(t=t, positions=x, planned=x.copy(), velocities=v, lost_at=np.full(2, np.inf), meta={})


def test_a_sway_in_place_is_rest_and_a_slow_drift_is_not():
    t = np.arange(301) * 0.01
    x = np.zeros((t.size, 2, 3))
    # MAV 0 sways 2 cm at 2 Hz: up to 0.25 m/s from sample to sample, yet stays put
    x[:, 0, 0] = 0.02 * np.sin(2 * np.pi * 2.0 * t)
    sway = flight_of(x)
    assert np.abs(sway.velocities[:, 0, 0]).max() > 2 * REST_SPEED
    assert _rest_speed(sway, [0, 1]) < REST_SPEED / 5
    # MAV 1 drifts at 1.5 REST_SPEED for the last window
    x[:, 1, 1] = np.maximum(0.0, t - (t[-1] - REST_WINDOW)) * 1.5 * REST_SPEED
    assert abs(_rest_speed(flight_of(x), [0, 1]) - 1.5 * REST_SPEED) < 1e-9
    assert _rest_speed(flight_of(x), [0]) < REST_SPEED / 5  # only the flying MAVs count
