"""The paper's experimental protocol, as the list of trials one stage runs (no ROS here).

Per stage, in order:
- every screw operation of the stage once per location: removal, then tightening
  (TrialMarker names ``removal`` / ``tightening``; trial index = location index, 0-based);
- every component removal of the stage ``component_trials`` times (paper: 10), each after an
  independent repositioning of the object at that stage (name = the operation's name, dis-1..3);
- on ``directional_stage`` (paper: the intact product), ``directional_trials`` (paper: 5) of each
  of the 11 directional-load tests, each after a repositioning.
Marker names and trial indices are exactly what `cell-margins` expects.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from cell_description.vocabulary import (ARM_COMPONENT_REMOVAL, ARM_DIRECTIONAL, ARM_KIND, COMPONENT_REMOVAL,
                                         DIRECTIONAL_TESTS, SCREW_MARKER, SCREW_REMOVAL, SCREW_TIGHTENING,
                                         TRIAL_DIRECTIONAL, TRIAL_OPERATION)

# The commanded motion of each directional-load test (Fig. fig:exp33), from the one table of
# cell_description.vocabulary: the unit vector of a translation, or the axis of a rotation (a, b, c
# about the object z, y, x: KUKA A, B, C), object frame. It goes out as RunOperation.direction.
DIRECTIONS: dict[str, tuple[float, float, float]] = {t.name: t.unit for t in DIRECTIONAL_TESTS}


@dataclass(frozen=True)
class ProtocolConfig:
    """How many trials of what; the defaults are the paper's protocol."""

    component_trials: int = 10
    directional_trials: int = 5
    directional_stage: int = 0
    screw_locations: int | None = None      # None: every screw of the stage
    reposition_noise_m: float = 0.002       # planar placement error, standard deviation [m]
    reposition_noise_rad: float = 0.02      # yaw placement error, standard deviation [rad]
    directions: tuple[str, ...] = tuple(DIRECTIONS)

    def __post_init__(self):
        for name in ("component_trials", "directional_trials", "directional_stage"):
            if getattr(self, name) < 0:
                raise ValueError(f"protocol: {name} must be >= 0, got {getattr(self, name)}")
        unknown = [d for d in self.directions if d not in DIRECTIONS]
        if unknown:
            raise ValueError(f"protocol: unknown directions {unknown}; known: {list(DIRECTIONS)}")

    @classmethod
    def quick(cls) -> "ProtocolConfig":
        """A short run for CI and `make demo QUICK=1`: every kind of trial, fewer repetitions."""
        return cls(component_trials=1, directional_trials=1, screw_locations=1,
                   directions=("x-p", "y-n", "z-p", "a-p", "b-n", "c-p"))


@dataclass(frozen=True)
class Trial:
    """One trial: what the arm does, and how it is marked on /cell/trial."""

    kind: str                 # TrialMarker.kind: TRIAL_OPERATION or TRIAL_DIRECTIONAL
    name: str                 # TrialMarker.name
    trial: int                # TrialMarker.trial
    operation: str            # RunOperation.kind
    target: np.ndarray = field(repr=False)     # object frame [m]
    direction: np.ndarray = field(repr=False)  # unit vector, object frame
    force: float = 0.0        # [N]
    torque: float = 0.0       # [N*m]
    reposition: bool = False  # set the object up afresh (with placement noise) before the trial


def stage_trials(product, stage: int, config: ProtocolConfig = ProtocolConfig()) -> list[Trial]:
    """The ordered trials of ``stage`` of a loaded product (cell_description Product)."""
    if not 0 <= stage < product.n_stages:
        raise ValueError(f"{product.name}: stage {stage} does not exist "
                         f"(stages 0..{product.n_stages - 1})")
    trials: list[Trial] = []
    screw_count = {SCREW_REMOVAL: 0, SCREW_TIGHTENING: 0}
    ops = product.stages[stage].operations
    for op in ops:
        if op.kind in SCREW_MARKER:
            index = screw_count[op.kind]
            screw_count[op.kind] += 1
            if config.screw_locations is not None and index >= config.screw_locations:
                continue
            force = float(np.linalg.norm(op.force))
            trials.append(Trial(TRIAL_OPERATION, SCREW_MARKER[op.kind], index, ARM_KIND[op.kind],
                                np.asarray(op.point, float), np.array([0.0, 0.0, -1.0]),
                                # a magnitude: the thread's sense is the tool's business
                                force=force, torque=abs(float(op.torque))))
    # screw removal of all locations first, then tightening, as in the paper's two panels
    trials.sort(key=lambda t: (t.name != SCREW_MARKER[SCREW_REMOVAL], t.trial))
    for op in ops:
        if op.kind == COMPONENT_REMOVAL:
            pull = np.asarray(op.force, float)
            unit = pull / np.linalg.norm(pull) if np.linalg.norm(pull) > 0 else np.array([0, 0, 1.0])
            for k in range(config.component_trials):
                # force 0: the arm's own pull-force limit; the table's peak is the expected load,
                # not a limit (a part held a little harder than the mean must still come off)
                trials.append(Trial(TRIAL_OPERATION, op.name, k, ARM_COMPONENT_REMOVAL,
                                    np.asarray(op.point, float), unit,
                                    force=0.0, torque=float(op.torque), reposition=True))
    if stage == config.directional_stage:
        grip = directional_grip_point(product, stage)
        for name in config.directions:
            for k in range(config.directional_trials):
                trials.append(Trial(TRIAL_DIRECTIONAL, name, k, ARM_DIRECTIONAL, grip,
                                    np.asarray(DIRECTIONS[name], float), reposition=True))
    return trials


def directional_grip_point(product, stage: int) -> np.ndarray:
    """Where the gripper holds the object in the directional tests (and a repair's hand-over):
    above the CoG, on the top surface of the stage mesh (the paper kept 'the gripper attachment
    region similar')."""
    st = product.stages[stage]
    cog = np.asarray(st.cog, float)
    top = float(np.max(st.vertices[:, 2]))
    return np.array([cog[0], cog[1], top])
