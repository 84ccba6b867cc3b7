"""The search for one shared layout (no ROS): DDPM initialisation, mixed-kernel BO, statistics,
ablations. Start with :func:`plan`, which takes the product's evaluator (built at the edge by
:func:`fixture_planner_node.resolve.load_evaluator`) and a search configuration
(``PlannerConfig.search``, by default the evaluator's).

Subpackages, by role (each depends only on those above it):

* :mod:`.encoding`: ``candidates`` (the stage-0 domain G_0, keys, features, stage-0 geometry),
  ``archive`` (the evaluated records of a run);
* :mod:`.surrogate`: ``kernels`` (mixed kernel), ``gp`` (exact GP with rank-1 updates);
* :mod:`.acquisition`: ``analytic`` (EI, gate, blend), ``selection`` (argmax / exploration);
* :mod:`.initialisation`: ``ddpm`` (network, loss, guided sampling, refinement rounds),
  ``structured_random`` (the baseline seeds);
* :mod:`.reporting`: ``statistics``, ``diagnosis`` (why nothing is feasible), ``tables``,
  ``plots``;
* :mod:`.loop`: ``bo`` (the BO loop), ``planner`` (one run), ``ablations``.

The search section's types live with the rest of the configuration in
:mod:`fixture_planner_node.config.search`.
"""
from ..config import SearchConfig
from .encoding import Archive, CandidateSpace
from .loop import InitialData, PlanResult, init_ablation, layout_dict, plan, weight_ablation

__all__ = ["Archive", "CandidateSpace", "InitialData", "PlanResult", "SearchConfig", "init_ablation", "layout_dict",
           "plan", "weight_ablation"]
