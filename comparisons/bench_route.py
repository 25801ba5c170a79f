"""Route-planner benchmarks (TOM-P): known optima, EA4OP scores, MILP proofs,
paper-sized missions and the paper's Fig. 12 scaling.

    python -m comparisons.bench_route [--set classic|oplib|milp|missions|scaling ...]
                                      [--planners SPEC,...] [--budget S] [--seeds N] [--out DIR]

Sets (several may be given; default: all):

- ``classic``: the 43 Tsiligirides / Chao instances; score against the proven
  optimum (or best published value): hits, mean gap, CPU per solve.
- ``oplib``: the 69 OPLib instances (48-400 nodes); gap to the EA4OP score
  (negative: better than EA4OP), and to the exact optimum where one is known.
- ``milp``: the MILP on Tsiligirides set 1 (proves the optimum? in what time?).
- ``missions``: ``comparisons.cases.mission_route_problem(seed)`` (50 waypoints,
  tasks on edges, 10 800 s); each planner's score against the MILP optimum,
  or its proven bound when the MILP times out.
- ``scaling``: missions of 20, 50, 100 and 150 waypoints: CPU time and final
  mission cost (eq. 17), and the cost-per-iteration curves (the paper's Fig. 12)
  as ``fig12.png``.

Every set writes ``SET.csv`` (one row per run) and ``SET.md`` (the summary
table) into ``--out`` (default ``results/bench_route``). Times in the tables are
process CPU seconds (``cpu_s``) and wall-clock seconds (``wall_s``).

The per-case work is in small functions (``classic_case``, ``oplib_case``,
``milp_case``, ``mission_reference``, ``mission_case``, ``scaling_case``) that
return plain row dicts, so that a comparisons framework can fold them in.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from pathlib import Path

import numpy as np

from planners.registry import make
from planners.route import common
from planners.route.instances import DATA_ROOT, classic_instances, known_value, load_instance, oplib_instances

__all__ = ["classic_case", "oplib_case", "milp_case", "mission_reference", "mission_case", "scaling_case",
           "summarise_classic", "summarise_oplib", "summarise_milp", "summarise_missions", "summarise_scaling",
           "plot_fig12", "write_csv", "read_csv", "split_specs", "run_set", "summarise_set", "report_only", "main", "SETS"]

SETS = ("classic", "oplib", "milp", "missions", "scaling")
DEFAULT_PLANNERS = {
    "classic": ["aco"],
    "oplib": ["aco:iterations=100000"],
    "milp": ["milp"],
    "missions": ["aco", "aco:variant=paper", "greedy"],
    "scaling": ["aco", "aco:variant=paper"],
}
DEFAULT_BUDGET = {"classic": 1.0, "oplib": 10.0, "milp": 60.0, "missions": 10.0, "scaling": 60.0}
SCALING_SIZES = (20, 50, 100, 150)
MISSION_REFERENCE_BUDGET = 600.0


# =========================================================================== per-case functions


def _result_row(res, problem) -> dict:
    return {"status": str(res.status), "feasible": bool(res.feasible), "score": float(res.score),
            "time": float(res.time_s), "budget": float(problem.time_budget_s), "bound": res.bound,
            "cpu_s": round(res.cpu_s, 4), "wall_s": round(res.wall_s, 4),
            "iterations": res.info.get("iterations_done", ""), "message": res.message,
            "sequence": " ".join(str(problem.labels[i]) for i in res.sequence)}


def _gap(score: float, ref: float | None) -> float | None:
    if ref is None or ref == 0:
        return None
    return (ref - score) / ref


def classic_case(path, spec: str, budget_s: float, seed: int = 1) -> dict:
    """One classic instance: the planner's score against the known value."""
    problem = load_instance(path)
    kv = known_value(path)
    res = make("route", spec).plan(problem, time_budget_s=budget_s, seed=seed)
    row = {"instance": Path(path).stem, "set": Path(path).parent.name, "n": problem.n, "planner": spec, "seed": seed}
    row.update(_result_row(res, problem))
    row["known"] = kv.value if kv else None
    row["known_kind"] = kv.kind if kv else ""
    row["gap"] = _gap(res.score, row["known"])
    row["hit"] = bool(kv is not None and res.feasible and res.score >= kv.value - 1e-9)
    return row


def oplib_case(path, spec: str, budget_s: float, seed: int = 1) -> dict:
    """One OPLib instance: gap to the EA4OP score (negative: better) and to the exact optimum when known."""
    problem = load_instance(path)
    kv = known_value(path)
    res = make("route", spec).plan(problem, time_budget_s=budget_s, seed=seed)
    row = {"instance": Path(path).stem, "generation": Path(path).parent.name, "n": problem.n, "planner": spec,
           "seed": seed}
    row.update(_result_row(res, problem))
    row["ea4op"] = kv.value if kv else None
    row["optimum"] = kv.optimum if kv else None
    row["gap_ea4op"] = _gap(res.score, row["ea4op"])
    row["gap_optimum"] = _gap(res.score, row["optimum"])
    return row


def milp_case(path, budget_s: float, spec: str = "milp") -> dict:
    """The MILP on one instance: proven optimum? time? bound?"""
    problem = load_instance(path)
    kv = known_value(path)
    res = make("route", spec).plan(problem, time_budget_s=budget_s, seed=0)
    row = {"instance": Path(path).stem, "n": problem.n, "planner": spec}
    row.update(_result_row(res, problem))
    row["known"] = kv.value if kv else None
    row["proven"] = res.status.value == "exact"
    row["gap"] = res.gap
    row["rounds"] = json.dumps(res.info.get("rounds", {}))
    return row


def mission_reference(seed: int, budget_s: float = MISSION_REFERENCE_BUDGET, n_waypoints: int = 50) -> dict:
    """The MILP on a paper-sized mission: optimum, or incumbent + bound."""
    from comparisons.cases import mission_route_problem

    problem = mission_route_problem(seed, n_waypoints=n_waypoints)
    res = make("route", "milp").plan(problem, time_budget_s=budget_s, seed=0)
    exact = res.status.value == "exact"
    return {"seed": seed, "status": str(res.status), "score": res.score, "bound": res.bound,
            "reference": res.score if exact else (res.bound if res.bound is not None else res.score),
            "reference_type": "optimum" if exact else "bound", "cpu_s": res.cpu_s, "wall_s": res.wall_s,
            "message": res.message}


def mission_case(seed: int, spec: str, budget_s: float, reference: dict | None = None, n_waypoints: int = 50) -> dict:
    """One planner on one mission: score against the MILP reference; mission cost (eq. 17)."""
    from comparisons.cases import mission_route_problem

    problem = mission_route_problem(seed, n_waypoints=n_waypoints)
    res = make("route", spec).plan(problem, time_budget_s=budget_s, seed=seed)
    row = {"seed": seed, "n": problem.n, "planner": spec}
    row.update(_result_row(res, problem))
    data = common.compile_problem(problem)
    row["mission_cost"] = common.mission_cost(data, common.to_internal(data, res.sequence)) if res.feasible else None
    if reference is not None:
        row["reference"] = reference["reference"]
        row["reference_type"] = reference["reference_type"]
        row["ratio"] = res.score / reference["reference"] if reference["reference"] else None
        row["gap"] = _gap(res.score, reference["reference"])
    return row


def scaling_case(n_waypoints: int, seed: int, spec: str, budget_s: float) -> dict:
    """One planner on one mission of ``n_waypoints``: CPU time, final mission cost and the per-iteration curve."""
    from comparisons.cases import mission_route_problem

    problem = mission_route_problem(seed, n_waypoints=n_waypoints)
    res = make("route", spec).plan(problem, time_budget_s=budget_s, seed=seed)
    row = {"n": n_waypoints, "seed": seed, "planner": spec}
    row.update(_result_row(res, problem))
    curve = res.info.get("mission_cost") or []
    row["mission_cost"] = curve[-1] if curve else None
    row["curve"] = json.dumps([round(float(c), 6) for c in curve])
    row["history"] = json.dumps([float(h) for h in res.history])
    return row


# =========================================================================== summaries


def _mean(xs):
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return statistics.fmean(xs) if xs else float("nan")


def _md(header: list[str], rows: list[list]) -> str:
    def fmt(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.4g}"
        return str(v)

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def summarise_classic(rows: list[dict]) -> str:
    head = ["planner", "set", "instances", "hits (known value reached)", "mean gap %", "max gap %",
            "mean CPU s", "max CPU s"]
    body = []
    for spec in sorted({r["planner"] for r in rows}):
        for st in sorted({r["set"] for r in rows}) + ["all"]:
            rs = [r for r in rows if r["planner"] == spec and (st == "all" or r["set"] == st)]
            if not rs:
                continue
            body.append([spec, st, len(rs), f"{sum(r['hit'] for r in rs)}/{len(rs)}",
                         100 * _mean([r["gap"] for r in rs]), 100 * max(r["gap"] for r in rs),
                         _mean([r["cpu_s"] for r in rs]), max(r["cpu_s"] for r in rs)])
    above = [r for r in rows if r["gap"] is not None and r["gap"] < -1e-9]
    text = "## Classic orienteering instances\n\n" + _md(head, body)
    if above:
        text += "\nAbove the known value (not proven optimal there): " + ", ".join(
            f"{r['instance']} {r['score']:g} > {r['known']:g} ({r['planner']})" for r in above) + "\n"
    misses = sorted((r for r in rows if not r["hit"]), key=lambda r: -(r["gap"] or 0))
    if misses:
        text += f"\nMissed ({len(misses)}, largest gaps first): " + ", ".join(
            f"{r['instance']} {r['score']:g} < {r['known']:g} ({r['planner']})" for r in misses[:12]) + "\n"
    return text


def summarise_oplib(rows: list[dict]) -> str:
    head = ["planner", "generation", "instances", "mean gap to EA4OP %", "mean max(gap, 0) %", "worst gap %",
            "better than EA4OP", "equal", "worse", "mean CPU s", "max CPU s", "max wall s"]
    body = []
    for spec in sorted({r["planner"] for r in rows}):
        for g in sorted({r["generation"] for r in rows}) + ["all"]:
            rs = [r for r in rows if r["planner"] == spec and (g == "all" or r["generation"] == g)]
            if not rs:
                continue
            gaps = [r["gap_ea4op"] for r in rs]
            body.append([spec, g, len(rs), 100 * _mean(gaps), 100 * _mean([max(x, 0.0) for x in gaps]),
                         100 * max(gaps), sum(x < -1e-12 for x in gaps), sum(abs(x) <= 1e-12 for x in gaps),
                         sum(x > 1e-12 for x in gaps), _mean([r["cpu_s"] for r in rs]),
                         max(r["cpu_s"] for r in rs), max(r["wall_s"] for r in rs)])
    text = "## OPLib instances (gap to the EA4OP score; negative = better than EA4OP)\n\n" + _md(head, body)
    for spec in sorted({r["planner"] for r in rows}):
        rs = [r for r in rows if r["planner"] == spec]
        wins = [r for r in rs if r["gap_ea4op"] < -1e-12]
        if wins:
            text += f"\n{spec} better than EA4OP ({len(wins)}): " + ", ".join(
                f"{r['instance']} {r['score']:g} vs {r['ea4op']:g}"
                + (f" (optimum {r['optimum']:g})" if r["optimum"] is not None else "") for r in wins) + "\n"
        worst = [r for r in sorted(rs, key=lambda r: -r["gap_ea4op"])[:8] if r["gap_ea4op"] > 1e-12]
        if worst:
            text += f"\n{spec} largest gaps: " + ", ".join(
                f"{r['instance']} {100 * r['gap_ea4op']:.2f} %" for r in worst) + "\n"
    per = _md(["instance", "n", "planner", "score", "EA4OP", "optimum", "gap %", "CPU s", "iterations", "status"],
              [[r["instance"], r["n"], r["planner"], r["score"], r["ea4op"],
                "" if r["optimum"] is None else r["optimum"], 100 * r["gap_ea4op"], r["cpu_s"], r["iterations"],
                r["status"]] for r in rows])
    return text + "\n### Per instance\n\n" + per


def summarise_milp(rows: list[dict]) -> str:
    head = ["instance", "n", "status", "score", "known", "bound", "gap %", "CPU s", "wall s", "solves"]
    body = [[r["instance"], r["n"], r["status"], r["score"], r["known"], r["bound"],
             100 * (r["gap"] or 0.0), r["cpu_s"], r["wall_s"], r["rounds"]] for r in rows]
    proven = sum(r["proven"] for r in rows)
    return (f"## MILP on Tsiligirides set 1\n\nProven optimal: {proven}/{len(rows)}; max wall "
            f"{max(r['wall_s'] for r in rows):.1f} s, max CPU {max(r['cpu_s'] for r in rows):.1f} s\n\n"
            + _md(head, body))


def summarise_missions(rows: list[dict], refs: dict) -> str:
    head = ["planner", "missions", "mean score", "mean ratio to MILP", "min ratio", "within 1 %", "mean CPU s"]
    body = []
    for spec in sorted({r["planner"] for r in rows}):
        rs = [r for r in rows if r["planner"] == spec]
        ratios = [r.get("ratio") for r in rs]
        body.append([spec, len(rs), _mean([r["score"] for r in rs]), _mean(ratios),
                     min(x for x in ratios if x is not None),
                     f"{sum(1 for x in ratios if x is not None and x >= 0.99 - 1e-12)}/{len(rs)}",
                     _mean([r["cpu_s"] for r in rs])])
    ref_rows = [[s, v["status"], v["score"], v["bound"], v["reference_type"], v["cpu_s"], v["wall_s"]]
                for s, v in sorted(refs.items())]
    return ("## Paper-sized missions (50 waypoints, tasks on edges, 10 800 s)\n\n" + _md(head, body)
            + "\nMILP references:\n\n" + _md(["seed", "status", "score", "bound", "reference", "CPU s", "wall s"],
                                              ref_rows)
            + "\n" + _md(["seed", "planner", "score", "reference", "ratio", "mission cost", "CPU s"],
                         [[r["seed"], r["planner"], r["score"], r.get("reference"), r.get("ratio"),
                           r.get("mission_cost"), r["cpu_s"]] for r in rows]))


def summarise_scaling(rows: list[dict]) -> str:
    head = ["planner", "nodes", "runs", "mean CPU s", "mean final mission cost", "mean score", "mean iterations"]
    body = []
    for spec in sorted({r["planner"] for r in rows}):
        for n in sorted({r["n"] for r in rows}):
            rs = [r for r in rows if r["planner"] == spec and r["n"] == n]
            if rs:
                body.append([spec, n, len(rs), _mean([r["cpu_s"] for r in rs]), _mean([r["mission_cost"] for r in rs]),
                             _mean([r["score"] for r in rs]),
                             _mean([float(r["iterations"]) for r in rs if r["iterations"] != ""])])
    return "## Scaling (the paper's Fig. 12)\n\n" + _md(head, body) + "\nFigure: fig12.png\n"


def plot_fig12(rows: list[dict], path) -> None:
    """Fig. 12: per planner, (a) the mission cost (eq. 17) of the best route so far per
    iteration and the best score per iteration, one curve per network size (median over
    the topologies); (b) CPU time and final score against the number of waypoints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    specs = sorted({r["planner"] for r in rows})
    sizes = sorted({r["n"] for r in rows})
    fig, axes = plt.subplots(2, len(specs) + 1, figsize=(5 * (len(specs) + 1), 7.5), squeeze=False)
    cmap = plt.get_cmap("viridis")
    for col, spec in enumerate(specs):
        for row_i, (key, label) in enumerate((("curve", "mission cost (eq. 17), best route so far"),
                                              ("history", "best score (collected weight)"))):
            ax = axes[row_i, col]
            for k, n in enumerate(sizes):
                curves = [json.loads(r[key]) for r in rows if r["planner"] == spec and r["n"] == n and r.get(key)]
                curves = [c for c in curves if c]
                if not curves:
                    continue
                L = min(len(c) for c in curves)
                med = np.median(np.array([c[:L] for c in curves]), axis=0)
                ax.plot(np.arange(1, L + 1), med, color=cmap(k / max(1, len(sizes) - 1)), label=f"{n} nodes")
            ax.set_title(f"(a) {spec}")
            ax.set_xlabel("iteration")
            ax.set_ylabel(label)
            ax.legend(fontsize=8)
    for row_i, (key, label) in enumerate((("cpu_s", "CPU s per plan"), ("score", "final score"))):
        ax = axes[row_i, -1]
        for spec in specs:
            ys = [_mean([r[key] for r in rows if r["planner"] == spec and r["n"] == n]) for n in sizes]
            ax.plot(sizes, ys, "o-", label=spec)
        ax.set_title("(b) " + label)
        ax.set_xlabel("waypoints")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def read_csv(path) -> list[dict]:
    """Rows written by :func:`write_csv`, with numbers, booleans and empty cells (None) restored."""
    def conv(v: str):
        if v == "":
            return None
        if v in ("True", "False"):
            return v == "True"
        try:
            f = float(v)
        except ValueError:
            return v
        return int(f) if f.is_integer() and "." not in v and "e" not in v.lower() else f

    with open(path, newline="") as fh:
        return [{k: conv(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def write_csv(rows: list[dict], path) -> None:
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


# =========================================================================== driver


def _jobs(name: str, planners: list[str], budget: float, seeds: int, data_root: Path):
    """(description, thunk) for every run of a set."""
    if name == "classic":
        return [(f"{p.stem} {s}", (lambda p=p, s=s: classic_case(p, s, budget)))
                for s in planners for p in classic_instances(data_root)]
    if name == "oplib":
        return [(f"{p.stem} {s}", (lambda p=p, s=s: oplib_case(p, s, budget)))
                for s in planners for p in oplib_instances(data_root)]
    if name == "milp":
        files = [p for p in classic_instances(data_root) if "set1" in str(p)]
        return [(f"{p.stem} {s}", (lambda p=p, s=s: milp_case(p, budget, s))) for s in planners for p in files]
    if name == "scaling":
        return [(f"{n} nodes seed {k} {s}", (lambda n=n, k=k, s=s: scaling_case(n, k, s, budget)))
                for s in planners for n in SCALING_SIZES for k in range(seeds)]
    raise ValueError(name)


def summarise_set(name: str, rows: list[dict], refs: dict | None = None, out: Path | None = None) -> str:
    """The Markdown summary of a set's rows (and, for ``scaling``, ``fig12.png`` in ``out``)."""
    if name == "classic":
        return summarise_classic(rows)
    if name == "oplib":
        return summarise_oplib(rows)
    if name == "milp":
        return summarise_milp(rows)
    if name == "missions":
        return summarise_missions(rows, refs or {})
    if out is not None:
        plot_fig12(rows, out / "fig12.png")
    return summarise_scaling(rows)


def report_only(name: str, out: Path) -> str:
    """Rebuild ``SET.md`` (and the figure) from ``SET.csv`` without running anything."""
    rows = read_csv(out / f"{name}.csv")
    refs = {}
    if name == "missions" and (out / "missions_references.csv").is_file():
        refs = {r["seed"]: r for r in read_csv(out / "missions_references.csv")}
    specs = sorted({str(r["planner"]) for r in rows})
    text = summarise_set(name, rows, refs, out) + f"\nPlanners: {', '.join(specs)} (report rebuilt from {name}.csv)\n"
    (out / f"{name}.md").write_text(text)
    return text


def run_set(name: str, planners: list[str], budget: float, seeds: int, out: Path, data_root: Path,
            reference_budget: float = MISSION_REFERENCE_BUDGET, progress: bool = True) -> str:
    from tqdm import tqdm

    refs = {}
    if name == "missions":
        jobs = [(f"milp reference seed {k}", (lambda k=k: refs.__setitem__(k, mission_reference(k, reference_budget)))
                 ) for k in range(seeds)]
        jobs += [(f"seed {k} {s}", (lambda k=k, s=s: mission_case(k, s, budget, refs[k])))
                 for s in planners for k in range(seeds)]
    else:
        jobs = _jobs(name, planners, budget, seeds, data_root)
    rows = []
    bar = tqdm(jobs, desc=name, unit="run", disable=not progress)
    for desc, job in bar:
        bar.set_postfix_str(desc[:40])
        row = job()
        if isinstance(row, dict):
            rows.append(row)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / f"{name}.csv")
    if name == "missions":
        write_csv(list(refs.values()), out / "missions_references.csv")
    text = summarise_set(name, rows, refs, out)
    text += f"\nBudget per run: {budget:g} s wall clock; planners: {', '.join(planners)}\n"
    (out / f"{name}.md").write_text(text)
    return text


def split_specs(text: str) -> list[str]:
    """``"aco:ants=40,iterations=50,greedy"`` -> ``["aco:ants=40,iterations=50", "greedy"]``
    (a ``key=value`` piece belongs to the spec before it; ``;`` also separates)."""
    out: list[str] = []
    for part in text.replace(";", ",").split(","):
        part = part.strip()
        if not part:
            continue
        if "=" in part and ":" not in part and out:
            out[-1] += "," + part
        else:
            out.append(part)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", choices=SETS, help="benchmark set (repeatable; default: all)")
    ap.add_argument("--planners", help="comma-separated planner specs (default: per set)")
    ap.add_argument("--budget", type=float, help="time budget per run, s (default: per set)")
    ap.add_argument("--seeds", type=int, default=5, help="missions / topologies per size (missions, scaling)")
    ap.add_argument("--reference-budget", type=float, default=MISSION_REFERENCE_BUDGET,
                    help="MILP budget per mission reference, s")
    ap.add_argument("--data", type=Path, default=DATA_ROOT, help="the orienteering data folder")
    ap.add_argument("--out", type=Path, default=Path("results/bench_route"))
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--report-only", action="store_true", help="rebuild the tables from the CSVs in --out")
    a = ap.parse_args(argv)
    sets = a.set or list(SETS)
    for name in sets:
        if a.report_only:
            print(report_only(name, a.out))
            continue
        planners = split_specs(a.planners) if a.planners else DEFAULT_PLANNERS[name]
        budget = a.budget if a.budget is not None else DEFAULT_BUDGET[name]
        text = run_set(name, planners, budget, a.seeds, a.out, a.data, a.reference_budget, not a.no_progress)
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
