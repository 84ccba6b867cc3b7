"""The search loop: :mod:`.bo` (the BO iterations over the candidate pool), :mod:`.planner` (one
planning run: initialisation, BO, verification, x*) and :mod:`.ablations` (the runs behind the
paper's ablation tables)."""
from .ablations import init_ablation, weight_ablation
from .bo import BayesianOptimiser, BORun
from .planner import InitialData, PlanResult, ProgressFn, layout_dict, plan

__all__ = ["BORun", "BayesianOptimiser", "InitialData", "PlanResult", "ProgressFn", "init_ablation", "layout_dict",
           "plan", "weight_ablation"]
