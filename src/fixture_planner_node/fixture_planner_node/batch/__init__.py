"""Planning many products, or one product under many mass/CoG scenarios, on Ray (``fixture-planner
plan-batch``).

* :mod:`.catalogue`: the catalogue YAML, validated, expanded into jobs;
* :mod:`.scenarios`: mass/CoG variants applied to a product;
* :mod:`.job`: one plan (what a Ray task runs; no Ray);
* :mod:`.runner`: Ray (local on loopback, or a cluster), the progress bar, the layout files;
* :mod:`.summary`: the summary table (Markdown, CSV, JSON).
"""
from .catalogue import Catalogue, catalogue_from_dict, load_catalogue
from .job import FAILED, FEASIBLE, INFEASIBLE, Job, JobResult, run_job
from .runner import LOCAL_RAY_ENV, BatchResult, RayStartError, ray_session, run_batch
from .scenarios import Scenario, apply_scenario, sweep
from .summary import COLUMNS, format_markdown, write_summary

__all__ = ["COLUMNS", "FAILED", "FEASIBLE", "INFEASIBLE", "LOCAL_RAY_ENV", "BatchResult", "Catalogue", "Job",
           "JobResult", "RayStartError", "Scenario", "apply_scenario", "catalogue_from_dict", "format_markdown",
           "load_catalogue", "ray_session", "run_batch", "run_job", "sweep", "write_summary"]
