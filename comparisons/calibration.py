"""Calibration of a stated probability: predicted P_home bins against the observed frequency.

Every route plan of a mission states P_home, the probability of reaching the destination with it.
Over a mission suite, the plans are binned by P_home; in each bin the mean predicted probability is
set against the share of those plans whose mission did arrive (with a 95 % Wilson interval). A
calibrated estimate has the two equal; a bin whose observed frequency is higher was pessimistic,
lower optimistic. The bins are finer towards 1, where the chance constraint keeps most plans.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["BIN_EDGES", "calibration_table", "calibration_figure", "wilson_interval"]

#: P_home bin edges (the last bin holds exactly 1 too)
BIN_EDGES = (0.0, 0.5, 0.8, 0.9, 0.95, 0.99, 0.999, 0.9999, 1.0)


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a frequency k / n (95 % by default); it
    always holds k / n itself (rounding once put 1 - 1e-16 as the top of 100
    of 100, and the figure's error bar below zero)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(min(c - h, p), 0.0), min(max(c + h, p), 1.0)


def calibration_table(predicted, observed, edges=BIN_EDGES, min_count: int = 30, tolerance: float = 0.02) -> list:
    """Bins of the predicted probabilities (``edges``) with, in each: ``n``,
    ``mean_predicted``, ``observed`` (the frequency of True), its Wilson
    interval ``low``/``high``, and ``within``: the observed frequency is
    within ``tolerance`` of the mean prediction (None when the bin holds
    fewer than ``min_count`` plans: too few to judge)."""
    p = np.asarray(predicted, float)
    o = np.asarray(observed, bool)
    keep = np.isfinite(p)
    p, o = p[keep], o[keep]
    rows = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == len(edges) - 2
        m = (p >= lo) & ((p <= hi) if last else (p < hi))
        n = int(m.sum())
        if n == 0:
            continue
        k = int(o[m].sum())
        mean_p = float(p[m].mean())
        low, high = wilson_interval(k, n)
        rows.append({"lo": float(lo), "hi": float(hi), "n": n, "mean_predicted": mean_p, "observed": k / n,
                     "low": low, "high": high,
                     "within": (abs(k / n - mean_p) <= tolerance) if n >= min_count else None})
    return rows


def calibration_figure(table: list, path, title: str = "", tolerance: float = 0.02) -> Path:
    """A reliability diagram of :func:`calibration_table`: observed
    frequency (with its interval) against the mean predicted P_home per bin,
    on a ``-log10(1 - p)`` axis that spreads the bins near 1, with the plans
    per bin written under each interval; the frequency axis starts a little
    below the lowest interval, so a 2-point band near 1 can be read; the
    legend under the axes.
    Written as PNG (atomically)."""
    from comparisons.plots import plt, save

    def axis(v):
        return -np.log10(np.maximum(1.0 - np.asarray(v, float), 1e-5))

    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    points = f"{100 * tolerance:.0f} points"
    grid = np.linspace(0.0, 1.0 - 1e-5, 400)
    ax.plot(axis(grid), grid, color="0.4", lw=1, label="calibrated (observed = predicted)")
    ax.fill_between(axis(grid), grid - tolerance, np.minimum(grid + tolerance, 1.0), color="0.85",
                    label=f"within {points}")
    for r in table:
        x = axis(r["mean_predicted"])
        colour, kind = {True: ("tab:blue", f"within {points}"), False: ("tab:red", f"outside {points}"),
                        None: ("0.5", "too few plans to judge")}[r["within"]]
        ax.errorbar([x], [r["observed"]], yerr=[[r["observed"] - r["low"]], [r["high"] - r["observed"]]], fmt="o",
                    color=colour, capsize=3, label=f"a bin, {kind} (95 % interval)")
        ax.annotate(f"{r['n']} plans", (x, r["low"]), textcoords="offset points", xytext=(0, -5), rotation=90,
                    ha="center", va="top", fontsize=8)  # under the interval: neighbouring bins' labels never meet
    ticks = [0.0, 0.9, 0.99, 0.999, 0.9999, 0.99999]
    ax.set_xticks(axis(ticks), [f"{t:g}" for t in ticks])
    ax.set_xlim(-0.2, axis(0.99999) + 0.2)
    ax.set_xlabel("predicted P_home, mean of the bin (scale: -log10(1 - P))")
    ax.set_ylabel("observed arrival frequency")
    lowest = min([r["low"] for r in table] + [r["mean_predicted"] for r in table], default=0.0)
    room = max(0.05, 0.2 * (1.01 - lowest))  # below the lowest interval: its label
    ax.set_ylim(max(math.floor((lowest - room) * 20.0) / 20.0, 0.0), 1.01)
    ax.set_title(title or "calibration of P_home", fontsize=10)
    named = dict(zip(*ax.get_legend_handles_labels()[::-1]))  # one entry per kind of bin (the last mark of each)
    ax.legend(named.values(), named.keys(), loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
              frameon=False)
    fig.subplots_adjust(bottom=0.27)
    return save(fig, path)
