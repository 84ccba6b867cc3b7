"""Applying a repaired layout as a real cell can: the product handed over to the Hand-E while the
fixture reconfigures under it (no ROS here; the sequencer node gives the hooks).

The balloon hands stand on height modules on a magnetic worktable: a module's height is a drive
(ApplyLayout), its place on the table and its balloon model are set by hand (an operator; in
the simulated cell, the twin). Neither may change under a product that rests on the hands, and
the product must never be left unsupported. So the cell hands it over:

1. ``hold``: the arm closes the Hand-E on the product where it lies (``product_hold`` at the
   stage's grip point, the directional tests' one: above the CoG on the top surface); the
   fixture still holds it too.
2. ``release``: the fixture vents its hands (``Grip{grip: false, release_holding: true}``: the
   fixture armed, the arm idle and holding).
3. ``lift``: the arm lifts the product ``lift_m`` clear of the pads (``product_lift``).
4. ``reconfigure``: the repaired layout becomes the cell's (``publish_layout``: the planner's
   ``fixture/layout``; the operator, or the twin, moves the hands it names) and the fixture
   drives its modules to the new heights (ApplyLayout).
5. ``baseline``: the empty-fixture baseline again (``record_baseline``): the hands moved, and the
   fixture's own weight and moment moved with them, so the baseline taken before the product
   went on is another fixture's; it would bias every later weighing (a pad of the screwdriver's
   moved 30 mm: 4-7 mm of CoG). The arm holds the product clear and still, the hands are where
   they will stay: the sensor weighs the fixture alone. A refused baseline does not stop the
   hand-over (the product must go back on); the step notes it, and the weigher refuses the later
   weighings rather than use the stale one.
6. ``place``: the arm lowers the product until the fixture sensor sees the pads take it
   (``product_place``, a guarded descent).
7. ``grip``: the fixture's vacuum goes on and every hand holds (Grip).
8. ``let_go``: the arm opens the Hand-E and retracts (``product_release``).

A step that fails ends the procedure with the step named. From the release on, the arm keeps
the product in the Hand-E when a later step fails (it is never dropped); before the release the
product still rests on the fixture. Moving one hand at a time while the other two hold was
considered and not taken: two suction hands hold the product only where the planner's checks say
so, which is exactly what a repair cannot assume.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Protocol

import numpy as np

from .protocol import directional_grip_point

STEPS = ("hold", "release", "lift", "reconfigure", "baseline", "place", "grip", "let_go")


class RepairHooks(Protocol):
    """What the procedure asks of the cell; each raises (any exception) when its step fails."""

    def arm(self, kind: str, target, direction=(0.0, 0.0, 0.0), max_displacement: float = 0.0) -> None: ...
    def fixture_release(self) -> None: ...
    def publish_layout(self, layout: dict) -> None: ...
    def fixture_apply(self, layout: dict) -> None: ...
    def fixture_grip(self) -> None: ...
    def record_baseline(self) -> str: ...


@dataclass
class RepairOutcome:
    """How the procedure went: ``success``, the step that failed (``failed_step``, ``reason``),
    each step's duration [s] in order, and whether the arm still holds the product."""

    success: bool
    failed_step: str = ""
    reason: str = ""
    steps: List[tuple] = field(default_factory=list)      # [(step, seconds)]
    arm_holds_product: bool = False
    baseline: str = ""                                    # what the baseline step says (taken, or why not)

    @property
    def duration_s(self) -> float:
        return float(sum(t for _, t in self.steps))

    def summary(self) -> str:
        timing = ", ".join(f"{s} {t:.1f} s" for s, t in self.steps)
        if self.success:
            note = f"; {self.baseline}" if self.baseline else ""
            return f"repair applied in {self.duration_s:.1f} s ({timing}){note}"
        held = "; the arm still holds the product" if self.arm_holds_product else ""
        return f"repair failed at {self.failed_step}: {self.reason}{held} ({timing})"


def apply_repair(hooks: RepairHooks, product, stage: int, layout: dict, lift_m: float = 0.02,
                 clock: Callable[[], float] = time.monotonic,
                 grip_point: Optional[np.ndarray] = None) -> RepairOutcome:
    """Hand the product of ``stage`` over to the arm, reconfigure the fixture to ``layout`` (the
    repaired layout JSON), weigh the empty fixture again and hand the product back (the module
    docstring's eight steps)."""
    target = np.asarray(grip_point if grip_point is not None else directional_grip_point(product, stage), float)
    out = RepairOutcome(True)
    up = (0.0, 0.0, 1.0)
    actions = [
        ("hold", lambda: hooks.arm("product_hold", target)),
        ("release", hooks.fixture_release),
        ("lift", lambda: hooks.arm("product_lift", target, up, lift_m)),
        ("reconfigure", lambda: (hooks.publish_layout(layout), hooks.fixture_apply(layout))),
        ("baseline", lambda: _baseline(hooks, out)),
        ("place", lambda: hooks.arm("product_place", target, (0.0, 0.0, -1.0), lift_m + 0.015)),
        ("grip", hooks.fixture_grip),
        ("let_go", lambda: hooks.arm("product_release", target)),
    ]
    for name, act in actions:
        t0 = clock()
        try:
            act()
        except Exception as exc:  # noqa: BLE001 - the step's failure is the outcome, named
            out.steps.append((name, clock() - t0))
            out.success, out.failed_step, out.reason = False, name, f"{type(exc).__name__}: {exc}" \
                if not isinstance(exc, RuntimeError) else str(exc)
            # from the release on the arm holds the product: it keeps it (never dropped)
            out.arm_holds_product = STEPS.index(name) >= STEPS.index("release")
            return out
        out.steps.append((name, clock() - t0))
    return out


def _baseline(hooks: RepairHooks, out: RepairOutcome) -> None:
    """The baseline step: never fails the hand-over (the product must go back on the fixture);
    a refusal is kept in the outcome, and the hooks' weigher has dropped the stale baseline."""
    try:
        out.baseline = hooks.record_baseline() or "new empty-fixture baseline taken"
    except Exception as exc:  # noqa: BLE001 - named in the outcome, the hand-over goes on
        out.baseline = f"no new baseline: {exc}"
