"""Where runs execute: every backend is a :class:`concurrent.futures.Executor`.

- ``serial``: in this process, one run at a time (debugging, tests);
- ``local`` (default) or ``local:N``: a process pool of N workers (default 2),
  started with ``spawn`` (safe with threads; workers import what they need);
- ``dask://HOST:PORT`` (or ``tcp://HOST:PORT``): a running Dask distributed
  scheduler, through ``Client.get_executor()``. The workers must have
  synchron installed (and, for file-based suites, see the same data folder).

Workers limit BLAS / OpenMP to one thread each, so a process pool of N
workers uses N cores, and floating-point results do not depend on how many
threads a library happened to use.
"""
from __future__ import annotations

import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

from models.errors import InputError

__all__ = ["ExecutorSpec", "parse_executor", "open_executor", "check_executor", "SerialExecutor", "ExecutorError",
           "single_thread_env", "DEFAULT_WORKERS"]

DEFAULT_WORKERS = 2
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                "VECLIB_MAXIMUM_THREADS", "SYNCHRON_THREADS")  # the last: the evaluation kernels' threads


class ExecutorError(InputError):
    """A bad executor spec, or a backend that cannot be reached / imported."""


@dataclass(frozen=True)
class ExecutorSpec:
    """kind: ``serial``, ``local`` or ``dask``; workers (local); address (dask)."""

    kind: str
    workers: int = DEFAULT_WORKERS
    address: str = ""

    def __str__(self) -> str:
        if self.kind == "local":
            return f"local ({self.workers} worker processes)"
        if self.kind == "dask":
            return f"dask ({self.address})"
        return "serial (in-process)"


def parse_executor(text: str, workers: int | None = None) -> ExecutorSpec:
    """``serial`` | ``local[:N]`` | ``dask://HOST:PORT`` | ``tcp://HOST:PORT``."""
    t = (text or "local").strip()
    if t == "serial":
        return ExecutorSpec("serial", 1)
    if t == "local" or t.startswith("local:"):
        n = workers or DEFAULT_WORKERS
        if t.startswith("local:"):
            try:
                n = int(t.split(":", 1)[1])
            except ValueError:
                raise ExecutorError(f"executor '{t}': the worker count must be an integer") from None
        if n < 1:
            raise ExecutorError(f"executor '{t}': needs at least one worker")
        return ExecutorSpec("local", n)
    for prefix in ("dask://", "tcp://"):
        if t.startswith(prefix):
            hostport = t[len(prefix):]
            if not hostport or ":" not in hostport:
                raise ExecutorError(f"executor '{t}': expected dask://HOST:PORT")
            return ExecutorSpec("dask", 0, "tcp://" + hostport)
    raise ExecutorError(f"unknown executor '{t}'; use local, local:N, serial or dask://HOST:PORT")


def single_thread_env() -> None:
    """Pin BLAS / OpenMP thread pools and the evaluation kernels (models._threads)
    to one thread (call before numpy loads): the workers already use the cores."""
    for v in _THREAD_VARS:
        os.environ[v] = "1"


def _worker_init() -> None:
    """Process-pool worker start: one BLAS thread; Ctrl-C is the parent's to
    handle (it stops the workers), so a worker ignores SIGINT; solver banners
    on the workers' stdout (HiGHS, IPOPT) would garble the progress bar, so
    stdout goes to /dev/null (stderr is kept)."""
    import signal

    single_thread_env()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    except OSError:
        pass


class SerialExecutor(Executor):
    """Runs each call at ``submit`` in the calling thread; returns a done Future."""

    def __init__(self):
        self._shutdown = False

    def submit(self, fn, /, *args, **kwargs) -> Future:
        if self._shutdown:
            raise RuntimeError("cannot submit after shutdown")
        f = Future()
        f.set_running_or_notify_cancel()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # KeyboardInterrupt included: the runner decides
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            f.set_exception(exc)
        return f

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True


def _dask_executor(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise ExecutorError("the dask executor needs dask[distributed]: pip install 'synchron[dask]'") from None
    try:
        client = Client(address, timeout=10, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ExecutorError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    return client, client.get_executor(pure=False)


def check_executor(spec: ExecutorSpec) -> None:
    """Fail early (ExecutorError) if a Dask scheduler cannot be reached."""
    if spec.kind == "dask":
        client, ex = _dask_executor(spec.address)
        client.close()


@contextmanager
def open_executor(spec: ExecutorSpec | str, workers: int | None = None):
    """Yield an Executor for ``spec``; shut it down (cancelling queued work) on exit."""
    if isinstance(spec, str):
        spec = parse_executor(spec, workers)
    if spec.kind == "serial":
        ex = SerialExecutor()
        try:
            yield ex
        finally:
            ex.shutdown()
        return
    if spec.kind == "local":
        import multiprocessing as mp

        ex = ProcessPoolExecutor(max_workers=spec.workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init)
        try:
            yield ex
        finally:
            ex.shutdown(wait=False, cancel_futures=True)
            _terminate_pool(ex)
        return
    client, ex = _dask_executor(spec.address)
    try:
        yield ex
    finally:
        try:
            ex.shutdown(wait=False)
        finally:
            client.close()


def _terminate_pool(ex: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now (an interrupted sweep must not wait for
    the runs in flight; their rows are simply not stored)."""
    procs = getattr(ex, "_processes", None) or {}
    for p in list(procs.values()):
        try:
            if p.is_alive():
                p.terminate()
        except Exception:
            pass
    for p in list(procs.values()):
        try:
            p.join(timeout=2)
        except Exception:
            pass
