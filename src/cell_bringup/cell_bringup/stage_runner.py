"""Runs one stage's trials in order and bounds each trial's active interval (no ROS here).

The runner is given four callables by the node that owns it, so the sequencing logic is tested
without ROS: ``reposition(stage, trial, seed)`` sets the object up afresh, ``run(trial, on_phase)``
executes the operation and calls ``on_phase(name)`` whenever the arm reports a phase,
``mark(trial, active, stamp_s)`` publishes a TrialMarker, ``status(...)`` reports progress, and the
optional ``identify(stage)`` weighs the product before the stage's first trial (raising fails the
stage: an implausible weight is a named fault).

Why markers follow the arm's phases and not the action call: the samples just before a trial's
active interval are its stationary signal (cell-margins subtracts their median), so the interval
must start when the load starts (press, pull, load), not when the arm starts approaching.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable, Protocol

from .protocol import Trial

DEFAULT_ACTIVE_PHASES = ("press", "loosen", "tighten", "pull", "load")


@dataclass
class OperationOutcome:
    success: bool
    reason: str = ""


def directional_outcome(success: bool, failure_reason: str) -> OperationOutcome:
    """What an ended directional-load test means. The test loads until support is lost, so a
    stop on the fixture's ``vacuum_lost`` (its watchdog saw the loss first) is the test's end,
    not a failure. Any other fixture fault (bus_error, heartbeat_lost, drive_fault) is the fixture
    failing, not support lost, and counts as a failed trial."""
    if success:
        return OperationOutcome(True, failure_reason)
    if failure_reason.startswith("fixture_fault: vacuum_lost"):
        return OperationOutcome(True, f"support lost ({failure_reason})")
    return OperationOutcome(False, failure_reason)


class StageHooks(Protocol):
    def reposition(self, stage: int, trial: Trial, seed: int) -> None: ...
    def run(self, trial: Trial, on_phase: Callable[[str], None]) -> OperationOutcome: ...
    def mark(self, trial: Trial, active: bool) -> None: ...
    def status(self, state: str, done: int, total: int, failed: int, message: str) -> None: ...
    # optional: ``identify(stage)`` weighs the product at the start of the stage; raising fails it


class StageCancelled(Exception):
    pass


class StageRunner:
    """Sequences trials; one stage at a time; ``cancel()`` stops after the current trial."""

    def __init__(self, hooks: StageHooks, active_phases=DEFAULT_ACTIVE_PHASES,
                 stationary_s: float = 0.5, sleep=time.sleep):
        self.hooks = hooks
        self.active_phases = frozenset(active_phases)
        self.stationary_s = stationary_s
        self._sleep = sleep
        self._cancel = threading.Event()
        self.busy = threading.Lock()

    def cancel(self) -> None:
        self._cancel.set()

    def run_stage(self, stage: int, trials: list[Trial], seed: int = 0) -> tuple[int, int]:
        """Run ``trials``; returns (done, failed). A failed operation, or a set-up (repositioning,
        re-grip) that fails, is reported as that trial's failure with its reason and the stage goes
        on with the next trial (the paper counts failures, e.g. screw-removal success rates; a
        node that died and comes back lets the later trials run)."""
        if not self.busy.acquire(blocking=False):
            raise RuntimeError("a stage is already running")
        self._cancel.clear()
        done = failed = 0
        error = None
        try:
            self.hooks.status("running", 0, len(trials), 0, f"stage {stage}: {len(trials)} trials")
            # weigh the product before the first trial (product held, tool away); an implausible
            # weight raises and fails the stage with its named fault
            identify = getattr(self.hooks, "identify", None)
            if identify is not None:
                identify(stage)
            if self._cancel.is_set():
                raise StageCancelled
            for i, trial in enumerate(trials):
                if self._cancel.is_set():
                    raise StageCancelled
                outcome = None
                if trial.reposition:
                    try:
                        self.hooks.reposition(stage, trial, seed * 100003 + i)
                    except Exception as exc:  # noqa: BLE001 - this trial fails, the stage goes on
                        outcome = OperationOutcome(False, f"set-up: {exc}")
                if outcome is None:
                    # the stationary window the analysis subtracts as offset
                    self._sleep(self.stationary_s)
                    if self._cancel.is_set():
                        raise StageCancelled
                    outcome = self._run_marked(trial)
                done += 1
                failed += 0 if outcome.success else 1
                self.hooks.status("running", done, len(trials), failed,
                                  f"{trial.name} #{trial.trial}: "
                                  + ("ok" if outcome.success else f"failed: {outcome.reason}"))
            final = ("done", f"stage {stage} finished")
        except StageCancelled:
            final = ("failed", f"stage {stage} cancelled")
        except Exception as exc:  # report, never leave the cell without a final status
            final, error = ("failed", f"stage {stage}: {exc}"), exc
        finally:
            self.busy.release()
        # only now: a client that answers "done" with the next StageRequest finds the runner free
        self.hooks.status(final[0], done, len(trials), failed, final[1])
        if error is not None:
            raise error
        return done, failed

    def _run_marked(self, trial: Trial) -> OperationOutcome:
        open_ = [False]

        def on_phase(phase: str) -> None:
            active = phase in self.active_phases
            if active and not open_[0]:
                open_[0] = True
                self.hooks.mark(trial, True)
            elif not active and open_[0]:
                open_[0] = False
                self.hooks.mark(trial, False)

        try:
            outcome = self.hooks.run(trial, on_phase)
        except StageCancelled:
            raise
        except Exception as exc:  # noqa: BLE001 - e.g. an unanswered goal: this trial fails, named
            outcome = OperationOutcome(False, f"{type(exc).__name__}: {exc}")
        finally:
            if open_[0]:
                self.hooks.mark(trial, False)
        return outcome
