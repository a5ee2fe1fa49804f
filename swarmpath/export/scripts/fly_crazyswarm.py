"""Fly a swarmpath plan with Crazyswarm or Crazyswarm2: written by ``swarmpath export --format crazyswarm``.

Reads ``trajectories.json`` and the ``cf*.csv`` tables (Crazyswarm's ``uav_trajectory``
format) beside this file. MAV ``i`` of the plan is flown by the Crazyflie whose
``initialPosition`` (crazyflies.yaml) is nearest its start (``start`` in trajectories.json);
each start must have one within 0.25 m.

Coordinates are absolute, in metres, in the scenario's frame (the motion-capture or
positioning frame must be that frame). Crazyswarm's ``startTrajectory`` defaults to
``relative=True``, which shifts a trajectory to where each Crazyflie is: this script passes
``relative=False``.

The script uploads the first trajectory, takes off to the plan's altitude, goes to the start,
starts every trajectory together (one broadcast), and lands where the plan ends. A plan of
several uploads flies them in sequence: at a ``rest`` start the team holds (a ``goTo`` where
it stands) while the next goes up; a ``flying`` upload goes up into the other half of the
memory while the one before flies, and starts as it ends.

Crazyswarm (ROS 1): copy this folder under ``ros_ws/src/crazyswarm/scripts`` and run it from
there (``cd ros_ws/src/crazyswarm/scripts && PYTHONPATH=. python FOLDER/fly_crazyswarm.py``,
``--sim`` to simulate). Crazyswarm2: ``python3 fly_crazyswarm.py`` with the crazyflie server
running.
"""

import json
import sys
from pathlib import Path

import numpy as np

try:  # Crazyswarm2 (ROS 2)
    from crazyflie_py import Crazyswarm
    from crazyflie_py.uav_trajectory import Trajectory
except ImportError:  # Crazyswarm (ROS 1), run from its scripts folder
    from pycrazyswarm import Crazyswarm
    from uav_trajectory import Trajectory

HERE = Path(__file__).resolve().parent
#: Seconds to climb to the altitude, to reach the start, to hold at a stop, to land.
TAKEOFF_S, GOTO_S, HOLD_S, LAND_S = 3.0, 3.0, 1.0, 3.0
#: How far (m) a Crazyflie's initialPosition may be from its MAV's start.
MATCH_M = 0.25


def load(folder=HERE):
    """trajectories.json and, per upload, per MAV, its uav_trajectory.Trajectory."""
    manifest = json.loads((Path(folder) / "trajectories.json").read_text(encoding="utf-8"))
    trajectories = []
    for up in manifest["uploads"]:
        trajectories.append([])
        for name in up["files"]:
            trajectory = Trajectory()
            trajectory.loadcsv(str(Path(folder) / name))
            trajectories[-1].append(trajectory)
    return manifest, trajectories


def assign(crazyflies, starts):
    """The Crazyflie of each MAV: the one whose initialPosition is nearest its start."""
    positions = np.array([np.asarray(cf.initialPosition, dtype=float)[:2] for cf in crazyflies])
    chosen = []
    for i, start in enumerate(np.asarray(starts, dtype=float)):
        gaps = np.linalg.norm(positions - start, axis=1)
        j = int(np.argmin(gaps))
        if gaps[j] > MATCH_M or j in chosen:
            sys.exit(f"no Crazyflie stands at MAV {i}'s start ({start[0]:.2f}, {start[1]:.2f}): set its "
                     f"initialPosition in crazyflies.yaml")
        chosen.append(j)
    return [crazyflies[j] for j in chosen]


def fly(swarm, manifest, trajectories):
    """The whole mission; ``swarm`` is a Crazyswarm (``allcfs``, ``timeHelper``)."""
    time_helper, allcfs = swarm.timeHelper, swarm.allcfs
    cfs = assign(allcfs.crazyflies, manifest["start"])
    z = manifest["altitude"]
    ups = manifest["uploads"]

    def put(k):
        for cf, trajectory in zip(cfs, trajectories[k]):
            cf.uploadTrajectory(ups[k]["trajectory_id"], ups[k]["offset"], trajectory)

    def go_to(points, duration):
        for cf, (x, y) in zip(cfs, points):
            cf.goTo(np.array([x, y, z]), 0.0, duration)

    def wait_until(t):
        time_helper.sleep(max(0.0, t - time_helper.time()))

    put(0)
    allcfs.takeoff(targetHeight=z, duration=TAKEOFF_S)
    time_helper.sleep(TAKEOFF_S + 0.5)
    go_to(manifest["start"], GOTO_S)
    time_helper.sleep(GOTO_S + 0.5)
    ends = time_helper.time()  # when the upload in flight ends
    for k, up in enumerate(ups):
        wait_until(ends)
        if up["start"] == "rest":  # the team stopped where the last upload ended: hold it there
            go_to(up["at"], HOLD_S)
            put(k)
        allcfs.startTrajectory(up["trajectory_id"], timescale=1.0, reverse=False, relative=False)
        ends = time_helper.time() + up["duration"]
        print(f"upload {k + 1}/{len(ups)}: plan time {up['t0']:.2f} to {up['t1']:.2f} s")
        if k + 1 < len(ups) and ups[k + 1]["start"] == "flying":  # beside this one, while it flies
            put(k + 1)
            if time_helper.time() > ends:
                print(f"warning: upload {k + 2} was not up before upload {k + 1} ended; the team held its end",
                      file=sys.stderr)
    wait_until(ends + 0.5)
    allcfs.land(targetHeight=0.06, duration=LAND_S)
    time_helper.sleep(LAND_S + 0.5)


def main():
    manifest, trajectories = load()
    print(f"{manifest['scenario']}: {manifest['mavs']} Crazyflies, {len(manifest['uploads'])} uploads, "
          f"{manifest['duration']:.1f} s at {manifest['altitude']:g} m; {manifest['frame']}")
    fly(Crazyswarm(), manifest, trajectories)
    return 0


if __name__ == "__main__":
    sys.exit(main())
