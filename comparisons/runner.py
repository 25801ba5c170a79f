"""The sweep: jobs, their seeds, the worker function, and the loop that runs
them through an Executor into the store.

Seeds. Each run's seed is drawn from ``numpy.random.SeedSequence(root_seed,
spawn_key=(id(case), id(planner), run))``, where ``id`` is the CRC-32 of the
name (a fixed checksum, not Python's per-process salted ``hash``). A run's
seed therefore depends only on (root seed, case name, planner spec, run
index): not on the executor, the order, the other planners or cases of the
sweep, or ``--quick``.

Resume. The store key is (suite, case, planner, run, seed); a job whose key
is stored is skipped. Rows are appended as runs finish, so re-running the
same command after an interruption runs exactly the missing jobs.

Failure isolation. :func:`execute` never raises: an exception in a suite or
planner becomes a row with status ``error``; a run that exceeds a hard CPU
limit (``3 * budget + 30`` s of the process's CPU time, enforced with
``SIGPROF`` where the run is in a process's main thread: a busy machine does
not move it, so whether a run is stopped does not depend on the load) or a
hang limit (``10`` times that, of wall time, ``SIGALRM``: a run that waits
without computing) becomes a ``timeout`` row; ``overrun`` flags runs
whose wall time exceeds ``budget * 1.1 + 0.5`` s. A process-pool worker that
dies (segfault, OOM killer) breaks the pool: the pool is restarted and the
runs that were in flight are re-run one at a time; one that breaks the pool
on its own is recorded as an ``error`` row (see :func:`sweep`).
"""
from __future__ import annotations

import os
import signal
import socket
import threading
import time
import traceback
import zlib
from concurrent.futures import FIRST_COMPLETED, CancelledError, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from comparisons.executors import ExecutorSpec, open_executor, parse_executor
from comparisons.store import REFERENCE, Store
from comparisons.suites import Case, Suite
from planners.problems import Status

__all__ = ["Job", "SweepResult", "run_seed", "plan_jobs", "execute", "sweep", "overrun",
           "hard_limit_s", "RESERVED"]

#: fields the runner owns in a row (a suite's metrics cannot override them)
RESERVED = ("suite", "case", "planner", "run", "seed", "kind", "budget_s", "case_index", "case_size",
            "overrun", "host", "pid", "finished_at", "runner_wall_s")


# =========================================================================== seeds and jobs


def _stable_id(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


def run_seed(root_seed: int, case_name: str, planner: str, run: int) -> int:
    """The seed (0 <= seed < 2**32) of one run, a pure function of its arguments."""
    ss = np.random.SeedSequence(int(root_seed), spawn_key=(_stable_id(case_name), _stable_id(planner), int(run)))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class Job:
    """One unit of work: a run of a planner on a case, or a case's reference."""

    suite: Suite = field(compare=False)
    case: Case
    planner: str
    run: int
    seed: int
    budget_s: float

    @property
    def is_reference(self) -> bool:
        return self.planner == REFERENCE

    @property
    def key(self) -> tuple:
        return (self.suite.name, self.case.name, self.planner, int(self.run), int(self.seed))

    def describe(self) -> str:
        what = "reference" if self.is_reference else f"{self.planner} #{self.run}"
        return f"{self.case.name} {what}"


def plan_jobs(suite: Suite, cases: list[Case], planners: list[str], runs: int, root_seed: int,
              budget_s: float, reference_budget_s: float | None = None) -> list[Job]:
    """Every job of a sweep: the references first (one per case, when the
    suite has one), then run 0 of every (case, planner), run 1, ... (so a
    partial sweep covers every planner evenly)."""
    jobs = []
    if suite.has_reference:
        rb = suite.reference_budget() if reference_budget_s is None else reference_budget_s
        for c in cases:
            jobs.append(Job(suite, c, REFERENCE, 0, run_seed(root_seed, c.name, REFERENCE, 0), rb))
    for r in range(runs):
        for c in cases:
            for p in planners:
                jobs.append(Job(suite, c, p, r, run_seed(root_seed, c.name, p, r), budget_s))
    return jobs


# =========================================================================== the worker


def hard_limit_s(budget_s: float) -> float:
    """CPU time (s, the run's process) after which the runner stops a run itself."""
    return 3.0 * float(budget_s) + 30.0


def hang_limit_s(budget_s: float) -> float:
    """Wall time (s) after which the runner stops a run that waits without computing."""
    return 10.0 * hard_limit_s(budget_s)


def overrun(wall_s, budget_s: float) -> bool:
    """Did a run overrun its budget (wall_s > budget * 1.1 + 0.5 s)?"""
    try:
        return float(wall_s) > float(budget_s) * 1.1 + 0.5
    except (TypeError, ValueError):
        return False


class _HardLimit(BaseException):
    """Raised by a timer; a BaseException so that planners' ``except Exception`` do not swallow it.
    ``args[0]``: which limit (``"CPU"`` or ``"hang"``)."""


#: the timers :func:`_hard_limit` sets: (limit name, signal, itimer)
_TIMERS = (("CPU", "SIGPROF", "ITIMER_PROF"), ("hang", "SIGALRM", "ITIMER_REAL"))


@contextmanager
def _hard_limit(cpu_s: float, wall_s: float):
    """Stop the run (raise :class:`_HardLimit`) after ``cpu_s`` of the process's
    CPU time or ``wall_s`` of wall time, whichever comes first."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return
    old = {}
    for (name, sig, timer), seconds in zip(_TIMERS, (cpu_s, wall_s)):
        def _stop(signum, frame, name=name):
            raise _HardLimit(name)
        old[sig] = signal.signal(getattr(signal, sig), _stop)
        signal.setitimer(getattr(signal, timer), seconds)
    try:
        yield
    finally:
        for name, sig, timer in _TIMERS:
            signal.setitimer(getattr(signal, timer), 0)
            signal.signal(getattr(signal, sig), old[sig])


@contextmanager
def _one_thread():
    """BLAS / OpenMP pools limited to one thread during a run (same numbers on every executor)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=1):
        yield


def _flat(out: dict) -> tuple[dict, dict]:
    """Split a suite's output into flat metrics and the ``extra`` dict."""
    metrics, extra = {}, dict(out.get("extra") or {})
    for k, v in out.items():
        if k == "extra":
            continue
        if isinstance(v, np.generic):
            v = v.item()
        if v is None or isinstance(v, (bool, int, float, str)):
            metrics[k] = v
        elif hasattr(v, "value") and isinstance(getattr(v, "value"), str):  # enums (Status)
            metrics[k] = v.value
        else:  # a nested value returned as a metric: keep it, but out of the flat columns
            extra[k] = v
    return metrics, extra


def _settle_status(metrics: dict) -> None:
    """A row's status by today's names (:meth:`planners.problems.Status.parse`;
    a suite that names none: ``valid``) and its success (default: a valid
    answer); a status no version knows makes the row an ``error`` saying so."""
    try:
        status = Status.parse(metrics.get("status", "valid"))
    except ValueError as exc:
        metrics.update(status="error", success=False, message=f"the suite's row: {exc}")
        return
    metrics["status"] = status.value
    metrics.setdefault("success", status.has_valid_answer)


def execute(job: Job) -> dict:
    """Run one job and return its row. Never raises (except KeyboardInterrupt)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    limit, hang = hard_limit_s(job.budget_s), hang_limit_s(job.budget_s)
    try:
        with _one_thread(), _hard_limit(limit, hang):
            if job.is_reference:
                out = job.suite.reference(job.case, seed=job.seed, budget_s=job.budget_s)
                out = {"value": None, "status": "error", "message": "the suite returned no reference"} \
                    if out is None else out
            else:
                out = job.suite.run(job.case, job.planner, seed=job.seed, budget_s=job.budget_s)
        if not isinstance(out, dict):
            raise TypeError(f"{type(job.suite).__name__}.run returned {type(out).__name__}, not a dict")
    except _HardLimit as stop:
        which = stop.args[0] if stop.args else "CPU"
        said = f"{limit:.0f} s of CPU time (hard limit)" if which == "CPU" else \
            f"{hang:.0f} s of wall time (hang limit)"
        out = {"status": "timeout", "success": False, "message": f"stopped by the runner after {said}"}
    except Exception as exc:
        out = {"status": "error", "success": False, "message": f"{type(exc).__name__}: {exc}",
               "extra": {"traceback": traceback.format_exc(limit=8)}}
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    metrics, extra = _flat(out)
    for k in RESERVED:
        if k in metrics:
            extra.setdefault("suite_" + k, metrics.pop(k))
    _settle_status(metrics)
    metrics.setdefault("cpu_s", cpu)
    metrics.setdefault("wall_s", wall)
    metrics.setdefault("message", "")
    row = {
        "suite": job.suite.name, "case": job.case.name, "planner": job.planner, "run": int(job.run),
        "seed": int(job.seed), "kind": "reference" if job.is_reference else "run",
        "budget_s": float(job.budget_s), "case_index": job.case.index, "case_size": job.case.size,
        **metrics,
        "overrun": overrun(metrics.get("wall_s"), job.budget_s),
        "runner_wall_s": wall,
        "host": socket.gethostname(), "pid": os.getpid(),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if extra:
        row["extra"] = extra
    return row


def _lost_row(job: Job, message: str) -> dict:
    """The row of a job whose worker process died twice while running it."""
    return {"suite": job.suite.name, "case": job.case.name, "planner": job.planner, "run": int(job.run),
            "seed": int(job.seed), "kind": "reference" if job.is_reference else "run",
            "budget_s": float(job.budget_s), "case_index": job.case.index, "case_size": job.case.size,
            "status": "error", "success": False, "cpu_s": None, "wall_s": None, "message": message,
            "overrun": False, "host": socket.gethostname(), "pid": None,
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


# =========================================================================== the sweep


@dataclass
class SweepResult:
    """total jobs; skipped (already stored); done (stored now); lost (not finished);
    interrupted (Ctrl-C); restarts (broken process pools); elapsed_s."""

    total: int = 0
    skipped: int = 0
    done: int = 0
    lost: int = 0
    interrupted: bool = False
    restarts: int = 0
    elapsed_s: float = 0.0
    errors: list = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.lost == 0 and not self.interrupted


def _capacity(executor, spec: ExecutorSpec) -> int:
    """How many jobs to keep in flight: twice the number of workers."""
    if spec.kind == "serial":
        return 1
    if spec.kind == "local":
        return 2 * spec.workers
    try:
        return max(2, 2 * sum(executor._client.nthreads().values()))
    except Exception:
        return 8


def _progress_bar(total: int, initial: int, desc: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="run", disable=not enabled, dynamic_ncols=True,
                smoothing=0.05, mininterval=0.5)


def sweep(jobs: list[Job], store: Store, executor: ExecutorSpec | str = "serial", *, progress: bool = True,
          max_restarts: int = 50, on_row=None, desc: str = "") -> SweepResult:
    """Run the jobs whose keys are not in ``store``; append each row as it finishes.

    ``on_row(row)`` is called after each stored row. KeyboardInterrupt stops
    the sweep (queued runs are cancelled, workers stopped) and is reported in
    the result, not raised: the caller writes the partial report.

    A broken process pool (a worker died) is restarted; the jobs that were in
    flight become suspects and are re-run one at a time, so a job that kills
    its worker on its own is identified and recorded as an ``error`` row
    while the others complete normally.
    """
    spec = parse_executor(executor) if isinstance(executor, str) else executor
    t_start = time.perf_counter()
    run = _Sweeper(jobs, store, spec, on_row, max_restarts)
    run.bar = _progress_bar(len(jobs), run.res.skipped, desc or (jobs[0].suite.name if jobs else ""), progress)
    try:
        run.run()
    except KeyboardInterrupt:
        run.res.interrupted = True
    finally:
        run.bar.close()
    res = run.res
    res.lost = res.total - res.skipped - res.done
    res.elapsed_s = time.perf_counter() - t_start
    return res


class _Sweeper:
    """One sweep's state: the queue of jobs to run (``pop()`` from the end
    keeps the planned order), the suspects (jobs in flight when a pool
    broke, re-run one at a time), the result and the progress bar."""

    def __init__(self, jobs: list[Job], store: Store, spec: ExecutorSpec, on_row, max_restarts: int):
        self.store, self.spec, self.on_row, self.max_restarts = store, spec, on_row, max_restarts
        todo = [j for j in jobs if j.key not in store]
        self.res = SweepResult(total=len(jobs), skipped=len(jobs) - len(todo))
        self.suspects: set[tuple] = set()
        self.queue = list(reversed(todo))
        self.bar = None
        self.broken_on_submit = False

    def run(self) -> None:
        """Pools one after another until the queue is empty (or too many restarts)."""
        while self.queue:
            casualties = self._one_pool()
            if self.broken_on_submit and not casualties:  # nothing was lost, just restart the pool
                self.res.restarts += 1
                if self.res.restarts > self.max_restarts:
                    break
                continue
            if casualties:
                self.res.restarts += 1
                if len(casualties) == 1 and casualties[0].key in self.suspects:
                    job = casualties[0]
                    self.record(job, _lost_row(job, "the worker process died while running this job alone "
                                                    "(crash in the planner or out of memory)"))
                else:
                    for job in casualties:
                        self.suspects.add(job.key)
                        self.queue.append(job)
                if self.res.restarts > self.max_restarts:
                    break

    def record(self, job: Job, row: dict) -> None:
        if self.store.append(row):
            self.res.done += 1
            if self.on_row is not None:
                self.on_row(row)
        if row.get("status") == "error":
            self.res.errors.append((job.describe(), row.get("message", "")))
        self.bar.update(1)
        self.bar.set_postfix_str(f"{job.describe()}: {row.get('status')}", refresh=False)

    def _one_pool(self) -> list[Job]:
        """Run queued jobs in one executor until the queue is empty or its
        pool breaks; returns the jobs lost with a broken pool."""
        casualties: list[Job] = []
        self.broken_on_submit = False
        with open_executor(self.spec) as ex:
            cap = _capacity(ex, self.spec)
            in_flight: dict = {}
            self._fill(ex, cap, in_flight)
            while in_flight:
                done, _ = wait(list(in_flight), timeout=1.0, return_when=FIRST_COMPLETED)
                for f in done:
                    job = in_flight.pop(f)
                    try:
                        row = f.result()
                    except (BrokenProcessPool, CancelledError):
                        casualties.append(job)
                        continue
                    except Exception as exc:  # transport errors, a Dask KilledWorker, unpicklable rows
                        row = _lost_row(job, f"{type(exc).__name__}: {exc}")
                    self.record(job, row)
                if casualties:
                    casualties.extend(in_flight.values())  # the pool is gone: all in flight are lost
                    in_flight.clear()
                    break
                self._fill(ex, cap, in_flight)
        return casualties

    def _fill(self, ex, cap: int, in_flight: dict) -> None:
        """Submit queued jobs up to ``cap`` in flight; a suspect runs alone."""
        while self.queue and len(in_flight) < cap and not self.broken_on_submit:
            nxt = self.queue[-1]
            alone = nxt.key in self.suspects
            if in_flight and (alone or any(j.key in self.suspects for j in in_flight.values())):
                return
            try:
                fut = ex.submit(execute, nxt)
            except BrokenProcessPool:  # the pool broke before we saw a failed future
                self.broken_on_submit = True
                return
            self.queue.pop()
            in_flight[fut] = nxt
            if alone:
                return
