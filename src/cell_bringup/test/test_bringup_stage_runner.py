"""StageRunner bounds each trial's active interval by the arm's load phases, in order."""
import numpy as np
import pytest

from cell_bringup.protocol import Trial
from cell_bringup.stage_runner import OperationOutcome, StageRunner, directional_outcome


def _trial(name, k, reposition=False):
    return Trial("operation", name, k, "screw_removal", np.zeros(3), np.array([0, 0, -1.0]),
                 reposition=reposition)


class Recorder:
    def __init__(self, phases, fail=()):
        self.phases, self.fail, self.events = phases, set(fail), []

    def reposition(self, stage, trial, seed):
        self.events.append(("reposition", trial.name, trial.trial))

    def run(self, trial, on_phase):
        for p in self.phases:
            self.events.append(("phase", p))
            on_phase(p)
            if p == "boom":
                raise RuntimeError("arm exploded")
        ok = (trial.name, trial.trial) not in self.fail
        return OperationOutcome(ok, "" if ok else "screw not found")

    def mark(self, trial, active):
        self.events.append(("mark", trial.name, trial.trial, active))

    def status(self, state, done, total, failed, message):
        self.events.append(("status", state, done, total, failed))
        self.messages = getattr(self, "messages", []) + [message]


def test_markers_open_on_first_active_phase_and_close_when_it_ends():
    hooks = Recorder(["approach", "descend", "press", "loosen", "retract"])
    runner = StageRunner(hooks, stationary_s=0, sleep=lambda s: None)
    assert runner.run_stage(0, [_trial("removal", 0), _trial("removal", 1, reposition=True)]) == (2, 0)
    marks = [e for e in hooks.events if e[0] in ("mark", "phase")]
    first = marks[:6]
    assert first == [("phase", "approach"), ("phase", "descend"), ("phase", "press"),
                     ("mark", "removal", 0, True), ("phase", "loosen"), ("phase", "retract")][:6]
    assert ("mark", "removal", 0, False) in hooks.events
    # close comes after loosen and before the retract phase is reported as done
    i_close = hooks.events.index(("mark", "removal", 0, False))
    assert hooks.events[i_close - 1] == ("phase", "retract")
    assert ("reposition", "removal", 1) in hooks.events
    assert hooks.events[-1] == ("status", "done", 2, 2, 0)


def test_a_failed_operation_is_counted_and_the_stage_goes_on():
    hooks = Recorder(["press"], fail={("removal", 0)})
    runner = StageRunner(hooks, stationary_s=0, sleep=lambda s: None)
    assert runner.run_stage(0, [_trial("removal", 0), _trial("removal", 1)]) == (2, 1)
    # the interval still open at the end of the action is closed
    assert hooks.events.count(("mark", "removal", 0, False)) == 1
    assert hooks.events[-1] == ("status", "done", 2, 2, 1)


def test_an_exception_closes_the_marker_and_fails_that_trial_named():
    hooks = Recorder(["press", "boom"])
    runner = StageRunner(hooks, stationary_s=0, sleep=lambda s: None)
    assert runner.run_stage(1, [_trial("dis-2", 0), _trial("dis-2", 1)]) == (2, 2)
    assert ("mark", "dis-2", 0, False) in hooks.events
    assert hooks.messages[1] == "dis-2 #0: failed: RuntimeError: arm exploded"
    assert hooks.events[-1] == ("status", "done", 2, 2, 2)
    assert not runner.busy.locked()


def test_cancel_stops_before_the_next_trial():
    hooks = Recorder(["press"])
    runner = StageRunner(hooks, stationary_s=0, sleep=lambda s: runner.cancel())
    runner.run_stage(0, [_trial("removal", 0), _trial("removal", 1)])
    assert hooks.events[-1][:2] == ("status", "failed")
    assert not any(e[:2] == ("mark", "removal") for e in hooks.events)


def test_the_final_status_comes_when_the_next_stage_can_start():
    """A client that answers "done" with the next StageRequest at once must not be refused."""
    class NextStageAtOnce(Recorder):
        def status(self, state, done, total, failed, message):
            super().status(state, done, total, failed, message)
            if state == "done" and not self.asked:
                self.asked = True
                self.next_run.append(runner.run_stage(1, [_trial("dis-2", 0)]))

    hooks = NextStageAtOnce(["press"])
    hooks.asked, hooks.next_run = False, []
    runner = StageRunner(hooks, stationary_s=0, sleep=lambda s: None)
    assert runner.run_stage(0, [_trial("removal", 0)]) == (1, 0)
    assert hooks.next_run == [(1, 0)]          # stage 1 ran from inside stage 0's "done"


@pytest.mark.parametrize("success, reason, counted_ok", [
    (True, "", True),                                                       # the arm saw the loss
    (False, "fixture_fault: vacuum_lost (hand 3): hand 3 lost vacuum while holding", True),
    (False, "fixture_fault: bus_error (hand 0): no frames from fixture nodes 11, 12", False),
    (False, "fixture_fault: heartbeat_lost (hand 2): hand 2 drive (node 12) heartbeat lost", False),
    (False, "ft_timeout: last F/T sample 0.51 s ago (limit 0.5 s)", False),
])
def test_a_directional_test_ends_by_losing_support_not_by_a_failing_fixture(success, reason, counted_ok):
    outcome = directional_outcome(success, reason)
    assert outcome.success is counted_ok
    assert reason in outcome.reason


def test_a_failed_set_up_fails_that_trial_only_and_the_stage_goes_on():
    """A repositioning or re-grip that fails (a node died) is that trial's failure, named; the
    next trials still run, so the cell continues once the node is back."""
    hooks = Recorder(["press"])
    calls = []

    def reposition(stage, trial, seed):
        calls.append(trial.trial)
        if trial.trial == 1:
            raise RuntimeError("no fixture/grip action server")
    hooks.reposition = reposition
    runner = StageRunner(hooks, sleep=lambda s: None)
    trials = [_trial("dis-1", k, reposition=True) for k in range(3)]
    assert runner.run_stage(1, trials) == (3, 1)
    assert calls == [0, 1, 2]
    assert [e for e in hooks.events if e[0] == "status"][-1] == ("status", "done", 3, 3, 1)
    assert hooks.messages[2] == "dis-1 #1: failed: set-up: no fixture/grip action server"
    assert [e[2] for e in hooks.events if e[0] == "mark" and e[3]] == [0, 2]   # trial 1 never loaded
