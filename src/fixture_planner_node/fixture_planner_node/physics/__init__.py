"""Physics of the planner (no ROS): stage surface model, support region, contact demands, scores and
the vectorised cross-stage evaluator. Start with :class:`Evaluator` (built from a product and its
configuration; :func:`fixture_planner_node.resolve.load_evaluator` resolves names at the edge)."""
from .evaluator import BatchEvaluation, Evaluator, LayoutReport

__all__ = ["BatchEvaluation", "Evaluator", "LayoutReport"]
