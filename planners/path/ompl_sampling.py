"""OMPL 2.x geometric planners with a travel-time-in-the-current objective.

The state space is a 2-D ``RealVectorStateSpace`` (x, y) bounded by the
problem's horizontal ``bounds``, at the start's depth (depth linear along the
returned track). 2-D, not 3-D: every benchmark field here is the same at all
depths (or varies slowly with depth), obstacles are spheres cut by the depth
band and the pitch limit makes depth changes of a 3 km leg negligible; a third
dimension would cost the sampling planners much of their budget for nothing.

Validity: a state is valid when it keeps ``clearance_m + margin_m`` from land
(the terrain's signed distance, tabulated once on a fine grid with a Lipschitz
allowance) and from every obstacle's inflated sphere (radius + k_sigma sigma,
on its widest slice in the depth band: exact discs). Motions are checked every
``resolution_m`` metres (OMPL's discrete motion validator), fine enough that a
motion cannot cut through an obstacle or a land feature.

Objective: travel time in the current. ``motionCost`` applies the shared law
to a midpoint quadrature of the motion (pieces of at most ``quad_m``);
``motionCostHeuristic`` is the admissible ``distance / (V + max current
speed)``. ``setCostThreshold(Cost(0))`` makes the optimising planners use the
whole budget. Two cost models: ``cost="law"`` calls the field's ``velocity``
and :func:`models.vehicle.ground_speed` on numpy arrays for every motion
(80-200 us per call: numpy's per-call overhead on a handful of points);
``cost="grid"`` (default) tabulates the current once on a fine grid with the
field's own vectorised ``velocity`` and applies the same law, a plain-Python
copy tested against ``ground_speed``, to bilinear look-ups (about 10 us per
motion, some 10x more motions in the budget and clearly better paths).

On the move (``problem.start_velocity``) the search starts at the end of a
straight lead-in along the vehicle's heading
(:func:`planners.path.lattice.heading_lead_in`) and the path is judged from
the start with the lead-in prepended: its corner may use the whole lead-in
(nothing turns where it begins), and a vertex after it too close for that
turn is dropped where the shortcut is free.

The objective cannot know when the vehicle reaches a motion: an evolving
field is taken at the start time (moving obstacles where they are then); the
returned path is re-evaluated time-aware by the shared evaluation.

The result is shortcut by OMPL's PathSimplifier with the same objective
(``partialShortcutPath`` on a subdivided path; ``simplify()`` itself is not
used: its ``reduceVertices`` and B-spline smoothing ignore the cost and make
paths in a current slower), kept only if it stays valid and does not raise
the time; corners too tight for the yaw-rate limit are cut where that is
free, the others rounded with arcs; the track is densified and judged by
:func:`planners.path.evaluation.path_result`.

No nanobind leak report at exit: every OMPL object lives inside ``plan`` and
is released before it returns (nothing is left for interpreter shutdown), so
stderr is not touched.
"""
from __future__ import annotations

import math
import time

import numpy as np

from models.vehicle import ground_speed
from planners.base import Param, PathPlannerBase, PathResult, Status
from planners.path.evaluation import evaluate_paths, path_result
from planners.path.lattice import (
    FreeSpace,
    fillet_polyline,
    heading_lead_in,
    min_turn_radius,
    relax_tight_corners,
    to_3d,
)

__all__ = ["OMPLPlanner", "SUPPORTED_PLANNERS", "REFUSED_PLANNERS"]

#: OMPL geometric planners that work with a Python objective in this wheel.
SUPPORTED_PLANNERS = ("RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "FMT", "BFMT")

#: Planners refused, and why (see /work/shared/notes/ompl-2.0.1.md).
REFUSED_PLANNERS = {
    "PRMstar": "PRM* deadlocks inside solve() with a Python objective (a second thread needs the GIL)",
    "PRM": "PRM deadlocks inside solve() with a Python objective (a second thread needs the GIL)",
    "LazyPRMstar": "the PRM family deadlocks inside solve() with a Python objective",
    "AORRTC": "AORRTC returns 'Invalid goal' / a zero-length path in this OMPL wheel",
    "SST": "SST (ompl.control) cannot be constructed in this OMPL wheel",
}

_LOG_SILENCED = False


def _silence_ompl():
    """OMPL logs at DEBUG by default: switch its log output off once."""
    global _LOG_SILENCED
    if not _LOG_SILENCED:
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_NONE)
        _LOG_SILENCED = True


def check_planner_name(name: str) -> str:
    """The planner name if supported, else ValueError with the reason and the list."""
    if name in SUPPORTED_PLANNERS:
        return name
    known = ", ".join(SUPPORTED_PLANNERS)
    if name in REFUSED_PLANNERS:
        raise ValueError(f"OMPL planner '{name}' is refused: {REFUSED_PLANNERS[name]}; use one of {known}")
    raise ValueError(f"unknown OMPL planner '{name}'; supported: {known}")


# --------------------------------------------------------------------------- tabulations


#: the most nodes a look-up table may have (time and memory of the set-up): a big
#: box gets a coarser table than ``grid_m``
_MAX_TABLE_NODES = 400_000


def _table_step(bounds, step_m: float) -> float:
    """``step_m``, or the coarser spacing (m) that keeps a table over the box within _MAX_TABLE_NODES."""
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    return max(step_m, math.sqrt(max(x1 - x0, 1.0) * max(y1 - y0, 1.0) / _MAX_TABLE_NODES))


class _LandTable:
    """Land signed distance at the nodes of a fine grid (plain Python list) for
    constant-time validity checks: a point is free when the value at its
    nearest node is at least ``required + step / sqrt(2)`` (the signed distance
    is 1-Lipschitz, so this never accepts a point closer than ``required``)."""

    def __init__(self, free: FreeSpace, bounds, step_m: float):
        (x0, x1), (y0, y1) = bounds[0], bounds[1]
        step_m = _table_step(bounds, step_m)
        self.x0, self.y0, self.h = x0, y0, step_m
        self.nx = int(math.ceil((x1 - x0) / step_m)) + 1
        self.ny = int(math.ceil((y1 - y0) / step_m)) + 1
        X, Y = np.meshgrid(x0 + step_m * np.arange(self.nx), y0 + step_m * np.arange(self.ny))
        sd = free.land_sd(np.stack([X, Y], -1))
        self.ok = (sd >= free.required_m + step_m / math.sqrt(2.0)).ravel().tolist()

    def free(self, x: float, y: float) -> bool:
        i = int((x - self.x0) / self.h + 0.5)
        j = int((y - self.y0) / self.h + 0.5)
        if i < 0 or j < 0 or i >= self.nx or j >= self.ny:
            return True
        return self.ok[j * self.nx + i]


class _CurrentTable:
    """Horizontal current (u, v) in m/s on a regular grid at one depth and time,
    from the field's vectorised ``velocity``; bilinear look-ups in plain Python."""

    def __init__(self, field_, bounds, z: float, t: float, step_m: float):
        (x0, x1), (y0, y1) = bounds[0], bounds[1]
        step_m = _table_step(bounds, step_m)
        self.x0, self.y0, self.h = x0, y0, step_m
        self.nx = int(math.ceil((x1 - x0) / step_m)) + 1
        self.ny = int(math.ceil((y1 - y0) / step_m)) + 1
        X, Y = np.meshgrid(x0 + step_m * np.arange(self.nx), y0 + step_m * np.arange(self.ny))
        c = field_.velocity(np.stack([X, Y, np.full_like(X, z)], -1), t)
        self.u = np.nan_to_num(c[..., 0], nan=1e3).ravel().tolist()  # unknown current: infeasible
        self.v = np.nan_to_num(c[..., 1], nan=1e3).ravel().tolist()

    def at(self, x: float, y: float):
        fx = min(max((x - self.x0) / self.h, 0.0), self.nx - 1.000001)
        fy = min(max((y - self.y0) / self.h, 0.0), self.ny - 1.000001)
        i = int(fx)
        j = int(fy)
        tx = fx - i
        ty = fy - j
        k = j * self.nx + i
        u, v, nx = self.u, self.v, self.nx
        a = (1 - tx) * (1 - ty)
        b = tx * (1 - ty)
        c = (1 - tx) * ty
        d = tx * ty
        return (a * u[k] + b * u[k + 1] + c * u[k + nx] + d * u[k + nx + 1],
                a * v[k] + b * v[k + 1] + c * v[k + nx] + d * v[k + nx + 1])


def _scalar_ground_speed(tx, ty, cu, cv, V, g_min):
    """The law of :func:`models.vehicle.ground_speed` for one horizontal piece:
    ground speed (m/s), or None where infeasible (c_perp >= V or g <= g_min)."""
    c_par = cu * tx + cv * ty
    px = cu - c_par * tx
    py = cv - c_par * ty
    perp2 = px * px + py * py
    if perp2 >= V * V:
        return None
    g = c_par + math.sqrt(V * V - perp2)
    return g if g > g_min else None


def _memoised(cost_fn):
    """cost_fn(x1, y1, x2, y2) with a dictionary of the motions already costed."""
    memo = {}

    def cost(x1, y1, x2, y2):
        key = (x1, y1, x2, y2)
        v = memo.get(key)
        if v is None:
            v = memo[key] = cost_fn(x1, y1, x2, y2)
        return v
    return cost


def _shortcut(ps, path, t_end: float, max_states: int, max_rounds: int = 0) -> int:
    """OMPL's cost-aware shortcutting (``partialShortcutPath`` with the
    objective) until ``t_end`` (perf_counter s) or ``max_rounds`` rounds (if
    > 0), subdividing the path while it has fewer than ``max_states`` states
    so that shortcuts can bend it. (``simplify``/``reduceVertices``/
    ``smoothBSpline`` ignore the cost and make paths in a current slower.)
    Returns the number of rounds."""
    rounds = 0
    while time.perf_counter() < t_end and (max_rounds <= 0 or rounds < max_rounds):
        ps.partialShortcutPath(path)
        if path.getStateCount() < max_states:
            path.subdivide()
        rounds += 1
    return rounds


# --------------------------------------------------------------------------- planner


class _Run:
    """One OMPL run's objects (the setup, its planner, objective, space
    information, state space and end states, the best path of FMT* restarts)
    and what the result reports of it (``info``; the turn radius m, the
    lead-in's start ``head`` (2,) m or None, the goal (x, y) m).
    :meth:`release` frees every OMPL object, so that nothing is left for the
    interpreter's shutdown (nanobind reports objects alive at exit)."""

    def __init__(self, *, ss, pl, obj, si, space, start, goal, info, turn_r, head, lead_in_m, goal_xy):
        self.ss, self.pl, self.obj, self.si, self.space, self.start, self.goal = ss, pl, obj, si, space, start, goal
        self.best_path = None
        self.info, self.turn_r, self.head, self.lead_in_m, self.goal_xy = info, turn_r, head, lead_in_m, goal_xy

    def release(self) -> None:
        self.ss.clear()
        self.ss = self.pl = self.obj = self.si = self.space = self.start = self.goal = self.best_path = None


class OMPLPlanner(PathPlannerBase):
    """OMPL geometric optimising planners (RRT*, Informed RRT*, SORRT*, BIT*,
    FMT*, BFMT*) with travel time in the current as the objective.

    Parameters
    ----------
    planner : str
        OMPL planner: one of RRTstar, InformedRRTstar, SORRTstar, BITstar,
        FMT, BFMT (PRMstar, AORRTC and SST are refused, see ``notes``).
    iterations : int
        The work budget (default 3000): stop after this many planner
        iterations (RRT* family, BIT*) and shortcut a fixed number of rounds:
        the same path for a seed; the wall-clock cap still caps the run. For
        FMT/BFMT it sets the number of samples of one run. 0: run until the
        cap (OMPL's timed termination: repeated runs with one seed differ
        slightly, e.g. 1837.57 / 1837.77 / 1837.65 s, because the tree grows
        as far as the machine's speed allows; FMT/BFMT then restart with
        ``fmt_samples``, twice, four times as many samples ... while the cap
        allows and keep the best path).
    cost : str
        "grid" (default): the current tabulated once on a ``grid_m`` grid at
        the start time (by the field's vectorised ``velocity``), the law of
        :func:`models.vehicle.ground_speed` applied in plain Python to
        bilinear look-ups (about 10 us per motion; the copy of the law is
        tested against ``ground_speed``). "law": each motion calls the
        field's ``velocity`` and ``ground_speed`` on numpy arrays (80-200 us
        per motion: some 10x fewer motions in the budget, worse paths).
    grid_m : float
        Grid spacing of the tabulated current (cost="grid") and of the land
        table, m.
    quad_m : float
        Longest quadrature piece of a motion's cost, m.
    range_m : float
        Longest motion the planner adds (RRT* family; also caps the rewiring
        radius unless ``k_nearest``), m; 0: OMPL's default (a fifth of the
        box's diagonal).
    resolution_m : float
        Motion validity checking step, m.
    margin_m : float
        Clearance kept beyond the problem's ``clearance_m`` (m), so that
        rounding the corners never touches land or an obstacle.
    simplify : bool
        Shortcut the solution with OMPL's PathSimplifier (cost-aware
        ``partialShortcutPath`` with the same objective, on a subdivided
        path); kept only if valid and not slower.
    simplify_share : float
        Fraction of the budget reserved for the simplifier.
    simplify_states : int
        Subdivide the path while it has fewer states than this.
    simplify_rounds : int
        Shortcut rounds; 0: as many as ``simplify_share`` of the budget allows
        (time-based), or 100 when ``iterations > 0`` (so that the whole run
        is deterministic for a seed).
    k_nearest : bool
        RRT*-family/BIT*/FMT neighbourhoods by k-nearest (OMPL's default)
        instead of a radius capped at ``range_m``. False by default: with
        k-nearest a sparse tree rewires over kilometre-long motions whose
        cost (a quadrature) dominates the budget.
    fmt_heuristics : bool
        FMT*/BFMT*: expand towards the goal with the cost heuristic.
    fmt_samples : int
        FMT*/BFMT*: samples of the first run (``iterations=0``).
    fmt_radius : float
        FMT*/BFMT*: radius multiplier of the connection radius (OMPL's
        default 1.1 connects kilometre-long motions and FMT asks for some
        150 motion costs per sample; 0.5 is about 3x faster). 0: OMPL's.
    """

    name = "ompl"
    summary = "OMPL 2.x optimising sampling planners (RRT*, InformedRRT*, SORRT*, BIT*, FMT*, BFMT*)"
    notes = ("2-D at the start's depth; the objective takes an evolving current (and moving obstacles) at the "
             "start time, only the final evaluation is time-aware; iterations>0 (the default) is deterministic "
             "for a seed, iterations=0 runs until the cap and differs slightly run to run; FMT/BFMT "
             "are one-shot (restarted with more samples) and far from optimal here (median 1.05-1.08 x "
             "reference on the vortex legs); warm_start is ignored; refused: PRMstar/PRM (deadlock in "
             "solve() with a Python objective), AORRTC (invalid goal / zero-length path), SST (no "
             "constructor in this wheel)")

    work_unit = "planner iterations"
    work_param = "iterations"
    evaluation_unit = "motion costs"
    params = {
        "planner": Param("str", doc=f"OMPL planner: one of {', '.join(SUPPORTED_PLANNERS)}"),
        "iterations": Param("int", 0, 100_000_000, doc="planner iterations (FMT/BFMT: samples): the work budget; "
                                                        "0 runs until the cap"),
        "cost": Param("str", choices=("grid", "law"), doc="motion cost: tabulated current or the law per motion"),
        "grid_m": Param("float", 0.1, 1e5, doc="spacing of the tabulated current and land, m"),
        "quad_m": Param("float", 0.1, 1e6, doc="longest quadrature piece of a motion's cost, m"),
        "range_m": Param("float", 0.0, 1e7, doc="longest motion (0: OMPL's default), m"),
        "resolution_m": Param("float", 0.01, 1e5, doc="motion validity checking step, m"),
        "margin_m": Param("float", 0.0, 1e4, doc="clearance kept beyond the problem's, m"),
        "simplify": Param("bool", doc="shortcut the solution with OMPL's PathSimplifier"),
        "simplify_share": Param("float", 0.0, 1.0, hi_open=True, doc="share of a real-time budget for the simplifier"),
        "simplify_states": Param("int", 2, 1_000_000, doc="subdivide the path while it has fewer states"),
        "k_nearest": Param("bool", doc="k-nearest neighbourhoods (OMPL's default) instead of a radius"),
        "fmt_heuristics": Param("bool", doc="FMT*/BFMT*: expand towards the goal with the cost heuristic"),
        "fmt_samples": Param("int", 10, 100_000_000, doc="FMT*/BFMT*: samples of the first run (iterations=0)"),
        "fmt_radius": Param("float", 0.0, 100.0, doc="FMT*/BFMT*: connection radius multiplier (0: OMPL's)"),
        "simplify_rounds": Param("int", 0, 1_000_000, doc="shortcut rounds (0: 100 with a work budget)"),
    }

    def _check_param_rules(self):
        try:
            check_planner_name(self.planner)
        except ValueError as exc:
            return "planner", str(exc)
        return None

    def __init__(self, planner: str = "RRTstar", iterations: int = 3000, cost: str = "grid", grid_m: float = 10.0,
                 quad_m: float = 50.0, range_m: float = 300.0, resolution_m: float = 5.0, margin_m: float = 3.0,
                 simplify: bool = True, simplify_share: float = 0.2, simplify_states: int = 50,
                 k_nearest: bool = False, fmt_heuristics: bool = True, fmt_samples: int = 500,
                 fmt_radius: float = 0.5, simplify_rounds: int = 0):
        self.planner = planner
        self.iterations = iterations
        self.cost = cost
        self.grid_m = grid_m
        self.quad_m = quad_m
        self.range_m = range_m
        self.resolution_m = resolution_m
        self.margin_m = margin_m
        self.simplify = simplify
        self.simplify_share = simplify_share
        self.k_nearest = k_nearest
        self.simplify_states = simplify_states
        self.fmt_heuristics = fmt_heuristics
        self.fmt_samples = fmt_samples
        self.fmt_radius = fmt_radius
        self.simplify_rounds = simplify_rounds

    # ------------------------------------------------------------------ pieces
    def _objective_class(self):
        from ompl import base as ob

        class TravelTimeObjective(ob.OptimizationObjective):
            """Travel time (s) of a straight motion in the current."""

            def __init__(self, si, cost_fn, v_max):
                super().__init__(si)
                self._cost = cost_fn
                self._vmax = v_max
                self.calls = 0
                self.setCostThreshold(ob.Cost(0.0))

            def stateCost(self, s):
                return ob.Cost(0.0)

            def motionCost(self, s1, s2):
                self.calls += 1
                return ob.Cost(self._cost(s1[0], s1[1], s2[0], s2[1]))

            def motionCostHeuristic(self, s1, s2):
                return ob.Cost(math.hypot(s2[0] - s1[0], s2[1] - s1[1]) / self._vmax)

            def isSymmetric(self):
                return False

        return TravelTimeObjective

    def _cost_function(self, problem, z):
        """cost(x1, y1, x2, y2) -> s for a straight motion at depth z (start time)."""
        V = float(problem.vehicle.speed)
        fld = problem.current
        t0 = float(problem.start_time_s)
        q = self.quad_m
        from models.vehicle import MIN_GROUND_SPEED_FRACTION

        g_min = MIN_GROUND_SPEED_FRACTION * V
        # an infeasible motion costs as if crawled at a hundredth of the crawl speed
        bad = 100.0 / g_min

        if self.cost == "law":
            def cost(x1, y1, x2, y2):
                dx = x2 - x1
                dy = y2 - y1
                L = math.hypot(dx, dy)
                if L <= 0.0:
                    return 0.0
                n = int(L / q) + 1
                f = (np.arange(n) + 0.5) / n
                pts = np.empty((n, 3))
                pts[:, 0] = x1 + f * dx
                pts[:, 1] = y1 + f * dy
                pts[:, 2] = z
                c = fld.velocity(pts, t0)
                tan = np.empty((n, 3))
                tan[:] = (dx / L, dy / L, 0.0)
                g, ok, _ = ground_speed(tan, c, V)
                if not ok.all():
                    return L * bad
                return float(np.sum((L / n) / g))
            return cost

        table = _CurrentTable(fld, problem.bounds, z, t0, self.grid_m)

        def cost_grid(x1, y1, x2, y2):
            dx = x2 - x1
            dy = y2 - y1
            L = math.hypot(dx, dy)
            if L <= 0.0:
                return 0.0
            n = int(L / q) + 1
            tx = dx / L
            ty = dy / L
            ds = L / n
            total = 0.0
            for k in range(n):
                f = (k + 0.5) / n
                cu, cv = table.at(x1 + f * dx, y1 + f * dy)
                g = _scalar_ground_speed(tx, ty, cu, cv, V, g_min)
                if g is None:
                    return L * bad
                total += ds / g
            return total
        return cost_grid

    def _validity(self, problem, free: FreeSpace):
        """A plain-Python state validity function (x, y) -> bool."""
        discs = [(float(cx), float(cy), float(r) * float(r)) for cx, cy, r in free.discs]
        land = _LandTable(free, problem.bounds, min(self.grid_m, 5.0)) if free.terrain is not None else None

        def valid(x, y):
            for cx, cy, r2 in discs:
                ex = x - cx
                ey = y - cy
                if ex * ex + ey * ey < r2:
                    return False
            return land is None or land.free(x, y)
        return valid

    def _make_planner(self, si):
        from ompl import geometric as og

        pl = getattr(og, self.planner)(si)
        if self.range_m > 0 and hasattr(pl, "setRange"):
            pl.setRange(float(self.range_m))
        if not self.k_nearest:
            for m in ("setKNearest", "setUseKNearest", "setNearestK"):
                if hasattr(pl, m):
                    getattr(pl, m)(False)
        if self.planner in ("FMT", "BFMT"):
            if hasattr(pl, "setHeuristics"):
                pl.setHeuristics(self.fmt_heuristics)
            if self.fmt_radius > 0 and hasattr(pl, "setRadiusMultiplier"):
                pl.setRadiusMultiplier(float(self.fmt_radius))
        return pl

    # ------------------------------------------------------------------ plan
    def _plan(self, problem, term, rng, seed, warm_start):
        _silence_ompl()
        zs = (min(problem.start[2], problem.goal[2]), max(problem.start[2], problem.goal[2]))
        free = FreeSpace(problem, margin_m=self.margin_m, z_lo=zs[0], z_hi=zs[1])
        bare = FreeSpace(problem, margin_m=0.0, z_lo=zs[0], z_hi=zs[1])
        straight = to_3d(np.array([problem.start[:2], problem.goal[:2]]), problem.start[2], problem.goal[2])
        for nm in ("start", "goal"):
            if not bare.points_free(getattr(problem, nm)[None, :2])[0]:
                return path_result(problem, straight, status=Status.INFEASIBLE,
                                   message=f"the {nm} lies inside the clearance of land or an obstacle")
        run = self._setup(problem, free, bare, seed)
        n_it = term.work_limit(self.iterations)
        status = self._solve(run, term, n_it)
        work_done = 0
        if hasattr(run.pl, "numIterations"):
            work_done = run.info["iterations"] = int(run.pl.numIterations())
        elif self.planner in ("FMT", "BFMT"):
            work_done = int(run.pl.getNumSamples())
        if n_it > 0 and (work_done >= n_it or self.planner in ("FMT", "BFMT")):
            stopped_by = "work_budget"
        else:
            stopped_by = "wall_clock"
            term.cap_hit = True
        result = self._answer(problem, run, free, term, n_it)
        if result is not None:
            result.stopped_by, result.work_done = stopped_by, work_done
        info = run.info
        run.release()
        if result is not None:
            return result
        res = path_result(problem, straight, info=info)  # valid when the straight line is
        if not res.valid:
            res.status = Status.TIMEOUT if stopped_by == "wall_clock" else Status.INFEASIBLE
        res.message = f"OMPL {self.planner} found no path ({status}); straight line attached ({res.message})"
        res.stopped_by, res.work_done = stopped_by, work_done
        return res

    def _setup(self, problem, free: FreeSpace, bare: FreeSpace, seed: int) -> "_Run":
        """OMPL's set-up: the 2-D state space over the box at the start depth,
        the validity checker (land and obstacles with the margin), the
        travel-time objective, the planner; on the move the search starts at
        the end of a straight lead-in along the heading."""
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        V = float(problem.vehicle.speed)
        z = float(problem.start[2])
        t_setup = time.perf_counter()
        (x0, x1), (y0, y1) = problem.bounds[0], problem.bounds[1]
        c_max = problem.current.max_speed((x0, x1), (y0, y1), (z, z),
                                          (problem.start_time_s, problem.start_time_s), n=100)
        v_max = V + 1.05 * c_max + 1e-9
        turn_r = min_turn_radius(V + problem.corner_margin_m_s, c_max, problem.vehicle.max_yaw_rate)
        # on the move: search from the end of a straight lead-in along the heading, judge from the start
        lead = heading_lead_in(problem, bare, turn_r)
        search, head = (problem, None) if lead is None else lead
        cost_fn = self._cost_function(search, z)
        valid_xy = self._validity(problem, free)
        # if the start/goal sit inside our extra margin, accept them anyway
        margin_ok = [valid_xy(*search.start[:2]), valid_xy(*problem.goal[:2])]

        ou.RNG.setSeed(int(seed) % (2 ** 31 - 1) + 1)
        space = ob.RealVectorStateSpace(2)
        bnd = ob.RealVectorBounds(2)
        bnd.setLow(0, x0)
        bnd.setHigh(0, x1)
        bnd.setLow(1, y0)
        bnd.setHigh(1, y1)
        space.setBounds(bnd)
        ss = og.SimpleSetup(space)
        sx, sy, gx, gy = (float(v) for v in (*search.start[:2], *problem.goal[:2]))

        def is_valid(s):
            x = s[0]
            y = s[1]
            if valid_xy(x, y):
                return True
            # the exact start/goal states even when inside the extra margin
            return (not margin_ok[0] and x == sx and y == sy) or (not margin_ok[1] and x == gx and y == gy)

        ss.setStateValidityChecker(is_valid)
        si = ss.getSpaceInformation()
        # OMPL takes the step as a fraction of the space's extent, in (0, 1): over an area smaller than the
        # step (a 1 m x 1 m box), half the extent (the shared evaluation judges the answer exactly anyway)
        si.setStateValidityCheckingResolution(min(self.resolution_m / si.getMaximumExtent(), 0.5))
        start = space.allocState()
        start[0], start[1] = sx, sy
        goal = space.allocState()
        goal[0], goal[1] = gx, gy
        ss.setStartAndGoalStates(start, goal)
        Obj = self._objective_class()
        if self.planner in ("FMT", "BFMT"):
            # FMT*/BFMT* ask for the same motion's cost many times (some 150
            # calls per sample): memoise them
            cost_fn = _memoised(cost_fn)
        obj = Obj(si, cost_fn, v_max)
        ss.setOptimizationObjective(obj)
        pl = self._make_planner(si)
        ss.setPlanner(pl)
        ss.setup()
        info = {"planner": self.planner, "cost_model": self.cost, "setup_s": time.perf_counter() - t_setup}
        return _Run(ss=ss, pl=pl, obj=obj, si=si, space=space, start=start, goal=goal, info=info, turn_r=turn_r,
                    head=head, lead_in_m=None if head is None else math.dist(search.start, problem.start),
                    goal_xy=(gx, gy))

    def _solve(self, run: "_Run", term, n_it: int):
        """Run the planner: its iterations (FMT*/BFMT*: samples) under the
        cap less a reserve for the simplifier, or, without a work budget
        (``iterations=0``), until the cap (FMT*/BFMT* restart with twice the
        samples while it allows, keeping the cheapest exact path). Returns
        OMPL's status; fills ``run.info`` and ``run.best_path``."""
        from ompl import base as ob
        from ompl import geometric as og

        ss, pl, obj = run.ss, run.pl, run.obj
        remaining = term.remaining()
        reserve = 0.3 + (self.simplify_share * remaining if self.simplify else 0.0)
        solve_s = max(remaining - reserve, 0.05)
        t_solve = time.perf_counter()
        restarts = []
        if self.planner in ("FMT", "BFMT") and n_it > 0:
            pl.setNumSamples(n_it)
            status = ss.solve(float(solve_s))
        elif n_it > 0 and hasattr(pl, "numIterations"):
            t_end = time.perf_counter() + solve_s
            ptc = ob.PlannerTerminationCondition(lambda: pl.numIterations() >= n_it or time.perf_counter() >= t_end)
            status = ss.solve(ptc)
        elif self.planner in ("FMT", "BFMT"):
            # FMT*/BFMT* stop after their sample batch: restart with twice the
            # samples while the budget allows, keep the cheapest exact path
            t_end = t_solve + solve_s
            n = int(self.fmt_samples)
            while True:
                if n != pl.getNumSamples():
                    pl.setNumSamples(n)
                t1 = time.perf_counter()
                status = ss.solve(max(t_end - t1, 0.01))
                dt = time.perf_counter() - t1
                restarts.append((n, round(dt, 3)))
                if ss.haveExactSolutionPath():
                    cand = og.PathGeometric(ss.getSolutionPath())
                    if run.best_path is None or cand.cost(obj).value() < run.best_path.cost(obj).value():
                        run.best_path = cand
                if time.perf_counter() + 2.5 * dt > t_end:
                    break
                n *= 2
                ss.clear()
        else:
            status = ss.solve(float(solve_s))
        run.info.update({"solve_s": time.perf_counter() - t_solve, "ompl_status": str(status),
                         "motion_costs": obj.calls, "turn_radius_m": run.turn_r,
                         "state_space": "RealVectorStateSpace(2) at the start depth"})
        if run.lead_in_m is not None:
            run.info["lead_in_m"] = run.lead_in_m
        if restarts:
            run.info["fmt_runs"] = restarts
        return status

    def _answer(self, problem, run: "_Run", free: FreeSpace, term, n_it: int):
        """The solution path with rounded corners, shortcut by OMPL's
        simplifier when that is valid and not slower, judged by the shared
        evaluation; None without a solution. An approximate solution is
        finished with the straight piece to the goal."""
        from ompl import geometric as og

        ss, obj, info = run.ss, run.obj, run.info
        if run.best_path is not None:
            exact = have = True
        else:
            exact = bool(ss.haveExactSolutionPath())
            have = bool(ss.haveSolutionPath())
        if not have:
            return None
        path = run.best_path if run.best_path is not None else ss.getSolutionPath()
        xy = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
        info["ompl_cost_s"] = float(path.cost(obj).value())
        if not exact:
            # an approximate solution stops short of the goal: finish it with the straight piece, so
            # that the returned path goes start -> goal and its violation shows what is missing
            info["gap_to_goal_m"] = float(np.hypot(*(xy[-1] - list(run.goal_xy))))
            xy = np.vstack([xy, list(run.goal_xy)])
        S, T, viol = self._judge(problem, xy, run.turn_r, free, run.head)
        info["raw_time_s"] = T
        if self.simplify and exact and term.remaining() > 0.2:
            ps = og.PathSimplifier(run.si, ss.getGoal(), obj)
            p2 = og.PathGeometric(path)
            t_simp = time.perf_counter()
            n_rounds = self.simplify_rounds or (100 if n_it > 0 else 0)
            rounds = _shortcut(ps, p2, t_simp + max(term.remaining() - 0.2, 0.02), self.simplify_states,
                               n_rounds)
            info["simplify_s"] = time.perf_counter() - t_simp
            info["simplify_rounds"] = rounds
            xy2 = np.array([[p2.getState(i)[0], p2.getState(i)[1]] for i in range(p2.getStateCount())])
            S2, T2, v2 = self._judge(problem, xy2, run.turn_r, free, run.head)
            info["simplified_time_s"] = T2
            if T2 <= T and (v2 <= PathResult.VALID_TOL or v2 <= viol):
                S, T, viol, xy = S2, T2, v2, xy2
                info["simplified"] = True
            else:
                info["simplified"] = False
            del p2, ps
        info["vertices"] = int(len(xy))
        st = None if exact else Status.VIOLATING
        msg = (f"OMPL {self.planner}: {T:.2f} s" + ("" if exact else " (approximate: goal not reached)")
               + ("" if viol <= PathResult.VALID_TOL else "; the path violates a constraint"))
        result = path_result(problem, S, status=st, message=msg, evaluations=obj.calls, info=info)
        if not exact:
            result.status = Status.VIOLATING
        return result

    def _judge(self, problem, xy, turn_r, free, head=None):
        """Dense 3-D samples of a 2-D OMPL path with rounded corners, its time and
        violation (corners too tight to round are cut first where that is free;
        ``head``: the start (2,) m of the lead-in the path was planned after)."""
        if head is not None:
            xy = np.vstack([head, xy])
        xy = relax_tight_corners(xy, turn_r, free.segments_free, lead_in=head is not None)
        S = to_3d(fillet_polyline(xy, turn_r, step_m=5.0, lead_in=head is not None), problem.start[2], problem.goal[2])
        ev = evaluate_paths(problem, S[None])
        return S, float(ev.time_s[0]), float(ev.violation[0])
