"""``route-scaling``: mission networks of 20 to 150 waypoints (the paper's
Fig. 12-13): CPU time and cost against the network size.

Cases: :func:`comparisons.cases.mission_route_problem` with N in
``SIZES`` waypoints, three topologies (seeds) each. No reference (the MILP
does not scale to 150 nodes); the figures are the paper's:

- ``fig12a_cost_per_iteration.png``: the mission cost (eq. 17) of the best
  route so far per iteration, one curve per network size (median over runs
  and topologies), one panel per planner that reports it
  (``info["mission_cost"]``; otherwise the best score, ``history``);
- ``fig12b_cpu_vs_nodes.png``: CPU time against the number of waypoints;
- ``fig13a_cost_80_nodes.png``: per-iteration mean and min-max of the
  mission cost over the runs on the 80-node networks, and of the ants'
  mean score (``info["iteration_mean"]``) when reported;
- ``fig13b_violation_80_nodes.png``: the per-iteration violation of the time
  restriction, when a planner reports a series whose name contains
  ``violation``.
"""
from __future__ import annotations

from pathlib import Path

from comparisons.cases import mission_route_problem
from comparisons.suites import Case, Suite, cached_problem, register_suite
from comparisons.suites.route_missions import route_run

__all__ = ["RouteScaling", "SIZES"]

SIZES = (20, 30, 50, 80, 100, 150)
QUICK_SIZES = (20, 50, 80)
FIG13_NODES = 80


@register_suite
class RouteScaling(Suite):
    name = "route-scaling"
    kind = "route"
    description = ("Mission networks of 20 to 150 waypoints (30 tasks, 10 800 s): CPU time and mission cost "
                   "against the network size, cost per iteration (the paper's Fig. 12-13).")
    default_planners = ("aco:variant=paper", "aco", "greedy")
    quick_planners = ("aco:variant=paper", "greedy")
    runs = 3
    budget_s = 20.0
    quick_runs = 1
    quick_budget_s = 1.0
    topologies = 3
    quick_topologies = 1
    quality = "score"
    higher_is_better = True
    metrics = ("score", "mission_cost", "budget_used", "iterations")
    size_axis = "nodes"

    def cases(self) -> list[Case]:
        sizes = QUICK_SIZES if self.options.quick else SIZES
        seeds = range(self.quick_topologies if self.options.quick else self.topologies)
        out = [Case(f"mission-{n}-{s}", {"seed": s, "n_waypoints": n}, float(n)) for n in sizes for s in seeds]
        return [Case(c.name, c.params, c.size, i) for i, c in enumerate(out)]

    def problem(self, case: Case):
        p = case.params
        return cached_problem((self.name, case.name),
                              lambda: mission_route_problem(p["seed"], n_waypoints=p["n_waypoints"]))

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        return route_run(self, self.problem(case), planner, seed=seed, budget_s=budget_s)

    def figures(self, report, out_dir) -> list:
        return scaling_figures(report, Path(out_dir))


def _cost_series(row) -> list | None:
    s = (row.get("extra") or {}).get("series") or {}
    return s.get("mission_cost")


def _series(row, name: str):
    return ((row.get("extra") or {}).get("series") or {}).get(name)


def scaling_figures(report, out: Path) -> list:
    """The paper's Fig. 12-13 from a route-scaling report."""
    from comparisons import plots

    figs = []
    sizes = sorted({r.get("case_size") for r in report.rows if r.get("case_size") is not None})
    fig12a = _cost_per_iteration(report, sizes, out)
    if fig12a is not None:
        figs.append(fig12a)
    # Fig. 12(b): CPU time vs nodes
    pts = {p: [(r.get("case_size"), r.get("cpu_s")) for r in report.for_planner(p)] for p in report.planners}
    figs.append(plots.scaling_figure(pts, out / "fig12b_cpu_vs_nodes.png", xlabel="waypoints (nodes)",
                                     ylabel="CPU time (s)", title="Fig. 12(b): CPU time vs network size"))
    # Fig. 13: the 80-node networks (or the closest size)
    if sizes:
        n13 = min(sizes, key=lambda n: abs(n - FIG13_NODES))
        rows = [r for r in report.rows if r.get("case_size") == n13]
        figs += [f for f in (_cost_at_size(report, rows, n13, out), _violation_at_size(report, rows, n13, out))
                 if f is not None]
    return figs


def _cost_per_iteration(report, sizes: list, out: Path):
    """Fig. 12(a): cost per iteration, one curve per size, one panel per planner (None: no series)."""
    import matplotlib.pyplot as plt

    from comparisons import plots

    with_cost = [p for p in report.planners if any(_cost_series(r) for r in report.for_planner(p))]
    panels = with_cost or [p for p in report.planners if report.series(p, "history")]
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.2), squeeze=False)
    for ax, p in zip(axes[0], panels):
        name = "mission_cost" if p in with_cost else "history"
        for i, n in enumerate(sizes):
            series = [_series(r, name) for r in report.for_planner(p) if r.get("case_size") == n]
            series = [s for s in series if s]
            if series:
                plots.band(ax, series, f"{n:g} nodes", plots.colour(i))
        ax.set_xlabel("iteration")
        ax.set_ylabel("mission cost (eq. 17, best so far)" if name == "mission_cost" else "best score")
        ax.set_title(p, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 12(a): cost per iteration for different network sizes (median, IQR)")
    fig.tight_layout()
    return plots.save(fig, out / "fig12a_cost_per_iteration.png")


def _cost_at_size(report, rows: list, n13, out: Path):
    """Fig. 13(a): per-iteration cost and the ants' mean score on the ``n13``-node networks (None: no series)."""
    import matplotlib.pyplot as plt

    from comparisons import plots

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), squeeze=False)
    ax_cost, ax_mean = axes[0]
    drawn = False
    for i, p in enumerate(report.planners):
        prow = [r for r in rows if r["planner"] == p]
        cost = [_cost_series(r) for r in prow if _cost_series(r)]
        mean = [s for s in (_series(r, "iteration_mean") for r in prow) if s]
        if cost:
            plots.iteration_errorbars(ax_cost, cost, p, plots.colour(i))
            drawn = True
        if mean:
            plots.iteration_errorbars(ax_mean, mean, p, plots.colour(i))
            drawn = True
    ax_cost.set_ylabel("mission cost of the best route (eq. 17)")
    ax_mean.set_ylabel("ants' mean score per iteration")
    for ax in (ax_cost, ax_mean):
        ax.set_xlabel("iteration")
        ax.grid(True, alpha=0.3)
        if ax.lines or ax.containers:
            ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 13(a): per-iteration cost over the runs on the {n13:g}-node networks")
    fig.tight_layout()
    if not drawn:
        plt.close(fig)
        return None
    return plots.save(fig, out / "fig13a_cost_80_nodes.png")


def _violation_at_size(report, rows: list, n13, out: Path):
    """Fig. 13(b): the time restriction's violation per iteration on the ``n13``-node networks (None: none)."""
    import matplotlib.pyplot as plt

    from comparisons import plots

    viol = {}
    for p in report.planners:
        for r in (r for r in rows if r["planner"] == p):
            for k, s in (((r.get("extra") or {}).get("series")) or {}).items():
                if "violation" in k and s:
                    viol.setdefault(f"{p}: {k}", []).append(s)
    if not viol:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, (label, series) in enumerate(viol.items()):
        plots.iteration_errorbars(ax, series, label, plots.colour(i))
    ax.set_xlabel("iteration")
    ax.set_ylabel("violation of the time restriction")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 13(b): violation per iteration, {n13:g} nodes", fontsize=10)
    fig.tight_layout()
    return plots.save(fig, out / "fig13b_violation_80_nodes.png")
