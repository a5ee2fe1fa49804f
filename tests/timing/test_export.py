"""Exports reload into the same trajectory (within 1 mm at the samples)."""

import numpy as np
import pytest

from conftest import ROOT
from swarmpath.errors import SwarmpathError
from swarmpath.export import export
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.parametrise import parametrise


@pytest.fixture(scope="module", params=["blend", "smooth", "stop"])
def timed(request):
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    W = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn).waypoints
    return scn, parametrise(W, FeasibilityChecker(scn), profile=request.param).path


def test_csv_reproduces_positions_velocities_accelerations(tmp_path, timed):
    scn, path = timed
    files = export(path, "csv", tmp_path, altitude=scn.motion.altitude)
    assert [f.name for f in files] == ["mav0.csv", "mav1.csv", "mav2.csv"]
    for i, f in enumerate(files):
        assert f.read_text().splitlines()[0] == "t,x,y,z,vx,vy,vz,ax,ay,az"
        data = np.loadtxt(f, delimiter=",", skiprows=1)
        t = data[:, 0]
        assert np.allclose(np.diff(t), 0.05) and t[-1] >= path.duration
        assert np.abs(data[:, 1:3] - path.evaluate(t)[:, i]).max() < 1e-3
        assert np.abs(data[:, 4:6] - path.evaluate(t, 1)[:, i]).max() < 1e-3
        assert np.all(data[:, 3] == scn.motion.altitude)


def test_mrs_lines_at_fixed_dt(tmp_path, timed):
    scn, path = timed
    files = export(path, "mrs", tmp_path, altitude=scn.motion.altitude, dt=0.2)
    assert files[0].name == "uav1.txt"
    for i, f in enumerate(files):
        data = np.loadtxt(f, delimiter=",", ndmin=2)
        assert data.shape[1] == 4  # x, y, z, heading
        t = 0.2 * np.arange(len(data))
        assert np.abs(data[:, :2] - path.evaluate(t)[:, i]).max() < 1e-3
        assert np.all(data[:, 2] == scn.motion.altitude) and np.all(data[:, 3] == 0)


def crazyswarm_eval(table, t):
    """Evaluate a uav_trajectory table as Crazyswarm's uav_trajectory.py does."""
    ends = np.cumsum(table[:, 0])
    k = np.minimum(np.searchsorted(ends, t, side="right"), len(table) - 1)
    tau = t - (ends[k] - table[k, 0])
    powers = tau[:, None] ** np.arange(8)
    x = np.sum(table[k, 1:9] * powers, axis=1)
    y = np.sum(table[k, 9:17] * powers, axis=1)
    z = np.sum(table[k, 17:25] * powers, axis=1)
    return np.column_stack([x, y]), z


def test_crazyswarm_polynomials_reproduce_the_trajectory(tmp_path, timed):
    scn, path = timed
    files = export(path, "crazyswarm", tmp_path, altitude=scn.motion.altitude)
    header = files[0].read_text().splitlines()[0].split(",")
    assert header[0] == "Duration" and header[1:9] == [f"x^{k}" for k in range(8)] and header[-1] == "yaw^7"
    t = np.linspace(0, path.duration, 3001)
    for i, f in enumerate(files):
        table = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
        assert table.shape[1] == 33 and len(table) <= 31
        xy, z = crazyswarm_eval(table, t)
        assert np.abs(xy - path.evaluate(t)[:, i]).max() < 1e-3
        assert np.allclose(z, scn.motion.altitude)


def test_crazyswarm_refuses_more_than_31_pieces(tmp_path):
    k = np.arange(12)
    zigzag = np.stack([k * 5.0, 1.0 + (k % 2)], axis=-1)  # 11 segments of 5 m: 3 pieces each when stopping
    W = np.stack([zigzag, zigzag + [1.0, 0.0]], axis=1)
    path = parametrise(W, profile="stop", max_speed=2, max_acceleration=1).path
    with pytest.raises(SwarmpathError, match="31"):
        export(path, "crazyswarm", tmp_path, altitude=2.0)
    assert not list(tmp_path.iterdir())
    assert len(export(parametrise(W, profile="smooth", max_speed=2, max_acceleration=1).path, "crazyswarm",
                      tmp_path, altitude=2.0)) == 2
