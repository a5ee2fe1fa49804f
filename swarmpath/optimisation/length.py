"""Length minimisation of a joint path, start and end fixed (Hobza 2015, section 4.3).

One entry point, :func:`optimise_length`, with interchangeable methods (as
``scipy.optimize.minimize``): ``'fast'`` (default), a trust-region sequence of
interior-point solves over smooth models with analytic derivatives, certified by the exact checker
(:mod:`swarmpath.optimisation.fast`), and ``'nelder-mead'``, the thesis's fminsearch with
an infinite penalty on any violation (:mod:`swarmpath.optimisation.nelder_mead`). A
callable ``method(W, checker, **options) -> OptimisationResult`` may be passed instead.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation.fast import minimise_fast
from swarmpath.optimisation.nelder_mead import minimise_nelder_mead
from swarmpath.optimisation.result import OptimisationResult

METHODS: dict[str, Callable[..., OptimisationResult]] = {
    "fast": minimise_fast,
    "nelder-mead": minimise_nelder_mead,
}


def optimise_length(
    W: np.ndarray,
    checker: FeasibilityChecker,
    *,
    method: str | Callable[..., OptimisationResult] = "fast",
    **options,
) -> OptimisationResult:
    """Minimise the team's total length over the interior configurations.

    Parameters
    ----------
    W : (r, n, 2) array
        feasible joint path, m; ``W[0]`` and ``W[-1]`` stay fixed. Not modified.
    checker : FeasibilityChecker
        the exact checker; the returned path passes it.
    method : {'fast', 'nelder-mead'} or callable
        see the module docstring.
    **options
        keyword options of the method (:func:`~swarmpath.optimisation.fast.minimise_fast`,
        :func:`~swarmpath.optimisation.nelder_mead.minimise_nelder_mead`).

    Returns
    -------
    OptimisationResult
        never longer (``metrics.length``) and never infeasible: when nothing shorter is
        certified, ``W`` is (a copy of) the input and ``status`` is ``NO_IMPROVEMENT``.

    Raises
    ------
    ValueError
        for an unknown method; 'fast' also for an infeasible input.

    Examples
    --------
    >>> from swarmpath.scenario.io import scenario_from_mapping
    >>> scn = scenario_from_mapping({"world": {"bounds": [0, 0, 10, 10], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]},
    ...     "team": {"start": [[1, 1], [2, 1]]}, "constraints": {"min_separation": 0.5, "max_range": 4}})
    >>> W = np.array([[[1, 1], [2, 1]], [[2, 3], [3, 3]], [[5, 1], [6, 1]]], dtype=float)
    >>> res = optimise_length(W, FeasibilityChecker(scn))
    >>> res.status.name, round(res.length_after, 3)
    ('CONVERGED', 8.0)
    """
    if callable(method):
        return method(W, checker, **options)
    try:
        run = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}") from None
    return run(W, checker, **options)
