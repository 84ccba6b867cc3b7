"""benchmarks/planner_peers.py --smoke: the planner and random search on the screwdriver, a few CPU
seconds each; the JSON carries anytime traces and figures that agree with each other."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# a few CPU seconds of work, but two fresh worker processes that import torch: generous on a busy machine
pytestmark = pytest.mark.timeout(1200)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("peers")
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "planner_peers.py"), "--smoke", "--clock", "cpu",
                           "--products", "screwdriver", "--seeds", "0", "--methods", "planner,random",
                           "--json", str(out / "peers.json"), "--out-dir", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return json.loads((out / "peers.json").read_text()), proc.stdout


def _runs(data, method):
    return [r for r in data["runs"] if r["method"] == method]


def test_every_method_ran_once_with_a_trace(smoke):
    data, stdout = smoke
    for method in ("planner", "random"):
        (run,) = _runs(data, method)
        trace = run["trace"]
        assert trace, method
        times = [t for t, _, _ in trace]
        assert times == sorted(times) and times[0] >= 0
        best = [b for _, _, b in trace if b is not None]
        assert best == sorted(best)          # best so far never falls
        if run["time"]["best_J"] is not None:
            assert best[-1] == pytest.approx(run["time"]["best_J"])
            assert 0 < run["time"]["best_J"] <= 1 and run["time"]["unique_feasible"] >= 1
        else:
            assert run["time"]["unique_feasible"] == 0
        assert 0 <= run["time"]["unique_feasible"] <= run["time"]["evaluations"]
    assert "## Equal time T" in stdout and "## Equal evaluation count N" in stdout


def test_peer_obeys_the_time_budget_and_lands_on_the_evaluation_target(smoke):
    data, _ = smoke
    (run,) = _runs(data, "random")
    T, N = data["T_s"]["screwdriver"], data["N"]["screwdriver"]
    assert T == 3.0 and run["budget_s"] == T
    (planner,) = _runs(data, "planner")
    assert N == planner["time"]["evaluations"] > 0          # N: the planner's own count
    assert run["time"]["elapsed_s"] <= T                      # the cut at T lies within T ..
    assert run["ran_s"] >= T                                  # .. and the run went on to T
    ev = run["evals"]
    assert ev["reached"] and ev["evaluations"] == N           # batches end exactly on N
    assert ev["unique_feasible"] <= run["time"]["unique_feasible"]


def test_jstar_is_the_best_of_all_runs(smoke):
    data, _ = smoke
    js = [r["time"]["best_J"] for r in data["runs"] if r["time"]["best_J"] is not None]
    jstar = data["summary"]["screwdriver"]["J_star"]
    if js:
        assert jstar == max(js)
        reached = [r for r in data["runs"] if r["time"]["best_J"] == jstar]
        assert all(r["t_jstar_s"] is not None and r["t_jstar_s"] <= r["ran_s"] for r in reached)
    else:
        assert jstar is None
    assert not math.isnan(data["T_s"]["screwdriver"])


def test_tables_from_the_json_alone(smoke, tmp_path):
    data, _ = smoke
    f = tmp_path / "peers.json"
    f.write_text(json.dumps(data))
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "planner_peers.py"), "--tables-from", str(f)],
                          capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-4000:]
    rows = [l for l in proc.stdout.splitlines() if l.startswith("| screwdriver | 3 |")]
    assert [l.split(" | ")[2] for l in rows] == ["planner", "random"]
    assert not data["partial"]
