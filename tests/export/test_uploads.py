"""Cutting a timed plan into Crazyflie uploads: what fits the memory, certified, close to the plan."""

import numpy as np
import pytest

from conftest import ROOT
from swarmpath.errors import SwarmpathError
from swarmpath.export.uploads import HALF_PIECES, MEMORY_BYTES, MEMORY_PIECES, PIECE_BYTES, certify, plan_uploads
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing import refit as R
from swarmpath.timing.parametrise import parametrise
from swarmpath.timing.schedule import plan_trajectory
from swarmpath.timing.trajectory import TimedPath


@pytest.fixture(scope="module")
def corridor():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    W = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn).waypoints
    checker = FeasibilityChecker(scn)
    return scn, checker, W


def flown(uploads, t: np.ndarray, *, float32: bool = True) -> np.ndarray:
    """The team's positions at plan times t, flying the uploads one after another (as the
    firmware stores them, or as written)."""
    out = np.empty(t.shape + (uploads.uploads[0].path.n, 2))
    for up in uploads.uploads:
        inside = (t >= up.t0) & (t <= up.t1)
        out[inside] = (R.to_float32(up.path) if float32 else up.path).evaluate(t[inside] - up.t0)
    return out


def check_invariants(uploads, path: TimedPath, checker) -> None:
    ups = uploads.uploads
    assert ups[0].t0 == 0 and ups[-1].t1 == pytest.approx(path.duration, abs=1e-9)
    assert ups[0].start == "takeoff" and all(u.start in ("rest", "flying") for u in ups[1:])
    rests = R.rest_breaks(path)
    for before, up in zip(ups[:-1], ups[1:]):
        assert up.t0 == before.t1
        if up.start == "rest":
            assert np.min(np.abs(rests - up.t0)) < 1e-12 and up.offset == 0
        else:  # beside the one in flight, in the other half of the memory
            assert up.offset != before.offset and up.pieces <= HALF_PIECES and before.pieces <= HALF_PIECES
    for up in ups:
        assert up.pieces >= 2  # Crazyswarm's loader reads a one-row table as a number
        assert up.path.duration == pytest.approx(up.t1 - up.t0, abs=1e-9)
        assert up.path.poly.c.shape[0] <= 8
        assert (up.offset + up.pieces) * PIECE_BYTES <= MEMORY_BYTES
        assert not certify(up.path, checker)
    t = np.linspace(0, path.duration, 20001)
    for float32 in (True, False):
        gap = np.linalg.norm(flown(uploads, t, float32=float32) - path.evaluate(t), axis=-1).max(axis=0)
        assert np.all(gap <= uploads.distance)
    assert uploads.distance.max() <= max(uploads.tolerance, 2e-5)  # float32 rounding of the plan's own pieces
    assert uploads.pieces == sum(u.pieces for u in ups)


def test_a_plan_that_fits_is_uploaded_as_it_is(corridor):
    scn, checker, W = corridor
    path = parametrise(W, checker, profile="blend").path
    uploads = plan_uploads(path, checker)
    assert len(uploads.uploads) == 1 and not uploads.refit
    assert uploads.pieces == uploads.plan_pieces == path.poly.c.shape[1] <= MEMORY_PIECES
    assert uploads.distance.max() < 2e-5  # float32 rounding only
    check_invariants(uploads, path, checker)


def test_a_snap_plan_of_more_pieces_is_refitted_into_one_upload(corridor):
    scn, checker, W = corridor
    path = parametrise(W, checker, profile="snap").path
    assert path.poly.c.shape[1] > MEMORY_PIECES
    uploads = plan_uploads(path, checker)
    assert len(uploads.uploads) == 1 and uploads.refit and uploads.pieces == MEMORY_PIECES
    up = uploads.uploads[0]
    assert up.path.poly.c.shape[0] == 8
    assert uploads.speed <= 1.05 * scn.motion.max_speed and uploads.acceleration <= 1.05 * scn.motion.max_acceleration
    check_invariants(uploads, path, checker)


def test_where_no_refit_is_close_enough_the_plans_own_pieces_fly_as_a_chain(corridor):
    scn, checker, W = corridor
    path = parametrise(W[:4], checker, profile="snap").path  # 47 pieces, no stop between the ends
    uploads = plan_uploads(path, checker, tolerance=1e-9)  # below float32 rounding: no refit passes
    assert not uploads.refit and uploads.pieces == uploads.plan_pieces
    assert len(uploads.uploads) == -(-uploads.plan_pieces // HALF_PIECES)
    sizes = [u.pieces for u in uploads.uploads]
    assert max(sizes) - min(sizes) <= 1  # shared evenly, no upload of a piece or two
    assert [u.offset for u in uploads.uploads] == [0, HALF_PIECES] * (len(uploads.uploads) // 2) + [0] * (len(uploads.uploads) % 2)
    check_invariants(uploads, path, checker)


def test_stops_let_the_next_upload_fill_the_memory(zigzag):
    scn, checker, plan = zigzag
    path = plan_trajectory(plan, checker)[0]
    assert path.poly.c.shape[1] > MEMORY_PIECES
    uploads = plan_uploads(path, checker)
    starts = [u.start for u in uploads.uploads]
    assert starts[0] == "takeoff" and "rest" in starts and "flying" not in starts
    check_invariants(uploads, path, checker)


def test_a_plan_of_one_piece_is_uploaded_as_two(corridor):
    scn, checker, W = corridor
    path = parametrise(W[:2], checker, profile="smooth").path
    assert path.poly.c.shape[1] == 1
    uploads = plan_uploads(path, checker)
    assert uploads.pieces == 2 and uploads.plan_pieces == 1
    check_invariants(uploads, path, checker)


def test_an_infeasible_plan_or_a_degree_above_7_is_refused(corridor):
    scn, checker, W = corridor
    path = parametrise(W, checker, profile="blend").path
    moved = TimedPath(type(path.poly)(path.poly.c + 0.0, path.poly.x))
    moved.poly.c[-1, :, 1, :] = moved.poly.c[-1, :, 0, :]  # MAV 1 on top of MAV 0
    with pytest.raises(SwarmpathError, match="not certified.*profile='snap'.*--profile snap"):
        plan_uploads(moved, checker)
    high = TimedPath(type(path.poly)(np.concatenate([np.zeros((3,) + path.poly.c.shape[1:]), path.poly.c]), path.poly.x))
    with pytest.raises(SwarmpathError, match="degree 8.*re-timed with profile snap") as refused:
        plan_uploads(high, checker)
    assert refused.value.keys == ("profile",)  # the command line says --profile
    with pytest.raises(SwarmpathError, match="tolerance"):
        plan_uploads(path, checker, tolerance=0)
