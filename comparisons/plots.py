"""Figure helpers shared by the report and the suites (PNG, written atomically).

Generic pieces, each a small function of plain data (dicts of lists), so a
suite (including the mission suites) composes its figures from them:

- :func:`box_figure`: box plots per planner (or, ``by_case`` panels, per
  case with one box per planner side by side), one panel per metric (+ a
  reference line, e.g. ratio 1); every mark of a box named in the legend;
- :func:`metric_label`: a metric's column name in words with its unit;
- :func:`band`, :func:`convergence_figure`: median curve and interquartile
  band of many runs' per-iteration series (best-so-far histories, or their
  relative error on a log axis);
- :func:`scaling_figure`: a metric against a size axis (median + IQR per size);
- :func:`iteration_errorbars`: per-iteration mean and spread (Fig. 13 style);
- :func:`path_map_figure`: paths over the current map (magnitude colour map +
  arrows with their scale, obstacles with their uncertainty, the vector
  coast; drawn by :mod:`mission.maps`), like the paper's Fig. 7-10;
- :func:`kinematics_figure`: per-iteration box plots of the path
  population's kinematic variables against their limits (Fig. 11).

Units are whatever the data carry; axis labels say them. Every ``*_figure``
function writes one PNG and returns its path.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from comparisons.stats import finite  # noqa: E402
from mission.io import atomic_savefig  # noqa: E402

__all__ = ["save", "metric_label", "box_panel", "box_panel_by_case", "box_plot", "box_figure", "convergence_plot",
           "pad_series", "band", "relative_error_series", "convergence_figure", "scaling_figure", "iteration_errorbars", "draw_path", "path_map_figure",
           "kinematics_figure", "COLOURS", "ERROR_FLOOR"]

COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def colour(i: int) -> str:
    return COLOURS[i % len(COLOURS)]


def save(fig, path) -> Path:
    """Write ``fig`` as PNG (atomically) and close it."""
    try:
        return atomic_savefig(fig, path, dpi=110)
    finally:
        plt.close(fig)


def _short(label: str, width: int = 22) -> str:
    return label if len(label) <= width else label[: width - 1] + "…"


# =========================================================================== distributions


#: metric column -> words with the unit (``metric_label``)
METRIC_LABELS = {
    "ratio": "ratio to the reference (-)",
    "travel_time_s": "travel time (s)",
    "length_m": "path length (m)",
    "violation": "violation (m of path, eq. 15)",
    "cost": "path cost: time + penalty (s, eq. 15)",
    "cpu_s": "CPU time (s)",
    "wall_s": "wall-clock time (s)",
    "score": "collected score (weight)",
    "weight": "collected weight",
    "gap": "optimality gap (fraction of the bound)",
    "budget_used": "share of the time budget used (-)",
    "route_nodes": "waypoints on the route",
    "mission_cost": "mission cost (eq. 17, -)",
    "iterations": "iterations",
    "rel_error": "relative error to the optimum (-)",
    "n_tasks": "tasks done",
    "distance_km": "distance flown (km)",
    "mission_time_s": "mission time (s)",
    "remaining_time_s": "time left at the end (s)",
    "n_replans": "route re-plans",
    "arrived": "arrived (1 yes, 0 no)",
    "cpu_per_tomp_s": "CPU time per TOM-P call (s)",
    "t_online_s": "leg time re-planning on line (s)",
    "t_offline_s": "leg time planned once (s)",
    "gain": "time saved by re-planning (-)",
    "replans": "LOP-P re-plans",
    "replans_kept": "LOP-P re-plans kept",
    "collisions_online": "collisions, on-line re-planning",
    "collisions_offline": "collisions, planned once",
}
_UNITS = {"_s": "s", "_m": "m", "_km": "km", "_deg": "deg", "_mps": "m/s"}


def metric_label(name: str) -> str:
    """A metric column in words with its unit: a known name
    (:data:`METRIC_LABELS`), else the name with underscores as spaces and a
    unit suffix (``_s``, ``_m``, ``_km``...) turned into "(s)"."""
    if name in METRIC_LABELS:
        return METRIC_LABELS[name]
    for suf, unit in _UNITS.items():
        if name.endswith(suf):
            return f"{name[: -len(suf)].replace('_', ' ')} ({unit})"
    return name.replace("_", " ")


#: a box plot's marks, each drawn its own way so that the legend tells them apart: the box (the
#: interquartile range) grey-filled, the median a thick orange line, the whiskers dashed with plain caps
BOX_STYLE = {"boxprops": {"facecolor": "0.88", "edgecolor": "black"},
             "medianprops": {"color": "#e65100", "linewidth": 2.4},
             "whiskerprops": {"color": "black", "linestyle": (0, (4, 2)), "linewidth": 1.0},
             "capprops": {"color": "black", "linewidth": 1.0}}
BOX_NAMES = {"boxes": "interquartile range (box)", "medians": "median", "whiskers": "whiskers: 1.5 IQR",
             "caps": "whiskers: 1.5 IQR", "fliers": "outlier beyond the whiskers", "means": "mean"}


def _label_boxes(parts: dict, colour_=None) -> None:
    """Name a boxplot's marks for the legend (one entry each kind)."""
    for kind, artists in parts.items():
        for a in artists:
            a.set_label(BOX_NAMES.get(kind, kind))


def _maybe_log(ax, data, log) -> None:
    allv = np.concatenate([d for d in data if d.size]) if any(d.size for d in data) else np.array([])
    pos = allv[allv > 0]
    if log is None:
        log = pos.size == allv.size and pos.size > 0 and pos.max() / pos.min() > 100
    if log:
        ax.set_yscale("log")


def box_panel(ax, groups: dict, ylabel: str = "", hline: float | None = None, log: bool | None = None,
              hline_label: str = "reference") -> None:
    """Box plots of ``groups`` ({label: values}) on ``ax``; missing values dropped.

    ``hline`` draws a dashed reference line (e.g. 1 for a ratio) named
    ``hline_label``; ``log`` uses a log axis (None: when the positive data span
    more than 2 decades). The runs themselves are drawn as jittered dots.
    """
    labels = list(groups)
    data = [finite(groups[k]) for k in labels]
    shown = [d if d.size else np.array([np.nan]) for d in data]
    parts = ax.boxplot(shown, showfliers=True, widths=0.6, patch_artist=True,
                       flierprops={"marker": "+", "markeredgecolor": "0.4"}, **BOX_STYLE)
    _label_boxes(parts)
    ax.set_xticks(range(1, len(labels) + 1), [_short(lb) for lb in labels], rotation=20, ha="right")
    for i, d in enumerate(data):
        if d.size:  # the runs themselves, jittered
            x = i + 1 + (np.random.default_rng(i).random(d.size) - 0.5) * 0.25
            ax.plot(x, d, ".", color=colour(i), alpha=0.5, ms=4, label="one run (dot)")
    if hline is not None:
        ax.axhline(hline, color="tab:red", ls="--", lw=1, label=hline_label)
    _maybe_log(ax, data, log)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("planner")
    ax.grid(True, axis="y", alpha=0.3)


def box_panel_by_case(ax, by_case: dict, ylabel: str = "", hline: float | None = None, log: bool | None = None,
                      hline_label: str = "reference") -> None:
    """Box plots per case (x axis) with one box per planner side by side:
    ``by_case`` = {case: {planner: values}}; planners keep one colour (legend)."""
    cases = list(by_case)
    planners = list(dict.fromkeys(p for c in cases for p in by_case[c]))
    n = max(len(planners), 1)
    width = 0.8 / n
    data_all = []
    for j, p in enumerate(planners):
        data = [finite(by_case[c].get(p, [])) for c in cases]
        data_all += data
        shown = [d if d.size else np.array([np.nan]) for d in data]
        pos = np.arange(len(cases)) + 1 - 0.4 + width * (j + 0.5)
        parts = ax.boxplot(shown, positions=pos, widths=0.85 * width, patch_artist=True, showfliers=True,
                           manage_ticks=False, flierprops={"marker": "+", "markeredgecolor": colour(j)},
                           **{**BOX_STYLE, "boxprops": {"facecolor": colour(j), "alpha": 0.55}})
        _label_boxes(parts)
        for b in parts["boxes"]:
            b.set_label(f"{_short(p, 30)} (box: interquartile range)")
    if hline is not None:
        ax.axhline(hline, color="tab:red", ls="--", lw=1, label=hline_label)
    ax.set_xticks(range(1, len(cases) + 1), [_short(c) for c in cases], rotation=20, ha="right")
    ax.set_xlim(0.4, len(cases) + 0.6)
    _maybe_log(ax, data_all, log)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("case")
    ax.grid(True, axis="y", alpha=0.3)


def box_figure(panels: list[dict], path, title: str = "") -> Path:
    """Write :func:`box_plot` as PNG; returns the path."""
    return save(box_plot(panels, title), path)


def box_plot(panels: list[dict], title: str = ""):
    """One figure, one box-plot panel per entry of ``panels``:
    ``{"groups": {label: values}, "ylabel": str, "title": str, "hline": float | None,
    "hline_label": str}``, or ``{"by_case": {case: {planner: values}}, ...}``
    for boxes per case. One legend under the panels names every mark (box,
    median and whiskers each drawn their own way, :data:`BOX_STYLE`)."""
    from mission.maps import unique_legend

    n = max(1, len(panels))
    ncols = 1 if any("by_case" in p for p in panels) else min(n, 3)
    nrows = math.ceil(n / ncols)
    nlab = max((len(p.get("groups") or p.get("by_case") or {}) for p in panels), default=1)
    npl = max((len(next(iter(p["by_case"].values()), {})) for p in panels if p.get("by_case")), default=1)
    wide = max(4.0, 1.1 * nlab * (npl if ncols == 1 else 1) ** 0.5 + 2)
    fig, axes = plt.subplots(nrows, ncols, figsize=(min(wide * ncols, 16.0), 4.2 * nrows), squeeze=False,
                             layout="constrained")
    for ax, p in zip(axes.flat, panels):
        kw = dict(ylabel=p.get("ylabel", ""), hline=p.get("hline"), log=p.get("log"),
                  hline_label=p.get("hline_label", "reference"))
        if "by_case" in p:
            box_panel_by_case(ax, p["by_case"], **kw)
        else:
            box_panel(ax, p["groups"], **kw)
        ax.set_title(p.get("title", ""), fontsize=10)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    # one legend for every panel, under them: it never covers a box or a run
    unique_legend(fig, fontsize=8, loc="outside lower center", ncol=3)
    return fig


# =========================================================================== series


def pad_series(series: list, length: int | None = None) -> np.ndarray:
    """(runs, length) array of per-iteration series, each padded with its last
    value (a best-so-far curve stays flat once its run has stopped); NaN for
    an empty series. Non-finite entries become NaN."""
    rows = [np.asarray([np.nan if v is None else v for v in s], float) for s in series]
    L = length or max((len(r) for r in rows), default=0)
    out = np.full((len(rows), L), np.nan)
    for i, r in enumerate(rows):
        if r.size:
            r = np.where(np.isfinite(r), r, np.nan)
            out[i, : min(L, r.size)] = r[:L]
            if r.size < L:
                out[i, r.size:] = r[-1]
    return out


def band(ax, series: list, label: str, colour_: str, x=None, logy: bool = False) -> None:
    """Median curve and interquartile band of many runs' series on ``ax``."""
    A = pad_series(series)
    if A.size == 0 or A.shape[1] == 0:
        return
    with warnings.catch_warnings():  # all-NaN columns (runs that stopped early) are expected
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(A, axis=0)
        q1 = np.nanpercentile(A, 25, axis=0)
        q3 = np.nanpercentile(A, 75, axis=0)
    x = np.arange(A.shape[1]) if x is None else np.asarray(x)[: A.shape[1]]
    ax.plot(x, med, color=colour_, label=f"{_short(label, 30)}: median (n={len(series)})", lw=1.6)
    if len(series) > 1:
        ax.fill_between(x, q1, q3, color=colour_, alpha=0.2, lw=0, label="interquartile range over runs (band)")
    if logy:
        ax.set_yscale("log")


#: relative errors below this are drawn at it on a log axis (an exact match would be 0)
ERROR_FLOOR = 1e-6


def relative_error_series(series: list, reference: float) -> list:
    """|v / reference - 1| of each value of a best-so-far series, at least
    :data:`ERROR_FLOOR` (None stays None); [] without a usable reference."""
    if reference is None or not np.isfinite(reference) or reference == 0:
        return []
    return [None if v is None else max(abs(float(v) / reference - 1.0), ERROR_FLOOR) for v in series]


def convergence_figure(curves: dict, path, ylabel: str, title: str = "", xlabel: str = "iteration",
                       hline: float | None = None, logy: bool | None = None, hline_label: str = "reference",
                       floor: float | None = None) -> Path:
    """Write :func:`convergence_plot` as PNG; returns the path."""
    return save(convergence_plot(curves, ylabel, title, xlabel, hline, logy, hline_label, floor), path)


def convergence_plot(curves: dict, ylabel: str, title: str = "", xlabel: str = "iteration",
                     hline: float | None = None, logy: bool | None = None, hline_label: str = "reference",
                     floor: float | None = None):
    """Convergence curves (a Figure): ``curves`` = {label: [series of one
    run, ...]}; ``floor``: a value drawn as a dotted line ("at or below"
    this), e.g. the relative-error floor on a log axis."""
    from mission.maps import unique_legend

    fig, ax = plt.subplots(figsize=(7, 4.4), layout="constrained")
    allv = finite(v for c in curves.values() for s in c for v in s)
    if logy is None:
        pos = allv[allv > 0]
        logy = pos.size == allv.size and pos.size > 0 and pos.max() / pos.min() > 100
    for i, (label, series) in enumerate(curves.items()):
        band(ax, series, label, colour(i), logy=logy)
    if hline is not None:
        ax.axhline(hline, color="tab:red", ls="--", lw=1, label=hline_label)
    if floor is not None:
        ax.axhline(floor, color="0.4", ls=":", lw=1, label=f"{floor:g}: at or below (exact)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3, which="both" if logy else "major")
    if curves:
        unique_legend(ax, fontsize=8)
    return fig


def scaling_figure(points: dict, path, xlabel: str, ylabel: str, title: str = "", logy: bool = False) -> Path:
    """A metric against a size axis: ``points`` = {label: [(size, value), ...]};
    the median per size with its interquartile range as error bars."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for i, (label, pts) in enumerate(points.items()):
        by = {}
        for x, y in pts:
            if y is not None and np.isfinite(y):
                by.setdefault(float(x), []).append(float(y))
        if not by:
            continue
        xs = np.array(sorted(by))
        med = np.array([np.median(by[x]) for x in xs])
        lo = np.array([np.percentile(by[x], 25) for x in xs])
        hi = np.array([np.percentile(by[x], 75) for x in xs])
        ax.errorbar(xs, med, yerr=[np.maximum(med - lo, 0.0), np.maximum(hi - med, 0.0)], marker="o", capsize=3, color=colour(i),
                    label=_short(label, 30))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logy:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    if points:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def iteration_errorbars(ax, series: list, label: str, colour_: str, every: int | None = None) -> None:
    """Per-iteration mean (cross) and min-max / IQR spread of many runs' series
    (the paper's Fig. 13 error-bar style)."""
    A = pad_series(series)
    if A.size == 0 or A.shape[1] == 0:
        return
    L = A.shape[1]
    step = every or max(1, L // 25)
    idx = np.arange(0, L, step)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(A[:, idx], axis=0)
        lo = np.nanmin(A[:, idx], axis=0)
        hi = np.nanmax(A[:, idx], axis=0)
    ax.errorbar(idx, mean, yerr=[np.maximum(mean - lo, 0.0), np.maximum(hi - mean, 0.0)], fmt="x", color=colour_, ecolor=colour_, capsize=2,
                alpha=0.9, label=f"{_short(label, 30)}: mean, min-max (n={len(series)})")


# =========================================================================== maps


def draw_path(ax, samples, label: str = "", colour_: str = "tab:red", lw: float = 1.8, ls: str = "-",
              alpha: float = 1.0) -> None:
    """A path's (x, y) samples (m) as a line."""
    S = np.asarray(samples, float)
    if S.ndim != 2 or len(S) < 2:
        return
    ax.plot(S[:, 0], S[:, 1], ls, color=colour_, lw=lw, label=label or None, alpha=alpha, zorder=5)


def path_map_figure(problem, paths: list[dict], path, title: str = "", t: float | None = None) -> Path:
    """Paths over the current map of a PathProblem (like the paper's Fig. 7-10).

    ``paths``: ``[{"label": str, "samples": (m, 3) m, "lw": float, "ls": str}, ...]``
    (colours cycle). The map shows the current speed (m/s) and arrows with
    their scale at the start's depth and time, the obstacles with their
    uncertainty, the coast, and start / goal.
    """
    from mission.maps import (
        current_colourbar,
        draw_current,
        draw_land,
        draw_obstacles,
        map_figsize,
        set_map_axes,
        set_map_title,
        unique_legend,
    )

    b = problem.bounds
    t0 = problem.start_time_s if t is None else t
    fig, ax = plt.subplots(figsize=map_figsize(b[0], b[1], width_in=7.6), layout="constrained")
    layer = draw_current(ax, problem.current, b[0], b[1], t0, float(problem.start[2]), terrain=problem.terrain)
    current_colourbar(fig, ax, layer)
    draw_land(ax, problem.terrain)
    obs = problem.obstacles
    if obs is not None and len(obs):
        st = obs.at(t0)
        draw_obstacles(ax, st.centres, st.radius, st.sigma, obs.moving, problem.k_sigma, when=f" at t = {t0:.0f} s")
    for i, p in enumerate(paths):
        draw_path(ax, p["samples"], p.get("label", ""), p.get("colour", colour(i + 1)), p.get("lw", 1.8),
                  p.get("ls", "-"))
    ax.plot(*problem.start[:2], "o", color="w", mec="k", ms=8, zorder=6, label="start")
    ax.plot(*problem.goal[:2], "*", color="w", mec="k", ms=13, zorder=6, label="goal")
    set_map_axes(ax, b[0], b[1])
    set_map_title(ax, title)
    unique_legend(fig, loc="outside lower center", ncol=2, fontsize=7)
    return save(fig, path)


# =========================================================================== kinematics (Fig. 11)

#: (quantile positions) of the per-iteration statistics planners report, see
#: planners.path.kinematics_stats.STAT_QUANTILES: 0, 5, 25, 50, 75, 95, 100 and the mean
_Q = {"min": 0, "p5": 1, "q1": 2, "med": 3, "q3": 4, "p95": 5, "max": 6, "mean": 7}


def kinematics_figure(stats: dict, limits: dict, path, title: str = "", max_boxes: int = 25,
                      labels: dict | None = None, iterations=None) -> Path:
    """Per-iteration box plots of the path population's kinematic variables.

    ``stats``: {variable: [[q0, q5, q25, q50, q75, q95, q100, mean] per iteration]}
    (boxes: quartiles; whiskers: 5-95 %; cross: mean). ``limits``: {variable:
    (low, high)} drawn as red dashed lines (None: no line). ``labels``: axis
    labels with units. ``iterations``: the iteration number of each row
    (default 0, 1, ...). At most ``max_boxes`` iterations are shown (evenly).
    """
    names = [k for k in stats if stats[k]]
    n = max(1, len(names))
    ncols = 2 if n > 1 else 1
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.2 * ncols, 3.2 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        rows = np.asarray([[np.nan if v is None else v for v in r] for r in stats[name]], float)
        idx = np.unique(np.linspace(0, len(rows) - 1, min(max_boxes, len(rows))).round().astype(int))
        its = np.asarray(iterations if iterations is not None and len(iterations) == len(rows)
                         else np.arange(len(rows)), float)
        pos = its[idx]
        bxp = [{"med": r[_Q["med"]], "q1": r[_Q["q1"]], "q3": r[_Q["q3"]], "whislo": r[_Q["p5"]],
                "whishi": r[_Q["p95"]], "mean": r[_Q["mean"]], "fliers": [], "label": f"{i:g}"}
               for i, r in zip(pos, rows[idx])]
        width = 0.6 * float(np.min(np.diff(pos))) if len(pos) > 1 else 0.6
        parts = ax.bxp(bxp, positions=pos, widths=width,
                       showmeans=True, meanprops={"marker": "x", "markeredgecolor": "tab:red"},
                       boxprops={"color": "tab:blue"}, medianprops={"color": "#e65100", "linewidth": 2.0},
                       whiskerprops={"color": "tab:blue", "linestyle": (0, (4, 2))}, manage_ticks=False)
        _label_boxes(parts)
        for kind, text in (("boxes", "population quartiles (box)"), ("whiskers", "whiskers: 5-95 %"),
                           ("caps", "whiskers: 5-95 %"), ("means", "mean (cross)")):
            for a in parts.get(kind, []):
                a.set_label(text)
        lo, hi = (limits.get(name) or (None, None))
        for v in (lo, hi):
            if v is not None:
                ax.axhline(v, color="tab:red", ls="--", lw=1.2, label="limit")
        ax.set_xlabel("iteration")
        ax.set_ylabel((labels or {}).get(name, name))
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    from mission.maps import unique_legend

    unique_legend(fig, loc="lower center", ncol=5, fontsize=8)  # one legend under the panels, on no box
    return save(fig, path)
