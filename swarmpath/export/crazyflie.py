"""Crazyflie exports: Crazyswarm's ``uav_trajectory`` tables, cflib's packing, the scripts that fly them.

Both formats write, per Crazyflie and upload, a table in Crazyswarm's ``uav_trajectory`` CSV
format: a header line ``Duration,x^0,...,x^7,y^0,...,z^0,...,yaw^0,...,yaw^7``, then one row
per polynomial piece, its duration (s) and the ascending coefficients of x, y, z and yaw in
the time since the piece began (m, rad). Comment lines (``#``, skipped by its loader's
``numpy.loadtxt``) say what the file is and that its coordinates are absolute. Crazyflie
``cf{i + 1}`` is MAV ``i``; z is the scenario's altitude, yaw 0.

``trajectories.json`` holds what the scripts need and what the export measured: every
upload's plan times, pieces, memory offset, trajectory id and how it starts; the team's start
and positions; the distance of the uploads to the plan; their largest speed and
acceleration against the limits. ``fly_crazyswarm.py`` (Crazyswarm or Crazyswarm2) and
``fly_cflib.py`` (a cflib swarm) are copied beside them from ``swarmpath/export/scripts``.

``cflib``: the export packs every upload with cflib's own ``Poly4D`` through its
``TrajectoryMemory.write_data``, keeping the bytes it would send, and checks them against the
trajectory memory (:data:`~swarmpath.export.uploads.MEMORY_BYTES` from the upload's offset).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.export.sampled import table_text
from swarmpath.export.uploads import DEGREE, MEMORY_BYTES, PIECE_BYTES, Upload, Uploads
from swarmpath.files import jsonable

MANIFEST = "trajectories.json"
MANIFEST_FORMAT = "swarmpath.crazyflie/1"
HEADER = "Duration," + ",".join(f"{axis}^{k}" for axis in ("x", "y", "z", "yaw") for k in range(DEGREE + 1))
FRAME = ("coordinates are absolute, in metres, in the scenario's frame (its map's x and y; z the flight "
         "altitude): start every trajectory with relative=False (Crazyswarm's startTrajectory defaults to "
         "relative=True, which shifts a trajectory to where each Crazyflie is)")
SCRIPTS = {"crazyswarm": "fly_crazyswarm.py", "cflib": "fly_cflib.py"}
#: cflib's default radio address of Crazyflie ``id`` (1 to n).
DEFAULT_URI = "radio://0/80/2M/E7E7E7E7{id:02X}"


def crazyflie_files(uploads: Uploads, scenario, *, fmt: str, profile: str, uris=None) -> tuple[dict, list[str]]:
    """File name -> text of a ``crazyswarm`` or ``cflib`` export, and the lines to print."""
    n, altitude = scenario.n, scenario.motion.altitude
    several = len(uploads.uploads) > 1
    files: dict[str, str | bytes] = {}
    entries = []
    packed = []
    for k, up in enumerate(uploads.uploads):
        names = [f"cf{i + 1}-{k + 1}.csv" if several else f"cf{i + 1}.csv" for i in range(n)]
        for i, (name, table) in enumerate(zip(names, tables(up, altitude))):
            files[name] = table_text(table, "\n".join([HEADER] + _comments(scenario, uploads, k, i)), fmt="%.17g")
            if fmt == "cflib":
                data = pack(table)
                end = up.offset * PIECE_BYTES + len(data)
                if end > MEMORY_BYTES:
                    raise SwarmpathError(f"cflib: upload {k + 1} packs into bytes {up.offset * PIECE_BYTES}-{end} of "
                                         f"the {MEMORY_BYTES}-byte trajectory memory")
                packed.append(len(data))
        entries.append({"files": names, "t0": up.t0, "t1": up.t1, "duration": up.path.duration, "pieces": up.pieces,
                        "offset": up.offset, "trajectory_id": up.trajectory_id, "start": up.start, "refit": up.refit,
                        "at": up.path.evaluate(0.0), "distance": float(up.distance.max()),
                        **({"packed_bytes": packed[-1]} if fmt == "cflib" else {})})
    motion = scenario.motion
    manifest = {
        "format": MANIFEST_FORMAT,
        "scenario": scenario.name,
        "mavs": n,
        "profile": profile,
        "frame": FRAME,
        "altitude": altitude,
        "duration": float(uploads.uploads[-1].t1),
        "start": scenario.team.start,
        "end": uploads.uploads[-1].path.evaluate(uploads.uploads[-1].path.duration),
        "uploads": entries,
        "plan_pieces": uploads.plan_pieces,
        "pieces": uploads.pieces,
        "refit": uploads.refit,
        "tolerance": uploads.tolerance,
        "distance": uploads.distance,
        "certified": True,
        "max_speed": uploads.speed,
        "speed_limit": motion.max_speed,
        "max_acceleration": uploads.acceleration,
        "acceleration_limit": motion.max_acceleration,
        "memory": {"bytes": MEMORY_BYTES, "piece_bytes": PIECE_BYTES},
    }
    if fmt == "cflib":
        manifest["uris"] = radio_uris(uris, n)
    files[MANIFEST] = json.dumps(jsonable(manifest), indent=1) + "\n"
    script = SCRIPTS[fmt]
    files[script] = resources.files("swarmpath.export").joinpath("scripts", script).read_text(encoding="utf-8")
    return files, summary(uploads, scenario, fmt=fmt, packed=packed)


def tables(upload: Upload, altitude: float) -> list[np.ndarray]:
    """Per MAV, the upload's (pieces, 33) table: duration, then eight ascending coefficients
    each of x, y, z (held at ``altitude``) and yaw (0)."""
    durations, coefs = upload.path.pieces()
    order = coefs.shape[1]
    out = []
    for i in range(coefs.shape[2]):
        table = np.zeros((durations.size, 1 + 4 * (DEGREE + 1)))
        table[:, 0] = durations
        table[:, 1:1 + order] = coefs[:, :, i, 0]
        table[:, 9:9 + order] = coefs[:, :, i, 1]
        table[:, 17] = altitude
        out.append(table)
    return out


def pack(table: np.ndarray) -> bytes:
    """The bytes cflib writes into a Crazyflie's trajectory memory for the rows of ``table``
    (a ``uav_trajectory`` table): cflib's ``Poly4D`` pieces, packed by its own
    ``TrajectoryMemory.write_data``, whose memory handler here keeps them instead of sending."""
    try:
        from cflib.crazyflie.mem import MemoryElement, Poly4D, TrajectoryMemory
    except ImportError:
        raise SwarmpathError("format cflib needs Bitcraze's cflib: pip install 'swarmpath[crazyflie]'",
                             key="format") from None

    class Keep:
        data = b""

        def write(self, memory, address, data, flush_queue=False):
            self.data = bytes(data)

    keep = Keep()
    memory = TrajectoryMemory(id=0, type=MemoryElement.TYPE_TRAJ, size=MEMORY_BYTES, mem_handler=keep)
    memory.trajectory = [Poly4D(float(row[0]), *(Poly4D.Poly([float(c) for c in row[1 + 8 * a:9 + 8 * a]])
                                                 for a in range(4))) for row in table]
    memory.write_data(lambda *_: None)
    return keep.data


def radio_uris(uris, n: int) -> list[str]:
    """n radio URIs from a sequence, a template with ``{id}`` (1 to n), or a file of one URI a line."""
    if uris is None:
        uris = DEFAULT_URI
    if isinstance(uris, (str, Path)) and "{" not in str(uris):
        path = Path(uris)
        try:
            uris = [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
        except OSError as exc:
            raise SwarmpathError(f"{path}: cannot read the radio URIs ({exc.strerror})") from None
        label = str(path)
    elif isinstance(uris, str):
        try:
            uris = [uris.format(id=i + 1) for i in range(n)]
        except (KeyError, IndexError, ValueError) as exc:
            raise SwarmpathError(f"uris: the template {uris!r} must name {{id}} only ({exc})", key="uris") from None
        label = "uris"
    else:
        uris, label = [str(u) for u in uris], "uris"
    if len(uris) != n or len(set(uris)) != n:
        raise SwarmpathError(f"{label}: needs {n} different radio URIs, one per MAV (got {len(uris)}, "
                             f"{len(set(uris))} different)", key="uris" if label == "uris" else None)
    return uris


def summary(uploads: Uploads, scenario, *, fmt: str, packed: list[int]) -> list[str]:
    """What the command prints after the files: pieces, uploads, distance, limits, the frame."""
    ups = uploads.uploads
    motion = scenario.motion
    how = "the plan's own" if not uploads.refit else "re-fitted (degree 7, continuous to snap)"
    lines = [f"  pieces: {uploads.plan_pieces} in the plan -> {uploads.pieces} {how}, "
             f"{len(ups)} upload{'s' if len(ups) > 1 else ''}; certified at every instant (rules 1-4)",
             f"  distance to the plan: at most {1e3 * uploads.distance.max():.3f} mm (tolerance "
             f"{1e3 * uploads.tolerance:g} mm; as written and in the firmware's float32)",
             f"  largest speed {uploads.speed:.3f} m/s (limit {motion.max_speed:g}), acceleration "
             f"{uploads.acceleration:.3f} m/s^2 (limit {motion.max_acceleration:g})"]
    if len(ups) > 1:
        rests = [u.t0 for u in ups if u.start == "rest"]
        flying = [u.t0 for u in ups if u.start == "flying"]
        if rests:
            lines.append(f"  the team holds at rest while the next upload goes up at t = "
                         + ", ".join(f"{t:.2f}" for t in rests) + " s")
        if flying:
            lines.append(f"  uploads go up in flight, each started as the one before ends, at t = "
                         + ", ".join(f"{t:.2f}" for t in flying) + " s")
    if fmt == "cflib":
        lines.append(f"  packed by cflib: {max(packed)} bytes per Crazyflie and upload at most, of the "
                     f"{MEMORY_BYTES}-byte trajectory memory")
    lines.append(f"  {FRAME}; fly with {SCRIPTS[fmt]} (see docs/flying.md)")
    return lines


def _comments(scenario, uploads: Uploads, k: int, i: int) -> list[str]:
    up = uploads.uploads[k]
    return [f"# swarmpath export of a {scenario.name} plan: MAV {i} (Crazyflie cf{i + 1}), upload {k + 1} of "
            f"{len(uploads.uploads)}, plan time {up.t0:.3f} to {up.t1:.3f} s, {up.pieces} pieces",
            f"# {FRAME}",
            f"# distance to the plan at most {1e3 * up.distance[i]:.4f} mm; see {MANIFEST}"]
