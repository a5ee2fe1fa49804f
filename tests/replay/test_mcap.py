"""`swarmpath export --format mcap`: read back with the mcap reader, every channel checked
against the plan (positions, edges, distances, map) and against a flight."""

import json

import numpy as np
import pytest
import shapely

from conftest import ROOT
from swarmpath.cli import main
from swarmpath.timing.schedule import plan_trajectory
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan, save_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.simulation.flight import Flight, save_flight
from swarmpath.timing.schedule import schedule

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("foxglove")
protobuf_decoder = pytest.importorskip("mcap_protobuf.decoder")

CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"
EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"
PLAN_TOPICS = {"/map": "foxglove.SceneUpdate", "/goal_areas": "foxglove.SceneUpdate",
               "/plan/paths": "foxglove.SceneUpdate", "/plan/team": "foxglove.SceneUpdate",
               "/plan/footprints": "foxglove.SceneUpdate", "/tf": "foxglove.FrameTransforms",
               "/plan/localization": "foxglove.SceneUpdate", "/plan/distances": "swarmpath.PairDistances"}
FLIGHT_TOPICS = {"/flight/paths": "foxglove.SceneUpdate", "/flight/team": "foxglove.SceneUpdate",
                 "/flight/tf": "foxglove.FrameTransforms", "/flight/localization": "foxglove.SceneUpdate",
                 "/flight/distances": "swarmpath.PairDistances"}


class JsonDecoders:
    """The mcap reader's decoder factory for JSON channels."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


@pytest.fixture(scope="module")
def timed(tmp_path_factory):
    """The corridor example timed with blend (its own pieces), and a made-up flight of it."""
    d = tmp_path_factory.mktemp("mcap")
    scenario = load_scenario(CORRIDOR)
    checker = FeasibilityChecker(scenario)
    plan, _, _ = schedule(load_plan(EXAMPLE, scenario), checker, profile="blend")
    save_plan(d / "plan.json", plan)
    path, _ = plan_trajectory(plan, checker)
    t = np.arange(int(path.duration / 0.01) + 150) * 0.01
    planned = np.concatenate([path.evaluate(t), np.full((len(t), scenario.n, 1), 2.0)], axis=-1)
    wobble = 0.05 * np.sin(t)[:, None, None] * np.array([1.0, -1.0, 0.5])
    flight = Flight(t=t, positions=planned + wobble, planned=planned, velocities=np.zeros_like(planned),
                    lost_at=np.full(scenario.n, np.inf), meta={"vehicle": "test"})
    save_flight(d / "flight", flight)
    return d, scenario, checker, path, flight


def read(file):
    with open(file, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[protobuf_decoder.DecoderFactory(), JsonDecoders()])
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        messages = {}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return topics, messages, metadata


def oracle_edges(scenario, P):
    """Edges by their definition (no line of sight in the corridor): pairs within max_range."""
    I, J = np.triu_indices(P.shape[1], k=1)
    return np.linalg.norm(P[:, I] - P[:, J], axis=-1) <= scenario.constraints.max_range + 1e-6


def test_every_channel_matches_the_plan(timed):
    d, scenario, checker, path, _ = timed
    assert main(["export", str(CORRIDOR), str(d / "plan.json"), "--format", "mcap", "--out", str(d / "out")]) == 0
    topics, messages, metadata = read(d / "out" / "corridor.mcap")
    assert topics == PLAN_TOPICS
    assert metadata["swarmpath"]["scenario"] == "corridor" and metadata["swarmpath"]["mavs"] == "3"

    # the team over time: one transform per MAV per frame, at the plan's positions
    tf = messages["/tf"]
    t = np.array([ns for ns, _ in tf]) / 1e9
    assert np.allclose(np.diff(t[:-1]), 0.05) and t[0] == 0 and t[-1] == pytest.approx(path.duration)
    P = np.array([[[x.translation.x, x.translation.y, x.translation.z] for x in m.transforms] for _, m in tf])
    assert [x.child_frame_id for x in tf[0][1].transforms] == ["mav0", "mav1", "mav2"]
    assert {x.parent_frame_id for _, m in tf for x in m.transforms} == {"map"}
    assert np.abs(P[..., :2] - path.evaluate(t)).max() < 1e-9 and np.all(P[..., 2] == scenario.motion.altitude)
    assert np.abs(P[-1, :, :2] - load_plan(d / "plan.json", scenario).waypoints[-1]).max() < 1e-6

    # localization edges, as pairs of MAV indices over the same points
    edges = []
    for (ns, m), q in zip(messages["/plan/localization"], P):
        line = m.entities[0].lines[0]
        assert np.allclose([[p.x, p.y, p.z] for p in line.points], q)
        pairs = {tuple(sorted(line.indices[k:k + 2])) for k in range(0, len(line.indices), 2)}
        edges.append([(i, j) in pairs for i, j in zip(*np.triu_indices(3, k=1))])
    assert np.array_equal(np.array(edges), oracle_edges(scenario, P[..., :2]))

    # pair distances beside the limits
    dist = messages["/plan/distances"]
    assert [ns for ns, _ in dist] == [ns for ns, _ in tf]
    I, J = np.triu_indices(3, k=1)
    pd = np.linalg.norm(P[:, I, :2] - P[:, J, :2], axis=-1)
    assert np.allclose([m["closest"] for _, m in dist], pd.min(axis=1))
    assert all(m["min_separation"] == 0.5 and m["max_range"] == 4.0 and m["localized"] for _, m in dist)
    assert [m["edges"] for _, m in dist] == np.array(edges).sum(axis=1).tolist()

    # map and goal areas: the triangles tile the polygons
    def area(entity):
        pts = np.array([[p.x, p.y] for p in entity.triangles[0].points]).reshape(-1, 3, 2)
        u, v = pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0]
        return np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum() / 2

    (_, world), = messages["/map"]
    obstacles = next(e for e in world.entities if e.id == "obstacles")
    assert area(obstacles) == pytest.approx(sum(shapely.Polygon(p).area for p in scenario.world.obstacles))
    assert len(obstacles.lines) == len(scenario.world.obstacles)
    (_, goals), = messages["/goal_areas"]
    assert area(goals.entities[0]) == pytest.approx(25.0)

    # static entities: paths through the samples; team and footprints locked to the MAV frames
    (_, paths), = messages["/plan/paths"]
    assert np.allclose([[p.x, p.y] for p in paths.entities[1].lines[0].points], P[:, 1, :2])
    (_, team), = messages["/plan/team"]
    (_, feet), = messages["/plan/footprints"]
    assert [e.frame_id for e in team.entities] == [e.frame_id for e in feet.entities] == ["mav0", "mav1", "mav2"]
    assert all(e.frame_locked for e in [*team.entities, *feet.entities])
    cube = feet.entities[0].cubes[0]
    assert (cube.size.x, cube.size.y) == tuple(scenario.camera.footprint)
    assert cube.pose.position.z == pytest.approx(-scenario.motion.altitude + 0.02)  # on the ground


def test_flight_channels_carry_the_flown_team(timed):
    d, scenario, _, _, flight = timed
    out = d / "with-flight"
    assert main(["export", str(CORRIDOR), str(d / "plan.json"), "--format", "mcap", "--out", str(out),
                 "--flight", str(d / "flight"), "--dt", "0.1"]) == 0
    topics, messages, _ = read(out / "corridor.mcap")
    assert topics == {**PLAN_TOPICS, **FLIGHT_TOPICS}
    tf = messages["/flight/tf"]
    t = np.array([ns for ns, _ in tf]) / 1e9
    assert t[-1] == pytest.approx(flight.t[-1]) and np.allclose(np.diff(t[:-1]), 0.1)
    P = np.array([[[x.translation.x, x.translation.y, x.translation.z] for x in m.transforms] for _, m in tf])
    idx = np.round(t / 0.01).astype(int)
    assert np.abs(P - flight.positions[idx]).max() < 1e-9
    assert tf[0][1].transforms[2].child_frame_id == "flown/mav2"
    assert len(messages["/flight/localization"]) == len(messages["/flight/distances"]) == len(tf)


def test_flight_with_another_format_is_refused(timed, capsys):
    d, *_ = timed
    assert main(["export", str(CORRIDOR), str(d / "plan.json"), "--format", "csv", "--out", str(d / "csv"),
                 "--flight", str(d / "flight")]) == 2
    assert "--flight goes with --format mcap only" in capsys.readouterr().err
