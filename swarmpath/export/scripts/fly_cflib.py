"""Fly a swarmpath plan with a cflib swarm: written by ``swarmpath export --format cflib``.

Reads ``trajectories.json`` and the ``cf*.csv`` tables beside this file. Crazyflie ``cf{i + 1}``
flies MAV ``i`` of the plan, over the radio URI ``uris[i]`` of trajectories.json (or of the
file given with ``--uris``, one URI a line).

Coordinates are absolute, in metres, in the scenario's frame: the positioning system (Lighthouse,
Loco, motion capture) must use that frame, and every MAV must stand below its start
(``start`` in trajectories.json) before take-off. Trajectories are started with
``relative_position=False``.

The script connects, resets the estimators, uploads the first trajectory, arms, takes off to
the plan's altitude, goes to the start, starts every trajectory together, and lands where the
plan ends. A plan of several uploads flies them in sequence: at a ``rest`` start the team holds
(a ``go_to`` where it stands) while the next goes up; a ``flying`` upload goes up into the other
half of the memory while the one before flies, and starts as it ends.

    python fly_cflib.py [--uris FILE] [--dry-run]

``--dry-run`` prints the sequence without connecting. Needs cflib (``pip install cflib``).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import cflib.crtp
from cflib.crazyflie.mem import MemoryElement, Poly4D
from cflib.crazyflie.swarm import CachedCfFactory, Swarm

HERE = Path(__file__).resolve().parent
#: Seconds to climb to the altitude, to reach the start, to hold at a stop, to land.
TAKEOFF_S, GOTO_S, HOLD_S, LAND_S = 3.0, 3.0, 1.0, 3.0
#: Bytes of one piece in the trajectory memory (struct poly4d).
PIECE_BYTES = 132


def load(folder=HERE):
    """trajectories.json and, per upload, per MAV, its (pieces, 33) table."""
    manifest = json.loads((Path(folder) / "trajectories.json").read_text(encoding="utf-8"))
    tables = [[np.loadtxt(Path(folder) / name, delimiter=",", skiprows=1, ndmin=2) for name in up["files"]]
              for up in manifest["uploads"]]
    return manifest, tables


def poly4d(table):
    """cflib's pieces of one table row by row: duration, then x, y, z and yaw coefficients."""
    return [Poly4D(float(row[0]), *(Poly4D.Poly([float(c) for c in row[1 + 8 * a:9 + 8 * a]]) for a in range(4)))
            for row in table]


def upload(scf, table, offset, trajectory_id):
    """Write one table into the trajectory memory at piece ``offset`` and define it."""
    memory = scf.cf.mem.get_mems(MemoryElement.TYPE_TRAJ)[0]
    memory.trajectory = poly4d(table)
    address = offset * PIECE_BYTES
    if address + len(table) * PIECE_BYTES > memory.size:
        raise RuntimeError(f"{scf.cf.link_uri}: {len(table)} pieces at byte {address} do not fit the "
                           f"{memory.size}-byte trajectory memory")
    if not memory.write_data_sync(start_addr=address):
        raise RuntimeError(f"{scf.cf.link_uri}: the trajectory upload failed")
    scf.cf.high_level_commander.define_trajectory(trajectory_id, address, len(table))


def arm(scf):
    scf.cf.supervisor.send_arming_request(True)


def take_off(scf, altitude):
    scf.cf.high_level_commander.takeoff(altitude, TAKEOFF_S)


def go_to(scf, x, y, z, duration):
    scf.cf.high_level_commander.go_to(x, y, z, 0.0, duration, relative=False)


def start(scf, trajectory_id):
    # absolute coordinates: relative_position=False
    scf.cf.high_level_commander.start_trajectory(trajectory_id, 1.0, relative_position=False)


def land(scf):
    scf.cf.high_level_commander.land(0.0, LAND_S)


def stop(scf):
    scf.cf.high_level_commander.stop()


def fly(swarm, manifest, tables, uris, clock=time):
    """The whole mission on an open ``Swarm``; ``clock`` gives ``monotonic`` and ``sleep``."""
    z = manifest["altitude"]
    ups = manifest["uploads"]

    def each(*columns):
        return {uri: [column[i] for column in columns] for i, uri in enumerate(uris)}

    def wait_until(t):
        clock.sleep(max(0.0, t - clock.monotonic()))

    def put(k):
        swarm.parallel_safe(upload, args_dict=each(tables[k], [ups[k]["offset"]] * len(uris),
                                                   [ups[k]["trajectory_id"]] * len(uris)))

    put(0)
    swarm.parallel_safe(arm)
    swarm.parallel_safe(take_off, args_dict=each([z] * len(uris)))
    clock.sleep(TAKEOFF_S + 0.5)
    start_xy = manifest["start"]
    swarm.parallel_safe(go_to, args_dict=each([p[0] for p in start_xy], [p[1] for p in start_xy], [z] * len(uris),
                                              [GOTO_S] * len(uris)))
    clock.sleep(GOTO_S + 0.5)
    ends = clock.monotonic()  # when the upload in flight ends
    for k, up in enumerate(ups):
        wait_until(ends)
        if up["start"] == "rest":  # the team stopped where the last upload ended: hold it there
            at = up["at"]
            swarm.parallel_safe(go_to, args_dict=each([p[0] for p in at], [p[1] for p in at], [z] * len(uris),
                                                      [HOLD_S] * len(uris)))
            put(k)
        swarm.parallel_safe(start, args_dict=each([up["trajectory_id"]] * len(uris)))
        ends = clock.monotonic() + up["duration"]
        print(f"upload {k + 1}/{len(ups)}: plan time {up['t0']:.2f} to {up['t1']:.2f} s")
        if k + 1 < len(ups) and ups[k + 1]["start"] == "flying":  # beside this one, while it flies
            put(k + 1)
            if clock.monotonic() > ends:
                print(f"warning: upload {k + 2} was not up before upload {k + 1} ended; the team held its end",
                      file=sys.stderr)
    wait_until(ends + 0.5)
    swarm.parallel_safe(land)
    clock.sleep(LAND_S + 0.5)
    swarm.parallel_safe(stop)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uris", help="a file of radio URIs, one a line, in MAV order (default: trajectories.json)")
    parser.add_argument("--dry-run", action="store_true", help="print the sequence without connecting")
    args = parser.parse_args(argv)
    manifest, tables = load()
    uris = manifest["uris"]
    if args.uris:
        uris = [line.strip() for line in Path(args.uris).read_text().splitlines() if line.strip()]
    if len(uris) != manifest["mavs"]:
        sys.exit(f"{len(uris)} radio URIs for {manifest['mavs']} MAVs")
    print(f"{manifest['scenario']}: {manifest['mavs']} Crazyflies, {len(manifest['uploads'])} uploads, "
          f"{manifest['duration']:.1f} s at {manifest['altitude']:g} m; {manifest['frame']}")
    if args.dry_run:
        for k, up in enumerate(manifest["uploads"]):
            print(f"  upload {k + 1}: {up['start']:8s} t = {up['t0']:.2f} to {up['t1']:.2f} s, {up['pieces']} pieces "
                  f"at piece {up['offset']}, trajectory {up['trajectory_id']}")
        return 0
    cflib.crtp.init_drivers()
    with Swarm(uris, factory=CachedCfFactory(rw_cache=str(HERE / "cache"))) as swarm:
        swarm.reset_estimators()
        fly(swarm, manifest, tables, uris)
    return 0


if __name__ == "__main__":
    sys.exit(main())
