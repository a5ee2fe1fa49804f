"""Exports that put a timed plan on real vehicles: CSV, CTU MRS, Crazyswarm, cflib; MCAP.

- ``csv``: per MAV, ``t,x,y,z,vx,vy,vz,ax,ay,az`` at a fixed dt.
- ``mrs``: the MRS UAV system's trajectory loader text, one ``x,y,z,heading`` line per
  sample at a fixed dt (the loader's default is 0.2 s), one file per MAV.
- ``crazyswarm``: Crazyswarm's ``uav_trajectory`` CSV per Crazyflie and upload, and
  ``fly_crazyswarm.py``; ``cflib``: the same tables, packed by Bitcraze's cflib into the
  trajectory memory, and ``fly_cflib.py`` for a cflib swarm. A plan of more pieces than the
  firmware holds is re-fitted or cut into uploads (:mod:`swarmpath.export.uploads`);
  ``trajectories.json`` says how, and how far from the plan (:mod:`swarmpath.export.crazyflie`).
- ``mcap``: one ``SCENARIO.mcap`` for Foxglove and ROS 2 tools: map, goal areas, the
  planned (and, given a flight, the flown) team over time, footprints, localization edges
  and pair distances (:mod:`swarmpath.replay.mcap`).

Every file of an export is computed before anything is written, written into a temporary
folder beside ``out`` and moved in at the end (:func:`swarmpath.files.staged_folder`): a
refused export writes nothing, and leaves no folder it created.
"""

from __future__ import annotations

from pathlib import Path

from swarmpath.errors import SwarmpathError

FORMATS = ("csv", "mrs", "crazyswarm", "cflib", "mcap")
DEFAULT_DT = {"csv": 0.05, "mrs": 0.2, "mcap": 0.05}


class Exported(list):
    """What :func:`export` wrote: the files (a list of paths) and ``summary``, the lines the
    command prints."""

    def __init__(self, files, summary: str):
        super().__init__(files)
        self.summary = summary


def export(plan, fmt: str, out, *, scenario, checker=None, profile: str | None = None, dt: float | None = None,
           flight=None, tolerance: float | None = None, uris=None) -> Exported:
    """Export ``plan``, a plan of ``scenario``, as ``fmt`` into the folder ``out``.

    Parameters
    ----------
    plan : a :class:`~swarmpath.plans.Plan`; its own ``pieces`` are exported unless
        ``profile`` re-times its waypoints (:func:`swarmpath.timing.schedule.plan_trajectory`)
    fmt : one of :data:`FORMATS`
    checker : a :class:`~swarmpath.geometry.feasibility.FeasibilityChecker` of ``scenario``
        (built when not given): crazyswarm and cflib certify what they write
    dt : sample spacing for csv, mrs and mcap, s
    flight : mcap only, a :class:`~swarmpath.simulation.Flight` of this scenario's team
    tolerance : crazyswarm and cflib, the largest distance of a re-fit to the plan, m
        (default :data:`swarmpath.export.uploads.TOLERANCE`, 1 mm)
    uris : cflib, the radio URIs: a sequence (one per MAV, in order), a template with
        ``{id}`` (the Crazyflie's number, 1 to n; ``radio://0/80/2M/E7E7E7E7{id:02X}``
        by default), or the path of a file with one URI per line

    Raises
    ------
    SwarmpathError
        for a plan or flight of another scenario, bad options, or a plan no upload can
        hold; nothing is written then.
    """
    from swarmpath.files import check_folder

    if fmt not in FORMATS:
        raise SwarmpathError(f"format must be one of {', '.join(FORMATS)} (got {fmt!r})", key="format")
    if dt is not None and not dt > 0:
        raise SwarmpathError(f"dt must be > 0 s (got {dt:g})", key="dt")
    if flight is not None and fmt != "mcap":
        raise SwarmpathError("flight goes with format mcap only", key=("flight", "format"))
    crazyflie = fmt in ("crazyswarm", "cflib")
    if tolerance is not None and not crazyflie:
        raise SwarmpathError("tolerance goes with format crazyswarm or cflib only", key=("tolerance", "format"))
    if uris is not None and fmt != "cflib":
        raise SwarmpathError("uris go with format cflib only", key=("uris", "format"))
    _check_plan(plan, scenario)
    if flight is not None:
        from swarmpath.simulation.flight import check_flight_of

        check_flight_of(flight, scenario)
    out = check_folder(out)  # before the work: a folder that cannot be made is refused at once
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.timing.schedule import plan_trajectory

    checker = checker or FeasibilityChecker(scenario)
    path, profile = plan_trajectory(plan, checker, profile=profile)
    altitude = scenario.motion.altitude
    head = f"{scenario.name}: {profile} profile, {path.duration:.2f} s"
    if fmt == "mcap":
        from swarmpath.files import staged_folder
        from swarmpath.replay.frames import make_replay
        from swarmpath.replay.mcap import write_mcap

        replay = make_replay(scenario, path, flight=flight, dt=dt or DEFAULT_DT[fmt])
        with staged_folder(out) as stage:
            write_mcap(replay, stage / f"{scenario.name}.mcap")
        return Exported([out / f"{scenario.name}.mcap"], f"{head}; wrote 1 mcap file to {out}")
    if crazyflie:
        from swarmpath.export.crazyflie import crazyflie_files
        from swarmpath.export.uploads import TOLERANCE, plan_uploads

        uploads = plan_uploads(path, checker, tolerance=TOLERANCE if tolerance is None else tolerance)
        texts, lines = crazyflie_files(uploads, scenario, fmt=fmt, profile=profile, uris=uris)
    else:
        from swarmpath.export.sampled import sampled_files

        texts, lines = sampled_files(path, fmt, altitude=altitude, dt=dt or DEFAULT_DT[fmt]), []
    files = _write_all(out, texts)
    summary = "\n".join([f"{head}; wrote {len(files)} {fmt} file{'s' if len(files) > 1 else ''} to {out}"] + lines)
    return Exported(files, summary)


def _check_plan(plan, scenario) -> None:
    """A plan of this scenario: its name and its team's size and start."""
    import numpy as np

    if plan.scenario != scenario.name:
        raise SwarmpathError(f"plan is of scenario '{plan.scenario}', not '{scenario.name}'; nothing exported",
                             key="plan")
    W = np.asarray(plan.waypoints)
    if W.ndim != 3 or W.shape[1:] != (scenario.n, 2) or np.abs(W[0] - scenario.team.start).max() > 1e-6:
        raise SwarmpathError(f"plan: its waypoints do not start at team.start of {scenario.name} "
                             f"({scenario.n} MAVs); nothing exported", key="plan")


def _write_all(out: Path, texts: dict) -> list[Path]:
    """Every file of ``texts`` (name -> text) into ``out``, through a folder staged beside it."""
    from swarmpath.files import staged_folder, write_atomic

    with staged_folder(out) as stage:
        for name, text in texts.items():
            write_atomic(stage / name, text)
    return [out / name for name in texts]
