"""Candidate steps (thesis eqs 3-4) and their sequential, compatible choice."""

import numpy as np
import pytest

from planning_cases import bundled
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning.steps import best_of, candidate_steps, choose_steps, heading_offsets


def test_offsets_span_the_spread():
    assert heading_offsets(5, np.pi / 4) == pytest.approx([-np.pi / 4, -np.pi / 8, 0, np.pi / 8, np.pi / 4])
    assert heading_offsets(1, np.pi / 4).tolist() == [0.0]


def test_candidates_are_steps_of_length_d_around_the_heading():
    X = np.array([[[0.0, 0.0], [5.0, 5.0]]])
    C, A = candidate_steps(X, np.array([[0.0, np.pi / 2]]), 2.0, heading_offsets(3, np.pi / 4))
    assert C.shape == (1, 2, 3, 2)
    assert np.linalg.norm(C - X[:, :, None], axis=-1) == pytest.approx(2.0)
    assert C[0, 0, 1] == pytest.approx([2.0, 0.0])
    assert C[0, 1, 1] == pytest.approx([5.0, 7.0])
    assert A[0, 1] == pytest.approx([np.pi / 4, np.pi / 2, 3 * np.pi / 4])


def test_best_of():
    ok = np.array([[True, False, True], [False, False, False]])
    assert best_of(np.array([[3.0, 0.0, 1.0], [0.0, 0.0, 0.0]]), ok).tolist() == [2, -1]


def _head_on():
    """Two MAVs 2 m apart facing each other: the straight steps would collide."""
    scn = bundled("corridor")
    checker = FeasibilityChecker(scn)
    X = np.array([[[1.0, 18.0], [3.0, 18.0], [2.0, 17.0]]])
    H = np.array([[0.0, np.pi, np.pi / 2]])
    C, _ = candidate_steps(X, H, 1.0, heading_offsets(5, np.pi / 4))
    valid = checker.mav_motions_valid(np.repeat(X, 5, axis=1).reshape(-1, 2), C.reshape(-1, 2)).reshape(1, 3, 5)
    return checker, X, C, valid


def test_later_mavs_avoid_the_steps_chosen_before_them():
    checker, X, C, valid = _head_on()
    straight = lambda i, ok, Y: np.where(ok[:, 2], 2, best_of(np.abs(np.arange(5) - 2.0)[None], ok))
    Y, choice, alive = choose_steps(checker, X, C, valid, np.array([[0, 1, 2]]), straight)
    assert alive.all()
    assert choice[0, 0] == 2 and choice[0, 1] != 2  # MAV 1 may not fly straight into MAV 0
    I, J = np.triu_indices(3, 1)
    assert checker.pair_motions_valid(X[0, I], Y[0, I], X[0, J], Y[0, J]).all()


def test_no_compatible_candidate_kills_the_proposal_unless_hovering():
    checker, X, C, valid = _head_on()
    never = lambda i, ok, Y: np.full(ok.shape[0], -1)
    _, _, alive = choose_steps(checker, X, C, valid, np.array([[0, 1, 2]]), never)
    assert not alive.any()
    Y, choice, alive = choose_steps(checker, X, C, valid, np.array([[0, 1, 2]]), never, hover=True)
    assert alive.all() and (choice == 5).all() and np.array_equal(Y, X)
