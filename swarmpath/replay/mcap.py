"""A replay as one MCAP file in Foxglove's well-known schemas (``foxglove-sdk``).

Foxglove's 3D panel draws it with no configuration, and ROS 2 tools read MCAP. Frames:
``map`` (x, y on the ground, z up, m) and one ``mav{i}`` (planned) or ``flown/mav{i}``
(flown) per MAV, moved by ``FrameTransforms``; the team and its footprints are entities
locked to those frames, logged once, so each instant costs one transform per MAV.

Topics (log times from 0 at the plan's start):

- ``/map``, ``/goal_areas`` (SceneUpdate, once): bounds, obstacles, goal areas
- ``/plan/paths``, ``/plan/team``, ``/plan/footprints`` (SceneUpdate, once)
- ``/tf`` (FrameTransforms, every frame): ``map -> mav{i}``
- ``/plan/localization`` (SceneUpdate, every frame): the edges, a line list over the MAVs
- ``/plan/distances`` (JSON, every frame): closest pair and nearest neighbours beside the
  limits, for the Plot panel
- with a flight, the same as ``/flight/...`` and ``/flight/tf`` (``map -> flown/mav{i}``)
- a mission's: ``/mission/events`` (Log, at each event's and each switch's time: what
  happened, in the Log panel and on the timeline), ``/mission/world`` (SceneUpdate, at each
  event's time: an obstacle outlined once known and filled once solid, a new goal area)
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import shapely

from swarmpath.errors import SwarmpathError
from swarmpath.replay.frames import Replay, Track, palette
from swarmpath.files import write_atomic

#: The JSON schema of the ``.../distances`` messages.
DISTANCES_SCHEMA = {
    "title": "swarmpath.PairDistances",
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "s since the plan's start"},
        "closest": {"type": "number", "description": "least pair distance, m"},
        "closest_pair": {"type": "array", "items": {"type": "integer"}},
        "farthest_nearest": {"type": "number", "description": "largest nearest-neighbour distance, m"},
        "nearest": {"type": "array", "items": {"type": "number"}, "description": "per MAV, m"},
        "min_separation": {"type": "number", "description": "limit, m"},
        "max_range": {"type": "number", "description": "limit, m"},
        "edges": {"type": "integer", "description": "localization edges"},
        "localized": {"type": "boolean", "description": "rule 4 holds"},
    },
}


def _foxglove():
    try:
        import foxglove
        from foxglove import channels, messages
    except ImportError:
        raise SwarmpathError("format mcap needs foxglove-sdk: pip install 'swarmpath[mcap]'") from None
    return foxglove, channels, messages


def write_mcap(replay: Replay, file: str | Path) -> Path:
    """Write the replay to ``file`` (atomically); returns the path."""
    foxglove, ch, fm = _foxglove()
    file = Path(file)
    ctx = foxglove.Context()  # our own, so concurrent writers never share channels
    buf = io.BytesIO()
    writer = foxglove.open_mcap(buf, context=ctx)
    try:
        scene = _Scene(fm, replay)
        sc = replay.scenario
        writer.write_metadata("swarmpath", {
            "scenario": sc.name, "mavs": str(sc.n), "min_separation": f"{sc.constraints.min_separation:g}",
            "max_range": f"{sc.constraints.max_range:g}", "localization": sc.constraints.localization,
            **{k: str(v) for k, v in (replay.meta or {}).items()},
        })
        ch.SceneUpdateChannel("/map", context=ctx).log(scene.map(), log_time=0)
        ch.SceneUpdateChannel("/goal_areas", context=ctx).log(scene.goal_areas(), log_time=0)
        for tr in replay.tracks:
            prefix = f"/{tr.label}"
            frames = scene.frames(tr)
            ch.SceneUpdateChannel(f"{prefix}/paths", context=ctx).log(scene.paths(tr), log_time=0)
            ch.SceneUpdateChannel(f"{prefix}/team", context=ctx).log(scene.team(tr, frames), log_time=0)
            if tr.label == "plan":
                ch.SceneUpdateChannel(f"{prefix}/footprints", context=ctx).log(scene.footprints(frames), log_time=0)
            tf = ch.FrameTransformsChannel("/tf" if tr.label == "plan" else f"{prefix}/tf", context=ctx)
            edges = ch.SceneUpdateChannel(f"{prefix}/localization", context=ctx)
            distances = foxglove.Channel(f"{prefix}/distances", schema=DISTANCES_SCHEMA, context=ctx)
            I, J = tr.pairs
            arg = tr.closest_pair
            for k, t in enumerate(tr.t):
                ns = int(round(t * 1e9))
                tf.log(scene.transforms(tr, frames, k), log_time=ns)
                edges.log(scene.edges(tr, k), log_time=ns)
                distances.log({
                    "t": float(t), "closest": float(tr.closest[k]), "closest_pair": [int(I[arg[k]]), int(J[arg[k]])],
                    "farthest_nearest": float(tr.nearest[k].max()), "nearest": tr.nearest[k].tolist(),
                    "min_separation": sc.constraints.min_separation, "max_range": sc.constraints.max_range,
                    "edges": int(tr.edges[k].sum()), "localized": bool(tr.localized[k]),
                }, log_time=ns)
        if replay.events or replay.switches:
            _mission_channels(ch, fm, ctx, scene, replay)
    finally:
        writer.close()
    file.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(file, buf.getvalue())
    return file


def _mission_channels(ch, fm, ctx, scene, replay: Replay) -> None:
    """A mission's events and switches as Log messages where they happen, and its obstacles and
    goal areas in the scene from when they are known."""
    log = ch.LogChannel("/mission/events", context=ctx)
    world = ch.SceneUpdateChannel("/mission/world", context=ctx)
    notes = [(e["t"], fm.LogLevel.Warning if e["kind"] == "lose" else fm.LogLevel.Info, f"event: {e['label']}")
             for e in replay.events]
    notes += [(s["t"], fm.LogLevel.Info, f"switch {k}: {s['label']}") for k, s in enumerate(replay.switches, 1)]
    for t, level, text in sorted(notes, key=lambda x: x[0]):
        log.log(fm.Log(timestamp=fm.Timestamp.from_epoch_secs(float(t)), level=level, message=text, name="mission"),
                log_time=int(round(t * 1e9)))
    purple, green = (0.42, 0.11, 0.6), (0.18, 0.49, 0.2)
    for k, e in enumerate(replay.events):
        if e["kind"] == "obstacle":
            known = scene._polygons([e["polygon"]], 0.02, scene._color(purple, 0.15), scene._color(purple), f"event-{k}")
            solid = scene._polygons([e["polygon"]], 0.02, scene._color(purple, 0.9), scene._color(purple), f"event-{k}")
            world.log(fm.SceneUpdate(entities=[known]), log_time=int(round(e["t"] * 1e9)))
            world.log(fm.SceneUpdate(entities=[solid]), log_time=int(round(e["solid_from"] * 1e9)))
        elif e["kind"] == "goal":
            goal = scene._polygons(e["goal_areas"], 0.02, scene._color(green, 0.3), scene._color(green), f"event-{k}")
            world.log(fm.SceneUpdate(entities=[goal]), log_time=int(round(e["t"] * 1e9)))


class _Scene:
    """Builds the Foxglove messages of one replay (``fm``: ``foxglove.messages``)."""

    def __init__(self, fm, replay: Replay):
        self.fm, self.replay = fm, replay
        self.colors = palette(replay.scenario.n)

    def _color(self, rgb, a: float = 1.0):
        return self.fm.Color(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=a)

    def _points(self, xyz) -> list:
        Point3 = self.fm.Point3
        return [Point3(x=x, y=y, z=z) for x, y, z in np.asarray(xyz, dtype=float).tolist()]

    def _entity(self, id: str, frame: str = "map", **kw):
        return self.fm.SceneEntity(id=id, frame_id=frame, timestamp=self.fm.Timestamp(0, 0), **kw)

    def _polygons(self, polys, z: float, fill, outline, id: str):
        """Filled polygons (constrained Delaunay triangles, so concave ones too) with outlines."""
        fm = self.fm
        tris, lines = [], []
        for poly in polys:
            cells = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(poly)))
            coords = np.concatenate([np.asarray(c.exterior.coords)[:3] for c in cells]) if len(cells) else np.zeros((0, 2))
            tris.append(np.column_stack([coords, np.full(len(coords), z)]))
            ring = np.asarray(poly, dtype=float)
            lines.append(fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, thickness=0.05,
                                          points=self._points(np.column_stack([ring, np.full(len(ring), z)])),
                                          color=outline))
        xyz = np.concatenate(tris) if tris else np.zeros((0, 3))
        return self._entity(id, triangles=[fm.TriangleListPrimitive(points=self._points(xyz), color=fill)], lines=lines)

    def map(self):
        fm, w = self.fm, self.replay.scenario.world
        xmin, ymin, xmax, ymax = w.bounds
        box = [(xmin, ymin, 0), (xmax, ymin, 0), (xmax, ymax, 0), (xmin, ymax, 0)]
        bounds = self._entity("bounds", lines=[fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, thickness=0.08,
                                                                points=self._points(box), color=self._color((0, 0, 0)))])
        entities = [bounds]
        if w.obstacles:
            entities.append(self._polygons(w.obstacles, 0.0, self._color((0.38, 0.38, 0.38), 0.9),
                                           self._color((0.13, 0.13, 0.13)), "obstacles"))
        return fm.SceneUpdate(entities=entities)

    def goal_areas(self):
        return self.fm.SceneUpdate(entities=[self._polygons(self.replay.scenario.world.goal_areas, 0.01,
                                                            self._color((0.5, 0.79, 0.5), 0.5),
                                                            self._color((0.18, 0.49, 0.2)), "goal_areas")])

    def frames(self, tr: Track) -> list[str]:
        return [f"mav{i}" if tr.label == "plan" else f"flown/mav{i}" for i in range(tr.n)]

    def paths(self, tr: Track):
        fm = self.fm
        alpha = 1.0 if tr.label == "plan" else 0.6
        return fm.SceneUpdate(entities=[
            self._entity(f"mav{i}", lines=[fm.LinePrimitive(thickness=0.04, points=self._points(tr.positions[:, i]),
                                                            color=self._color(self.colors[i], alpha))])
            for i in range(tr.n)])

    def team(self, tr: Track, frames: list[str]):
        fm, sc = self.fm, self.replay.scenario
        d = max(2 * sc.team.mav_radius, 0.25)
        alpha = 1.0 if tr.label == "plan" else 0.55
        return fm.SceneUpdate(entities=[
            self._entity(f"mav{i}", frames[i], frame_locked=True,
                         spheres=[fm.SpherePrimitive(size=fm.Vector3(x=d, y=d, z=d),
                                                     color=self._color(self.colors[i], alpha))],
                         texts=[fm.TextPrimitive(pose=fm.Pose(position=fm.Vector3(z=d)), billboard=True, font_size=12,
                                                 scale_invariant=True, color=self._color((0, 0, 0)),
                                                 text=str(i) if tr.label == "plan" else "")])
            for i in range(tr.n)])

    def footprints(self, frames: list[str]):
        """Camera footprints: ground rectangles below each planned MAV (cameras look down)."""
        fm, sc = self.fm, self.replay.scenario
        w, h = sc.camera.footprint
        return fm.SceneUpdate(entities=[
            self._entity(f"footprint{i}", frames[i], frame_locked=True,
                         cubes=[fm.CubePrimitive(pose=fm.Pose(position=fm.Vector3(z=-sc.motion.altitude + 0.02)),
                                                 size=fm.Vector3(x=float(w), y=float(h), z=0.02),
                                                 color=self._color(self.colors[i], 0.35))])
            for i in range(len(frames))])

    def transforms(self, tr: Track, frames: list[str], k: int):
        fm = self.fm
        stamp = fm.Timestamp.from_epoch_secs(float(tr.t[k]))
        identity = fm.Quaternion(w=1.0)
        FrameTransform, Vector3 = fm.FrameTransform, fm.Vector3
        return fm.FrameTransforms(transforms=[
            FrameTransform(timestamp=stamp, parent_frame_id="map", child_frame_id=frame, rotation=identity,
                           translation=Vector3(x=x, y=y, z=z))
            for frame, (x, y, z) in zip(frames, tr.positions[k].tolist())])

    def edges(self, tr: Track, k: int):
        """The edges at frame k: a line list over the MAV centres (``indices`` name the pairs)."""
        fm = self.fm
        I, J = tr.pairs
        on = np.flatnonzero(tr.edges[k])
        indices = np.column_stack([I[on], J[on]]).reshape(-1).tolist()
        color = (1.0, 0.55, 0.0) if tr.localized[k] else (0.85, 0.1, 0.1)
        line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, thickness=0.03,
                                points=self._points(tr.positions[k]), indices=indices, color=self._color(color, 0.8))
        return fm.SceneUpdate(entities=[fm.SceneEntity(id="edges", frame_id="map",
                                                       timestamp=fm.Timestamp.from_epoch_secs(float(tr.t[k])),
                                                       lines=[line])])
