"""Initial data of the BO: :mod:`.ddpm` (the DDPM refinement rounds R0..R5, the paper's method) or
:mod:`.structured_random` (the paper's baseline). Both add evaluated records to the run's
:class:`~fixture_planner_node.search.encoding.Archive`."""
from .ddpm import DDPMRun, run_ddpm
from .structured_random import random_seeds

__all__ = ["DDPMRun", "random_seeds", "run_ddpm"]
