"""The one tolerance of every feasibility threshold, and messages that show the real comparison.

Every check of the evaluator compares a computed value with a configured limit (a tipping margin
of 4 mm, a coverage of 0.90, a tensile capacity, a boundary margin, a spacing). A value that lies
*on* its limit passes: without a tolerance a CoG placed exactly at the 4 mm minimum came out at
3.9999999999999996 mm and was reported "infeasible: 4.0 mm < 4.0 mm". The tolerance is
``ABS_TOL + REL_TOL * |limit|`` in the quantity's SI unit: far below anything a layout or a sensor
can resolve (1 nm, 1 nN), far above floating-point rounding of the evaluator's arithmetic.
"""
from __future__ import annotations

import numpy as np

ABS_TOL = 1e-9
REL_TOL = 1e-9


def at_least(value, limit) -> np.ndarray:
    """``value >= limit`` within the tolerance, elementwise (an infinite limit compares exactly)."""
    value = np.asarray(value, float)
    limit = np.asarray(limit, float)
    finite = np.isfinite(limit)
    slack = np.where(finite, ABS_TOL + REL_TOL * np.abs(np.where(finite, limit, 0.0)), 0.0)
    return value >= limit - slack


def at_most(value, limit) -> np.ndarray:
    """``value <= limit`` within the tolerance (elementwise)."""
    return at_least(-np.asarray(value, float), -np.asarray(limit, float))


def compare(value: float, limit: float, scale: float = 1.0, unit: str = "", relation: str = "<") -> str:
    """``"3.9999 mm < 4 mm"`` with as many digits as it takes for the two numbers to differ in
    print (up to 12 significant digits): a failed check never reads as ``4.0 mm < 4.0 mm``.
    ``scale`` converts from SI for display (1e3 for millimetres)."""
    a, b = float(value) * scale, float(limit) * scale
    u = f" {unit}" if unit else ""
    for digits in range(3, 13):
        sa, sb = f"{a:.{digits}g}", f"{b:.{digits}g}"
        if sa != sb:
            break
    return f"{sa}{u} {relation} {sb}{u}"
