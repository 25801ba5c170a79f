"""Tests of the comparisons framework (``synchron compare``).

A tiny suite (two uniform-current legs with a closed-form reference) and a
tiny seeded test planner are defined here, at module level, so that worker
processes (process pool, Dask) import them by reference like any suite.
"""
from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from comparisons import stats
from comparisons.cases import uniform_problem
from comparisons.report import (
    Report,
    assemble,
    ompl_log_text,
    summary_rows,
    write_report,
)
from comparisons.runner import execute, overrun, plan_jobs, run_seed, sweep
from comparisons.store import REFERENCE, Store, row_key
from comparisons.suites import Case, Suite, cached_problem, register_suite
from comparisons.suites.common import path_metrics
from planners.base import PathPlannerBase, Termination
from planners.path.evaluation import path_result
from planners.registry import register

TESTS = Path(__file__).resolve().parent
_PARENT_PID = int(os.environ.setdefault("TINY_TEST_PARENT_PID", str(os.getpid())))
REPO = TESTS.parent
#: fields that legitimately differ between two executions of the same run
VOLATILE = {"cpu_s", "wall_s", "runner_wall_s", "host", "pid", "finished_at", "overrun", "message", "extra"}


# =========================================================================== the tiny planner and suite


@register
class TinyPlanner(PathPlannerBase):
    """A seeded bent line start -> goal (its travel time depends on the seed)."""

    name = "tiny-test"
    summary = "test planner: a seeded bent line"

    def __init__(self, bend_m: float = 80.0, sleep_s: float = 0.0, fail: bool = False, crash: bool = False,
                 spin_s: float = 0.0):
        self.bend_m = bend_m
        self.sleep_s = sleep_s
        self.spin_s = spin_s
        self.fail = fail
        self.crash = crash

    def _plan(self, problem, deadline, rng, seed, warm_start):
        if self.crash and os.getpid() != _PARENT_PID:  # a segfault, but only inside a worker process
            os._exit(3)
        if self.fail:
            raise RuntimeError("tiny-test was asked to fail")
        if self.sleep_s:
            time.sleep(self.sleep_s)
        c0 = time.process_time()
        while time.process_time() - c0 < self.spin_s:  # computing, in Python (where the runner's timers act)
            pass
        s = np.linspace(0.0, 1.0, problem.n_samples)
        d = problem.goal - problem.start
        normal = np.array([-d[1], d[0], 0.0]) / np.linalg.norm(d[:2])
        bend = rng.normal(0.0, self.bend_m)
        P = problem.start + s[:, None] * d + (bend * np.sin(np.pi * s))[:, None] * normal
        res = path_result(problem, P, evaluations=1)
        res.history = [res.cost * (1.0 + 0.2 / (i + 1)) for i in range(12)]
        return res


@register_suite
class TinySuite(Suite):
    name = "tiny-test"
    kind = "path"
    description = "Two uniform-current legs; reference: the closed form."
    default_planners = ("straight", "tiny-test")
    runs = 2
    budget_s = 2.0
    quick_runs = 1
    quick_budget_s = 1.0
    quality = "travel_time_s"
    higher_is_better = False
    metrics = ("travel_time_s", "length_m")
    ratio_label = "travel time / closed form"
    reference_label = "closed form"

    CASES = (("cross", 0.8, -0.5, 3000.0, 1000.0), ("tail", 0.3, 0.2, 2000.0, -500.0))

    def cases(self):
        return [Case(n, {"u": u, "v": v, "gx": gx, "gy": gy}, None, i) for i, (n, u, v, gx, gy) in enumerate(self.CASES)]

    def problem(self, case):
        p = case.params
        return cached_problem((self.name, case.name), lambda: uniform_problem(p["u"], p["v"], goal=(p["gx"], p["gy"])))

    def reference(self, case, *, seed, budget_s):
        from models.vehicle import straight_uniform_time

        prob = self.problem(case)
        p = case.params
        return {"value": straight_uniform_time(prob.goal - prob.start, np.array([p["u"], p["v"], 0.0]),
                                               prob.vehicle.speed), "status": "exact"}

    def run(self, case, planner, *, seed, budget_s):
        from planners.registry import make

        prob = self.problem(case)
        return path_metrics(make("path", planner).plan(prob, Termination(wall_s=budget_s), seed=seed), prob)


def _compare(*argv) -> int:
    from synchron.cli import main

    return main(["compare", *map(str, argv)])


def _rows(out: Path) -> list[dict]:
    return [json.loads(ln) for ln in (out / "results.jsonl").read_text().splitlines() if ln.strip()]


def _stable(rows) -> dict:
    """key -> the row's non-volatile fields (what must not depend on the executor or on interruptions)."""
    out = {}
    for r in rows:
        k = row_key(r)
        assert k not in out, f"duplicate row {k}"
        out[k] = {f: v for f, v in r.items() if f not in VOLATILE}
    return out


# =========================================================================== end to end


def test_tiny_suite_end_to_end(tmp_path, capsys):
    out = tmp_path / "rep"
    assert _compare("tiny-test", "--executor", "serial", "--out", out, "--runs", 3, "--seed", 5) == 0
    rows = _rows(out)
    assert len(rows) == 2 * 2 * 3  # cases x planners x runs
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(rows)
    header = csv_lines[0].split(",")
    for col in ("suite", "case", "planner", "seed", "status", "cpu_s", "wall_s", "travel_time_s", "ratio",
                "reference", "overrun"):
        assert col in header
    for r in rows:
        assert r["status"] in ("optimal", "valid") and r["success"] is True
        if r["planner"] == "straight":  # the straight leg is optimal in a uniform current
            assert r["ratio"] == pytest.approx(1.0, abs=1e-9)
        else:
            assert r["ratio"] >= 1.0 - 1e-9
    md = (out / "summary.md").read_text()
    assert "| planner | runs | success | ratio median [95% CI]" in md
    assert "`straight`" in md and "`tiny-test`" in md and "100% (6/6)" in md
    for png in ("boxplots.png", "convergence.png"):
        assert (out / png).stat().st_size > 1000
    assert "tiny-test" in capsys.readouterr().out
    # a second call runs nothing and rewrites the same report
    assert _compare("tiny-test", "--executor", "serial", "--out", out, "--runs", 3, "--seed", 5) == 0
    assert "0 to run" in capsys.readouterr().err
    assert _stable(_rows(out)) == _stable(rows)


def test_path_zermelo_quick_straight(tmp_path):
    """The real suite, cheaply: the straight line against the analytic optima."""
    out = tmp_path / "pz"
    assert _compare("path-zermelo", "--quick", "--planners", "straight", "--executor", "serial", "--out", out) == 0
    rows = {r["case"]: r for r in _rows(out) if r["run"] == 0}
    assert rows["uniform-cross"]["rel_error"] == pytest.approx(0.0, abs=1e-9)
    # the straight line in Zermelo's shear takes 3000 / 2.5 = 1200 s against 1182.97 s
    assert rows["zermelo-a0.0005"]["ratio"] == pytest.approx(1200.0 / 1182.9748, rel=1e-5)


def test_unknown_suite_exits_2_with_the_list(capsys):
    assert _compare("no-such-suite") == 2
    err = capsys.readouterr().err
    assert "unknown suite 'no-such-suite'" in err and "path-zermelo" in err and "route-scaling" in err
    assert len(err.strip().splitlines()) == 1


def test_unknown_planner_exits_2(tmp_path, capsys):
    assert _compare("tiny-test", "--planners", "nope", "--out", tmp_path / "x", "--executor", "serial") == 2
    assert "unknown path planner 'nope'" in capsys.readouterr().err


# =========================================================================== seeds, executors, failures


def test_seeds_depend_only_on_case_planner_run():
    suite = TinySuite()
    cases = suite.cases()
    a = {j.key[1:4]: j.seed for j in plan_jobs(suite, cases, ["straight", "tiny-test"], 3, 7, 1.0)}
    b = {j.key[1:4]: j.seed for j in plan_jobs(suite, cases[::-1], ["tiny-test"], 3, 7, 1.0)}
    assert all(a[k] == s for k, s in b.items())
    assert a[("cross", "tiny-test", 0)] == run_seed(7, "cross", "tiny-test", 0)
    assert len(set(a.values())) == len(a)  # distinct streams
    assert run_seed(8, "cross", "tiny-test", 0) != run_seed(7, "cross", "tiny-test", 0)


@pytest.mark.slow
def test_serial_process_pool_and_dask_give_identical_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    common = ["tiny-test", "--runs", 1, "--seed", 3]
    assert _compare(*common, "--executor", "serial", "--out", tmp_path / "serial") == 0
    assert _compare(*common, "--executor", "local:2", "--out", tmp_path / "pool") == 0
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        addr = cluster.scheduler_address.replace("tcp://", "dask://")
        assert _compare(*common, "--executor", addr, "--out", tmp_path / "dask") == 0
    serial = _stable(_rows(tmp_path / "serial"))
    assert len(serial) == 2 * 2 * 1
    assert _stable(_rows(tmp_path / "pool")) == serial
    assert _stable(_rows(tmp_path / "dask")) == serial
    pids = {r["pid"] for r in _rows(tmp_path / "pool")}
    assert os.getpid() not in pids  # really ran in worker processes


def test_failing_and_overrunning_runs_are_rows(tmp_path):
    suite = TinySuite()
    jobs = plan_jobs(suite, suite.cases(), ["tiny-test:fail=true", "tiny-test:sleep_s=0.8"], 1, 0, 0.1)
    with Store(tmp_path / "s.jsonl") as store:
        res = sweep(jobs, store, "serial", progress=False)
        assert res.complete and res.done == len(jobs)
        by = {(r["case"], r["planner"]): r for r in store.rows if r["planner"] != REFERENCE}
    failed = by[("cross", "tiny-test:fail=true")]
    assert failed["status"] == "error" and failed["success"] is False
    assert "asked to fail" in failed["message"]
    slow = by[("cross", "tiny-test:sleep_s=0.8")]
    assert slow["overrun"] is True  # 0.8 s > 0.1 * 1.1 + 0.5 s
    assert overrun(0.6, 0.1) is False and overrun(0.62, 0.1) is True
    # a suite that raises is an error row too
    bad = execute(type(jobs[0])(suite, Case("nowhere", {}), "straight", 0, 1, 1.0))
    assert bad["status"] == "error" and "KeyError" in bad["message"]


def test_the_hard_limit_counts_cpu_time_and_a_hang_has_its_own_wall_limit(monkeypatch):
    """A run is stopped by its CPU time, which a busy machine does not stretch (a loaded host's wall clock
    used to stop missions that had computed a third of their limit), and by a much longer wall limit only
    when it waits without computing."""
    import comparisons.runner as runner

    monkeypatch.setattr(runner, "hard_limit_s", lambda budget_s: 1.5)
    monkeypatch.setattr(runner, "hang_limit_s", lambda budget_s: 60.0)  # 1.5 s of CPU may take 30 s at a load of 20
    suite = TinySuite()
    case = suite.cases()[0]
    spin = execute(runner.Job(suite, case, "tiny-test:spin_s=8", 0, 1, 1.0))
    assert spin["status"] == "timeout" and "2 s of CPU time (hard limit)" in spin["message"], spin["message"]
    assert spin["success"] is False  # stopped by its CPU limit before the 8 s it asked for: no answer
    waits = execute(runner.Job(suite, case, "tiny-test:sleep_s=0.8", 0, 1, 1.0))
    assert waits["status"] != "timeout" and waits["wall_s"] >= 0.8  # 0.8 s of wall, no CPU: not stopped
    monkeypatch.setattr(runner, "hang_limit_s", lambda budget_s: 1.0)
    hangs = execute(runner.Job(suite, case, "tiny-test:sleep_s=30", 0, 1, 1.0))
    assert hangs["status"] == "timeout" and "(hang limit)" in hangs["message"] and hangs["success"] is False


def test_a_planner_that_kills_its_worker_is_an_error_row(tmp_path):
    suite = TinySuite()
    jobs = plan_jobs(suite, suite.cases(), ["straight", "tiny-test:crash=true", "tiny-test"], 1, 0, 1.0)
    with Store(tmp_path / "s.jsonl") as store:
        res = sweep(jobs, store, "local:2", progress=False)
        rows = {(r["case"], r["planner"]): r for r in store.rows}
    assert res.complete and res.restarts >= 1 and len(rows) == len(jobs)
    for case in ("cross", "tail"):
        assert rows[(case, "tiny-test:crash=true")]["status"] == "error"
        assert "worker process died" in rows[(case, "tiny-test:crash=true")]["message"]
        assert rows[(case, "straight")]["status"] == "valid" and rows[(case, "tiny-test")]["success"]


# =========================================================================== the store and resume


def test_store_drops_a_half_written_line_and_supersedes_errors(tmp_path):
    p = tmp_path / "store.jsonl"
    rows = [{"suite": "s", "case": "c", "planner": "p", "run": i, "seed": 1, "status": "exact", "x": i}
            for i in range(3)]
    with Store(p) as st:
        for r in rows:
            assert st.append(r)
        assert not st.append(rows[0])  # a final key is never written twice
        assert st.append({**rows[0], "run": 9, "status": "error"})
    with open(p, "ab") as fh:
        fh.write(b'{"suite": "s", "case": "c", "planner": "p", "run": 5, "se')  # killed mid-write
    with Store(p) as st:
        assert st.repaired["truncated_bytes"] > 0
        assert len(st) == 4 and ("s", "c", "p", 2, 1) in st
        assert ("s", "c", "p", 9, 1) not in st  # an error row is not final ...
        assert st.append({**rows[0], "run": 9, "status": "exact"})  # ... and is superseded
    with Store(p) as st:
        assert st.repaired["duplicates"] == 1 and len(st) == 4
        # a row of an earlier version ("exact") is read by today's name
        assert st.get(("s", "c", "p", 9, 1))["status"] == "valid"
    assert p.read_bytes().endswith(b"\n")


def test_store_is_locked_while_a_sweep_writes(tmp_path):
    from comparisons.store import StoreLocked

    with Store(tmp_path / "s.jsonl"):
        with pytest.raises(StoreLocked):
            Store(tmp_path / "s.jsonl")


def _cli_subprocess(argv, **kw):
    code = ("import sys; sys.path[:0] = [%r, %r]; import test_comparisons; "
            "from comparisons.cli import main; sys.exit(main(%r))" % (str(TESTS), str(REPO), list(map(str, argv))))
    return subprocess.Popen([sys.executable, "-c", code], cwd=REPO, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


@pytest.mark.slow
def test_resume_after_kill_9_and_a_torn_line(tmp_path):
    out = tmp_path / "killed"
    argv = ["tiny-test", "--planners", "straight,tiny-test:sleep_s=0.2", "--runs", 4, "--seed", 11]
    proc = _cli_subprocess(argv + ["--executor", "local:2", "--out", out, "--no-progress", "--no-figures"])
    store = out / "store.jsonl"
    t0 = time.time()
    while time.time() - t0 < 60:
        if store.exists() and store.read_bytes().count(b"\n") >= 6:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
    proc.wait()
    n_before = store.read_bytes().count(b"\n")
    assert 6 <= n_before < 2 + 2 * 2 * 4  # interrupted part-way
    with open(store, "ab") as fh:
        fh.write(b'{"suite": "tiny-test", "case": "cross", "planner": "straight", "ru')  # a torn last line
    # resume (another executor: results must not depend on it)
    assert _compare(*argv, "--executor", "serial", "--out", out) == 0
    resumed = _stable(_rows(out))
    assert _compare(*argv, "--executor", "serial", "--out", tmp_path / "full") == 0
    full = _stable(_rows(tmp_path / "full"))
    assert len(resumed) == len(full) == 2 * 2 * 4
    assert resumed == full
    lines = [json.loads(ln) for ln in store.read_text().splitlines()]
    assert len(lines) == len({row_key(r) for r in lines}) == 2 + 2 * 2 * 4  # no duplicates, references included


def test_ctrl_c_keeps_finished_rows(tmp_path):
    out = tmp_path / "int"
    argv = ["tiny-test", "--planners", "tiny-test:sleep_s=0.2", "--runs", 4, "--executor", "serial", "--out", out]
    proc = _cli_subprocess(argv + ["--no-progress", "--no-figures"])
    store = out / "store.jsonl"
    t0 = time.time()
    while time.time() - t0 < 60 and not (store.exists() and store.read_bytes().count(b"\n") >= 4):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"rerun the same command to resume" in err
    partial = _rows(out)
    assert 2 <= len(partial) < 8
    assert _compare(*argv) == 0
    assert len(_rows(out)) == 8


# =========================================================================== statistics and the summary


def test_statistics_on_known_data():
    assert stats.median([5, 1, 3, None, float("nan"), 2, 4]) == 3.0
    assert stats.quartiles([1, 2, 3, 4, 5]) == (2.0, 4.0)
    assert stats.iqr(range(1, 10)) == 4.0  # 7 - 3
    assert math.isnan(stats.median([None, math.inf]))
    assert stats.bootstrap_ci([2.5] * 7) == (2.5, 2.5)
    assert stats.bootstrap_ci([4.0]) == (4.0, 4.0)
    x = np.random.default_rng(1).normal(10.0, 1.0, 400)
    lo, hi = stats.bootstrap_ci(x)
    assert lo < np.median(x) < hi and hi - lo < 0.4  # ~ 2 x 1.96 x 1.2533 / sqrt(400) = 0.25
    assert stats.bootstrap_ci(x) == (lo, hi)  # seeded
    lo90, hi90 = stats.bootstrap_ci(x, confidence=0.9)
    assert lo <= lo90 and hi90 <= hi
    assert stats.success_rate([True, True, False, None]) == (0.5, 2, 4)
    w_lo, w_hi = stats.wilson_interval(0, 10)
    assert w_lo == 0.0 and 0.25 < w_hi < 0.35  # 0.2775
    s = stats.summarize([1, 2, 3, 4, None])
    assert (s.n, s.median, s.q25, s.q75, s.mean, s.min, s.max) == (4, 2.5, 1.75, 3.25, 2.5, 1, 4)


def test_summary_rows_on_known_runs():
    suite = TinySuite()
    case = Case("c", {})
    ratios = [1.0, 1.1, 1.2, 1.3, 1.4]
    rows = [{"suite": "tiny-test", "case": "c", "planner": "a", "run": i, "seed": i, "status": "exact",
             "success": True, "ratio": r, "travel_time_s": 100 * r, "cpu_s": 0.5, "overrun": i == 0}
            for i, r in enumerate(ratios)]
    rows.append({"suite": "tiny-test", "case": "c", "planner": "a", "run": 5, "seed": 5, "status": "error",
                 "success": False, "ratio": None, "travel_time_s": None, "cpu_s": 1.5, "overrun": False})
    rep = Report(suite, [case], ["a"], rows, {}, 6)
    (s,) = summary_rows(rep)
    assert s["runs"] == 6 and s["successes"] == 5 and s["success_rate"] == pytest.approx(5 / 6)
    assert s["ratio"]["median"] == pytest.approx(1.2) and s["ratio"]["iqr"] == pytest.approx(0.2)
    lo, hi = s["ratio_ci"]
    assert 1.0 <= lo <= 1.2 <= hi <= 1.4
    assert s["metrics"]["travel_time_s"]["median"] == pytest.approx(120.0)
    assert s["cpu_s"]["median"] == 0.5 and s["cpu_s"]["n"] == 6  # CPU over all runs
    assert s["overruns"] == 1 and s["errors"] == 1


def test_a_yes_no_metric_is_counted_over_all_runs():
    class Flags(TinySuite):
        metrics = ("travel_time_s", "arrived")

    rows = [{"suite": "tiny-test", "case": "c", "planner": "a", "run": i, "seed": i, "status": "exact",
             "success": i < 3, "ratio": 1.0, "travel_time_s": 100.0, "arrived": i != 1, "cpu_s": 0.1}
            for i in range(4)]
    (s,) = summary_rows(Report(Flags(), [Case("c", {})], ["a"], rows, {}, 4))
    assert (s["metrics"]["arrived"]["true"], s["metrics"]["arrived"]["of"]) == (3, 4)
    assert s["metrics"]["travel_time_s"]["median"] == 100.0 and "true" not in s["metrics"]["travel_time_s"]


def test_a_declared_summary_aggregates_over_all_runs_and_other_suites_report_as_before():
    from comparisons.report import render_markdown

    class Safety(TinySuite):
        metrics = ("travel_time_s",)
        summary = (("hit", "count_true"), ("pieces", "sum"), ("clearance_m", "median"), ("clearance_m", "min"))

    rows = [{"suite": "tiny-test", "case": "c", "planner": "a", "run": i, "seed": i, "status": "exact",
             "success": i == 0, "ratio": 1.0, "travel_time_s": 100.0, "cpu_s": 0.1, "hit": i > 0, "pieces": 2 * i,
             "clearance_m": [30.0, -5.0, None, 10.0][i]} for i in range(4)]
    rows.append({"suite": "tiny-test", "case": "c", "planner": "a", "run": 4, "seed": 4, "status": "error",
                 "success": False, "cpu_s": 0.1})
    rep = Report(Safety(), [Case("c", {})], ["a"], rows, {}, 5)
    (s,) = summary_rows(rep)
    assert s["aggregates"] == {"hit count_true": {"count": 3, "of": 4}, "pieces sum": 12.0,
                               "clearance_m median": 10.0, "clearance_m min": -5.0}
    md = render_markdown(rep, [s], [])
    assert "| `a` | 5 | 3/4 | 12 | 10 | -5 |" in md
    plain = Report(TinySuite(), [Case("c", {})], ["a"], rows, {}, 5)
    (p,) = summary_rows(plain)
    assert "aggregates" not in p and "Over all runs" not in render_markdown(plain, [p], [])
    assert "summary" not in TinySuite().describe() and Safety().describe()["summary"][0] == ["hit", "count_true"]


def test_ompl_log_is_read_by_the_shipped_reader(tmp_path):
    bench = pytest.importorskip("ompl._benchmark_statistics")
    suite = TinySuite()
    cases = suite.cases()
    jobs = plan_jobs(suite, cases, ["straight", "tiny-test"], 3, 0, 1.0)
    with Store(tmp_path / "store.jsonl") as store:
        sweep(jobs, store, "serial", progress=False)
        rep = assemble(suite, jobs, store.rows, {"seed": 0, "budget_s": 1.0})
    written = write_report(rep, tmp_path / "rep", ompl_log=True, figures=False)
    logs = sorted(str(p) for p in written["files"] if str(p).endswith(".log"))
    assert len(logs) == 2
    assert "suite_name TEXT = tiny-test" in ompl_log_text(rep, cases[0])
    db = tmp_path / "bench.db"
    bench.readBenchmarkLog(str(db), logs, False)
    bench.computeViews(str(db), False)
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 2 * 2 * 3
    names = {n for (n,) in con.execute("SELECT name FROM plannerConfigs")}
    assert names == {"straight", "tiny-test"}
    solved, cost = con.execute("SELECT AVG(solved), MIN(best_cost) FROM runs").fetchone()
    assert solved == 1.0 and cost > 0
    assert con.execute("SELECT suite_name FROM experiments").fetchone()[0] == "tiny-test"
    con.close()


def test_planner_list_splitting():
    from comparisons.cli import split_planner_list

    assert split_planner_list("aco:ants=40,iterations=5,greedy") == ["aco:ants=40,iterations=5", "greedy"]
    assert split_planner_list("firefly:iterations=5,fireflies=10>casadi,straight") == [
        "firefly:iterations=5,fireflies=10>casadi", "straight"]
    assert split_planner_list("a;b:x=1;c") == ["a", "b:x=1", "c"]


def test_missing_orienteering_data_is_a_clear_input_error(tmp_path):
    from comparisons.cli import compare_command
    from models.errors import InputError

    class A:
        suite, quick, data, out = "route-orienteering", True, str(tmp_path / "nowhere"), str(tmp_path / "o2")

    with pytest.raises(InputError, match="orienteering data .* not found"):
        compare_command(A())


def test_path_vortex_records_the_fig11_population_statistics_on_its_first_case_only():
    from comparisons.suites import get_suite

    suite = get_suite("path-vortex")()
    first, second = suite.cases()[:2]
    spec = "firefly:fireflies=12,iterations=4"
    m0 = suite.run(first, spec, seed=1, budget_s=20)
    m1 = suite.run(second, spec, seed=1, budget_s=20)
    assert m0["success"] and m1["success"]
    kin = m0["extra"]["kinematics"]
    assert len(kin["surge_m_s"]) == 5  # the initial swarm and 4 iterations, quantiles + mean each
    assert all(row[6] <= 2.5 + 1e-9 for row in kin["surge_m_s"])  # surge never above V
    assert "kinematics" not in m1["extra"]


def test_perf_refuses_bad_options_before_any_work(capsys):
    from comparisons import perf

    assert perf.main(["--repeats", "0", "--only", "firefly"]) == 2
    assert "--repeats must be at least 1" in capsys.readouterr().err
    assert perf.main(["--rounds", "-1"]) == 2
    assert perf.main(["--only", "firefly,nosuch"]) == 2
    assert "unknown figure(s) nosuch" in capsys.readouterr().err
    assert perf.main(["--baseline", "no-such-revision-xyz", "--only", "firefly"]) == 2
    assert "is not a revision" in capsys.readouterr().err


def test_perf_route_refuses_bad_options_before_any_work(capsys):
    from comparisons import perf_route

    for argv, says in ((["--seeds", "a,b"], "--seeds must be comma-separated integers"),
                       (["--repeats", "0"], "--repeats must be at least 1"),
                       (["--oplib", "no-such-instance"], "no such instance"),
                       (["--baseline", "no-such-revision-xyz"], "is not a revision")):
        assert perf_route.main(argv) == 2
        assert says in capsys.readouterr().err
