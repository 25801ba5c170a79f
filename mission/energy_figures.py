"""Energy against time for a leg across speeds (issue 28): the Pareto figure.

:func:`leg_pareto` takes a planned leg's geometry and flies it (by the shared
verdict) at constant through-water speeds across the vehicle's range, and at
the best speed profiles for objectives from the time alone to the energy
alone (:func:`planners.path.evaluation.best_speeds` for each weighting):
each gives a (time, energy) point. :func:`pareto_figure` draws them, with the
plan itself; ``synchron path --out`` writes it as ``pareto.png`` where the
speed is a decision or the objective weighs energy.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.energy import Objective
from planners.path.evaluation import best_speeds, evaluate_paths

__all__ = ["leg_pareto", "pareto_figure", "WEIGHTS"]

#: (time, energy) weights of the profile points, from the time alone to the energy alone
WEIGHTS = ((1.0, 0.0), (4.0, 1.0), (1.0, 1.0), (1.0, 4.0), (0.0, 1.0))


def leg_pareto(problem, result, n_speeds: int = 24) -> dict:
    """Time (s) and energy (Wh) of the leg's path flown at ``n_speeds``
    constant speeds over the speed range (the cruise speed's 40-100 % where it
    is fixed), valid or not, and at the best profile for each of
    :data:`WEIGHTS`; the plan's own point. Needs the vehicle's energy model."""
    veh = problem.vehicle
    S = np.asarray(result.samples, float)
    lo, hi = veh.speed_bounds if veh.decides_speed else (0.4 * veh.speed, veh.speed)
    v = np.linspace(lo, hi, n_speeds)
    free = replace(problem, vehicle=replace(veh, speed_range=(min(lo, veh.speed), max(hi, veh.speed))))
    ev = evaluate_paths(free, np.broadcast_to(S, (n_speeds,) + S.shape),
                        speeds=np.repeat(v[:, None], len(S) - 1, axis=1))
    profiles = []
    for a, b in WEIGHTS:
        p = replace(free, objective=Objective(time=a, energy=b))
        V = best_speeds(p, S)
        e = evaluate_paths(p, S[None], speeds=V[None])
        profiles.append({"time": a, "energy": b, "time_s": float(e.time_s[0]), "energy_wh": float(e.energy_j[0]) / 3600,
                         "valid": bool(e.violation[0] <= 1e-9), "mean_speed_m_s": float(V.mean())})
    return {"speeds_m_s": v.tolist(), "time_s": ev.time_s.tolist(), "energy_wh": (ev.energy_j / 3600.0).tolist(),
            "valid": (ev.violation <= 1e-9).tolist(), "profiles": profiles,
            "plan": {"time_s": float(result.travel_time_s), "energy_wh": result.energy_wh}}


def pareto_figure(data: dict, title: str = ""):
    """Energy (Wh) against time (s) of :func:`leg_pareto`'s points (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0), layout="constrained")
    T, E = np.asarray(data["time_s"], float), np.asarray(data["energy_wh"], float)
    ok = np.asarray(data["valid"], bool)
    sc = ax.scatter(T[ok], E[ok], c=np.asarray(data["speeds_m_s"])[ok], cmap="viridis", s=22, zorder=3,
                    label="the path at a constant speed (colour: m/s)")
    fig.colorbar(sc, ax=ax, label="constant through-water speed (m/s)")
    if (~ok).any():
        ax.scatter(T[~ok], E[~ok], marker="x", color="#9e9e9e", s=20, label="constant speed: not valid")
    prof = data["profiles"]
    ax.plot([p["time_s"] for p in prof], [p["energy_wh"] for p in prof], "-D", color="#e65100", ms=5, zorder=4,
            label="best speed profile, weights time:energy " + ", ".join(f"{p['time']:g}:{p['energy']:g}"
                                                                          for p in prof))
    plan = data["plan"]
    if plan["energy_wh"] is not None:
        ax.plot(plan["time_s"], plan["energy_wh"], "*", color="#c62828", ms=15, zorder=5, label="the plan")
    ax.set_xlabel("travel time (s)")
    ax.set_ylabel("energy (Wh)")
    ax.set_title(title or "energy against time for the leg across speeds", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    return fig
