"""The best time to leave (issue 28): a departure window [t0, t1] of mission
seconds searched for the start time that minimises the objective.

- a leg (``synchron path``, ``[leg] depart``): :func:`best_leg_departure`
  plans the leg at every departure time of the search (a grid over the
  window, ``depart_step_s`` apart, 0: a 20th of the window, ends included),
  each plan warm-started from the one before (the path of a neighbouring
  departure is a good start), and keeps the best (valid first, then the lower
  objective; the earliest on a tie);
- a mission (``synchron run``, ``[mission] depart``): :func:`best_mission_departure`
  has TOM-P plan the first route from the start at every departure time, its
  edges estimated from that time on, in the current the planners know before
  the mission (the scenario's forecast, else its current model: a tide table),
  and keeps the route with the most weight, then the least expected time or
  energy (the budget's unit).

Both return the curve (the objective against the departure time) for the
record and the figure (:func:`departure_figure`).
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from planners.path.verdict import DEFAULT_PENALTY_S_PER_M
from planners.problems import path_rank

__all__ = ["departure_times", "best_leg_departure", "best_mission_departure", "departure_figure",
           "write_departure_figure", "DEFAULT_STEPS"]

#: the search's default: the window in this many steps
DEFAULT_STEPS = 20


def departure_times(window, step_s: float = 0.0) -> np.ndarray:
    """The departure times (s) searched over ``window`` = [t0, t1]: every
    ``step_s`` from t0 (0: a 20th of the window) and t1 itself."""
    t0, t1 = (float(v) for v in window)
    if t1 <= t0:
        return np.array([t0])
    step = float(step_s) if step_s > 0 else (t1 - t0) / DEFAULT_STEPS
    n = int(math.floor((t1 - t0) / step + 1e-9))
    times = t0 + step * np.arange(n + 1)
    return times if times[-1] >= t1 - 1e-9 else np.r_[times, t1]


def best_leg_departure(planner, problem, budget, seed: int, window, step_s: float = 0.0):
    """(the best plan, its problem, the curve): ``problem`` planned from every
    departure time of :func:`departure_times`, warm-started from the plan
    before. The curve: ``window_s``, ``step_s``, ``times_s`` and per departure
    ``objective_s`` (the cost without the violation's penalty), ``valid``,
    ``travel_time_s``, ``energy_wh``; ``depart_s`` the chosen time."""
    times = departure_times(window, step_s)
    rows, warm = [], None
    for t in times:
        p = replace(problem, start_time_s=float(t))
        res = planner.plan(p, budget, seed=seed, warm_start=warm)
        rows.append((float(t), p, res))
        if res.samples is not None:
            warm = res
    k = min(range(len(rows)), key=lambda i: path_rank(rows[i][2].valid, rows[i][2].cost))
    curve = {"window_s": [float(window[0]), float(window[1])], "step_s": float(times[1] - times[0]) if len(times) > 1
             else 0.0, "times_s": [r[0] for r in rows],
             "objective_s": [float(r[2].cost - DEFAULT_PENALTY_S_PER_M * r[2].violation) for r in rows],
             "valid": [bool(r[2].valid) for r in rows], "travel_time_s": [float(r[2].travel_time_s) for r in rows],
             "energy_wh": [r[2].energy_wh for r in rows], "depart_s": rows[k][0], "what": "leg"}
    return rows[k][2], rows[k][1], curve


def best_mission_departure(plan_at, window, step_s: float = 0.0, unit: str = "s"):
    """(the chosen departure time s, the curve): ``plan_at(t)`` is TOM-P's
    first route planned for a departure at t (a :class:`mission.tomp.RoutePlan`);
    the best is the valid route of most weight, then of least expected amount
    (T_M s, or E_M Wh on a battery: ``unit``), the earliest on a tie."""
    times = departure_times(window, step_s)
    rows = []
    for t in times:
        plan = plan_at(float(t))
        spent = plan.t_m_s if unit == "s" else float(sum(plan.e_eps_wh or [math.inf]))
        rows.append((float(t), bool(plan.valid), float(plan.weight) if plan.valid else 0.0, spent if plan.valid
                     else math.inf))
    k = min(range(len(rows)), key=lambda i: (not rows[i][1], -rows[i][2], rows[i][3]))
    curve = {"window_s": [float(window[0]), float(window[1])], "step_s": float(times[1] - times[0]) if len(times) > 1
             else 0.0, "times_s": [r[0] for r in rows], "valid": [r[1] for r in rows],
             "weight": [r[2] for r in rows], "expected": [r[3] if math.isfinite(r[3]) else None for r in rows],
             "unit": unit, "depart_s": rows[k][0], "what": "mission"}
    return rows[k][0], curve


def departure_figure(curve: dict, title: str = ""):
    """The objective against the departure time (a matplotlib Figure): a leg's
    objective (s), or a mission's planned weight and expected time / energy,
    the chosen departure marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(curve["times_s"], float)
    fig, ax = plt.subplots(figsize=(8.0, 4.2), layout="constrained")
    best = curve["depart_s"]
    if curve.get("what") == "leg":
        y = np.asarray(curve["objective_s"], float)
        ok = np.asarray(curve["valid"], bool)
        ax.plot(t, y, "-", color="#37474f", lw=1.2, label="the leg's objective (planned at each departure)")
        ax.plot(t[ok], y[ok], "o", color="#1565c0", ms=4, label="valid plan")
        if (~ok).any():
            ax.plot(t[~ok], y[~ok], "x", color="#c62828", ms=6, label="no valid plan")
        ax.set_ylabel("objective (s)")
    else:
        w = np.asarray(curve["weight"], float)
        ax.plot(t, w, "-o", color="#1565c0", ms=4, label="planned weight of the first route")
        ax.set_ylabel("weight")
        e = np.array([np.nan if v is None else v for v in curve["expected"]], float)
        ax2 = ax.twinx()
        unit = curve.get("unit", "s")
        ax2.plot(t, e, "--s", color="#e65100", ms=3, label=f"its expected {'time' if unit == 's' else 'energy'}")
        ax2.set_ylabel(f"expected {'time (s)' if unit == 's' else 'energy (Wh)'}")
        ax2.legend(loc="lower right", fontsize=8)
    ax.axvline(best, color="#2e7d32", lw=1.5, ls=":", label=f"chosen departure t = {best:.0f} s")
    ax.set_xlabel("departure time (s of mission time)")
    ax.set_title(title or f"departure window {curve['window_s'][0]:.0f}-{curve['window_s'][1]:.0f} s, "
                          f"step {curve['step_s']:.0f} s")
    ax.legend(loc="best", fontsize=8)
    return fig


def write_departure_figure(curve: dict, path) -> Path:
    """Write :func:`departure_figure` of ``curve`` to ``path`` (atomically); returns the path."""
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig

    fig = departure_figure(curve)
    try:
        return atomic_savefig(fig, Path(path))
    finally:
        plt.close(fig)
