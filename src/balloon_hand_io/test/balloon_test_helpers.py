"""Helpers of balloon_hand_io's tests that several test modules share (module name unique across
the repository: test directories share one import namespace)."""
import time


def wait_until(pred, timeout_s=2.0):
    """Poll ``pred`` until true or ``timeout_s``; returns its last value."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def hold(rig, heights=(0.02, 0.03, 0.025)):
    """Apply heights to hands 1..3 and grip: the fixture holds the object."""
    out = rig.fixture.apply_heights(dict(zip((1, 2, 3), heights)))
    assert out.success, out.message
    grip = rig.fixture.grip()
    assert grip.success, grip.message
