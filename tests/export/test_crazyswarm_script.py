"""fly_crazyswarm.py flown against stand-ins of Crazyswarm2's ``crazyflie_py`` (its
``Crazyswarm``, ``uav_trajectory.Trajectory``): what it uploads where, when it starts, that it
starts with ``relative=False``, that no upload overwrites the trajectory in flight."""

import importlib.util
import json
import sys
import types

import numpy as np
import pytest

from conftest import ROOT
from firmware_oracle import positions, read_uav_trajectory
from swarmpath.export import export
from swarmpath.export.uploads import MEMORY_PIECES
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.schedule import plan_trajectory, schedule


class Trajectory:
    """uav_trajectory.Trajectory as documented: loadcsv reads the table, duration its sum."""

    def loadcsv(self, filename):
        self.table = read_uav_trajectory(filename)
        self.duration = float(self.table[:, 0].sum())


class TimeHelper:
    def __init__(self):
        self.now = 0.0

    def time(self):
        return self.now

    def sleep(self, seconds):
        self.now += max(0.0, seconds)


class Crazyflie:
    def __init__(self, cf_id, initial, clock):
        self.id, self.initialPosition, self.clock = cf_id, initial, clock
        self.slots, self.definitions, self.active, self.flown, self.log = {}, {}, None, [], []

    def uploadTrajectory(self, trajectoryId, pieceOffset, trajectory):
        n = len(trajectory.table)
        assert pieceOffset + n <= MEMORY_PIECES
        if self.active is not None:
            lo, count = self.active
            assert pieceOffset + n <= lo or pieceOffset >= lo + count, "overwrote the trajectory in flight"
        for k, row in enumerate(trajectory.table):
            self.slots[pieceOffset + k] = row
        self.definitions[trajectoryId] = (pieceOffset, n)

    def goTo(self, goal, yaw, duration, relative=False, groupMask=0):
        assert not relative
        self.active = None
        self.log.append(("goTo", *goal))

    def start(self, trajectory_id):
        self.active = offset, n = self.definitions[trajectory_id]
        self.flown.append((self.clock.now, np.array([self.slots[offset + k] for k in range(n)])))


class Server:
    def __init__(self, crazyflies, clock):
        self.crazyflies, self.log = crazyflies, []

    def takeoff(self, targetHeight, duration, groupMask=0):
        self.log.append(("takeoff", targetHeight))

    def land(self, targetHeight, duration, groupMask=0):
        self.log.append(("land", targetHeight))

    def startTrajectory(self, trajectoryId, timescale=1.0, reverse=False, relative=True, groupMask=0):
        assert relative is False and timescale == 1.0 and not reverse
        self.log.append(("start", trajectoryId))
        for cf in self.crazyflies:
            cf.start(trajectoryId)


@pytest.fixture
def crazyflie_py(monkeypatch):
    """Stand-in modules ``crazyflie_py`` and ``crazyflie_py.uav_trajectory``."""
    package = types.ModuleType("crazyflie_py")
    module = types.ModuleType("crazyflie_py.uav_trajectory")
    module.Trajectory = Trajectory
    package.Crazyswarm = None  # set per test
    package.uav_trajectory = module
    monkeypatch.setitem(sys.modules, "crazyflie_py", package)
    monkeypatch.setitem(sys.modules, "crazyflie_py.uav_trajectory", module)
    return package


@pytest.mark.parametrize("tolerance", [None, 1e-9])  # one re-fitted upload; the plan's pieces in a chain
def test_fly_crazyswarm_flies_the_plan(tmp_path, crazyflie_py, tolerance):
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    checker = FeasibilityChecker(scn)
    plan = schedule(load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn), checker, profile="snap")[0]
    path = plan_trajectory(plan, checker)[0]
    out = tmp_path / "cs"
    export(plan, "crazyswarm", out, scenario=scn, tolerance=tolerance)
    manifest = json.loads((out / "trajectories.json").read_text())

    spec = importlib.util.spec_from_file_location("fly_crazyswarm_under_test", out / "fly_crazyswarm.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    clock = TimeHelper()
    # the Crazyflies listed out of the plan's order, each standing at a MAV's start
    order = [2, 0, 1]
    cfs = [Crazyflie(10 + j, [*scn.team.start[j], 0.0], clock) for j in order]
    server = Server(cfs, clock)
    swarm = types.SimpleNamespace(allcfs=server, timeHelper=clock)
    loaded, trajectories = script.load(out)
    script.fly(swarm, loaded, trajectories)

    assert server.log[0] == ("takeoff", scn.motion.altitude) and server.log[-1][0] == "land"
    ups = manifest["uploads"]
    assert [e for e in server.log if e[0] == "start"] == [("start", up["trajectory_id"]) for up in ups]
    stated = max(manifest["distance"])
    for cf, i in zip(cfs, order):  # each flies its own MAV
        assert cf.log[0] == ("goTo", *scn.team.start[i], scn.motion.altitude)
        for k, ((began, table), up) in enumerate(zip(cf.flown, ups)):
            if up["start"] == "flying":
                assert began == pytest.approx(cf.flown[k - 1][0] + ups[k - 1]["duration"])
            t = np.linspace(0, up["duration"], 2001)
            xyz = positions(table, np.minimum(t, table[:, 0].sum()))
            assert np.linalg.norm(xyz[:, :2] - path.evaluate(up["t0"] + t)[:, i], axis=1).max() <= stated + 1e-9


def test_a_crazyflie_missing_from_a_start_stops_the_script(tmp_path, crazyflie_py):
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    checker = FeasibilityChecker(scn)
    plan = schedule(load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn), checker, profile="blend")[0]
    out = tmp_path / "cs"
    export(plan, "crazyswarm", out, scenario=scn)
    spec = importlib.util.spec_from_file_location("fly_crazyswarm_under_test", out / "fly_crazyswarm.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    clock = TimeHelper()
    cfs = [Crazyflie(j, [*scn.team.start[0], 0.0], clock) for j in range(3)]  # all at MAV 0's start
    with pytest.raises(SystemExit, match="MAV 1's start"):
        script.fly(types.SimpleNamespace(allcfs=Server(cfs, clock), timeHelper=clock), *script.load(out))
