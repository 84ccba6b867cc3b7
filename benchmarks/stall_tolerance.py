"""How the simulated cell copes with a host that stops scheduling a process for a moment.

Runs the quick demo (`cell_bringup.demo --quick`) once per pause length; from 25 s in (the cell
is up) until it ends, every 1..3 s one of its node processes, picked at random, is stopped
(SIGSTOP) for that long and continued. Prints, per pause length, how many pauses hit which
process, the demo's exit code, its failed trials and, for each failure, the pauses in the 8 s
before its result (a trial with its repositioning takes up to about that long). Only processes this script started (the demo's children) are paused.

Run: tools/isolated .venv/bin/python benchmarks/stall_tolerance.py [--pause-s 0.4 0.6] [--seed 1]
     [--target cell_twin] [--max-pauses 1] [--start-s 25] [--after 'stage 0 \(intact\)']
(`--target` pauses only the process of that name, `--max-pauses` stops pausing after that many,
`--start-s` is when pausing starts, counted from the first demo line matching `--after` if given:
together they reproduce one pause of one node at one moment.)
"""
from __future__ import annotations

import argparse
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

STAGE = re.compile(r"stage (\d+)")
FAILED = re.compile(r"^\[demo (\d\d:\d\d:\d\d)\] .*?(\S+ #\d+): failed: (.*)$")


def _children(pid: int) -> list[int]:
    try:
        return [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _stage_now(log_path: Path) -> str:
    """The stage the demo's newest line speaks of (where a pause fell)."""
    for line in reversed(log_path.read_text(errors="replace").splitlines()):
        m = STAGE.search(line)
        if m:
            return f"stage {m.group(1)}"
    return "before stage 0"


def _name(pid: int) -> str:
    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    return os.path.basename((argv[1] if len(argv) > 1 and argv[1] else argv[0]).decode())


def run(pause_s: float, seed: int, out: Path, target: str | None = None, max_pauses: int | None = None,
        start_s: float = 25.0, after: str | None = None) -> dict:
    log_path = out / "demo.log"
    with open(log_path, "w") as log:
        demo = subprocess.Popen([sys.executable, "-m", "cell_bringup.demo", "--quick", "--out", str(out),
                                 "--bags-dir", str(out / "bags")], stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
    rng = random.Random(seed)
    pauses: list[tuple[float, str]] = []          # (wall time, process name)
    start = t0 = time.monotonic()
    armed = after is None
    try:
        while demo.poll() is None:
            if not armed:
                time.sleep(0.2)
                if re.search(after, log_path.read_text(errors="replace")):
                    armed, start = True, time.monotonic()
                continue
            time.sleep(0.5 if time.monotonic() - start < start_s else rng.uniform(1.0, 3.0))
            done = max_pauses is not None and len(pauses) >= max_pauses
            kids = _children(demo.pid) if time.monotonic() - start >= start_s and not done else []
            try:
                kids = [(k, _name(k)) for k in kids]
            except (OSError, IndexError):
                continue                                  # one just ended
            kids = [(k, n) for k, n in kids if target is None or n == target]
            if not kids:
                continue
            victim, name = rng.choice(kids)
            try:
                os.kill(victim, signal.SIGSTOP)
            except OSError:
                continue                                  # it just ended
            try:
                pauses.append((time.time(), name))
                if max_pauses is not None:
                    print(f"  paused {name} for {pause_s:.2f} s at {time.monotonic() - start:.1f} s "
                          f"({_stage_now(log_path)})", flush=True)
                time.sleep(pause_s)
            finally:
                try:
                    os.kill(victim, signal.SIGCONT)
                except OSError:
                    pass
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGINT)
        demo.wait(60)
    failures = []
    today = time.strftime("%Y-%m-%d")
    for line in log_path.read_text().splitlines():
        m = FAILED.match(line)
        if not m:
            continue
        t = time.mktime(time.strptime(f"{today} {m.group(1)}", "%Y-%m-%d %H:%M:%S"))
        recent = [f"{n} at -{t + 1.0 - tp:.1f} s" for tp, n in pauses if t - 8.0 <= tp <= t + 1.0]
        failures.append((m.group(2), m.group(3), recent))
    return {"rc": demo.returncode, "pauses": Counter(n for _, n in pauses), "failures": failures,
            "wall_s": time.monotonic() - t0, "log": log_path}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pause-s", type=float, nargs="+", default=[0.4, 0.6])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--target", help="pause only the process of this name (e.g. cell_twin)")
    parser.add_argument("--max-pauses", type=int, help="stop pausing after this many pauses")
    parser.add_argument("--start-s", type=float, default=25.0, help="seconds into the demo when pausing starts")
    parser.add_argument("--after", help="count --start-s from the first demo log line matching this regex")
    args = parser.parse_args(argv)
    tmp = tempfile.mkdtemp(prefix="stall_tolerance_")          # kept: the node logs explain failures
    for i, pause in enumerate(args.pause_s):
        out = Path(tmp) / f"run{i}_pause_{pause}"
        out.mkdir()
        print(f"== pauses of {pause:.2f} s (seed {args.seed})", flush=True)
        r = run(pause, args.seed, out, args.target, args.max_pauses, args.start_s, args.after)
        hits = ", ".join(f"{n} {c}" for n, c in sorted(r["pauses"].items()))
        print(f"demo exit {r['rc']} after {r['wall_s']:.0f} s; {sum(r['pauses'].values())} pauses ({hits}); "
              f"{len(r['failures'])} failed trial(s)")
        for trial, reason, recent in r["failures"]:
            print(f"  {trial}: {reason}  [paused just before: {', '.join(recent) or 'none'}]")
        print(f"  logs: {r['log']} and {out / 'cell' / 'logs'}")
        if r["rc"] != 0:
            print("  demo log tail:\n    " + "\n    ".join(r["log"].read_text().splitlines()[-8:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
