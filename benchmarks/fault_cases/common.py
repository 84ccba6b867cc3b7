"""What every fault case returns (one row of the campaign's table), and the child-process
helpers the cases share."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field


@dataclass
class Row:
    case: str                       # short name, e.g. "kill_fixture"
    injected: str                   # what was done to the cell, in words
    outcome: str = "not run"        # what the cell did, with the measured figures
    failures: list[str] = field(default_factory=list)   # each failed trial or sample, named
    ok: bool = False                # the expected behaviour held


def start(cmd: list, lines: list) -> subprocess.Popen:
    """Start ``cmd`` in a process group of its own; its merged output lines are appended to
    ``lines`` as they come."""
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, stdin=subprocess.DEVNULL, start_new_session=True)

    def pump():
        for raw in proc.stdout:
            lines.append(raw.rstrip("\n"))
    threading.Thread(target=pump, daemon=True).start()
    return proc


def end(proc: subprocess.Popen, timeout_s: float = 5.0) -> int | None:
    """SIGINT, then SIGTERM, then SIGKILL to the group of a process this case started; its exit
    code (None if it could not be reaped)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout_s)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            continue
    return proc.poll()


def wait(cond, timeout_s: float, poll_s: float = 0.01) -> bool:
    """True as soon as ``cond()`` is, False after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(poll_s)
    return False


def wait_line(lines: list, pattern: str, timeout_s: float) -> bool:
    """True once one of ``lines`` matches the regex ``pattern``."""
    regex = re.compile(pattern)
    return wait(lambda: any(regex.search(line) for line in list(lines)), timeout_s, poll_s=0.05)
