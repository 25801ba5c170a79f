"""Path-planner benchmark on seeded Lamb-vortex legs (the paper's LOP-P area).

For each seed, ``comparisons.cases.vortex_problem(seed)`` is planned by every
planner spec; each answer's travel time (judged by the shared evaluation) is
divided by the seed's reference time: the ``reference`` planner's when it is
available, otherwise the best valid time any planner in the run found
(the table says which). Writes a Markdown table, a CSV of every run and PNG
plots of the paths over the current map (magnitude colour map, arrows,
obstacles; like the paper's Fig. 7-10).

    python -m comparisons.bench_path --planners firefly,firefly>casadi --seeds 20 --out results/bench_path

One function per planner spec (:func:`run_spec`) so a comparisons framework
can fold it in: it returns plain rows (dicts).
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
from pathlib import Path

import numpy as np

from comparisons.cases import vortex_problem
from planners.base import PathResult
from planners.registry import SpecError, make

__all__ = ["run_spec", "reference_times", "summarise", "markdown_table", "plot_paths", "plot_population_stats",
           "main"]

ROW_FIELDS = ["seed", "planner", "status", "valid", "travel_time_s", "length_m", "violation", "cost",
              "cpu_s", "wall_s", "ratio", "reference_s", "reference_source", "message"]


def _problem(seed: int):
    return vortex_problem(seed)


def run_spec(spec: str, seeds, time_budget_s: float = 10.0, progress=None, keep_results: bool = False):
    """Plan every seeded vortex leg with one planner spec.

    Returns a list of row dicts (``ROW_FIELDS`` without the reference
    columns, which :func:`reference_times` fills in), and with
    ``keep_results`` also the PathResults in ``row["result"]``.
    """
    planner = make("path", spec)
    rows = []
    for seed in seeds:
        res: PathResult = planner.plan(_problem(seed), time_budget_s=time_budget_s, seed=seed)
        row = {
            "seed": seed, "planner": spec, "status": str(res.status), "valid": bool(res.valid),
            "travel_time_s": res.travel_time_s, "length_m": res.length_m, "violation": res.violation,
            "cost": res.cost, "cpu_s": res.cpu_s, "wall_s": res.wall_s, "message": res.message,
            "stages": [(s["planner"], s["cpu_s"]) for s in res.info.get("stages", [])],
        }
        if keep_results:
            row["result"] = res
        rows.append(row)
        if progress is not None:
            progress.update(1)
    return rows


def reference_times(rows, seeds, time_budget_s: float = 30.0, use_reference_planner: bool = True) -> dict:
    """{seed: (time_s, source)}: the ``reference`` planner's time if it can be
    made, else the best valid time among ``rows``."""
    ref = {}
    planner = None
    if use_reference_planner:
        try:
            planner = make("path", "reference")
        except (SpecError, ImportError, ModuleNotFoundError):
            planner = None
    for seed in seeds:
        best = min((r["travel_time_s"] for r in rows if r["seed"] == seed and r["valid"]), default=math.inf)
        if planner is not None:
            res = planner.plan(_problem(seed), time_budget_s=time_budget_s, seed=seed)
            if res.valid and res.travel_time_s <= best * 1.5:
                ref[seed] = (res.travel_time_s, "reference")
                continue
        ref[seed] = (best, "best found")
    return ref


def summarise(rows, refs) -> dict:
    """Per planner: median / mean / worst ratio to the reference, valid count,
    median and max CPU seconds (total and per stage)."""
    out = {}
    for r in rows:
        t_ref, src = refs[r["seed"]]
        r["reference_s"] = t_ref
        r["reference_source"] = src
        r["ratio"] = r["travel_time_s"] / t_ref if (r["valid"] and math.isfinite(t_ref)) else math.inf
    for spec in dict.fromkeys(r["planner"] for r in rows):
        rs = [r for r in rows if r["planner"] == spec]
        ratios = [r["ratio"] for r in rs]
        cpu = [r["cpu_s"] for r in rs]
        stage_cpu = {}
        for r in rs:
            for name, c in r.get("stages", []):
                stage_cpu.setdefault(name, []).append(c)
        out[spec] = {
            "n": len(rs), "valid": sum(r["valid"] for r in rs),
            "median_ratio": statistics.median(ratios), "mean_ratio": float(np.mean(ratios)),
            "worst_ratio": max(ratios),
            "median_cpu_s": statistics.median(cpu), "max_cpu_s": max(cpu),
            "stage_median_cpu_s": {k: statistics.median(v) for k, v in stage_cpu.items()},
            "stage_max_cpu_s": {k: max(v) for k, v in stage_cpu.items()},
        }
    return out


def markdown_table(summary: dict, refs: dict) -> str:
    sources = sorted({s for _, s in refs.values()})
    lines = [
        f"Reference time per seed: {', '.join(sources)}.",
        "",
        "| planner | valid | median t/t_ref | mean | worst | median CPU s | max CPU s | per stage: median / max CPU s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for spec, s in summary.items():
        stages = ", ".join(f"{k}: {v:.2f} / {s['stage_max_cpu_s'][k]:.2f}"
                           for k, v in s["stage_median_cpu_s"].items()) or "-"
        lines.append(f"| `{spec}` | {s['valid']}/{s['n']} | {s['median_ratio']:.4f} | {s['mean_ratio']:.4f} | "
                     f"{s['worst_ratio']:.4f} | {s['median_cpu_s']:.2f} | {s['max_cpu_s']:.2f} | {stages} |")
    return "\n".join(lines) + "\n"


def plot_paths(problem, results: dict, path, title: str = "", grid: int = 120, arrows: int = 25):
    """PNG of paths over the current map: |c| colour map, arrows, obstacles
    (nominal radius solid, radius + k_sigma sigma + clearance dashed), land,
    start and goal. ``results``: {label: PathResult}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (x0, x1), (y0, y1), _ = problem.bounds
    z = float(problem.start[2])
    t = float(problem.start_time_s)
    xs, ys = np.linspace(x0, x1, grid), np.linspace(y0, y1, grid)
    X, Y = np.meshgrid(xs, ys)
    c = problem.current.velocity(np.stack([X, Y, np.full_like(X, z)], -1), t)
    fig, ax = plt.subplots(figsize=(7.2, 6.4))
    im = ax.pcolormesh(X, Y, np.hypot(c[..., 0], c[..., 1]), shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="current speed (m/s)")
    xa, ya = np.linspace(x0, x1, arrows), np.linspace(y0, y1, arrows)
    XA, YA = np.meshgrid(xa, ya)
    ca = problem.current.velocity(np.stack([XA, YA, np.full_like(XA, z)], -1), t)
    ax.quiver(XA, YA, ca[..., 0], ca[..., 1], color="white", alpha=0.7, width=0.0025)
    ter = problem.terrain
    if ter is not None and getattr(ter, "has_land", False):
        land = ter.is_land(np.stack([X, Y], -1))
        ax.contourf(X, Y, land.astype(float), levels=[0.5, 1.5], colors=["#8c6d46"])
    obs = problem.obstacles
    if obs is not None and len(obs):
        for cen, r, s in zip(obs.centres, obs.radius, obs.sigma):
            ax.add_patch(plt.Circle(cen[:2], r, color="black", alpha=0.8))
            ax.add_patch(plt.Circle(cen[:2], r + problem.k_sigma * s + problem.clearance_m,
                                    fill=False, ls="--", color="black"))
    colours = ["#ff4040", "#ffb000", "#40c0ff", "#ff60ff", "#ffffff"]
    for i, (label, res) in enumerate(results.items()):
        if res.samples is None:
            continue
        S = res.samples
        ax.plot(S[:, 0], S[:, 1], color=colours[i % len(colours)], lw=2.2 if i == len(results) - 1 else 1.4,
                label=f"{label}: {res.travel_time_s:.1f} s{'' if res.valid else ' (invalid)'}")
    ax.plot(*problem.start[:2], "o", color="white", mec="black", ms=8)
    ax.plot(*problem.goal[:2], "*", color="white", mec="black", ms=13)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(title or problem.name)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_population_stats(result: PathResult, problem, path, every: int = 5):
    """PNG of the firefly population's kinematics per iteration (the paper's
    Fig. 11): boxes of yaw, pitch, sway and surge (5-95 % whiskers) from
    ``result.info["population_stats"]``, with the limits as red dashed lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stats = result.info.get("population_stats") or {}
    panels = [("yaw_deg", "yaw (deg)", None), ("pitch_deg", "pitch (deg)", math.degrees(problem.vehicle.max_pitch)),
              ("sway_m_s", "sway (m/s)", problem.vehicle.speed), ("surge_m_s", "surge (m/s)", problem.vehicle.speed)]
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for ax, (key, label, limit) in zip(axes, panels):
        rows = stats.get(key, [])
        its = list(range(0, len(rows), every))
        boxes = [{"med": rows[i][3], "q1": rows[i][2], "q3": rows[i][4], "whislo": rows[i][1],
                  "whishi": rows[i][5], "mean": rows[i][7], "label": str(i)} for i in its]
        if boxes:
            ax.bxp(boxes, positions=its, widths=0.6 * every, showfliers=False, showmeans=True,
                   boxprops={"color": "tab:blue"}, meanprops={"marker": "x", "markeredgecolor": "tab:red"})
        if limit is not None:
            for sgn in ((-1, 1) if key != "surge_m_s" else (1,)):
                ax.axhline(sgn * limit, color="red", ls="--", lw=1)
        ax.set_ylabel(label)
    axes[-1].set_xlabel("iteration")
    axes[0].set_title(f"{problem.name}: population kinematics per iteration (Fig. 11)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--planners", default="firefly,firefly>casadi",
                    help="comma-separated planner specs (chains with >)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1")
    ap.add_argument("--time-budget", type=float, default=10.0, help="seconds per plan call")
    ap.add_argument("--out", default="results/bench_path")
    ap.add_argument("--plots", type=int, default=20, help="plot the first N seeds")
    ap.add_argument("--no-reference", action="store_true", help="do not try the reference planner")
    a = ap.parse_args(argv)
    from tqdm import tqdm

    specs = [s.strip() for s in a.planners.split(",") if s.strip()]
    seeds = list(range(a.seeds))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tqdm(total=len(specs) * len(seeds), desc="bench_path") as bar:
        for spec in specs:
            bar.set_postfix_str(spec)
            rows += run_spec(spec, seeds, a.time_budget, progress=bar, keep_results=True)
    refs = reference_times(rows, seeds, use_reference_planner=not a.no_reference)
    summary = summarise(rows, refs)
    table = markdown_table(summary, refs)
    (out / "summary.md").write_text(f"# Path planners on {len(seeds)} Lamb-vortex legs\n\n" + table)
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    for seed in seeds[: a.plots]:
        res = {r["planner"]: r["result"] for r in rows if r["seed"] == seed}
        plot_paths(_problem(seed), res, out / f"vortex-{seed:02d}.png",
                   title=f"vortex-{seed}: reference {refs[seed][0]:.1f} s ({refs[seed][1]})")
    for r in rows:  # the first firefly run's population statistics (Fig. 11)
        if r["result"].info.get("population_stats"):
            plot_population_stats(r["result"], _problem(r["seed"]), out / f"fig11-{r['planner']}-{r['seed']:02d}.png")
            break
    print(table)
    print(f"wrote {out / 'summary.md'}, {out / 'runs.csv'} and {min(a.plots, len(seeds))} plots to {out}{os.sep}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
