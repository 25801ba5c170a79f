"""A first run's compile workers (mission/kernel_workers.py): a command's load of a kernel a running
worker claimed waits for the worker's copy in numba's cache, and compiles it itself (numba's own path)
once the worker has ended without it; a warm cache starts no worker; a bad setting is refused.
(tests/test_kernel_signatures.py checks that the workers' warm-ups compile the commands' very
signatures and every claimed kernel.)"""
import os
import subprocess
import sys
from pathlib import Path

from mission import kernel_workers
from mission.kernel_workers import _AwaitedCache

REPO = Path(__file__).resolve().parents[1]


class _Cache:
    """numba's cache as a worker fills it: the version appears after ``saved_after`` looks."""

    def __init__(self, saved_after):
        self.saved_after, self.looks = saved_after, 0
        self.index_name = "kernel.nbi"

    def load_overload(self, sig, target_context):
        self.looks += 1
        return f"compiled {sig}" if self.saved_after is not None and self.looks > self.saved_after else None


def test_a_load_waits_for_the_running_worker_and_gets_its_copy(monkeypatch):
    monkeypatch.setattr(kernel_workers, "_POLL_S", 0.0)
    inner = _Cache(saved_after=3)
    cache = _AwaitedCache(inner, running=lambda: True)
    assert cache.load_overload("(float64,)", None) == "compiled (float64,)" and inner.looks == 4
    assert cache.index_name == "kernel.nbi"  # everything else is numba's cache


def test_a_load_after_the_worker_ended_without_it_compiles_in_the_process(monkeypatch):
    monkeypatch.setattr(kernel_workers, "_POLL_S", 0.0)
    alive = iter([True, True, False])
    inner = _Cache(saved_after=None)  # the worker died (or never reached this version)
    cache = _AwaitedCache(inner, running=lambda: next(alive))
    assert cache.load_overload("(int64,)", None) is None and inner.looks == 3  # numba then compiles it here


def test_a_warm_cache_starts_no_worker_and_a_bad_setting_is_refused(tmp_path):
    from tests.test_compile_notice import _warm_every_kernel

    _warm_every_kernel()
    assert kernel_workers.start(2) == 0 and kernel_workers._WORKERS == []
    env = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_WORKERS="3")
    r = subprocess.run([sys.executable, "-m", "synchron", "run", "--out", str(tmp_path)], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "synchron: error: SYNCHRON_COMPILE_WORKERS: expected 0, 1 or 2, got '3'"]
    assert kernel_workers.workers_from_env("0") == 0 and kernel_workers.workers_from_env(" 1 ") == 1


def test_a_sweep_on_local_workers_compiles_once_before_its_pool_and_serial_does_not(monkeypatch):
    """``synchron compare`` on local worker processes fills a cold cache with the compile workers, and
    waits for them, before its pool starts (its workers then load, not compile at once); in-process
    (serial) and one worker compile as a command does."""
    from comparisons import cli
    from comparisons.executors import parse_executor

    calls = []
    monkeypatch.setattr(kernel_workers, "start", lambda n=None: calls.append(("start", n)) or 2)
    monkeypatch.setattr(kernel_workers, "wait", lambda: calls.append(("wait",)))
    for text in ("serial", "local:1"):
        cli._compile_before_workers(parse_executor(text))
    assert calls == []
    cli._compile_before_workers(parse_executor("local:2"))
    assert calls == [("start", 2), ("wait",)]
