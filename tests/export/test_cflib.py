"""``export --format cflib``: packed by cflib into the trajectory memory, and fly_cflib.py flown
against a Swarm of stand-ins that keep what cflib would send (no radio, no hardware)."""

import importlib.util
import json
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import ROOT
from firmware_oracle import positions, unpack_poly4d
from swarmpath.errors import SwarmpathError
from swarmpath.export import export
from swarmpath.export.crazyflie import pack, radio_uris
from swarmpath.export.uploads import MEMORY_BYTES, PIECE_BYTES
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.schedule import plan_trajectory, schedule

cflib = pytest.importorskip("cflib")
from cflib.crazyflie.mem import MemoryElement, TrajectoryMemory  # noqa: E402


@pytest.fixture(scope="module")
def corridor():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    checker = FeasibilityChecker(scn)
    return scn, checker, schedule(load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn), checker,
                                  profile="snap")[0]


def test_pack_is_cflibs_poly4d_layout():
    table = np.zeros((3, 33))
    table[:, 0] = [0.5, 1.0, 2.0]
    table[:, 1:] = np.arange(32) / 8.0
    data = pack(table)
    assert len(data) == 3 * PIECE_BYTES
    assert np.array_equal(unpack_poly4d(data), table.astype(np.float32))


def load_script(folder):
    spec = importlib.util.spec_from_file_location("fly_cflib_under_test", folder / "fly_cflib.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # imports cflib; connects nothing
    return module


class Clock:
    def __init__(self):
        self.now = 0.0

    def monotonic(self):
        return self.now

    def sleep(self, seconds):
        self.now += max(0.0, seconds)


class Memory:
    """The memory handler cflib's TrajectoryMemory writes through: an image of the firmware's
    4096 bytes. Writing over the trajectory being flown (or held at its end) is an error."""

    def __init__(self, crazyflie):
        self.image = bytearray(MEMORY_BYTES)
        self.crazyflie = crazyflie

    def write(self, memory, address, data, flush_queue=False):
        active = self.crazyflie.active
        if active is not None:
            lo, hi = active[0], active[0] + active[1] * PIECE_BYTES
            assert address + len(data) <= lo or address >= hi, "overwrote the trajectory in flight"
        self.image[address:address + len(data)] = data
        memory.write_done(memory, address)


class Crazyflie:
    """What fly_cflib.py uses of a SyncCrazyflie's ``cf``, recording every command."""

    def __init__(self, uri, clock):
        self.link_uri, self.clock = uri, clock
        self.log, self.definitions, self.active, self.flown = [], {}, None, []
        self.handler = Memory(self)
        self.memory = TrajectoryMemory(id=0, type=MemoryElement.TYPE_TRAJ, size=MEMORY_BYTES, mem_handler=self.handler)
        self.mem = SimpleNamespace(get_mems=lambda kind: (self.memory,) if kind == MemoryElement.TYPE_TRAJ else ())
        self.supervisor = SimpleNamespace(send_arming_request=lambda arm: self.log.append(("arm", arm)))
        self.high_level_commander = self

    def define_trajectory(self, trajectory_id, offset, n_pieces, type=0):
        self.definitions[trajectory_id] = (offset, n_pieces)

    def start_trajectory(self, trajectory_id, time_scale=1.0, relative_position=False, relative_yaw=False,
                         reversed=False, group_mask=0):
        assert relative_position is False and time_scale == 1.0 and not reversed
        self.active = self.definitions[trajectory_id]
        offset, n = self.active
        self.flown.append((self.clock.now, unpack_poly4d(bytes(self.handler.image[offset:offset + n * PIECE_BYTES]))))
        self.log.append(("start", trajectory_id))

    def go_to(self, x, y, z, yaw, duration_s, relative=False, linear=False, group_mask=0):
        assert not relative
        self.active = None  # the go_to's own polynomial: the memory is free
        self.log.append(("go_to", x, y, z))

    def takeoff(self, height, duration, group_mask=0, yaw=0.0):
        self.log.append(("takeoff", height))

    def land(self, height, duration, group_mask=0, yaw=0.0):
        self.log.append(("land", height))

    def stop(self, group_mask=0):
        self.log.append(("stop",))


class Swarm:
    def __init__(self, uris, clock):
        self.cfs = {uri: SimpleNamespace(cf=Crazyflie(uri, clock)) for uri in uris}

    def parallel_safe(self, func, args_dict=None):
        for uri, scf in self.cfs.items():
            func(scf, *(args_dict[uri] if args_dict else []))


@pytest.mark.parametrize("case", ["refit", "chain", "stops"])
def test_fly_cflib_uploads_starts_and_lands_flying_the_plan(tmp_path, corridor, zigzag, case):
    scn, checker, plan = zigzag if case == "stops" else corridor
    out = tmp_path / "cflib"
    exported = export(plan, "cflib", out, scenario=scn, tolerance=1e-9 if case == "chain" else None)
    manifest = json.loads((out / "trajectories.json").read_text())
    kinds = [up["start"] for up in manifest["uploads"]]
    assert {"refit": ["takeoff"], "chain": ["takeoff"] + ["flying"] * (len(kinds) - 1)}.get(case, kinds) == kinds
    if case == "stops":
        assert "rest" in kinds
    assert all(up["packed_bytes"] == up["pieces"] * PIECE_BYTES <= MEMORY_BYTES for up in manifest["uploads"])
    assert "packed by cflib" in exported.summary
    path = plan_trajectory(plan, checker)[0]

    script = load_script(out)
    assert "cflib" in sys.modules and script.PIECE_BYTES == PIECE_BYTES
    loaded, tables = script.load(out)
    clock = Clock()
    swarm = Swarm(manifest["uris"], clock)
    script.fly(swarm, loaded, tables, manifest["uris"], clock=clock)

    stated = max(manifest["distance"])
    for i, uri in enumerate(manifest["uris"]):
        cf = swarm.cfs[uri].cf
        kinds = [entry[0] for entry in cf.log]
        assert kinds[:2] == ["arm", "takeoff"] and cf.log[1][1] == scn.motion.altitude
        assert cf.log[2] == ("go_to", *scn.team.start[i], scn.motion.altitude)
        assert kinds[-2:] == ["land", "stop"] and kinds.count("start") == len(manifest["uploads"])
        # what each start flew, read back from the memory image, against the plan
        ups = manifest["uploads"]
        for k, ((began, table), up) in enumerate(zip(cf.flown, ups)):
            if up["start"] == "flying":  # started the instant the one before ended
                assert began == pytest.approx(cf.flown[k - 1][0] + ups[k - 1]["duration"])
            elif up["start"] == "rest":  # after the one before, held where it stopped
                assert began >= cf.flown[k - 1][0] + ups[k - 1]["duration"]
            t = np.linspace(0, up["duration"], 2001)
            xyz = positions(table, np.minimum(t, table[:, 0].sum()))
            assert np.linalg.norm(xyz[:, :2] - path.evaluate(up["t0"] + t)[:, i], axis=1).max() <= stated + 1e-6
            assert np.allclose(xyz[:, 2], scn.motion.altitude)


def test_the_script_reads_uris_from_a_template_or_a_file(tmp_path):
    assert radio_uris(None, 2) == ["radio://0/80/2M/E7E7E7E701", "radio://0/80/2M/E7E7E7E702"]
    assert radio_uris("radio://0/{id}0/2M", 2) == ["radio://0/10/2M", "radio://0/20/2M"]
    f = tmp_path / "uris.txt"
    f.write_text("radio://0/80/2M/A\n\nradio://0/80/2M/B\n")
    assert radio_uris(str(f), 2) == ["radio://0/80/2M/A", "radio://0/80/2M/B"]
    with pytest.raises(SwarmpathError, match="needs 3 different"):
        radio_uris(str(f), 3)
    with pytest.raises(SwarmpathError, match="cannot read"):
        radio_uris(str(tmp_path / "none.txt"), 2)
    with pytest.raises(SwarmpathError, match="needs 2 different"):
        radio_uris(["a", "a"], 2)


def test_export_plan_of_the_api_writes_the_cflib_folder(tmp_path, corridor):
    import swarmpath

    scn, checker, plan = corridor
    uris = [f"radio://0/80/2M/E7E7E7E7{k}" for k in "ABC"]
    files = swarmpath.export_plan(scn, plan, tmp_path / "cf", format="cflib", uris=uris)
    assert {f.name for f in files} >= {"cf1.csv", "cf2.csv", "cf3.csv", "trajectories.json", "fly_cflib.py"}
    assert json.loads((tmp_path / "cf" / "trajectories.json").read_text())["uris"] == uris
    # waypoints alone are timed with snap first, as the API's other functions do
    files = swarmpath.export_plan(scn, plan.waypoints, tmp_path / "wp", format="crazyswarm")
    assert json.loads((tmp_path / "wp" / "trajectories.json").read_text())["profile"] == "snap"
    with pytest.raises(swarmpath.SwarmpathError, match="uris go with format cflib only"):
        swarmpath.export_plan(scn, plan, tmp_path / "x", format="crazyswarm", uris=uris)
    assert not (tmp_path / "x").exists()
