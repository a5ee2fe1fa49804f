"""The outcome of a length minimisation, shaped like scipy's ``OptimizeResult``."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class Status(enum.Enum):
    """Why a minimiser stopped."""

    #: the tolerances were met.
    CONVERGED = 0
    #: the iteration or evaluation budget ran out; the best certified path is returned.
    MAX_ITERATIONS = 1
    #: the time budget ran out; the best certified path is returned.
    TIME_LIMIT = 2
    #: nothing shorter was certified; the input is returned.
    NO_IMPROVEMENT = 3


@dataclass(frozen=True)
class OptimisationResult:
    """Outcome of :func:`swarmpath.optimisation.optimise_length`.

    W, (r', n, 2) certified joint path, m (r' may differ from the input's r)
    success, whether the minimiser met its tolerances
    status, :class:`Status`
    message, one line for people
    n_iter, iterations of the method (Nelder-Mead iterations, or outer rounds of 'fast')
    n_motion_checks, joint segments the checker judged during the call
    time_s, wall-clock time, s
    length_before, length_after, ``metrics.length`` of the input and of ``W``, m
    n_newton, Newton systems solved ('fast'; 0 for other methods)
    """

    W: np.ndarray
    success: bool
    status: Status
    message: str
    n_iter: int
    n_motion_checks: int
    time_s: float
    length_before: float
    length_after: float
    n_newton: int = 0
