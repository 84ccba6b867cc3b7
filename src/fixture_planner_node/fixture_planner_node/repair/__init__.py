"""Repair of a shared layout when the product in the cell is not what its file says (issue #17).

No ROS here. Entry point: :func:`repair_layout` (``fixture-planner repair`` and the planner node's
``planner/repair`` action call it). Modules, one concept each:

* :mod:`.measured`: ``M.json`` (measured mass and CoG per stage, weak hands), parsed and checked,
  and the mass properties of every stage still to come;
* :mod:`.weak`: the weak-hand model (a hand that lost vacuum);
* :mod:`.search`: the change sets (retract / move / re-model hands) and their cheapest-first search;
* :mod:`.plan`: :func:`repair_layout`, the request checks and the output JSON;
* :mod:`.config`: the ``repair:`` section of ``config/planner.yaml``.

Example:
    >>> from fixture_planner_node.resolve import load_evaluator
    >>> from fixture_planner_node.layout_io import read_layout
    >>> from fixture_planner_node.repair import read_measured, repair_layout
    >>> ev = load_evaluator("screwdriver")
    >>> lay = read_layout("layout.json")                                          # doctest: +SKIP
    >>> res = repair_layout(ev, lay, 2, read_measured("M.json", ev.product))      # doctest: +SKIP
    >>> res.success, res.moved_hands, res.reason                                  # doctest: +SKIP
"""
from .config import RepairConfig, repair_config
from .measured import Measured, MeasuredError, StageProperties, measured_from_dict, measured_from_text, read_measured
from .plan import EXIT_NO_REPAIR, RepairRequestError, RepairResult, repair_layout

__all__ = ["EXIT_NO_REPAIR", "Measured", "MeasuredError", "RepairConfig", "RepairRequestError", "RepairResult",
           "StageProperties", "measured_from_dict", "measured_from_text", "read_measured", "repair_config",
           "repair_layout"]
