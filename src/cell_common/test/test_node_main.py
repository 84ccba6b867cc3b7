"""run_node: one way to stop for every node: SIGINT and SIGTERM alike, at any moment, exit 0;
a bad parameter exits 2 with one line, an unexpected error 1."""
import signal
import textwrap
import time

import pytest

NODE = textwrap.dedent('''
    import sys, time
    from rclpy.node import Node
    from cell_common.node_main import run_node

    class Slow(Node):
        def __init__(self):
            super().__init__("slow_start")
            print("BUILDING", flush=True)
            time.sleep(float(sys.argv[1]))          # a long start-up (a product loaded, a model built)
            self.pub = self.create_publisher(__import__("std_msgs.msg").msg.String, "x", 1)
            self.create_timer(0.05, lambda: None)
            print("SPINNING", flush=True)

        def destroy_node(self):
            time.sleep(0.3)                         # a bag's close, a reader thread's join
            print("DESTROYED", flush=True)
            return super().destroy_node()

    sys.exit(run_node(Slow, name="slow_start"))
''')


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("when", ["start-up", "spinning"])
def test_a_stop_signal_exits_0_without_a_traceback(procs, sig, when):
    node = procs.python("-c", NODE, "1.5" if when == "start-up" else "0", name="node")
    node.wait_for_line("BUILDING" if when == "start-up" else "SPINNING", timeout_s=30)
    time.sleep(0.2)
    node.popen.send_signal(sig)
    assert node.popen.wait(20) == 0, node.output
    assert "Traceback" not in node.output and "terminate called" not in node.output


def test_a_second_signal_does_not_cut_the_shutdown_short(procs):
    node = procs.python("-c", NODE, "0", name="node")
    node.wait_for_line("SPINNING", timeout_s=30)
    node.popen.send_signal(signal.SIGTERM)
    time.sleep(0.1)
    node.popen.send_signal(signal.SIGINT)                       # while destroy_node runs
    assert node.popen.wait(20) == 0, node.output
    assert "DESTROYED" in node.output and "Traceback" not in node.output


BAD = textwrap.dedent('''
    import sys
    from dataclasses import dataclass
    from rclpy.node import Node
    from cell_common.node_main import run_node
    from cell_common.params import declare_parameters, param

    @dataclass(frozen=True)
    class P:
        rate_hz: float = param(10.0, "rate", unit="Hz", gt=0.0)

    class Bad(Node):
        def __init__(self):
            super().__init__("bad")
            declare_parameters(self, P)
            if sys.argv[1] == "bug":
                raise RuntimeError("a bug")
            print("SPINNING", flush=True)

    sys.exit(run_node(Bad, name="bad", args=sys.argv[2:]))
''')


@pytest.mark.parametrize("case,code,line", [
    ("param", 2, "bad: invalid configuration: parameter rate_hz = -1.0: must be a finite number > 0 Hz"),
    ("bug", 1, "bad: internal error: RuntimeError: a bug"),
])
def test_a_bad_parameter_exits_2_with_one_line_and_a_bug_exits_1(procs, case, code, line):
    args = ["--ros-args", "-p", "rate_hz:=-1.0"] if case == "param" else []
    node = procs.python("-c", BAD, case, *args, name="node")
    assert node.popen.wait(20) == code, node.output
    node.wait_for_line("^" + line.replace("(", r"\(").replace(")", r"\)") + "$", timeout_s=5)
    if case == "param":
        assert "Traceback" not in node.output
        assert [l for l in node.output.splitlines() if l.startswith("bad:")] == ["bad: starting", line]
    else:
        assert "Traceback" in node.output                 # a bug keeps its traceback


UNRAISABLE = textwrap.dedent('''
    # a stop signal that lands inside a weakref callback, as one did inside importlib's module
    # lock callback while a node was still importing (CI): Python cannot raise it there
    import os, signal, weakref
    from cell_common import stop_signals
    stop_signals.install()
    class Thing: pass
    thing = Thing()
    def on_collected(_ref):
        os.kill(os.getpid(), signal.SIGTERM)
        sum(i for i in range(100000))          # the handler runs in here
    ref = weakref.ref(thing, on_collected)
    del thing
    print("stop requested:", stop_signals.stop_requested(), flush=True)
    # an unraisable error that is not our stop is still reported
    class Broken:
        def __del__(self): raise ValueError("not a stop")
    Broken()
''')


def test_a_stop_signal_that_python_cannot_raise_is_kept_quiet_and_still_recorded(procs):
    proc = procs.python("-c", UNRAISABLE, name="unraisable")
    assert proc.popen.wait(30) == 0
    out = proc.output
    assert "stop requested: True" in out
    assert "KeyboardInterrupt" not in out, out
    assert "ValueError: not a stop" in out, out
