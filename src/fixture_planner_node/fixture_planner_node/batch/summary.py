"""The summary table of a batch: one row per job, written as Markdown, CSV and JSON into the output
folder (``summary.md``, ``summary.csv``, ``summary.json``), in catalogue order."""
from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .job import FEASIBLE, Job, JobResult

#: the table's columns, in order
COLUMNS = ("entry", "product", "scenario", "seed", "status", "feasible", "J", "time_s", "cpu_s", "layout_file",
           "reason")
SUMMARY_FILES = ("summary.md", "summary.csv", "summary.json")


def summary_row(job: Job, result: JobResult, layout_file: Optional[str]) -> Dict[str, Any]:
    """One row: ``layout_file`` relative to the output folder (empty unless feasible)."""
    return {"entry": job.entry, "product": job.product, "scenario": job.scenario.name, "seed": job.seed,
            "status": result.status, "feasible": result.status == FEASIBLE,
            "J": None if result.J is None else round(float(result.J), 6), "time_s": round(float(result.time_s), 2),
            "cpu_s": round(float(result.cpu_s), 2), "layout_file": layout_file or "", "reason": result.reason}


def short_reason(reason: str, limit: int = 160) -> str:
    """The first clause of a reason (a diagnosis runs on per stage), at most ``limit`` characters;
    the CSV and JSON keep it whole."""
    first = reason.split("; ")[0]
    return first if len(first) <= limit else first[:limit - 3] + "..."


def format_markdown(rows: Sequence[Dict[str, Any]], title: str = "plan-batch summary") -> str:
    """The rows as a Markdown table (``|`` in a reason escaped)."""
    def cell(k, v):
        if v is None:
            return "-"
        if k == "J":
            return f"{v:.4f}"
        if k == "feasible":
            return "yes" if v else "no"
        if k == "reason":
            v = short_reason(v)
        return str(v).replace("|", "\\|").replace("\n", " ")

    n_ok = sum(1 for r in rows if r["feasible"])
    lines = [f"# {title}", "", f"{len(rows)} plans: {n_ok} feasible, "
             f"{sum(1 for r in rows if r['status'] == 'infeasible')} infeasible, "
             f"{sum(1 for r in rows if r['status'] == 'failed')} failed.", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cell(k, r[k]) for k in COLUMNS) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_summary(out_dir: Path, rows: List[Dict[str, Any]]) -> List[Path]:
    """Write ``summary.md``, ``summary.csv`` and ``summary.json`` into ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    md, cs, js = (out_dir / n for n in SUMMARY_FILES)
    md.write_text(format_markdown(rows))
    with cs.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in COLUMNS})
    js.write_text(json.dumps(rows, indent=2) + "\n")
    return [md, cs, js]
