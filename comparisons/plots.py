"""Figure helpers shared by the report and the suites (PNG, written atomically).

Generic pieces, each a small function of plain data (dicts of lists), so a
suite (including the mission suites) composes its figures from them:

- :func:`box_figure`: box plots per planner, one panel per metric (+ a
  reference line, e.g. ratio 1);
- :func:`band`, :func:`convergence_figure`: median curve and interquartile
  band of many runs' per-iteration series (best-so-far histories);
- :func:`scaling_figure`: a metric against a size axis (median + IQR per size);
- :func:`iteration_errorbars`: per-iteration mean and spread (Fig. 13 style);
- :func:`draw_current`, :func:`draw_obstacles`, :func:`draw_coast`,
  :func:`path_map_figure`: paths over the current map (magnitude colour map +
  arrows, obstacles with their uncertainty, coast), like the paper's Fig. 7-10;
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

__all__ = ["save", "box_panel", "box_figure", "pad_series", "band", "convergence_figure", "scaling_figure",
           "iteration_errorbars", "draw_current", "draw_obstacles", "draw_coast", "draw_path",
           "path_map_figure", "kinematics_figure", "COLOURS"]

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


def box_panel(ax, groups: dict, ylabel: str = "", hline: float | None = None, log: bool | None = None) -> None:
    """Box plots of ``groups`` ({label: values}) on ``ax``; missing values dropped.

    ``hline`` draws a dashed reference line (e.g. 1 for a ratio); ``log``
    uses a log axis (None: when the positive data span more than 2 decades).
    """
    labels = list(groups)
    data = [finite(groups[k]) for k in labels]
    shown = [d if d.size else np.array([np.nan]) for d in data]
    ax.boxplot(shown, showfliers=True, widths=0.6, medianprops={"color": "k"})
    ax.set_xticks(range(1, len(labels) + 1), [_short(lb) for lb in labels], rotation=20, ha="right")
    for i, d in enumerate(data):
        if d.size:  # the runs themselves, jittered
            x = i + 1 + (np.random.default_rng(i).random(d.size) - 0.5) * 0.25
            ax.plot(x, d, ".", color=colour(i), alpha=0.5, ms=4)
    if hline is not None:
        ax.axhline(hline, color="tab:red", ls="--", lw=1)
    allv = np.concatenate([d for d in data if d.size]) if any(d.size for d in data) else np.array([])
    pos = allv[allv > 0]
    if log is None:
        log = pos.size == allv.size and pos.size > 0 and pos.max() / pos.min() > 100
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)


def box_figure(panels: list[dict], path, title: str = "") -> Path:
    """One figure, one box-plot panel per entry of ``panels``:
    ``{"groups": {label: values}, "ylabel": str, "title": str, "hline": float | None}``."""
    n = max(1, len(panels))
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    nlab = max((len(p["groups"]) for p in panels), default=1)
    fig, axes = plt.subplots(nrows, ncols, figsize=(max(4.0, 1.1 * nlab + 2) * ncols, 3.6 * nrows), squeeze=False)
    for ax, p in zip(axes.flat, panels):
        box_panel(ax, p["groups"], p.get("ylabel", ""), p.get("hline"), p.get("log"))
        ax.set_title(p.get("title", ""), fontsize=10)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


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
    ax.plot(x, med, color=colour_, label=f"{_short(label, 30)} (n={len(series)})", lw=1.6)
    if len(series) > 1:
        ax.fill_between(x, q1, q3, color=colour_, alpha=0.2, lw=0)
    if logy:
        ax.set_yscale("log")


def convergence_figure(curves: dict, path, ylabel: str, title: str = "", xlabel: str = "iteration",
                       hline: float | None = None, logy: bool | None = None) -> Path:
    """Convergence curves: ``curves`` = {label: [series of one run, ...]}."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    allv = finite(v for c in curves.values() for s in c for v in s)
    if logy is None:
        pos = allv[allv > 0]
        logy = pos.size == allv.size and pos.size > 0 and pos.max() / pos.min() > 100
    for i, (label, series) in enumerate(curves.items()):
        band(ax, series, label, colour(i), logy=logy)
    if hline is not None:
        ax.axhline(hline, color="tab:red", ls="--", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    if curves:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)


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
        ax.errorbar(xs, med, yerr=[med - lo, hi - med], marker="o", capsize=3, color=colour(i),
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
    ax.errorbar(idx, mean, yerr=[mean - lo, hi - mean], fmt="x", color=colour_, ecolor=colour_, capsize=2,
                alpha=0.9, label=f"{_short(label, 30)}: mean, min-max (n={len(series)})")


# =========================================================================== maps


def draw_current(ax, field, bounds, t: float = 0.0, depth: float = 10.0, n_grid: int = 120,
                 n_arrows: int = 22, cmap: str = "viridis"):
    """Current magnitude (m/s) as a colour map plus arrows over ``bounds``
    ((x0, x1), (y0, y1), ...) at depth ``depth`` m and time ``t`` s."""
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    xs = np.linspace(x0, x1, n_grid)
    ys = np.linspace(y0, y1, n_grid)
    X, Y = np.meshgrid(xs, ys)
    P = np.stack([X, Y, np.full_like(X, depth)], axis=-1)
    V = np.asarray(field.velocity(P, t))
    mag = np.hypot(V[..., 0], V[..., 1])
    im = ax.imshow(mag, origin="lower", extent=(x0, x1, y0, y1), cmap=cmap, aspect="equal", alpha=0.9)
    xa = np.linspace(x0, x1, n_arrows + 2)[1:-1]
    ya = np.linspace(y0, y1, n_arrows + 2)[1:-1]
    XA, YA = np.meshgrid(xa, ya)
    PA = np.stack([XA, YA, np.full_like(XA, depth)], axis=-1)
    VA = np.asarray(field.velocity(PA, t))
    ax.quiver(XA, YA, VA[..., 0], VA[..., 1], color="w", alpha=0.7, width=0.0025)
    return im


def draw_obstacles(ax, obstacles, k_sigma: float = 3.0, t: float = 0.0) -> None:
    """Obstacles at time ``t`` s: the nominal disc (black) and the radius
    inflated by ``k_sigma`` standard deviations (dashed)."""
    if obstacles is None or len(obstacles) == 0:
        return
    st = obstacles.at(t)
    C, R, S = np.asarray(st.centres), np.asarray(st.radius), np.asarray(st.sigma)
    for c, r, s in zip(C, R, S):
        ax.add_patch(plt.Circle((c[0], c[1]), r, color="k", alpha=0.85, zorder=4))
        ax.add_patch(plt.Circle((c[0], c[1]), r + k_sigma * s, fill=False, ls="--", color="k", lw=0.8, zorder=4))


def draw_coast(ax, terrain) -> None:
    """Land (and uncertain cells) of a Terrain as a grey overlay with the coastline."""
    if terrain is None or not getattr(terrain, "has_land", False):
        return
    M = np.asarray(terrain.map_values, float)
    xg, yg = terrain.x_grid, terrain.y_grid
    land = np.ma.masked_where(M >= terrain.blocked_below, 1.0 - M)
    ax.pcolormesh(xg, yg, land, cmap="Greys", vmin=0, vmax=1.2, shading="nearest", zorder=3)
    ax.contour(xg, yg, M, levels=[terrain.blocked_below], colors="k", linewidths=0.8, zorder=3)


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
    (colours cycle). The map shows the current magnitude (m/s) and arrows at
    the start's depth and time, the obstacles with their uncertainty, the
    coast, and start / goal.
    """
    fig, ax = plt.subplots(figsize=(7.2, 6.2))
    b = problem.bounds
    t0 = problem.start_time_s if t is None else t
    im = draw_current(ax, problem.current, b, t=t0, depth=float(problem.start[2]))
    fig.colorbar(im, ax=ax, label="current speed (m/s)", shrink=0.8)
    draw_coast(ax, problem.terrain)
    draw_obstacles(ax, problem.obstacles, problem.k_sigma, t0)
    for i, p in enumerate(paths):
        draw_path(ax, p["samples"], p.get("label", ""), p.get("colour", colour(i + 1)), p.get("lw", 1.8),
                  p.get("ls", "-"))
    ax.plot(*problem.start[:2], "o", color="w", mec="k", ms=8, zorder=6, label="start")
    ax.plot(*problem.goal[:2], "*", color="w", mec="k", ms=13, zorder=6, label="goal")
    ax.set_xlim(*b[0])
    ax.set_ylim(*b[1])
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="best", framealpha=0.85)
    fig.tight_layout()
    return save(fig, path)


# =========================================================================== kinematics (Fig. 11)

#: (quantile positions) of the per-iteration statistics planners report, see
#: planners.path.common.STAT_QUANTILES: 0, 5, 25, 50, 75, 95, 100 and the mean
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
        ax.bxp(bxp, positions=pos, widths=width,
               showmeans=True, meanprops={"marker": "x", "markeredgecolor": "tab:red"},
               boxprops={"color": "tab:blue"}, medianprops={"color": "tab:blue"}, manage_ticks=False)
        lo, hi = (limits.get(name) or (None, None))
        for v in (lo, hi):
            if v is not None:
                ax.axhline(v, color="tab:red", ls="--", lw=1.2)
        ax.set_xlabel("iteration")
        ax.set_ylabel((labels or {}).get(name, name))
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)
