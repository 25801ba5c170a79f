"""``synchron compare SUITE``: run a comparison suite and write its report folder.

    synchron compare SUITE [--planners A,B,...] [--runs N] [--seed N]
                           [--executor local|local:N|serial|dask://HOST:PORT] [--out DIR] [--quick]
                           [--budget S] [--data DIR] [--option KEY=VALUE ...] [--ompl-log]
                           [--no-progress] [--no-figures] [--report-only]
    synchron compare list

``synchron.cli`` defines the first line's options and calls
:func:`compare_command`; the others are read with defaults when absent
(:func:`add_arguments` adds them all; ``python -m comparisons.cli`` has them).

Exit codes: 0 the sweep is complete (planner failures are results, not
errors); 1 runs were lost (a worker kept dying): rerun to resume; 2 bad
input (unknown suite or planner, missing data, store in use); 130
interrupted: the report of what finished is written, rerun the same command
to resume.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["compare_command", "add_arguments", "split_planner_list", "main", "MAX_RUNS", "MAX_BUDGET_S", "MAX_JOBS"]

#: the most seeded runs per (case, planner)
MAX_RUNS = 10_000
#: the longest planner cap per run, s (the scenario's planner caps go no higher)
MAX_BUDGET_S = 1e5
#: the most jobs (runs and references) one sweep may plan
MAX_JOBS = 100_000


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Every option of ``synchron compare`` (for synchron.cli's sub-parser)."""
    p.add_argument("suite", help="suite name, or 'list'")
    p.add_argument("--planners", help="planner specs, separated by ',' or ';' (default: the suite's); "
                                      "a spec's own key=value parameters may follow it: aco:ants=40,iterations=50,greedy")
    p.add_argument("--runs", type=int, help="seeded runs per (case, planner) (default: the suite's)")
    p.add_argument("--seed", type=int, default=0, help="root seed of the sweep (default 0)")
    p.add_argument("--executor", default="local", help="local (2 processes), local:N, serial, or dask://HOST:PORT")
    p.add_argument("--out", help="report folder (default: results/SUITE, results/SUITE-quick with --quick)")
    p.add_argument("--quick", action="store_true", help="a small version of the suite (few cases, short budgets)")
    p.add_argument("--budget", type=float, help="planner wall-clock cap per run, s (default: the suite's); the "
                                                "planners run their work budgets under it, or, with --realtime, "
                                                "it is their deadline")
    p.add_argument("--realtime", action="store_true",
                   help="real-time mode: the planners' deadlines rule (default: deterministic work budgets)")
    p.add_argument("--data", help="data folder of file-based suites (default: $SYNCHRON_DATA, then "
                                  "../shared/data/orienteering next to the repository)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a suite-specific option (repeatable), e.g. --option missions=200")
    p.add_argument("--ompl-log", action="store_true", help="also write OMPL benchmark logs (path suites)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--report-only", action="store_true", help="regenerate the report from the store, run nothing")
    return p


def split_planner_list(text: str) -> list[str]:
    """``"aco:ants=40,iterations=5,greedy;milp"`` -> ``["aco:ants=40,iterations=5", "greedy", "milp"]``.

    ``;`` always separates specs; a ``,`` segment that is a bare ``key=value``
    (no ``:`` of its own) continues the previous spec's parameters."""
    specs = []
    for chunk in text.split(";"):
        for seg in chunk.split(","):
            seg = seg.strip()
            if not seg:
                continue
            head = seg.split(">")[0]
            if specs and "=" in head and ":" not in head and specs[-1] is not None:
                specs[-1] = specs[-1] + "," + seg
            else:
                specs.append(seg)
        specs.append(None)  # a ';' closes the spec
    return [s for s in specs if s]


def _opt(args, name, default=None):
    return getattr(args, name, default)


def parse_options(items) -> dict:
    """``["missions=200", "waypoints=20-50"]`` -> ``{"missions": "200", "waypoints": "20-50"}``."""
    from models.errors import InputError

    out = {}
    for it in items or []:
        k, eq, v = str(it).partition("=")
        if not eq or not k.strip():
            raise InputError(f"--option expects KEY=VALUE, got '{it}'")
        out[k.strip()] = v.strip()
    return out


def _command_line(args, suite_name: str, out: Path) -> str:
    parts = ["synchron", "compare", suite_name]
    if _opt(args, "quick"):
        parts.append("--quick")
    for flag, name in (("--planners", "planners"), ("--runs", "runs"), ("--budget", "budget"), ("--data", "data")):
        v = _opt(args, name)
        if v is not None:
            parts += [flag, str(v)]
    for o in _opt(args, "option") or []:
        parts += ["--option", str(o)]
    parts += ["--seed", str(_opt(args, "seed", 0) or 0)]
    if _opt(args, "executor", "local") != "local":
        parts += ["--executor", str(_opt(args, "executor"))]
    parts += ["--out", str(out)]
    return " ".join(shlex.quote(p) for p in parts)


def _print_suites(file=sys.stdout) -> None:
    from comparisons.suites import get_suite, suite_names

    for n in suite_names():
        try:
            d = get_suite(n).description
        except Exception as exc:
            d = f"(unavailable: {exc})"
        print(f"  {n:<20} {d if len(d) <= 110 else d[:107] + '...'}", file=file)


def _resolve_planners(suite, given: str | None) -> tuple[list[str], list[str]]:
    """(planners to run, notes). Given specs must all build (else SpecError);
    the suite's defaults that cannot be built here are skipped with a note."""
    notes = []
    if given:
        specs = split_planner_list(given)
        if not specs:
            from models.errors import InputError

            raise InputError("--planners: no planner spec given")
        for s in specs:
            suite_check(suite, s)
        return list(dict.fromkeys(specs)), notes
    out = []
    for s in suite.planner_defaults():
        try:
            suite_check(suite, s)
            out.append(s)
        except Exception as exc:  # an optional planner not installed / not written yet
            notes.append(f"skipped the default planner '{s}': {exc}")
    return out, notes


def suite_check(suite, spec: str) -> None:
    """Raise if ``spec`` cannot run in the suite (:meth:`Suite.check_planner`)."""
    suite.check_planner(spec)


@dataclass
class _Sweep:
    """A validated ``synchron compare`` request: the suite, its cases, what to
    run them with and where the report goes."""

    name: str
    suite: object
    cases: list
    planners: list
    notes: list
    runs: int
    budget: float
    seed: int
    executor: object
    out: Path
    quick: bool


def compare_command(args) -> int:
    """Run (or resume) a suite and write its report; returns the exit code."""
    from comparisons.report import assemble, write_report
    from comparisons.runner import plan_jobs

    if args.suite == "list":
        print("comparison suites:")
        _print_suites()
        return 0
    req = _validated_request(args)
    jobs = plan_jobs(req.suite, req.cases, req.planners, req.runs, req.seed, req.budget)
    store = _open_store(req.out)
    for n in req.notes:
        print(f"note: {n}", file=sys.stderr)
    _note_repairs(store.repaired)
    meta = {"command": _command_line(args, req.name, req.out), "seed": req.seed, "runs": req.runs,
            "budget_s": req.budget, "budget_mode": "wall" if req.suite.options.realtime else "work",
            "executor": str(req.executor), "quick": req.quick, "planners": req.planners}
    try:
        code = _run_jobs(args, req, jobs, store, meta)
        report = assemble(req.suite, jobs, store.reload(), meta)
    finally:
        store.close()
    written = write_report(report, req.out, ompl_log=bool(_opt(args, "ompl_log")),
                           figures=not _opt(args, "no_figures"))
    _print_summary(report, written)
    return code


def _validated_request(args) -> _Sweep:
    """Every option checked before any work (exit 2 with one line naming it):
    the suite and its cases, the planners, runs, budget, seed, executor and
    the output folder."""
    from comparisons.executors import ExecutorError, parse_executor
    from comparisons.report import REPORT_FILES
    from comparisons.store import STORE_FILES
    from comparisons.suites import SuiteInputError, SuiteOptions, get_suite, suite_names
    from mission.io import check_output_dir
    from models.errors import InputError

    name = args.suite
    try:
        cls = get_suite(name)
    except KeyError:
        raise InputError(f"unknown suite '{name}'; known suites: {', '.join(suite_names())}") from None
    quick = bool(_opt(args, "quick"))
    suite = cls(SuiteOptions(quick=quick, data=_opt(args, "data"), extra=parse_options(_opt(args, "option")),
                             realtime=bool(_opt(args, "realtime"))))
    runs, budget, seed = _sweep_numbers(args, suite)
    try:
        suite.check_options()
        cases = suite.cases()
    except SuiteInputError as exc:
        raise InputError(f"{name}: {exc}") from None
    if not cases:
        raise InputError(f"{name}: the suite has no cases")
    planners, notes = _resolve_planners(suite, _opt(args, "planners"))
    if not planners:
        raise InputError(f"{name}: none of the suite's planners is available here ({'; '.join(notes)})")
    jobs = len(cases) * len(planners) * runs + (len(cases) if suite.has_reference else 0)
    if jobs > MAX_JOBS:
        raise InputError(f"--runs: {len(cases)} cases x {len(planners)} planners x {runs} runs is {jobs} jobs, over "
                         f"the limit of {MAX_JOBS} per sweep; use fewer runs, cases or planners")
    try:
        executor = parse_executor(_opt(args, "executor", "local") or "local")
    except ExecutorError as exc:
        raise InputError(f"--executor: {exc}") from None
    given = _opt(args, "out")
    out = check_output_dir(os.path.join("results", suite.name + ("-quick" if quick else "")) if given is None
                           else given, "--out", REPORT_FILES + STORE_FILES)
    return _Sweep(name, suite, cases, planners, notes, runs, budget, seed, executor, out, quick)


def _sweep_numbers(args, suite) -> tuple[int, float, int]:
    """(runs, budget s, seed) of the sweep: the options given (checked: runs
    in 1..MAX_RUNS, a positive finite budget of at most MAX_BUDGET_S, seed >=
    0) or the suite's defaults."""
    from models.errors import InputError, shown_number

    runs = _opt(args, "runs")
    runs = suite.run_count() if runs is None else runs
    if not 1 <= runs <= MAX_RUNS:
        raise InputError(f"--runs: must be in [1, {MAX_RUNS}], got {runs}")
    budget = _opt(args, "budget")
    budget = suite.run_budget_s() if budget is None else budget
    if not 0 < budget <= MAX_BUDGET_S:  # also refuses NaN and infinity
        raise InputError(f"--budget: must be a positive finite number of seconds, at most {shown_number(MAX_BUDGET_S)}, "
                         f"got {shown_number(budget)}")
    seed = _opt(args, "seed", 0)
    seed = 0 if seed is None else seed
    if seed < 0:
        raise InputError(f"--seed: must be a non-negative integer, got {seed}")
    return runs, float(budget), int(seed)


def _open_store(out: Path):
    """The result store of the report folder ``out`` (exit 2 when another sweep holds it)."""
    from comparisons.store import STORE_FILES, Store, StoreLocked
    from models.errors import InputError

    try:
        return Store(out / STORE_FILES[0])
    except StoreLocked as exc:
        raise InputError(str(exc)) from None


def _note_repairs(rep: dict) -> None:
    if rep["truncated_bytes"] or rep["bad_lines"] or rep["duplicates"]:
        print(f"note: repaired the store: cut a half-written last line ({rep['truncated_bytes']} bytes), "
              f"dropped {rep['bad_lines']} bad and {rep['duplicates']} duplicate lines", file=sys.stderr)


def _compile_before_workers(spec) -> None:
    """A cold numba cache and local worker processes: compile the kernels once, in
    :mod:`mission.kernel_workers`' two compile workers, before the pool starts. Worker
    processes that all compile the same kernels into an empty cache at once cost each one the
    whole compilation and can fail (numba's "no compiled object yet for <Library ...>", seen
    on 2 of the first 4 missions of a Monte Carlo sweep in a fresh tree)."""
    from mission import kernel_workers
    from mission.compile_notice import first_run_notice

    if spec.kind != "local" or spec.workers < 2:
        return
    first_run_notice(("path", "route"))
    kernel_workers.fill_cache(2)


def _run_jobs(args, req: _Sweep, jobs, store, meta: dict) -> int:
    """Run the jobs not yet in ``store`` (unless ``--report-only``); the exit
    code (0, 1: jobs lost, 130: interrupted); ``meta`` gets the elapsed time."""
    from comparisons.executors import ExecutorError, check_executor
    from comparisons.report import fmt
    from comparisons.runner import sweep
    from models.errors import InputError

    todo = sum(1 for j in jobs if j.key not in store)
    n_ref = sum(1 for j in jobs if j.is_reference)
    print(f"{req.name}: {len(req.cases)} cases x {len(req.planners)} planners x {req.runs} runs"
          + (f" + {n_ref} references" if n_ref else "")
          + f" = {len(jobs)} jobs; {len(jobs) - todo} already stored, {todo} to run on {req.executor}; "
            f"budget {fmt(req.budget)} s per run -> {req.out}", file=sys.stderr)
    if _opt(args, "report_only") or not todo:
        return 0
    try:
        check_executor(req.executor)
        _compile_before_workers(req.executor)
        res = sweep(jobs, store, req.executor, progress=not _opt(args, "no_progress"), desc=req.name)
    except ExecutorError as exc:
        raise InputError(str(exc)) from None
    meta["elapsed_s"] = res.elapsed_s
    code = 0
    if res.interrupted:
        print(f"interrupted: {res.skipped + res.done} of {res.total} jobs stored; "
              "rerun the same command to resume", file=sys.stderr)
        code = 130
    elif res.lost:
        print(f"{res.lost} jobs were lost (worker processes kept dying); rerun the same command to resume",
              file=sys.stderr)
        code = 1
    for what, msg in res.errors[:5]:
        print(f"error row: {what}: {msg}", file=sys.stderr)
    if len(res.errors) > 5:
        print(f"... and {len(res.errors) - 5} more error rows (see results.csv)", file=sys.stderr)
    return code


def _print_summary(report, written) -> None:
    from comparisons.report import fmt, fmt_aggregate, fmt_ratio

    s = report.suite
    print(f"{s.name}: {len(report.rows)} of {report.expected} runs"
          + (f"; ratio = {s.ratio_label}" if s.has_reference else ""))
    head = f"  {'planner':<34} {'success':>9} " + (f"{'ratio':>9} {'95% CI':>21} " if s.has_reference else "") \
        + f"{s.quality + ' med':>18} {'CPU s med':>10}"
    print(head)
    for r in written["summary"]:
        succ = f"{r['successes']}/{r['runs']}"
        line = f"  {r['planner'][:34]:<34} {succ:>9} "
        if s.has_reference:
            lo, hi = r["ratio_ci"]
            line += f"{fmt_ratio(r['ratio']['median']):>9} {'[' + fmt_ratio(lo) + ', ' + fmt_ratio(hi) + ']':>21} "
        q = r["metrics"].get(s.quality, {})
        line += f"{fmt(q.get('median')):>18} {fmt(r['cpu_s']['median']):>10}"
        print(line)
    for r in written["summary"]:
        if r.get("aggregates"):
            print(f"  {r['planner'][:34]:<34} over all runs: "
                  + ", ".join(f"{k} {fmt_aggregate(v)}" for k, v in r["aggregates"].items()))
    for n in written["notes"]:
        print(f"  note: {n}")
    files = [Path(f) for f in written["files"]] + [Path(f) for f in written["figures"]]
    if files:
        print(f"report: {files[0].parent}/ ({', '.join(sorted({f.name for f in files if f.parent == files[0].parent}))})")


def main(argv=None) -> int:
    """``python -m comparisons.cli SUITE ...`` (the same as ``synchron compare``, with every option)."""
    from mission.console import OneLineParser, guarded

    args = add_arguments(OneLineParser(prog="python -m comparisons.cli")).parse_args(argv)
    return guarded(compare_command, args)


if __name__ == "__main__":  # pragma: no cover
    from mission.console import EXIT_INTERRUPTED, exit_process

    try:
        code = main()
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    exit_process(code)
