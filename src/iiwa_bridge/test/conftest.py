"""Shared harness of the iiwa_bridge tests: a fake clock, a recording simulated arm, and a loop
that drives a BridgeCore cycle by cycle with a scripted fixture wrench."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pytest

from iiwa_bridge.backend.sim import SimulatedArm
from iiwa_bridge.config import (BridgeConfig, ComponentConfig, load_cell_geometry)
from iiwa_bridge.kinematics import IiwaKinematics
from iiwa_bridge.runner import BridgeCore


class FakeClock:
    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


class RecordingArm(SimulatedArm):
    """The simulated arm, remembering every commanded setpoint and every integrated position."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.commanded: list[np.ndarray] = []
        self.positions: list[np.ndarray] = []
        self.holds = 0
        self.external = None

    def command(self, q, dq=None):
        super().command(q, dq)
        self.commanded.append(np.array(q, dtype=float))

    def hold(self):
        super().hold()
        self.holds += 1

    def tick(self, dt):
        super().tick(dt)
        self.positions.append(self.state().q)

    def state(self):
        s = super().state()
        if self.external is not None:
            from iiwa_bridge.backend.base import ArmState
            return ArmState(s.stamp_s, s.q, s.dq, np.asarray(self.external, dtype=float))
        return s


@dataclass
class Cycle:
    t: float
    phase: str
    q: np.ndarray
    stop: object = None


@dataclass
class Harness:
    core: BridgeCore
    arm: RecordingArm
    clock: FakeClock
    kin: IiwaKinematics
    cycles: list[Cycle] = field(default_factory=list)

    def feed_quiet(self, n: int = 30, wrench=None) -> None:
        w = np.zeros(6) if wrench is None else wrench
        for _ in range(n):
            self.clock.t += 0.01
            self.core.on_wrench(w)

    def run(self, wrench_fn=None, max_cycles: int = 300000, on_cycle=None) -> None:
        """Step until the operation ends. ``wrench_fn(harness)`` gives the fixture wrench sample
        fed before each cycle (None: no sample this cycle); ``on_cycle(harness, i)`` may act."""
        dt = self.core.config.control.period_s
        for i in range(max_cycles):
            if not self.core.running:
                return
            self.clock.t += dt
            if on_cycle is not None:
                on_cycle(self, i)
            w = np.zeros(6) if wrench_fn is None else wrench_fn(self)
            if w is not None:
                self.core.on_wrench(w)
            if self.core.tools.busy:
                time.sleep(0.002)       # the tool works in real time: do not spin fake cycles
            stop = self.core.step(dt)
            self.cycles.append(Cycle(self.clock.t, self.core.phase, self.arm.state().q, stop))
        raise AssertionError("operation did not finish")

    def tcp(self, q):
        return self.kin.fk(q, self.core.frame)

    def phase_end(self, phase: str) -> np.ndarray:
        """Joint positions at the last cycle of the first run of ``phase``."""
        last = None
        for c in self.cycles:
            if c.phase == phase:
                last = c.q
            elif last is not None:
                break
        assert last is not None, f"phase {phase} never ran: {self.phases()}"
        return last

    def phases(self) -> list[str]:
        out = []
        for c in self.cycles:
            if not out or out[-1] != c.phase:
                out.append(c.phase)
        return out


FAST_GRIPPER = ComponentConfig(grasp_speed_m_s=0.15, open_width_m=0.03)


@pytest.fixture(scope="session")
def cell():
    geo = load_cell_geometry()
    return geo, IiwaKinematics(tool_offsets=geo.tool_offsets())


@pytest.fixture
def make_harness(cell):
    geo, kin = cell
    made = []

    def make(tool_name: str, tool=None, config: BridgeConfig | None = None, require_ft=True,
             require_fixture_state=False, client_lease_timeout_s=0.5) -> Harness:
        """``require_fixture_state`` is False unless the test is about it: the harness feeds no
        fixture states (the tests that need them call ``core.on_fixture_state``)."""
        config = config or BridgeConfig(component=FAST_GRIPPER)
        clock = FakeClock()
        arm = RecordingArm(config.motion.home_joint_positions_rad, kin.velocity_limits, clock=clock)
        core = BridgeCore(kin, geo, config, arm, tool_name, tool, require_ft=require_ft, clock=clock,
                          require_fixture_state=require_fixture_state,
                          client_lease_timeout_s=client_lease_timeout_s)
        h = Harness(core, arm, clock, kin)
        made.append(h)
        h.feed_quiet()
        return h

    yield make
    for h in made:
        h.core.close()
