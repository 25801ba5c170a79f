"""The report folder, regenerated from the store (every file written atomically).

- ``results.csv`` / ``results.jsonl``: one row per run of this sweep (key,
  status, success, overrun, cpu_s, wall_s, the suite's metrics, the
  reference and the ratio to it); ``references.csv``: one row per case;
- ``summary.md`` (+ ``summary.json``): per planner, the success rate, the
  median ratio to the reference with a 95 % bootstrap confidence interval,
  the median and interquartile range of each metric, CPU time; the suite's
  ``summary`` aggregates over all runs (when it declares them); a per-case
  table; the references; the figures;
- PNG figures: ``boxplots.png`` (+ ``boxplots_by_case.png`` with several
  cases), ``convergence.png`` (when runs report a ``history``: the relative
  error to the reference on a log axis), ``scaling_*.png`` (suites with a
  size axis), and the suite's own figures (:meth:`Suite.figures`);
- optionally ``ompl/CASE.log``: OMPL's benchmark log format, one experiment
  per case, readable by ``ompl_benchmark_statistics.py`` / Planner Arena.

Conventions: metric statistics are over *successful* runs (a failed run's
travel time or score is not a quality); CPU time is over all runs; the
success rate counts every planned run that finished.
"""
from __future__ import annotations

import csv
import io
import json
import math
import socket
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from comparisons import stats
from comparisons.runner import RESERVED, Job
from comparisons.store import row_key
from comparisons.suites import Case, Suite
from mission.io import atomic_write_json, atomic_write_text
from planners.base import to_jsonable
from planners.problems import Status

__all__ = ["Report", "assemble", "summary_rows", "aggregates", "aggregate_label", "render_markdown", "write_report",
           "write_results", "fmt", "fmt_ratio", "fmt_aggregate",
           "ompl_log_text", "write_ompl_logs", "LEADING_COLUMNS", "REPORT_FILES"]

#: the tables :func:`write_report` writes into the report folder (figures and ompl/ logs beside them)
REPORT_FILES = ("results.csv", "results.jsonl", "references.csv", "summary.md", "summary.json")

LEADING_COLUMNS = ("suite", "case", "planner", "run", "seed", "status", "success", "overrun", "cpu_s", "wall_s",
                   "budget_s")
TRAILING_COLUMNS = ("message", "case_index", "case_size", "host", "pid", "finished_at", "runner_wall_s")


# =========================================================================== the joined data


@dataclass
class Report:
    """The runs of one sweep joined with their cases' references.

    rows : run rows (flat metrics + ``extra``), each with ``reference`` and
        ``ratio`` (and whatever :meth:`Suite.derive` adds).
    references : case name -> reference row.
    expected : number of planned runs (without references).
    meta : how the sweep was made (command, seed, runs, budget, executor...).
    """

    suite: Suite
    cases: list
    planners: list
    rows: list
    references: dict
    expected: int
    meta: dict = field(default_factory=dict)

    def for_planner(self, planner: str) -> list:
        return [r for r in self.rows if r["planner"] == planner]

    def values(self, planner: str, metric: str, successful: bool = True) -> list:
        return [r.get(metric) for r in self.for_planner(planner) if r.get("success") or not successful]

    def series(self, planner: str, name: str, case: str | None = None) -> list:
        """Per-run series ``extra.series[name]`` of a planner (optionally one case)."""
        out = []
        for r in self.for_planner(planner):
            if case is not None and r["case"] != case:
                continue
            s = ((r.get("extra") or {}).get("series") or {}).get(name)
            if s:
                out.append(s)
        return out

    def case(self, name: str) -> Case | None:
        return next((c for c in self.cases if c.name == name), None)

    @property
    def derived_columns(self) -> list:
        cols = []
        for r in self.rows:
            for k in r.get("_derived", ()):
                if k not in cols:
                    cols.append(k)
        return cols


def assemble(suite: Suite, jobs: list[Job], store_rows: list[dict], meta: dict | None = None) -> Report:
    """The rows of ``store_rows`` that belong to ``jobs``, in planned order,
    joined with their references (ratios are computed here, at report time)."""
    by_key = {row_key(r): r for r in store_rows}
    refs, runs = {}, []
    cases, planners = [], []
    for j in jobs:
        if j.case.name not in {c.name for c in cases}:
            cases.append(j.case)
        if not j.is_reference and j.planner not in planners:
            planners.append(j.planner)
        r = by_key.get(j.key)
        if r is None:
            continue
        if j.is_reference:
            refs[j.case.name] = r
        else:
            runs.append(r)
    joined = []
    for r in runs:
        ref = refs.get(r["case"])
        ref_metrics = ref if (ref is not None and ref.get("status") != "error") else None
        try:
            derived = suite.derive(r, ref_metrics) or {}
        except Exception as exc:  # a suite bug must not lose the report
            derived = {"derive_error": f"{type(exc).__name__}: {exc}"}
        row = {**r, **{k: v for k, v in derived.items() if k not in RESERVED}}
        row["_derived"] = list(derived)
        joined.append(row)
    expected = sum(1 for j in jobs if not j.is_reference)
    return Report(suite, cases, planners, joined, refs, expected, dict(meta or {}))


# =========================================================================== results files


def _columns(report: Report) -> list:
    seen = set(LEADING_COLUMNS) | set(TRAILING_COLUMNS) | {"extra", "_derived", "kind"}
    cols = list(LEADING_COLUMNS)
    s = report.suite
    for k in [s.quality, *report.derived_columns, *s.metrics]:
        if k and k not in seen:
            cols.append(k)
            seen.add(k)
    rest = sorted({k for r in report.rows for k in r} - seen)
    return cols + rest + list(TRAILING_COLUMNS)


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return v


def _flat_row(row: dict, columns) -> dict:
    return {c: row.get(c) for c in columns}


def write_results(report: Report, out_dir) -> list[Path]:
    """results.csv, results.jsonl and references.csv (atomically)."""
    out = Path(out_dir)
    cols = _columns(report)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in report.rows:
        w.writerow({c: _cell(r.get(c)) for c in cols})
    paths = [atomic_write_text(out / "results.csv", buf.getvalue())]
    lines = [json.dumps(to_jsonable(_flat_row(r, cols)), separators=(",", ":")) for r in report.rows]
    paths.append(atomic_write_text(out / "results.jsonl", "".join(ln + "\n" for ln in lines)))
    if report.suite.has_reference:
        ref_cols = ["case", "value", "status", "cpu_s", "wall_s", "message"]
        extra = sorted({k for r in report.references.values() for k in r}
                       - set(ref_cols) - set(RESERVED) - {"extra", "success", "_derived"})
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=ref_cols + extra, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for c in report.cases:
            r = report.references.get(c.name)
            if r is not None:
                w.writerow({k: _cell(r.get(k)) for k in ref_cols + extra})
        paths.append(atomic_write_text(out / "references.csv", buf.getvalue()))
    return paths


# =========================================================================== summary


def summary_rows(report: Report, confidence: float = 0.95, n_boot: int = 2000) -> list[dict]:
    """Per planner: runs, success rate, ratio (median + bootstrap CI), metric
    summaries (over successful runs), CPU time (over all runs), overruns, errors."""
    s = report.suite
    out = []
    for p in report.planners:
        rows = report.for_planner(p)
        rate, k, n = stats.success_rate(r.get("success") for r in rows)
        ok = [r for r in rows if r.get("success")]
        ratios = [r.get("ratio") for r in ok]
        lo, hi = stats.bootstrap_ci(ratios, confidence=confidence, n_boot=n_boot)
        metrics = {}
        for m in dict.fromkeys([s.quality, *s.metrics]):
            if m:
                metrics[m] = stats.summarize(r.get(m) for r in ok).to_dict()
                flags = [r.get(m) for r in rows if r.get(m) is not None]
                if flags and all(isinstance(v, (bool, np.bool_)) for v in flags):
                    # a yes/no metric (e.g. arrived): how many of all runs, not a median
                    metrics[m].update(true=int(sum(bool(v) for v in flags)), of=len(flags))
        extra = {"aggregates": aggregates(s, rows)} if s.summary else {}
        out.append({
            "planner": p,
            "runs": n,
            "successes": k,
            "success_rate": rate,
            "success_ci": stats.wilson_interval(k, n),
            "ratio": stats.summarize(ratios).to_dict(),
            "ratio_ci": (lo, hi),
            "metrics": metrics,
            "cpu_s": stats.summarize(r.get("cpu_s") for r in rows).to_dict(),
            "overruns": sum(1 for r in rows if r.get("overrun")),
            "errors": sum(1 for r in rows if r.get("status") == "error"),
            "statuses": _count(r.get("status") for r in rows),
            "cases": len({r["case"] for r in rows}),
            **extra,
        })
    return out


def aggregate_label(metric: str, how: str) -> str:
    """The key / column of a suite's ``summary`` pair: ``"weight median"``."""
    return f"{metric} {how}"


def aggregates(suite: Suite, rows: list) -> dict:
    """The suite's ``summary`` pairs over ``rows`` (all runs of a planner):
    {``"metric how"``: value} (see :data:`comparisons.stats.AGGREGATES`)."""
    return {aggregate_label(m, how): stats.aggregate((r.get(m) for r in rows), how) for m, how in suite.summary}


def fmt_aggregate(v) -> str:
    """An aggregate for a table: ``count/of`` for a count, else :func:`fmt`."""
    if isinstance(v, dict):
        return f"{v['count']}/{v['of']}"
    return fmt(v)


def _count(values) -> dict:
    c = {}
    for v in values:
        c[str(v)] = c.get(str(v), 0) + 1
    return dict(sorted(c.items()))


def fmt(v, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, '-' when missing."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v == 0:
            return "0"
        a = abs(v)
        if 1e-3 <= a < 1e6:
            return f"{v:.{digits}g}" if a < 10 ** digits else f"{v:.0f}"
        return f"{v:.{max(1, digits - 1)}e}"
    return str(v)


def fmt_ratio(v) -> str:
    """A ratio (dimensionless, near 1): four decimals."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.4f}"


def _med_iqr(d: dict) -> str:
    if d and "true" in d:
        return f"{d['true']}/{d['of']}"
    if not d or not d.get("n"):
        return "-"
    return f"{fmt(d['median'])} ({fmt(d['iqr'], 3)})"


def _table(header: list, rows: list) -> str:
    esc = lambda t: str(t).replace("|", "\\|")  # noqa: E731
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def render_markdown(report: Report, summary: list[dict], figures: list[Path], notes: list[str] = (),
                    findings: list[str] = ()) -> str:
    """summary.md: the per-planner table, the suite's findings, the per-case table, the references and the figures."""
    s = report.suite
    lines = [f"# {s.name}", "", s.description, ""]
    lines += _md_header(report)
    lines += _md_planners(report, summary)
    lines += _md_aggregates(report, summary)
    if findings:
        lines += ["## Findings", ""] + list(findings) + [""]
    lines += _md_per_case(report)
    lines += _md_references(report)
    lines += ["## Statuses", ""]
    lines += [f"- `{r['planner']}`: " + ", ".join(f"{k} {v}" for k, v in r["statuses"].items()) for r in summary]
    lines.append("")
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{f.stem}]({f.name})" for f in figures]
        lines.append("")
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    return "\n".join(lines)


def _md_header(report: Report) -> list[str]:
    """The sweep's command, size, seed, budget and how to read the tables."""
    s, m = report.suite, report.meta
    done = len(report.rows)
    lines = [f"- command: `{m.get('command', '')}`",
             f"- {len(report.cases)} cases x {len(report.planners)} planners x {m.get('runs', '?')} runs: "
             f"{done} of {report.expected} runs stored"
             + ("" if done == report.expected else " (**incomplete**: rerun the same command to resume)"),
             f"- root seed {m.get('seed', '?')}; planner budget {fmt(m.get('budget_s'))} s per run; "
             f"executor {m.get('executor', '?')}; generated {m.get('generated', '')}"]
    if s.has_reference:
        lines.append(f"- reference: {s.reference_label}; ratio = {s.ratio_label} "
                     f"({'higher' if s.higher_is_better else 'lower'} is better)")
    lines.append("- metric columns: median (interquartile range) over successful runs (yes/no metrics: "
                 "count of yes over all runs); CPU over all runs; "
                 "ratio CI: 95 % percentile bootstrap of the median (2000 resamples, seed 0); "
                 "success: valid answer (Wilson 95 % interval)")
    lines.append("- overrun: wall time > budget x 1.1 + 0.5 s")
    lines.append("")
    return lines


def _md_planners(report: Report, summary: list[dict]) -> list[str]:
    """The per-planner table: runs, success, ratio, the suite's metrics, CPU, overruns, errors."""
    s = report.suite
    has_ref = s.has_reference
    metric_names = [x for x in dict.fromkeys([s.quality, *s.metrics]) if x]
    header = ["planner", "runs", "success"]
    if has_ref:
        header.append("ratio median [95% CI]")
    header += metric_names + ["CPU s", "overruns", "errors"]
    body = []
    for r in summary:
        cells = [f"`{r['planner']}`", str(r["runs"]),
                 f"{fmt(100 * r['success_rate'], 3)}% ({r['successes']}/{r['runs']})" if r["runs"] else "-"]
        if has_ref:
            rc = r["ratio"]
            cells.append(f"{fmt_ratio(rc['median'])} [{fmt_ratio(r['ratio_ci'][0])}, {fmt_ratio(r['ratio_ci'][1])}]"
                         if rc["n"] else "-")
        cells += [_med_iqr(r["metrics"].get(k)) for k in metric_names]
        cells += [_med_iqr(r["cpu_s"]), str(r["overruns"]), str(r["errors"])]
        body.append(cells)
    return [_table(header, body), ""]


def _md_aggregates(report: Report, summary: list[dict]) -> list[str]:
    """The suite's over-all-runs aggregates per planner (none: no section)."""
    s = report.suite
    if not s.summary:
        return []
    labels = [aggregate_label(m, how) for m, how in s.summary]
    body = [[f"`{r['planner']}`", str(r["runs"])] + [fmt_aggregate(r["aggregates"].get(k)) for k in labels]
            for r in summary]
    return ["## Over all runs", "",
            "count_true: runs that say yes / runs that report it; sum, median, min: of the runs' values "
            "('-': none)", "", _table(["planner", "runs"] + labels, body), ""]


def _md_per_case(report: Report) -> list[str]:
    """Per case: the median ratio (or quality) of each planner over its successful runs."""
    has_ref = report.suite.has_reference
    col = "ratio" if has_ref else report.suite.quality
    if not col or not report.cases:
        return []
    header = ["case"] + (["reference"] if has_ref else []) + [f"`{p}`" for p in report.planners]
    body = []
    for c in report.cases:
        ref = report.references.get(c.name)
        cells = [c.name] + ([fmt((ref or {}).get("value"))] if has_ref else [])
        for p in report.planners:
            rs = [r for r in report.rows if r["case"] == c.name and r["planner"] == p]
            ok = [r for r in rs if r.get("success")]
            med = stats.median(r.get(col) for r in ok)
            cells.append(f"{fmt_ratio(med) if has_ref else fmt(med)} ({len(ok)}/{len(rs)})" if rs else "-")
        body.append(cells)
    return [f"## Per case: median {'ratio' if has_ref else col} over successful runs (successes/runs)", "",
            _table(header, body), ""]


def _md_references(report: Report) -> list[str]:
    """The references of the cases (value, status, CPU, their own fields)."""
    if not (report.suite.has_reference and report.references):
        return []
    keys = sorted({k for r in report.references.values() for k in r}
                  - set(RESERVED) - {"extra", "success", "_derived", "message", "value", "status", "cpu_s",
                                     "wall_s"})
    header = ["case", "value", "status", "CPU s"] + keys + ["message"]
    body = []
    for c in report.cases:
        r = report.references.get(c.name)
        if r is None:
            body.append([c.name, "(not computed yet)"] + [""] * (len(header) - 2))
            continue
        body.append([c.name, fmt(r.get("value")), str(r.get("status")), fmt(r.get("cpu_s"))]
                    + [fmt(r.get(k)) for k in keys] + [str(r.get("message") or "")[:80]])
    return ["## References", "", _table(header, body), ""]


# =========================================================================== generic figures


def _by_case(report: Report, metric: str, rows_of) -> dict:
    """{case: {planner: [values]}} of a metric (rows chosen by ``rows_of(planner)``)."""
    out = {}
    for c in report.cases:
        out[c.name] = {p: [r.get(metric) for r in rows_of(p) if r["case"] == c.name] for p in report.planners}
    return out


def generic_figures(report: Report, out_dir) -> list[Path]:
    """``boxplots.png``: per planner, the ratio to the reference (all cases:
    the ratio is comparable across them) or, with one case, the quality
    metric, and the CPU time; ``boxplots_by_case.png`` (when there are several
    cases): the same per case, one box per planner side by side, so that raw
    values of different cases are never pooled; ``convergence.png``: the
    relative error of the best-so-far value to the case's reference on a log
    axis (without a reference: the best-so-far value on the first case);
    scaling curves for suites with a size axis."""
    from comparisons import plots

    s = report.suite
    out = Path(out_dir)
    figs = []
    ok = {p: [r for r in report.for_planner(p) if r.get("success")] for p in report.planners}
    several = len(report.cases) > 1
    quality = plots.metric_label(s.quality) if s.quality else ""
    panels, by_case = [], []
    if s.has_reference:
        panels.append({"groups": {p: [r.get("ratio") for r in ok[p]] for p in report.planners},
                       "ylabel": s.ratio_label, "hline": 1.0, "hline_label": f"equal to the {s.reference_label}",
                       "title": f"ratio to the {s.reference_label}" + (", all cases" if several else "")})
        if several:
            by_case.append({"by_case": _by_case(report, "ratio", lambda p: ok[p]), "ylabel": s.ratio_label,
                            "hline": 1.0, "hline_label": f"equal to the {s.reference_label}",
                            "title": f"ratio to the {s.reference_label}, per case (successful runs)"})
    if s.quality and any(r.get(s.quality) is not None for rr in ok.values() for r in rr):
        if not several:
            panels.append({"groups": {p: [r.get(s.quality) for r in ok[p]] for p in report.planners},
                           "ylabel": quality, "title": f"{quality} (successful runs)"})
        else:
            by_case.append({"by_case": _by_case(report, s.quality, lambda p: ok[p]), "ylabel": quality,
                            "title": f"{quality}, per case (successful runs)"})
    panels.append({"groups": {p: report.values(p, "cpu_s", successful=False) for p in report.planners},
                   "ylabel": "CPU time (s)", "title": "CPU time per run" + (", all cases" if several else "")})
    figs.append(plots.box_figure(panels, out / "boxplots.png", title=s.name))
    if by_case:
        by_case.append({"by_case": _by_case(report, "cpu_s", report.for_planner), "ylabel": "CPU time (s)",
                        "title": "CPU time per run, per case (all runs)"})
        figs.append(plots.box_figure(by_case, out / "boxplots_by_case.png", title=f"{s.name}: per case"))

    curves = {p: report.series(p, "history") for p in report.planners}
    curves = {p: c for p, c in curves.items() if c}
    if curves:
        if s.has_reference:  # relative to each case's reference, so all cases share an axis
            err = {}
            for p in curves:
                err[p] = []
                for r in report.for_planner(p):
                    h = ((r.get("extra") or {}).get("series") or {}).get("history")
                    e = plots.relative_error_series(h or [], r.get("reference"))
                    if e:
                        err[p].append(e)
            figs.append(plots.convergence_figure(
                {p: c for p, c in err.items() if c}, out / "convergence.png", logy=True, floor=plots.ERROR_FLOOR,
                ylabel=f"relative error |best so far / {s.reference_label} - 1| (-)", xlabel="iteration",
                title=f"{s.name}: convergence (median and IQR over runs and cases)"))
        else:
            first = report.cases[0].name if report.cases else None
            figs.append(plots.convergence_figure(
                {p: report.series(p, "history", first) for p in curves}, out / "convergence.png",
                ylabel=f"best so far: {quality}" if quality else "best so far", xlabel="iteration",
                title=f"{s.name}: convergence on {first} (median and IQR over runs)"))

    if s.size_axis:
        for metric in ("cpu_s", s.quality):
            label = plots.metric_label(metric)
            pts = {p: [(r.get("case_size"), r.get(metric)) for r in (report.for_planner(p) if metric == "cpu_s"
                                                                       else ok[p]) if r.get("case_size") is not None]
                   for p in report.planners}
            figs.append(plots.scaling_figure(pts, out / f"scaling_{metric}.png", xlabel=s.size_axis, ylabel=label,
                                             title=f"{s.name}: {label} vs {s.size_axis}"))
    return figs


# =========================================================================== OMPL benchmark log

#: OMPL's planner status enum, in its order (ompl::base::PlannerStatus)
OMPL_STATUS = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
               "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible")
#: planners.base.Status -> OMPL's enum: a valid answer is OMPL's exact solution, one that breaks a constraint its
#: approximate solution
_STATUS_TO_OMPL = {"optimal": 6, "valid": 6, "violating": 5, "timeout": 4, "infeasible": 9, "invalid_input": 1,
                   "error": 7}
#: (OMPL property "name TYPE", row field)
_OMPL_PROPS = (("time REAL", "wall_s"), ("cpu time REAL", "cpu_s"), ("solved BOOLEAN", "success"),
               ("approximate solution BOOLEAN", "_approximate"), ("status ENUM", "_status"),
               ("best cost REAL", "travel_time_s"), ("solution length REAL", "length_m"),
               ("violation REAL", "violation"), ("ratio REAL", "ratio"), ("seed INTEGER", "seed"),
               ("overrun BOOLEAN", "overrun"))


def _row_status(row: dict) -> str:
    """A stored row's status by today's names (rows of earlier versions: ``exact``, ``approximate``); "" when
    the row names none or a status this version does not know."""
    try:
        return Status.parse(row.get("status")).value
    except ValueError:
        return ""


def _ompl_value(v) -> str:
    if v is None:
        return "nan"
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else "nan"
    return str(v)


def ompl_log_text(report: Report, case: Case) -> str:
    """One OMPL benchmark experiment (a case) in OMPL's log format.

    Planner names are the specs; per-run properties are time (wall, s), CPU
    time, solved (valid), status (OMPL's enum), best cost (travel time, s),
    solution length (m), violation, ratio to the reference, seed, overrun.
    Experiment properties are written ``name TYPE = value``.
    """
    s = report.suite
    rows = [r for r in report.rows if r["case"] == case.name]
    ref = report.references.get(case.name) or {}
    planners = [p for p in report.planners if any(r["planner"] == p for r in rows)]
    props = [("suite_name TEXT", s.name), ("case_name TEXT", case.name),
             ("reference_value REAL", _ompl_value(ref.get("value"))),
             ("reference_label TEXT", s.reference_label or "none")]  # names: SQLite columns (no keywords)
    total = sum(float(r.get("wall_s") or 0.0) for r in rows)
    n_runs = max((sum(1 for r in rows if r["planner"] == p) for p in planners), default=0)
    out = [f"OMPL version {report.meta.get('ompl_version', '2.0.1')}",
           "Experiment " + f"{s.name}/{case.name}".replace(" ", "_"),
           f"{len(props)} experiment properties"]
    out += [f"{k} = {v}" for k, v in props]
    out += [f"Running on {report.meta.get('host', socket.gethostname())}",
            f"Starting at {report.meta.get('generated', time.strftime('%Y-%m-%d %H:%M:%S'))}",
            "<<<|", f"synchron comparison suite {s.name}, case {case.name}: {json.dumps(case.params)}", "|>>>",
            "<<<|", "|>>>",
            f"{report.meta.get('seed', 0)} is the random seed",
            f"{float(report.meta.get('budget_s') or 0.0)} seconds per run",
            "0 MB per run",
            f"{n_runs} runs per planner",
            f"{total} seconds spent to collect the data",
            "1 enum types",
            "status|" + "|".join(OMPL_STATUS),
            f"{len(planners)} planners"]
    for p in planners:
        prow = [r for r in rows if r["planner"] == p]
        out += [p, "1 common properties", f"budget_s REAL = {float(report.meta.get('budget_s') or 0.0)}",
                f"{len(_OMPL_PROPS)} properties for each run"]
        out += [name for name, _ in _OMPL_PROPS]
        out.append(f"{len(prow)} runs")
        for r in prow:
            vals = []
            for _, fld in _OMPL_PROPS:
                status = _row_status(r)
                if fld == "_status":
                    v = _STATUS_TO_OMPL.get(status, 0)
                elif fld == "_approximate":
                    v = status == "violating"
                else:
                    v = r.get(fld)
                vals.append(_ompl_value(v))
            out.append("; ".join(vals) + "; ")
        out.append(".")
    return "\n".join(out) + "\n"


def write_ompl_logs(report: Report, out_dir) -> list[Path]:
    """``ompl/CASE.log`` for every case with runs (path suites)."""
    d = Path(out_dir) / "ompl"
    paths = []
    for c in report.cases:
        if any(r["case"] == c.name for r in report.rows):
            safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in c.name)
            paths.append(atomic_write_text(d / f"{safe}.log", ompl_log_text(report, c)))
    return paths


# =========================================================================== everything


def write_report(report: Report, out_dir, *, ompl_log: bool = False, figures: bool = True) -> dict:
    """Write every report file; returns {"files": [...], "figures": [...], "notes": [...]}.

    A figure that fails is reported in the notes (the tables are still written)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report.meta.setdefault("generated", time.strftime("%Y-%m-%d %H:%M:%S"))
    files = write_results(report, out)
    notes, figs = [], []
    if figures and report.rows:
        for name, fn in (("generic figures", generic_figures), ("suite figures", report.suite.figures)):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)
                    figs += [Path(p) for p in (fn(report, out) or [])]
            except Exception as exc:
                notes.append(f"{name} failed: {type(exc).__name__}: {exc}")
    if ompl_log:
        if report.suite.kind == "path":
            files += write_ompl_logs(report, out)
        else:
            notes.append("--ompl-log applies to path suites only")
    summary = summary_rows(report)
    findings = []
    if report.rows:
        try:
            findings = list(report.suite.findings(report))
        except Exception as exc:
            notes.append(f"suite findings failed: {type(exc).__name__}: {exc}")
    files.append(atomic_write_text(out / "summary.md", render_markdown(report, summary, figs, notes, findings)))
    files.append(atomic_write_json(out / "summary.json", {"suite": report.suite.describe(), "meta": report.meta,
                                                          "planners": summary, "findings": findings, "notes": notes}))
    return {"files": files, "figures": figs, "notes": notes, "summary": summary}
