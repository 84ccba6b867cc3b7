"""The sequencer's repair step at the start of a stage (ROS wiring; the logic is plain Python in
:mod:`cell_bringup.repair_procedure` and :func:`decide`).

After the stage's identification, the measured mass properties (``{"stages": {"S": {"mass_kg",
"cog_m"}}, "weak_hands": [...]}``) and the layout in force go to the planner's
``planner/repair`` action (fixture_msgs/action/RepairLayout). When it says a change is needed:

- ``auto_repair`` true: the cell applies it (:func:`cell_bringup.repair_procedure.apply_repair`:
  the Hand-E holds the product while the fixture reconfigures) and the stage goes on;
- ``auto_repair`` false: the stage stops, its status naming the change it would make.

No feasible repair stops the stage either way.
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

from cell_common.action_client import ActionClient
from cell_common.futures import wait_for_future
from cell_description import topics
from cell_description.qos import LATCHED

from fixture_msgs.action import ApplyLayout, Grip, RepairLayout, RunOperation
from fixture_msgs.msg import FixtureFault, FixtureLayout

from .repair_procedure import RepairOutcome, apply_repair


@dataclass
class RepairDecision:
    """What the repair step did at a stage's start: ``action`` one of ``none`` (the layout
    holds), ``repaired``, ``stop`` (a change is needed and auto_repair is off, or no feasible
    repair, or the procedure failed)."""

    stage: int
    action: str
    reason: str = ""
    moved_hands: list = field(default_factory=list)
    layout: Optional[dict] = None
    check_s: float = 0.0
    outcome: Optional[RepairOutcome] = None

    def message(self) -> str:
        moved = f"hands {self.moved_hands} move" if self.moved_hands else "no hand moves"
        models = (self.layout or {}).get("changed_models") or []
        if models:
            moved += f", hands {sorted(int(h) for h in models)} change model"
        if self.action == "none":
            return f"stage {self.stage}: the layout holds ({self.reason})"
        if self.action == "repaired":
            return f"stage {self.stage}: repaired ({moved}; {self.reason}); {self.outcome.summary()}"
        change = "" if self.layout is None else f"; it would apply {layout_text(self.layout)}"
        done = f"; {self.outcome.summary()}" if self.outcome is not None else ""
        return f"stage {self.stage}: stopped: {self.reason} ({moved}{change}){done}"


def layout_text(layout: dict) -> str:
    return ", ".join(f"hand {h['id']} {h['model']} at {[round(1000 * v, 1) for v in h['position']]} mm"
                     for h in layout.get("hands", []))


def needs_change(current: dict, repaired: dict) -> bool:
    """Whether ``repaired`` moves, re-heights or swaps any hand of ``current`` (1 µm tolerance)."""
    def key(layout):
        return sorted((int(h["id"]), str(h["model"]), tuple(round(float(v), 6) for v in h["position"]))
                      for h in layout["hands"])
    return key(current) != key(repaired)


def decide(success: bool, current: dict, repaired: Optional[dict], moved_hands, reason: str,
           auto_repair: bool) -> tuple[str, str]:
    """``("none" | "apply" | "stop", why)`` from the planner's RepairLayout result."""
    if not success:
        return "stop", f"no feasible repair: {reason}"
    if repaired is None or not (moved_hands or needs_change(current, repaired)):
        return "none", reason or "no change needed"
    if not auto_repair:
        return "stop", f"a repair is needed and auto_repair is off: {reason}"
    return "apply", reason


def losses_after_repair(vacuum_losses: list, repaired: Optional[dict]) -> list:
    """The (stage, hand id) vacuum losses that still make a hand weak after ``repaired`` was
    applied: a hand whose model the repair changed has a new balloon (the planner's weak-hand
    model, repair/weak.py), so its earlier losses no longer count; kept, they would make the next
    stage's re-check take the new balloon as weak and replace it again."""
    new = {int(h) for h in (repaired or {}).get("changed_models") or []}
    return [(s, h) for s, h in vacuum_losses if int(h) not in new]


def layout_to_msg(layout: dict, product: str) -> FixtureLayout:
    from fixture_msgs.msg import BalloonHand

    msg = FixtureLayout(product=product)
    msg.header.frame_id = "object"
    for h in layout["hands"]:
        hand = BalloonHand(id=int(h["id"]), model=str(h["model"]))
        hand.position.x, hand.position.y, hand.position.z = (float(v) for v in h["position"])
        msg.hands.append(hand)
    return msg


def msg_to_layout(msg: FixtureLayout) -> dict:
    return {"product": msg.product,
            "hands": [{"id": int(h.id), "model": h.model,
                       "position": [h.position.x, h.position.y, h.position.z]} for h in msg.hands]}


class RepairStep:
    """The repair step's clients on the sequencer node ``node`` (which also owns ``arm_goal``:
    the RunOperation client with its lease)."""

    def __init__(self, node, product, run_arm, callback_group, auto_repair: bool, lift_m: float,
                 repair_timeout_s: float = 120.0, record_baseline=None):
        self.node, self.product, self.run_arm = node, product, run_arm
        #: () -> str: the empty-fixture baseline again, during the hand-over (the sequencer's
        #: weigher); raises when refused. None: not taken (a cell that does not weigh)
        self._record_baseline = record_baseline
        self.auto_repair, self.lift_m, self.repair_timeout_s = auto_repair, lift_m, repair_timeout_s
        self.repair = ActionClient(node, RepairLayout, topics.PLANNER_REPAIR, callback_group=callback_group)
        self.apply = ActionClient(node, ApplyLayout, topics.FIXTURE_APPLY_LAYOUT, callback_group=callback_group)
        self.grip = ActionClient(node, Grip, topics.FIXTURE_GRIP, callback_group=callback_group)
        self._layout_msg: Optional[FixtureLayout] = None
        from cell_description.qos import reliable
        self.adopt_pub = node.create_publisher(FixtureLayout, topics.PLANNER_ADOPT_LAYOUT, reliable(10))
        self._cond = threading.Condition()
        node.create_subscription(FixtureLayout, topics.FIXTURE_LAYOUT, self._on_layout, LATCHED,
                                 callback_group=callback_group)
        node.create_subscription(FixtureFault, topics.FIXTURE_FAULT, self._on_fault, LATCHED,
                                 callback_group=callback_group)
        self.decisions: list[RepairDecision] = []
        #: (stage, hand id) of every vacuum lost while ``excused`` was false: the repair takes such
        #: a hand as weak (a directional test, which loads until support is lost, sets excused)
        self.vacuum_losses: list[tuple[int, int]] = []
        self.excused = False
        self.stage = 0
        #: hands a repair lowered out of contact (the layout's ``retracted_hands``): they cannot
        #: seal, so every grip from then on asks for the others only
        self.retracted: set[int] = set()
        self._applying: Optional[dict] = None        # the repaired layout while its hand-over runs

    def _on_layout(self, msg: FixtureLayout) -> None:
        with self._cond:
            self._layout_msg = msg
            self._cond.notify_all()

    def _on_fault(self, msg: FixtureFault) -> None:
        if msg.active and msg.code == FixtureFault.CODE_VACUUM_LOST and msg.hand_id and not self.excused:
            with self._cond:
                if (self.stage, int(msg.hand_id)) not in self.vacuum_losses:
                    self.vacuum_losses.append((self.stage, int(msg.hand_id)))

    def weak_hands(self) -> list[int]:
        """Hands that lost vacuum outside the directional tests, so far."""
        with self._cond:
            return sorted({h for _, h in self.vacuum_losses})

    def grip_hand_ids(self) -> list[int]:
        """The hands a grip asks for (Grip ``hand_ids``; empty = all): every hand of the layout in
        force but the retracted ones (during a hand-over: the repaired layout's)."""
        layout = self._applying or self.current_layout()
        out = set(self.retracted) if self._applying is None else \
            {int(h) for h in self._applying.get("retracted_hands") or []}
        if not out or layout is None:
            return []
        return sorted(int(h["id"]) for h in layout["hands"] if int(h["id"]) not in out)

    def current_layout(self) -> Optional[dict]:
        with self._cond:
            return None if self._layout_msg is None else msg_to_layout(self._layout_msg)

    # ------------------------------------------------------------------ the step
    def at_stage_start(self, stage: int, measured: dict) -> RepairDecision:
        current = self.current_layout()
        if current is None:
            return RepairDecision(stage, "stop", "no layout on fixture/layout to re-check")
        t0 = time.monotonic()
        result = self._result(self.repair, RepairLayout.Goal(
            product="", layout_json=json.dumps(current), from_stage=stage,
            measured_json=json.dumps(measured)), self.repair_timeout_s, topics.PLANNER_REPAIR)
        check_s = time.monotonic() - t0
        repaired = json.loads(result.layout_json) if result.layout_json else None
        action, why = decide(result.success, current, repaired, list(result.moved_hands), result.reason,
                             self.auto_repair)
        decision = RepairDecision(stage, "none" if action == "none" else "stop", why,
                                  [int(h) for h in result.moved_hands], repaired, check_s)
        if action == "apply":
            # the arm refuses the hold while any fixture fault is active: clear the ones whose
            # cause is gone first (the sequencer's re-grip does the same before every trial; a
            # bus gap on a busy machine, cleared long since, stopped two hand-overs at their hold)
            clear = getattr(self.node, "_clear_faults", None)
            remaining = clear() if clear is not None else ""
            if remaining:
                decision.reason = f"the repair could not be applied: fixture faults remain: {remaining}: {why}"
                self.decisions.append(decision)
                return decision
            self._applying = repaired
            try:
                decision.outcome = apply_repair(self, self.product, stage, repaired, self.lift_m)
            finally:
                self._applying = None
            decision.action = "repaired" if decision.outcome.success else "stop"
            if decision.outcome.success:
                with self._cond:
                    self.vacuum_losses = losses_after_repair(self.vacuum_losses, repaired)
            current = self.current_layout()
            if current is not None and not needs_change(current, repaired):
                # the repaired layout is in force (also after a hand-over that failed past its
                # reconfiguration): its retracted hands stay out of the grips
                self.retracted = {int(h) for h in repaired.get("retracted_hands") or []}
            if not decision.outcome.success:
                decision.reason = f"the repair could not be applied: {why}"
        self.decisions.append(decision)
        return decision

    # ------------------------------------------------------------------ RepairHooks
    def arm(self, kind, target, direction=(0.0, 0.0, 0.0), max_displacement=0.0) -> None:
        goal = RunOperation.Goal(kind=kind, name=f"repair {kind}", max_displacement=float(max_displacement))
        goal.target.x, goal.target.y, goal.target.z = (float(v) for v in target)
        goal.direction.x, goal.direction.y, goal.direction.z = (float(v) for v in direction)
        outcome = self.run_arm(goal)
        if not outcome.success:
            raise RuntimeError(f"{kind}: {outcome.reason}")

    def fixture_release(self) -> None:
        result = self._result(self.grip, Grip.Goal(grip=False, release_holding=True), 30.0,
                              f"{topics.FIXTURE_GRIP} release")
        if not result.success:
            raise RuntimeError(f"fixture release refused: {result.message}")

    def publish_layout(self, layout: dict) -> None:
        """Make the repaired layout the cell's: sent to the planner (``planner/adopt_layout``),
        which publishes it on ``fixture/layout`` (the operator station, or the twin, moves the
        hands it names); wait until it is there (sent again each second)."""
        deadline = time.monotonic() + 15.0
        msg, next_send = layout_to_msg(layout, self.product.name), 0.0
        with self._cond:
            while self._layout_msg is None or needs_change(msg_to_layout(self._layout_msg), layout):
                now = time.monotonic()
                if now >= deadline:
                    raise RuntimeError("the planner did not publish the repaired layout on fixture/layout "
                                       "within 15 s (planner/adopt_layout)")
                if now >= next_send:
                    self.adopt_pub.publish(msg)
                    next_send = now + 1.0
                self._cond.wait(min(deadline - now, 0.5))

    def fixture_apply(self, layout: dict) -> None:
        with self._cond:
            msg = self._layout_msg
        result = self._result(self.apply, ApplyLayout.Goal(layout=msg), 60.0, topics.FIXTURE_APPLY_LAYOUT)
        if not result.success:
            raise RuntimeError(f"apply layout failed: {result.message}")

    def record_baseline(self) -> str:
        if self._record_baseline is None:
            return "no new baseline (the sequencer does not weigh)"
        return self._record_baseline()

    def fixture_grip(self) -> None:
        result = self._result(self.grip, Grip.Goal(grip=True, hand_ids=self.grip_hand_ids()), 30.0,
                              topics.FIXTURE_GRIP)
        if not result.success:
            raise RuntimeError(f"grip failed: {result.message}")

    def _result(self, client, goal, timeout_s, what):
        deadline = time.monotonic() + timeout_s
        if not client.wait_for_server(timeout_sec=min(10.0, timeout_s)):
            raise RuntimeError(f"no {what} action server")
        handle = wait_for_future(client.send_goal_async(goal), max(0.1, deadline - time.monotonic()),
                                 f"the {what} goal response")
        if not handle.accepted:
            raise RuntimeError(f"{what} goal rejected")
        return wait_for_future(handle.get_result_async(), max(0.1, deadline - time.monotonic()), what).result
