"""Running a catalogue's jobs on Ray: a local Ray that stays on loopback, or an existing cluster.

:func:`run_batch` starts Ray (:func:`ray_session`) and runs each :class:`~.job.Job` as one Ray
task (:func:`~.job.run_job`, one CPU each, at most ``workers`` at a time). It writes each feasible
plan's layout JSON as it arrives, then the summary table. A progress bar on stderr shows plans
done out of the total and the feasible/infeasible/failed counts with the best J.

Network. A local Ray must not send anything off the machine. On Linux, Ray 2.61 replaces
``_node_ip_address="127.0.0.1"`` with the routable address it finds by "connecting" a UDP socket
to 8.8.8.8. It then binds its gRPC servers to every interface. Even with usage stats off, its
dashboard process asks the cloud metadata servers (169.254.169.254, metadata.google.internal)
which cloud it runs on. :data:`LOCAL_RAY_ENV` stops all three. ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``
makes every Ray process take 127.0.0.1 (the single-machine mode Ray uses on macOS). The HTTP proxy
variables send the metadata requests to a closed loopback port. Loopback itself is exempt
through ``no_proxy``. Ray reads the first variable when it is imported. If ``ray`` was imported
in this process before, and this is not a loopback-only namespace, :func:`ray_session` refuses to
start a local Ray. How this was checked (strace in a namespace with a dead-end route) is in the
planner README.
"""
from __future__ import annotations

import json
import logging
import os
import socket
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Sequence

from ..errors import FixturePlannerError
from .job import FAILED, FEASIBLE, INFEASIBLE, Job, JobResult, run_job
from .summary import summary_row, write_summary

_CLOSED = "http://127.0.0.1:9"  # the discard port: nothing listens, the connection is refused at once
_LOOPBACK = "127.0.0.1,localhost,::1"
#: the environment of a local Ray (and of every process it starts): loopback only, no usage stats
LOCAL_RAY_ENV = {
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_USAGE_STATS_REPORT_URL": _CLOSED + "/",
    "http_proxy": _CLOSED, "https_proxy": _CLOSED, "HTTP_PROXY": _CLOSED, "HTTPS_PROXY": _CLOSED,
    "no_proxy": _LOOPBACK, "NO_PROXY": _LOOPBACK,
}
#: object store of a local Ray [bytes]: results are small (a layout JSON each); Ray's minimum is 75 MiB
OBJECT_STORE_BYTES = 96 * 1024 * 1024


class RayStartError(FixturePlannerError):
    """Ray could not be started or joined, or would not stay on loopback."""


def loopback_only() -> bool:
    """True when the only network interface this process sees is loopback (``tools/isolated``)."""
    return [name for _, name in socket.if_nameindex()] == ["lo"]


@contextmanager
def _environment(values: Dict[str, str]) -> Iterator[None]:
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _code_path() -> str:
    """PYTHONPATH that makes local Ray workers import this very copy of the planner (and of
    ``cell_description``), whatever the driver's sys.path tricks (pytest, a worktree)."""
    import cell_description

    import fixture_planner_node

    dirs = [str(Path(m.__file__).resolve().parents[1]) for m in (fixture_planner_node, cell_description)]
    rest = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p not in dirs]
    return os.pathsep.join(dict.fromkeys(dirs + rest))


#: attempts to start a local Ray: its raylet must register within a fixed 30 s, which a loaded
#: machine can miss (seen at load average 15 on 2 cores); a second start then usually succeeds
LOCAL_START_ATTEMPTS = 3


def _init(ray, address: Optional[str], kwargs: Dict[str, Any]) -> None:
    attempts = 1 if address else LOCAL_START_ATTEMPTS
    for attempt in range(1, attempts + 1):
        try:
            ray.init(logging_level=logging.WARNING, log_to_driver=False, **kwargs)
            return
        except Exception as exc:  # noqa: BLE001 - ConnectionError, RuntimeError, ValueError, Exception from ray.init
            ray.shutdown()  # ends the processes a failed local start left
            if attempt == attempts or "timed out during startup" not in str(exc):
                where = f"--address {address}" if address else "local Ray"
                tries = f" ({attempt} attempts)" if attempt > 1 else ""
                raise RayStartError(f"{where}: Ray did not start{tries}: {type(exc).__name__}: {exc}") from None
            print(f"fixture-planner: warning: local Ray did not start in time (attempt {attempt} of {attempts}): "
                  "starting it again", file=sys.stderr)


@contextmanager
def ray_session(workers: Optional[int], address: Optional[str] = None) -> Iterator[Any]:
    """Start a local Ray with ``workers`` CPUs (loopback only), or join the cluster at ``address``;
    yields the ``ray`` module and shuts Ray down on exit.

    Raises:
        RayStartError: Ray did not start or join, or a local Ray would not stay on loopback.
    """
    if address:
        env = {"RAY_USAGE_STATS_ENABLED": "0"}
        kwargs: Dict[str, Any] = dict(address=address)
    else:
        env = dict(LOCAL_RAY_ENV, PYTHONPATH=_code_path())
        kwargs = dict(address="local", num_cpus=int(workers or 1), include_dashboard=False,
                      _node_ip_address="127.0.0.1", object_store_memory=OBJECT_STORE_BYTES)
    with _environment(env):
        import ray
        from ray._private import ray_constants

        isolated = loopback_only()
        if not address and ray_constants.ENABLE_RAY_CLUSTER and not isolated:
            raise RayStartError("ray was imported in this process before its loopback settings were made, and this "
                                "is not a loopback-only network namespace: run plan-batch in a fresh process, or "
                                "under tools/isolated")
        _init(ray, address, kwargs)
        try:
            ip = ray.util.get_node_ip_address()
            if not address and not isolated and ip not in ("127.0.0.1", "::1"):
                raise RayStartError(f"local Ray took node address {ip}, not loopback: run plan-batch under tools/isolated")
            yield ray
        finally:
            ray.shutdown()


class BatchBar:
    """The tqdm bar of a batch (stderr): plans done / total, feasible, infeasible and failed counts
    and the best J so far."""

    def __init__(self, total: int, enabled: bool):
        self.counts = {FEASIBLE: 0, INFEASIBLE: 0, FAILED: 0}
        self.best: Optional[float] = None
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="plans", unit="plan", file=sys.stderr, dynamic_ncols=True)
            self._postfix()

    def _postfix(self) -> None:
        best = "-" if self.best is None else f"{self.best:.4f}"
        self.bar.set_postfix_str(f"feasible {self.counts[FEASIBLE]}, infeasible {self.counts[INFEASIBLE]}, "
                                 f"failed {self.counts[FAILED]}, best J {best}", refresh=False)

    def update(self, result: JobResult) -> None:
        self.counts[result.status] = self.counts.get(result.status, 0) + 1
        if result.status == FEASIBLE and result.J is not None:
            self.best = result.J if self.best is None else max(self.best, result.J)
        if self.bar is not None:
            self._postfix()
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclass
class BatchResult:
    """The rows of the summary table (catalogue order), the files written and the counts."""

    rows: List[Dict[str, Any]]
    files: List[Path]
    counts: Dict[str, int] = field(default_factory=dict)
    workers: int = 0
    wall_s: float = 0.0
    #: the address the Ray node took (127.0.0.1 for a local Ray)
    node_ip: str = ""
    #: of wall_s, the time to start (or join) Ray [s]
    ray_start_s: float = 0.0


def _write_layout(out_dir: Path, job: Job, result: JobResult) -> Optional[str]:
    if result.layout is None:
        return None
    rel = Path("layouts") / f"{job.label}.json"
    try:
        (out_dir / rel).write_text(json.dumps(result.layout, indent=2) + "\n")
    except OSError as exc:
        result.reason = f"layout not written: {out_dir / rel}: {exc.strerror}"
        return None
    return str(rel)


def _task_failure(job: Job, exc: BaseException) -> JobResult:
    """A task that died (worker crash, out of memory, cancelled) as a failed row."""
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return JobResult(job.index, FAILED, reason=f"Ray task failed: {type(exc).__name__}: {first}"[:300])


def run_batch(jobs: Sequence[Job], out_dir: Path, *, workers: Optional[int] = None, address: Optional[str] = None,
              progress: bool = False) -> BatchResult:
    """Plan every job on Ray and write the layouts and the summary table into ``out_dir``.

    Args:
        jobs: the catalogue's jobs (:attr:`Catalogue.jobs`).
        out_dir: the output folder (created); layouts go to ``out_dir/layouts/``.
        workers: plans at a time (local Ray: its CPUs; default ``min(jobs, CPUs)``; with
            ``address``: default the cluster's CPUs).
        address: an existing Ray cluster to join instead of a local Ray.
        progress: show the progress bar on stderr.

    Returns:
        :class:`BatchResult`. An entry that fails is a row (status ``failed``, its reason); it never
        ends the batch. On KeyboardInterrupt the rows done so far are written, then it re-raises.

    Raises:
        RayStartError: Ray could not start (local) or be joined (``address``).
    """
    out_dir = Path(out_dir)
    try:
        (out_dir / "layouts").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FixturePlannerError(f"--out {out_dir}: cannot create the folder ({exc.strerror})") from None
    if workers is not None and workers < 1:
        raise FixturePlannerError(f"--workers: must be >= 1 (got {workers})")
    if not address and workers is None:
        workers = max(1, min(len(jobs), os.cpu_count() or 1))
    rows: Dict[int, Dict[str, Any]] = {}
    bar = BatchBar(len(jobs), progress)
    t0 = time.perf_counter()
    node_ip, t_ray = "", 0.0
    try:
        with ray_session(workers, address) as ray:
            node_ip, t_ray = ray.util.get_node_ip_address(), time.perf_counter() - t0
            if workers is None:
                workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
            task = ray.remote(num_cpus=1, max_retries=0)(run_job)
            queue, pending = list(jobs), {}
            try:
                while queue or pending:
                    while queue and len(pending) < workers:
                        job = queue.pop(0)
                        pending[task.remote(job)] = job
                    done, _ = ray.wait(list(pending), num_returns=1)
                    for ref in done:
                        job = pending.pop(ref)
                        try:
                            res = ray.get(ref)
                        except Exception as exc:  # noqa: BLE001 - RayTaskError, WorkerCrashedError, ...
                            res = _task_failure(job, exc)
                        rows[job.index] = summary_row(job, res, _write_layout(out_dir, job, res))
                        bar.update(res)
            except KeyboardInterrupt:
                for ref in pending:
                    ray.cancel(ref, force=True)
                raise
    finally:
        bar.close()
        done_rows = [rows[j.index] if j.index in rows else
                     summary_row(j, JobResult(j.index, FAILED, reason="not run: the batch was interrupted"), None)
                     for j in jobs]
        files = write_summary(out_dir, done_rows) if rows else []
    counts = {s: sum(1 for r in done_rows if r["status"] == s) for s in (FEASIBLE, INFEASIBLE, FAILED)}
    return BatchResult(done_rows, files, counts, int(workers or 0), time.perf_counter() - t0, node_ip, t_ray)
