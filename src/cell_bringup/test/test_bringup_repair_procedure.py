"""A repair as the cell applies it (repair_procedure, repair_step.decide; no ROS): the product is
handed to the Hand-E before the fixture lets go, lifted before the hands move, lowered onto the
reconfigured fixture, gripped before the Hand-E opens; a failure names its step and, once the
fixture has let go, leaves the product in the Hand-E. The decision follows auto_repair."""
import pytest
from cell_description.products import load_product

from cell_bringup.protocol import directional_grip_point
from cell_bringup.repair_procedure import STEPS, apply_repair
from cell_bringup.repair_step import decide, losses_after_repair, needs_change

CURRENT = {"hands": [{"id": 1, "model": "SGB40", "position": [0.143, -0.001, 0.0]},
                     {"id": 2, "model": "SGB40", "position": [0.034, 0.001, 0.0]},
                     {"id": 3, "model": "SGB40", "position": [0.023, -0.128, 0.002]}]}
REPAIRED = {"hands": [dict(h, position=[h["position"][0] + (0.015 if h["id"] == 3 else 0.0), *h["position"][1:]])
                      for h in CURRENT["hands"]]}


class Cell:
    """Records what the procedure asks, in order; ``fail`` names a call that raises."""

    def __init__(self, fail=None):
        self.calls, self.fail = [], fail

    def _do(self, what, *args):
        self.calls.append((what, *args))
        if what == self.fail:
            raise RuntimeError(f"{what} refused")

    def arm(self, kind, target, direction=(0.0, 0.0, 0.0), max_displacement=0.0):
        self._do(kind, tuple(round(float(v), 6) for v in target), tuple(direction), max_displacement)

    def fixture_release(self):
        self._do("release")

    def publish_layout(self, layout):
        self._do("publish", layout)

    def fixture_apply(self, layout):
        self._do("apply", layout)

    def fixture_grip(self):
        self._do("grip")

    def record_baseline(self):
        self._do("baseline")
        return "baseline taken"


@pytest.fixture(scope="module")
def screwdriver():
    return load_product("screwdriver")


def test_the_hand_over_order(screwdriver):
    cell = Cell()
    out = apply_repair(cell, screwdriver, 1, REPAIRED, lift_m=0.02)
    assert out.success and [s for s, _ in out.steps] == list(STEPS)
    # the new empty-fixture baseline: after the hands moved, before the product goes back on
    assert [c[0] for c in cell.calls] == ["product_hold", "release", "product_lift", "publish", "apply",
                                          "baseline", "product_place", "grip", "product_release"]
    grip = tuple(round(float(v), 6) for v in directional_grip_point(screwdriver, 1))
    assert cell.calls[0][1] == grip                              # above the stage's CoG, on top
    assert cell.calls[2][2:] == ((0.0, 0.0, 1.0), 0.02)          # up, clear of the pads
    assert cell.calls[3][1] is REPAIRED and cell.calls[4][1] is REPAIRED
    assert cell.calls[6][3] > 0.02                               # may descend past where it was lifted from
    assert "repair applied" in out.summary() and out.summary().endswith("; baseline taken")
    assert out.baseline == "baseline taken"


def test_a_refused_baseline_does_not_stop_the_hand_over(screwdriver):
    """The product must go back on the fixture: the refusal is noted (the weigher then refuses
    the later weighings), the hand-over goes on."""
    cell = Cell("baseline")
    out = apply_repair(cell, screwdriver, 1, REPAIRED)
    assert out.success and [c[0] for c in cell.calls][-3:] == ["product_place", "grip", "product_release"]
    assert out.baseline == "no new baseline: baseline refused"


@pytest.mark.parametrize("fail, step, holds", [
    ("product_hold", "hold", False), ("release", "release", True), ("apply", "reconfigure", True),
    ("product_place", "place", True), ("grip", "grip", True)])
def test_a_failed_step_is_named_and_the_product_is_never_dropped(screwdriver, fail, step, holds):
    cell = Cell(fail)
    out = apply_repair(cell, screwdriver, 0, REPAIRED)
    assert not out.success and out.failed_step == step and f"{fail} refused" in out.reason
    assert out.arm_holds_product is holds
    assert "product_release" not in [c[0] for c in cell.calls]   # the Hand-E never opens after a failure
    assert cell.calls[-1][0] == fail                              # nothing after the failed step


def test_the_decision_follows_auto_repair():
    assert needs_change(CURRENT, REPAIRED) and not needs_change(CURRENT, CURRENT)
    assert decide(True, CURRENT, CURRENT, [], "stage 1 feasible", auto_repair=True) == ("none", "stage 1 feasible")
    assert decide(True, CURRENT, REPAIRED, [3], "stage 2 tips", auto_repair=True) == ("apply", "stage 2 tips")
    action, why = decide(True, CURRENT, REPAIRED, [3], "stage 2 tips", auto_repair=False)
    assert action == "stop" and "auto_repair is off" in why and "stage 2 tips" in why
    action, why = decide(False, CURRENT, None, [], "no layout within budget", auto_repair=True)
    assert action == "stop" and why == "no feasible repair: no layout within budget"


def test_a_new_balloon_is_no_longer_weak_but_a_moved_or_retracted_hand_is():
    losses = [(0, 2), (1, 2), (1, 3)]
    # hand 2 got another model: its earlier losses were the old balloon's
    assert losses_after_repair(losses, {"changed_models": [2], "moved_hands": []}) == [(1, 3)]
    # moved or retracted hands keep their balloon, and so their losses
    assert losses_after_repair(losses, {"changed_models": [], "moved_hands": [2],
                                        "retracted_hands": [3]}) == losses
    assert losses_after_repair(losses, None) == losses


def test_a_grip_after_a_retraction_asks_for_the_hands_in_contact_only():
    import threading

    from cell_bringup.repair_step import RepairStep

    step = RepairStep.__new__(RepairStep)            # the bookkeeping only: no node, no clients
    step._cond, step._layout_msg, step.retracted, step._applying = threading.Condition(), None, set(), None
    layout = {"hands": [{"id": 1}, {"id": 2}, {"id": 3}]}
    step.current_layout = lambda: layout
    assert step.grip_hand_ids() == []                                 # nothing retracted: all hands
    step._applying = {"hands": layout["hands"], "retracted_hands": [2]}  # the hand-over's own grip
    assert step.grip_hand_ids() == [1, 3]
    step._applying, step.retracted = None, {2}                        # every later grip
    assert step.grip_hand_ids() == [1, 3]
