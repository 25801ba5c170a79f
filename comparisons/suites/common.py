"""Helpers shared by the suites: a planner result -> a flat row of metrics.

Units: times in s (route times in the instance's unit, which is s for
missions and distance for the benchmark files), lengths in m, CPU in s.
"""
from __future__ import annotations

import math

import numpy as np

from planners.base import PathResult, RouteResult

__all__ = ["route_metrics", "path_metrics", "numeric_series", "thin", "path_extra", "MAX_SERIES"]

#: longest per-iteration series kept in the store (longer ones are thinned)
MAX_SERIES = 500


def numeric_series(v) -> list | None:
    """A list of numbers (None for non-finite entries), or None if ``v`` is not one."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (list, tuple)) or not v:
        return None
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
            if x is None:
                out.append(None)
                continue
            return None
        x = float(x)
        out.append(x if math.isfinite(x) else None)
    if len(out) > MAX_SERIES:
        idx = np.unique(np.linspace(0, len(out) - 1, MAX_SERIES).round().astype(int))
        out = [out[i] for i in idx]
    return out


def _series(res) -> dict:
    """``history`` plus every numeric list in ``info`` (per-iteration curves)."""
    s = {}
    h = numeric_series(res.history)
    if h:
        s["history"] = h
    for k, v in (res.info or {}).items():
        nv = numeric_series(v)
        if nv:
            s[k] = nv
    return s


def _info_scalars(res, prefix: str = "info_") -> dict:
    out = {}
    for k, v in (res.info or {}).items():
        if isinstance(v, (bool, int, float, np.integer, np.floating)) and not isinstance(v, np.bool_):
            out[prefix + k] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(v, str) and len(v) <= 80:
            out[prefix + k] = v
    return out


def route_metrics(res: RouteResult, problem) -> dict:
    """Flat metrics of a route result: status, success, score, time, budget use, bound, CPU."""
    budget = float(problem.time_budget_s)
    m = {
        "status": str(res.status),
        "success": bool(res.success),
        "score": float(res.score) if res.success else None,
        "raw_score": float(res.score),
        "route_time": float(res.time_s),
        "budget_used": (float(res.time_s) / budget) if budget > 0 else None,
        "feasible": bool(res.feasible),
        "route_nodes": len(res.sequence),
        "bound": None if res.bound is None else float(res.bound),
        "gap_to_own_bound": res.gap,
        "cpu_s": float(res.cpu_s),
        "wall_s": float(res.wall_s),
        "evaluations": int(res.evaluations),
        "iterations": len(res.history),
        "message": (res.message or "")[:200],
        "nodes": int(problem.n),
    }
    m.update(_info_scalars(res))
    m["extra"] = {"series": _series(res), "sequence": [int(v) for v in res.sequence]}
    return m


def thin(samples, n: int = 120) -> list | None:
    """At most ``n`` evenly spaced rows of (m, 3) samples, rounded to 0.1 m (for figures)."""
    if samples is None:
        return None
    S = np.asarray(samples, float)
    idx = np.unique(np.linspace(0, len(S) - 1, min(n, len(S))).round().astype(int))
    return np.round(S[idx], 1).tolist()


def path_metrics(res: PathResult, problem) -> dict:
    """Flat metrics of a path result: status, validity (success), travel time,
    length, violation and its terms, cost, CPU."""
    valid = bool(res.valid)
    m = {
        "status": str(res.status),
        "success": valid,
        "valid": valid,
        "travel_time_s": float(res.travel_time_s) if valid else None,
        "raw_travel_time_s": float(res.travel_time_s) if math.isfinite(res.travel_time_s) else None,
        "length_m": float(res.length_m) if res.samples is not None else None,
        "violation": float(res.violation) if math.isfinite(res.violation) else None,
        "cost": float(res.cost) if math.isfinite(res.cost) else None,
        "cpu_s": float(res.cpu_s),
        "wall_s": float(res.wall_s),
        "evaluations": int(res.evaluations),
        "iterations": len(res.history),
        "message": (res.message or "")[:200],
        "distance_m": float(problem.distance_m),
    }
    for k, v in (res.violations or {}).items():
        m[f"violation_{k}"] = float(v) if math.isfinite(v) else None
    m.update(_info_scalars(res))
    m["extra"] = {"series": _series(res)}
    return m


def record_population_stats(planner):
    """Switch on the per-iteration population statistics (Fig. 11) of a
    planner, or of every stage of a chain, that can record them
    (``record_stats``); returns the planner."""
    for stage in getattr(planner, "planners", [planner]):
        if hasattr(stage, "record_stats"):
            stage.record_stats = True
    return planner


def path_extra(res: PathResult, *, samples: bool, kinematics: bool, max_iterations: int = 60) -> dict:
    """Figure data of a path run: thinned samples (maps) and the population's
    per-iteration kinematics statistics (Fig. 11) when the planner reports
    them in ``info["population_stats"]``."""
    out = {}
    if samples and res.samples is not None:
        out["samples"] = thin(res.samples)
    ps = (res.info or {}).get("population_stats")
    if kinematics and isinstance(ps, dict) and ps:
        k = {}
        for name, rows in ps.items():
            rows = list(rows)
            if len(rows) > max_iterations:
                idx = np.unique(np.linspace(0, len(rows) - 1, max_iterations).round().astype(int))
                rows = [rows[i] for i in idx]
                k.setdefault("_iterations", [int(i) for i in idx])
            k[name] = [[None if (x is None or not math.isfinite(float(x))) else float(x) for x in r] for r in rows]
        out["kinematics"] = k
    return out
