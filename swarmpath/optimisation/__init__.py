"""Length minimisation with start and end fixed (Hobza 2015, section 4.3)."""

from swarmpath.optimisation.fast import minimise_fast
from swarmpath.optimisation.length import METHODS, optimise_length
from swarmpath.optimisation.nelder_mead import minimise_nelder_mead
from swarmpath.optimisation.result import OptimisationResult, Status

__all__ = ["METHODS", "OptimisationResult", "Status", "minimise_fast", "minimise_nelder_mead", "optimise_length"]
