"""Reference and OMPL path planners on seeded Lamb-vortex legs.

For each seed, ``comparisons.cases.vortex_problem(seed)`` (3.5 km x 3.5 km,
3-6 vortices up to 2 m/s, 2-5 static uncertain obstacles, one on the straight
line) is solved by the near-exact ``reference`` planner; its time, its own
discretisation bound and the straight line's time (invalid: it collides, but
it shows what the current is worth) are recorded, then every OMPL planner
spec runs with the same time budget and its time is divided by the
reference's.

    python -m comparisons.bench_path_ref --seeds 20 --out results/bench_path_ref
           [--budget 5] [--planners RRTstar,SORRTstar,...] [--reference SPEC]

Writes ``runs.csv`` (one row per planner run), ``summary.md`` (per-seed
table and per-planner summary) into ``--out``. Times are the shared
evaluation's travel times (s); ``wall_s`` / ``cpu_s`` are the planners'
wall-clock and process CPU seconds.

One function per planner spec (:func:`reference_case`, :func:`ompl_case`),
returning plain row dicts, so that the comparisons framework can fold them in.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
from dataclasses import replace
from pathlib import Path

import numpy as np

from comparisons.cases import vortex_problem
from planners.path.evaluation import evaluate_paths
from planners.registry import make

__all__ = ["reference_case", "ompl_case", "straight_time", "summarise", "markdown", "write_csv", "main",
           "OMPL_PLANNERS"]

#: OMPL planners benchmarked by default (all those that work in this wheel).
OMPL_PLANNERS = ("RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "FMT", "BFMT")

FIELDS = ["seed", "planner", "status", "valid", "travel_time_s", "reference_s", "ratio", "violation",
          "bound_rel", "straight_s", "straight_ratio", "wall_s", "cpu_s", "evaluations", "message"]


def straight_time(problem, n: int = 400) -> tuple[float, float]:
    """Travel time (s) and violation of the straight segment start -> goal."""
    S = np.linspace(problem.start, problem.goal, n)
    ev = evaluate_paths(problem, S[None])
    return float(ev.time_s[0]), float(ev.violation[0])


def reference_case(seed: int, spec: str = "reference", time_budget_s: float = 120.0,
                   without_obstacles: bool = True) -> dict:
    """The reference planner on one seeded vortex leg: a row with its time,
    discretisation bound, lattice time, the straight line's time, and (with
    ``without_obstacles``) the reference time of the same leg with the
    obstacles removed, against which the straight line is a fair baseline
    (with them it collides)."""
    prob = vortex_problem(seed)
    res = make("path", spec).plan(prob, time_budget_s=time_budget_s, seed=seed)
    t_straight, v_straight = straight_time(prob)
    T = res.travel_time_s
    row = {
        "seed": seed, "planner": spec, "status": str(res.status), "valid": bool(res.valid),
        "travel_time_s": T, "reference_s": T, "ratio": 1.0, "violation": res.violation,
        "bound_rel": res.info.get("bound_rel", math.nan), "lattice_s": res.info.get("lattice_time_s", math.nan),
        "refine_gain_rel": res.info.get("refine_gain_rel", 0.0), "stage": res.info.get("stage", ""),
        "straight_s": t_straight, "straight_violation": v_straight,
        "straight_ratio": t_straight / T if res.valid else math.nan,
        "wall_s": res.wall_s, "cpu_s": res.cpu_s, "evaluations": res.evaluations, "message": res.message,
    }
    if without_obstacles:
        free = make("path", spec).plan(replace(prob, obstacles=None), time_budget_s=time_budget_s, seed=seed)
        row["free_reference_s"] = free.travel_time_s if free.valid else math.nan
        row["straight_free_ratio"] = t_straight / free.travel_time_s if free.valid else math.nan
    return row


def ompl_case(seed: int, spec: str, reference_s: float, time_budget_s: float = 5.0) -> dict:
    """One OMPL planner spec on one seeded vortex leg: a row with its time and
    its ratio to the reference time (inf when its path is invalid)."""
    prob = vortex_problem(seed)
    res = make("path", spec).plan(prob, time_budget_s=time_budget_s, seed=seed)
    T = res.travel_time_s
    ratio = T / reference_s if (res.valid and math.isfinite(reference_s)) else math.inf
    return {
        "seed": seed, "planner": spec, "status": str(res.status), "valid": bool(res.valid),
        "travel_time_s": T, "reference_s": reference_s, "ratio": ratio, "violation": res.violation,
        "bound_rel": math.nan, "straight_s": math.nan, "straight_ratio": math.nan,
        "wall_s": res.wall_s, "cpu_s": res.cpu_s, "evaluations": res.evaluations, "message": res.message,
        "motion_costs": res.info.get("motion_costs"), "iterations": res.info.get("iterations"),
    }


def summarise(rows: list[dict]) -> list[dict]:
    """Per planner: runs, valid runs, median / mean / max ratio (invalid = inf), mean wall s."""
    out = []
    for spec in dict.fromkeys(r["planner"] for r in rows):
        rs = [r for r in rows if r["planner"] == spec]
        ratios = [r["ratio"] for r in rs]
        finite = [x for x in ratios if math.isfinite(x)]
        out.append({
            "planner": spec, "runs": len(rs), "valid": sum(r["valid"] for r in rs),
            "median": statistics.median(ratios) if ratios else math.nan,
            "mean": statistics.fmean(finite) if finite else math.nan,
            "max": max(ratios) if ratios else math.nan,
            "within_1pct": sum(x <= 1.01 for x in ratios),
            "wall_s": statistics.fmean(r["wall_s"] for r in rs),
        })
    return out


def _f(x, fmt="{:.4f}"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "invalid"
    return fmt.format(x)


def markdown(ref_rows: list[dict], ompl_rows: list[dict], budget_s: float) -> str:
    """The per-seed table and the per-planner summary."""
    specs = list(dict.fromkeys(r["planner"] for r in ompl_rows))
    by = {(r["seed"], r["planner"]): r for r in ompl_rows}
    head = (["seed", "reference s", "stage", "bound %", "ref wall s", "straight/ref", "straight/ref no obst."]
            + [s.split("planner=")[-1] for s in specs])
    lines = [f"Reference and OMPL planners on vortex_problem(seed); OMPL budget {budget_s:g} s; "
             "OMPL columns: time / reference time (invalid: the path violates a constraint).", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in ref_rows:
        cells = [str(r["seed"]), _f(r["travel_time_s"], "{:.2f}") + ("" if r["valid"] else " (invalid)"),
                 r.get("stage", ""), _f(100 * r["bound_rel"], "{:.2g}"), _f(r["wall_s"], "{:.1f}"),
                 _f(r["straight_ratio"], "{:.3f}"), _f(r.get("straight_free_ratio", math.nan), "{:.3f}")]
        cells += [_f(by[(r["seed"], s)]["ratio"]) if (r["seed"], s) in by else "-" for s in specs]
        lines.append("| " + " | ".join(cells) + " |")
    ref_ok = [r for r in ref_rows if r["valid"]]
    if ref_ok:
        sr = [r["straight_ratio"] for r in ref_ok]
        bd = [r["bound_rel"] for r in ref_ok if math.isfinite(r["bound_rel"])] or [math.nan]
        sf = [r["straight_free_ratio"] for r in ref_ok if math.isfinite(r.get("straight_free_ratio", math.nan))]
        n_ref = sum(r.get("stage") == "refined" for r in ref_ok)
        gains = [r.get("refine_gain_rel", 0.0) for r in ref_ok if r.get("stage") == "refined"]
        lines += ["", f"Reference: {len(ref_ok)}/{len(ref_rows)} valid; wall s median "
                      f"{statistics.median(r['wall_s'] for r in ref_rows):.1f}, max "
                      f"{max(r['wall_s'] for r in ref_rows):.1f}; discretisation bound median "
                      f"{100 * statistics.median(bd):.2g} %, max {100 * max(bd):.2g} %; straight line / reference: "
                      f"median {statistics.median(sr):.3f}, min {min(sr):.3f}, max {max(sr):.3f} "
                      "(the straight line always collides: one obstacle sits on it)."]
        if sf:
            lines += ["", f"Without the obstacles (current only): straight line / reference median "
                          f"{statistics.median(sf):.3f}, min {min(sf):.3f}, max {max(sf):.3f}."]
        lines += ["", f"3-D casadi refinement kept on {n_ref}/{len(ref_ok)} legs"
                      + (f" (gain median {100 * statistics.median(gains):.3g} %, max {100 * max(gains):.3g} %)"
                         if gains else "") + "; the OMPL planners are 2-D."]
    lines += ["", "| OMPL planner | runs | valid | median | mean (valid) | max | <= 1.01 | wall s |",
              "|---|---|---|---|---|---|---|---|"]
    for s in summarise(ompl_rows):
        lines.append(f"| {s['planner']} | {s['runs']} | {s['valid']} | {_f(s['median'])} | {_f(s['mean'])} | "
                     f"{_f(s['max'])} | {s['within_1pct']} | {s['wall_s']:.2f} |")
    return "\n".join(lines) + "\n"


def write_csv(path: Path, rows: list[dict]) -> None:
    keys = list(FIELDS) + sorted({k for r in rows for k in r} - set(FIELDS))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m comparisons.bench_path_ref", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    ap.add_argument("--budget", type=float, default=5.0, help="OMPL time budget per run, s (default 5)")
    ap.add_argument("--planners", default=",".join(OMPL_PLANNERS),
                    help="OMPL planner names or full 'ompl:...' specs, comma-separated")
    ap.add_argument("--reference", default="reference", help="reference planner spec (default 'reference')")
    ap.add_argument("--reference-budget", type=float, default=120.0, help="reference time budget, s")
    ap.add_argument("--out", default="results/bench_path_ref", help="output directory")
    ap.add_argument("--no-free-reference", action="store_true",
                    help="skip the obstacle-free reference (straight-line comparison)")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    specs = [p if p.startswith("ompl") else f"ompl:planner={p}" for p in args.planners.split(",") if p]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ref_rows, ompl_rows = [], []
    with tqdm(total=args.seeds * (1 + len(specs)), desc="bench_path_ref", unit="run") as bar:
        for seed in range(args.seeds):
            bar.set_postfix_str(f"seed {seed} reference")
            ref = reference_case(seed, args.reference, args.reference_budget, not args.no_free_reference)
            ref_rows.append(ref)
            bar.update()
            for spec in specs:
                bar.set_postfix_str(f"seed {seed} {spec}")
                ompl_rows.append(ompl_case(seed, spec, ref["travel_time_s"] if ref["valid"] else math.nan,
                                           args.budget))
                bar.update()
            write_csv(out / "runs.csv", ref_rows + ompl_rows)
            (out / "summary.md").write_text(markdown(ref_rows, ompl_rows, args.budget))
    text = markdown(ref_rows, ompl_rows, args.budget)
    print(text)
    print(f"load average during the run: {os.getloadavg()[0]:.1f} (cores: {os.cpu_count()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
