"""The near-exact time-optimal path in a current: lattice Dijkstra, then polish.

1. **Lattice** (:mod:`planners.path.lattice`): Dijkstra on a dense grid over
   the search box at the start's depth (spacing ``h_m``, stencil of radius
   ``radius``: 48 moves for 4), each edge timed exactly by the travel-time law
   on sub-pieces; edges through land, obstacles (+ ``margin_m``) or a current
   the vehicle cannot beat are removed. Time-dependent Dijkstra (FIFO arrival
   times) for evolving fields and moving obstacles. This finds the globally
   best corridor (homotopy class) up to the lattice's resolution.
2. **Polish**: the lattice path, resampled to vertices every
   ``polish_spacing_m``, is a polyline whose interior vertices are moved by
   SLSQP to minimise its travel time (the shared law, time-aware, by
   :func:`models.vehicle.travel_time`) subject to clearance constraints at
   every sub-sample (obstacle discs exactly, land by its signed distance),
   inside a trust box around the lattice path. This removes the lattice's
   angular and spatial discretisation error.
3. **Check** (``check=True``): steps 1-2 again on a second, different
   lattice (spacing ``check_h_m``, stencil ``check_radius``) and polish
   spacing (``check_spacing_m``); the better path is kept.
4. **Refine** (``refine=True``, the default): the casadi planner through the
   registry, warm-started from the path; kept only if it is valid and
   faster. Steps 1-3 are 2-D at the start's depth; casadi is 3-D and may
   dive away from a spherical obstacle's centre depth, where its cross
   section is narrower (measured: 0.02-0.15 % faster on 6 of 20 vortex
   legs, the others unchanged). If casadi is missing or fails, the 2-D
   answer stands (``info["refine"]`` says why).

The discretisation bound ``info["bound_rel"]`` (also in the message) is, for
a polished path, the larger of the relative difference of the two
independent solutions and the change between the polish's last two vertex
spacings; for a pure lattice path, the larger of the stencil's a-priori
angular bound (``1/cos(gap/2) - 1``, 0.75 % for 48 moves) and the difference
of the two lattices; after a kept refinement, at least the refinement's gain
(``info["refine_gain_rel"]``). These are estimates from two resolutions (or
two stages), not proofs.

Corners are rounded with arcs the vehicle can turn at its yaw-rate limit at
the fastest ground speed, the track is sampled every ``step_m`` and judged by
:func:`planners.path.evaluation.path_result` (the one shared evaluation).
Units: metres, seconds.

**Energy-optimal mode** (issue 28: the vehicle has a speed range, or the
objective weighs energy): every candidate is ranked by the problem's
objective with its speeds chosen for its geometry
(:func:`planners.path.evaluation.best_speeds`, the exact per-piece
optimum in a steady field), not by its time at the cruise speed; a steady
lattice weighs its edges by the objective at their best speeds (the
objective's corridor; a time-dependent one keeps the time-optimal corridor);
the polish still moves vertices for the time and is kept only where the
objective improves; the refinement (casadi) optimises geometry and speeds
for the objective together. On a straight leg in still water or a uniform
current this is the closed form: ``v*`` of least ``rate(P(v)) / g(v)``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from models import linalg
from models.limits import check_memory
from models.vehicle import travel_time
from planners.base import Param, PathPlannerBase, PathResult, Status
from planners.path.evaluation import (
    DEFAULT_PENALTY_S_PER_M,
    evaluate_paths,
    path_result,
)
from planners.path.lattice import (
    FreeSpace,
    Grid,
    current_speed_bound,
    fillet_polyline,
    heading_lead_in,
    lattice_shortest_path,
    min_turn_radius,
    polyline_length,
    to_3d,
)

__all__ = ["ReferencePlanner", "polish_polyline", "polish_multilevel", "resample_polyline"]

#: the refinement's spec: casadi at the settings the reference was checked with (n_nlp=100, IPOPT's objective
#: unscaled), not the casadi planner's defaults (tuned for the firefly>casadi chain's CPU)
REFINE_SPEC = "casadi:n_nlp=100,obj_scale=1,end_turns=false"

#: memory of one lattice node (48 timed edges, their sparse matrix and temporaries), bytes
_BYTES_PER_NODE = 3000


def _objective_mode(problem) -> bool:
    """The energy-optimal mode (the module docstring): the speed is a decision
    or the objective is not the time alone."""
    obj = problem.objective
    return problem.vehicle.decides_speed or not (obj is None or obj.is_time)


# --------------------------------------------------------------------------- polish


def resample_polyline(xy, spacing_m: float) -> np.ndarray:
    """Points every ~``spacing_m`` (m) along a polyline (n, 2) by arc length, ends kept."""
    xy = np.asarray(xy, float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=-1))])
    K = max(2, int(math.ceil(s[-1] / spacing_m)) + 1)
    t = np.linspace(0.0, s[-1], K)
    return np.column_stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])])


def _interp_matrix(K: int, n_sub: int) -> np.ndarray:
    """(1 + (K-1) n_sub, K): samples of a K-vertex polyline, n_sub pieces per segment."""
    m = 1 + (K - 1) * n_sub
    B = np.zeros((m, K))
    for seg in range(K - 1):
        for k in range(n_sub):
            f = k / n_sub
            B[seg * n_sub + k, seg] = 1.0 - f
            B[seg * n_sub + k, seg + 1] = f
    B[-1, -1] = 1.0
    return B


def _normals(xy: np.ndarray) -> np.ndarray:
    """Unit normals (K-2, 2) at the interior vertices: perpendicular to the chord
    of the two neighbours."""
    d = xy[2:] - xy[:-2]
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    return np.column_stack([-d[:, 1], d[:, 0]])


def polish_polyline(problem, xy0, free: FreeSpace, n_sub: int = 4, trust_m: float = 100.0,
                    max_iter: int = 150, deadline=None, fd_step_m: float = 1e-2, ftol_s: float = 1e-6,
                    max_work: int | None = None):
    """Move the interior vertices of the polyline ``xy0`` (K, 2) (m) sideways
    (along the normal of the initial polyline, at most ``trust_m``) to
    minimise its travel time in ``problem.current`` subject to the clearance
    of ``free`` at every sample (each segment split into ``n_sub`` pieces).

    Sideways moves only: sliding a vertex along the path does not change the
    time (a flat direction that slows the optimiser down), and one variable
    per vertex makes SLSQP's dense QPs 8x cheaper. SLSQP with forward
    differences for the time gradient (per segment in a steady field, whole
    perturbed polylines in an evolving one) and exact constraint Jacobians;
    variables scaled by the curvature of the time for a sideways move.

    ``max_work``: a work budget in SLSQP iterations times the variables squared
    (about how its dense QP's cost grows; info ``work``), SLSQP stopping after
    the iteration that reaches it (None: ``max_iter``, ``ftol_s``, ``deadline``).

    Returns ``(xy, time_s, info)``; ``xy`` is the best constraint-satisfying
    iterate found (``xy0`` itself if none is better; time inf if even
    ``xy0`` violates and nothing feasible was found).
    """
    from scipy.optimize import minimize

    xy0 = np.asarray(xy0, float)
    K = len(xy0)
    if K < 3:
        tt = travel_time(to_3d(xy0, problem.start[2], problem.goal[2])[None], problem.current, problem.vehicle.speed,
                         t0=problem.start_time_s)
        return xy0, float(tt.time_s[0]), {"iterations": 0, "evaluations": 1, "vertices": K}
    task = _SidewaysPolish(problem, xy0, free, n_sub, trust_m, fd_step_m)
    w0 = np.zeros(task.nv)
    best = {"w": None, "t": math.inf}
    T0 = task.fun(w0)
    if task.feasible(w0):
        best.update(w=w0.copy(), t=T0)
    hist = []

    # SLSQP starts from an identity Hessian: scale the variables so that the
    # curvature of the time for a vertex's sideways move, about
    # 2 / (V * spacing) s/m^2, becomes 1.
    sigma = math.sqrt(2.0 / (task.V * max(polyline_length(xy0) / (K - 1), 1e-6)))

    def callback(uk, *args):
        w = np.asarray(uk, float) / sigma
        t = task.fun(w)
        hist.append(t)
        if t < best["t"] and task.feasible(w):
            best.update(w=w.copy(), t=t)
        if deadline is not None and (deadline.expired() or (deadline.realtime and deadline.remaining() < 0.5)):
            raise StopIteration
        if max_work is not None and len(hist) * task.nv ** 2 >= max_work:  # the work: iterations x variables^2
            raise StopIteration

    lo, hi = task.box(trust_m)
    constraints = [{"type": "ineq", "fun": lambda u: task.cons(u / sigma),
                    "jac": lambda u: task.cons_jac(u / sigma) / sigma}] if task.has_constraints else []
    res = None
    try:
        res = minimize(lambda u: task.fun(u / sigma), w0, jac=lambda u: task.jac(u / sigma) / sigma, method="SLSQP",
                       bounds=list(zip(lo * sigma, hi * sigma)), constraints=constraints,
                       callback=callback, options={"maxiter": max_iter, "ftol": ftol_s})
        wr = np.asarray(res.x, float) / sigma
        tr = task.fun(wr)
        if tr < best["t"] and task.feasible(wr):
            best.update(w=wr, t=tr)
    except StopIteration:
        pass
    work = len(hist) * task.nv ** 2
    stopped = "the work budget" if max_work is not None and work >= max_work else "the time budget"
    info = {"iterations": int(getattr(res, "nit", 0)) if res is not None else -1,
            "slsqp": str(res.message) if res is not None else f"stopped by {stopped}",
            "evaluations": task.n_eval, "work": work, "vertices": K, "history": hist,
            "constraints": int(task.cons(w0).size)}
    if best["w"] is None:
        return xy0, math.inf, info
    info["hit_trust_box"] = bool(np.any(np.abs(best["w"]) >= trust_m - 1e-3))  # the box edge does not count
    return task.full(best["w"]), float(best["t"]), info


class _SidewaysPolish:
    """The problem :func:`polish_polyline` gives SLSQP: the variables w (nv,) m
    move the interior vertices of ``xy0`` (K, 2) m along their normals ``N``;
    the time (s, with infeasible stretches penalised) and its forward-difference
    gradient (:meth:`fun`, :meth:`jac`; the last point's both cached); the
    clearance of the obstacle discs and the land near the initial path at the
    samples (``n_sub`` pieces per segment) as inequalities with exact
    Jacobians (:meth:`cons`, :meth:`cons_jac`); the search box (:meth:`box`)."""

    def __init__(self, problem, xy0: np.ndarray, free: FreeSpace, n_sub: int, trust_m: float, fd_step_m: float):
        self.problem, self.xy0, self.free, self.fd_step_m = problem, xy0, free, fd_step_m
        K = len(xy0)
        self.V = problem.vehicle.speed
        self.fld = problem.current
        self.t0 = problem.start_time_s
        self.B = _interp_matrix(K, n_sub)
        m = self.B.shape[0]
        self.zs = problem.start[2] + np.linspace(0.0, 1.0, m) * (problem.goal[2] - problem.start[2])
        self.nv = K - 2
        self.N = _normals(xy0)  # (nv, 2)
        self.steady = bool(getattr(self.fld, "steady", True))
        self.n_eval = 0
        self.fr = np.arange(n_sub + 1) / n_sub
        self.zpiece = np.stack([self.zs[i * n_sub:(i + 1) * n_sub + 1] for i in range(K - 1)])  # (K-1, n_sub+1)
        self.cache = {}
        self._near_constraints(trust_m)

    # ------------------------------------------------------------------ the time
    def full(self, w) -> np.ndarray:
        """The polyline (K, 2) m of the sideways moves w."""
        P = self.xy0.copy()
        P[1:-1] += np.asarray(w, float)[:, None] * self.N
        return P

    def samples3(self, Pxy) -> np.ndarray:
        """(..., K, 2) -> (..., m, 3): the samples with their depths."""
        Q = linalg.matmul(self.B, Pxy)
        zz = np.broadcast_to(self.zs, Q.shape[:-1])[..., None]
        return np.concatenate([Q, zz], axis=-1)

    @staticmethod
    def _penalised(tt):
        return tt.time_s + np.where(tt.feasible, 0.0, 1e3 * tt.infeasible_m)

    def seg_times(self, A, Bp):
        """Times (s) of segments A -> Bp (..., K-1, 2) on n_sub pieces (steady field)."""
        Q = A[..., None, :] + self.fr[:, None] * (Bp - A)[..., None, :]
        zz = np.broadcast_to(self.zpiece, Q.shape[:-1])[..., None]
        return self._penalised(travel_time(np.concatenate([Q, zz], -1), self.fld, self.V, t0=self.t0))

    def _f_and_grad_local(self, w):
        """Steady field: a vertex only changes the times of its two segments."""
        P = self.full(w)
        A, Bp = P[:-1], P[1:]
        nA = np.zeros_like(A)
        nA[1:] = self.N  # segment k starts at vertex k (interior from k = 1)
        nB = np.zeros_like(Bp)
        nB[:-1] = self.N  # segment k ends at vertex k + 1
        h = self.fd_step_m
        T = self.seg_times(np.stack([A, A + h * nA, A]), np.stack([Bp, Bp, Bp + h * nB]))
        self.n_eval += 1
        g = (T[1, 1:] - T[0, 1:]) / h + (T[2, :-1] - T[0, :-1]) / h
        return float(T[0].sum()), g

    def _f_and_grad_batch(self, w):
        """Evolving field: a vertex moves every later arrival time, so the
        gradient takes whole perturbed polylines (one batched call)."""
        P = self.full(w)
        batch = np.repeat(P[None], self.nv + 1, axis=0)
        idx = np.arange(self.nv)
        batch[1 + idx, 1 + idx] += self.fd_step_m * self.N
        T = self._penalised(travel_time(self.samples3(batch), self.fld, self.V, t0=self.t0))
        self.n_eval += self.nv + 1
        return float(T[0]), (T[1:] - T[0]) / self.fd_step_m

    def fun(self, w) -> float:
        key = np.asarray(w, float).tobytes()
        if key not in self.cache:
            self.cache.clear()
            self.cache[key] = self._f_and_grad_local(w) if self.steady else self._f_and_grad_batch(w)
        return self.cache[key][0]

    def jac(self, w) -> np.ndarray:
        self.fun(w)
        return self.cache[np.asarray(w, float).tobytes()][1]

    # ------------------------------------------------------------------ the clearance
    def _near_constraints(self, trust_m: float) -> None:
        """The obstacle discs (where moving obstacles are when the vehicle
        passes, at the initial arrival times) and the land samples within
        reach of the initial path: ``pairs`` (sample indices, centre x, y,
        radius m), ``land_idx``."""
        free, xy0, K = self.free, self.xy0, len(self.xy0)
        Q0 = linalg.matmul(self.B, xy0)
        pairs = []
        reach = trust_m + 2.0 * polyline_length(xy0) / (K - 1) + 50.0
        if free.moving:
            arr = travel_time(self.samples3(xy0), self.fld, self.V, t0=self.t0).arrival_s
            st = free.obstacles.at(arr)
            C = np.asarray(st.centres)  # (m, Kobs, 3)
            R = np.asarray(st.inflated_radius(self.problem.k_sigma)) + free.required_m
            for k in range(C.shape[1]):
                near = np.nonzero(np.hypot(Q0[:, 0] - C[:, k, 0], Q0[:, 1] - C[:, k, 1]) < R[:, k] + reach)[0]
                if near.size:
                    pairs.append((near, C[near, k, 0], C[near, k, 1], R[near, k]))
        else:
            for cx, cy, r in free.discs:
                near = np.nonzero(np.hypot(Q0[:, 0] - cx, Q0[:, 1] - cy) < r + reach)[0]
                if near.size:
                    pairs.append((near, cx, cy, r))
        self.pairs = pairs
        self.land_idx = np.zeros(0, dtype=int)
        if free.terrain is not None:
            self.land_idx = np.nonzero(free.land_sd(Q0) < free.required_m + reach)[0]
        self.has_constraints = bool(pairs) or self.land_idx.size > 0

    def cons(self, w) -> np.ndarray:
        Q = linalg.matmul(self.B, self.full(w))
        out = [np.hypot(Q[near, 0] - cx, Q[near, 1] - cy) - r for near, cx, cy, r in self.pairs]
        if self.land_idx.size:
            out.append(self.free.land_sd(Q[self.land_idx]) - self.free.required_m)
        return np.concatenate(out) if out else np.zeros(0)

    def cons_jac(self, w) -> np.ndarray:
        Q = linalg.matmul(self.B, self.full(w))
        N, Bn, free, eps = self.N, self.B[:, 1:-1], self.free, 1.0  # Bn: d sample / d interior vertex
        rows = []
        for near, cx, cy, r in self.pairs:
            dx = Q[near, 0] - cx
            dy = Q[near, 1] - cy
            d = np.maximum(np.hypot(dx, dy), 1e-9)
            # d c / d w_k = grad_p c . (B[j, k] n_k)
            rows.append(Bn[near] * ((dx / d)[:, None] * N[None, :, 0] + (dy / d)[:, None] * N[None, :, 1]))
        if self.land_idx.size:
            q = Q[self.land_idx]
            gx = (free.land_sd(q + [eps, 0]) - free.land_sd(q - [eps, 0])) / (2 * eps)
            gy = (free.land_sd(q + [0, eps]) - free.land_sd(q - [0, eps])) / (2 * eps)
            rows.append(Bn[self.land_idx] * (gx[:, None] * N[None, :, 0] + gy[:, None] * N[None, :, 1]))
        return np.concatenate(rows) if rows else np.zeros((0, self.nv))

    def feasible(self, w) -> bool:
        c = self.cons(w)
        return c.size == 0 or float(c.min()) >= -1e-6

    def box(self, trust_m: float):
        """(lo, hi) (nv,) m: per vertex the interval of sideways moves within
        ``trust_m`` that keeps it in the search box (the box is convex, so
        vertices inside it keep every sample inside it); a vertex already
        outside stays where it is at worst."""
        xy0, N = self.xy0, self.N
        lo = np.full(self.nv, -trust_m)
        hi = np.full(self.nv, trust_m)
        for d, (b0, b1) in enumerate(self.problem.bounds[:2]):
            nd = N[:, d]
            p0 = xy0[1:-1, d]
            with np.errstate(divide="ignore", invalid="ignore"):
                a = (b0 - p0) / nd
                b = (b1 - p0) / nd
            pos = nd > 1e-12
            neg = nd < -1e-12
            lo = np.where(pos, np.maximum(lo, a), np.where(neg, np.maximum(lo, b), lo))
            hi = np.where(pos, np.minimum(hi, b), np.where(neg, np.minimum(hi, a), hi))
        return np.minimum(lo, 0.0), np.maximum(hi, 0.0)


def polish_multilevel(problem, xy, free: FreeSpace, spacing_m: float, levels: int = 3, sample_m: float = 10.0,
                      deadline=None, ftol_s: float = 1e-6, coarse_ftol_s: float = 1e-4,
                      max_work: int | None = None):
    """Coarse-to-fine polish: vertex spacings ``spacing_m * 2**k`` for k =
    levels-1 .. 0 (a coarse polyline fixes the large-scale shape quickly,
    the fine levels converge from there); at each level the pieces between
    constraint samples are at most ``sample_m`` m; a level whose result
    touches its trust box is repeated (at most twice). SLSQP stops when the
    time changes by less than ``ftol_s`` (s) at the finest level,
    ``coarse_ftol_s`` at the others; ``max_work`` (None: no limit) bounds
    the work of all levels together (:func:`polish_polyline`'s unit: the same
    polish on any machine, however busy). Returns (xy, info)."""
    info = {"levels": []}
    used = 0
    L = polyline_length(xy)
    cur = np.asarray(xy, float)
    for k in range(levels - 1, -1, -1):
        sp = spacing_m * 2 ** k
        if sp > L / 3 and k > 0:
            continue
        if deadline is not None and (deadline.expired() or (deadline.realtime and deadline.remaining() < 1.0)):
            info["stopped"] = "time budget"
            break
        if max_work is not None and used >= max_work:
            info["stopped"] = "work budget"
            break
        n_sub = max(2, int(math.ceil(sp / sample_m)))
        for rep in range(3):
            left = None if max_work is None else max_work - used
            if left is not None and left <= 0:
                break
            xy0 = resample_polyline(cur, sp)
            new, T, pi = polish_polyline(problem, xy0, free, n_sub=n_sub, deadline=deadline, trust_m=max(100.0, sp),
                                         ftol_s=ftol_s if k == 0 else coarse_ftol_s, max_work=left)
            used += pi.get("work", 0)
            pi = {kk: v for kk, v in pi.items() if kk != "history"}
            info["levels"].append(dict(pi, spacing_m=sp, time_s=T))
            if math.isfinite(T):
                cur = new
            if not pi.get("hit_trust_box") or not math.isfinite(T):
                break
    info["evaluations"] = sum(lv.get("evaluations", 0) for lv in info["levels"])
    # change between the last two spacings: the polyline's own discretisation estimate
    finals = {}
    for lv in info["levels"]:
        if math.isfinite(lv["time_s"]):
            finals[lv["spacing_m"]] = lv["time_s"]
    sps = sorted(finals)
    if len(sps) >= 2:
        info["level_diff_rel"] = abs(finals[sps[0]] - finals[sps[1]]) / finals[sps[0]]
    return cur, info


# --------------------------------------------------------------------------- planner


class ReferencePlanner(PathPlannerBase):
    """Near-exact time-optimal path: lattice Dijkstra + SLSQP polish (+ a
    second lattice as a check, + optional casadi refinement).

    Parameters
    ----------
    h_m : float
        Lattice spacing, m.
    radius : int
        Stencil radius: moves (i, j) with max(|i|, |j|) <= radius, gcd 1
        (3: 32, 4: 48, 5: 80 neighbours).
    sub_m : float
        Longest sub-piece of a lattice edge for its time quadrature, m.
    margin_m : float
        Clearance kept beyond the problem's ``clearance_m`` (m), so that
        rounding the corners and sampling never touch land or an obstacle.
    polish : bool
        Polish the lattice path with SLSQP (False: the pure lattice path).
    polish_spacing_m : float
        Vertex spacing of the polished polyline, m.
    polish_work : int
        The polish's work budget per lattice: SLSQP iterations times the
        polyline's variables squared, over all its levels (0: none; the polish
        then converges, or the cap stops it, so a busy machine gets another
        path). LOP-P's rescue sets one.
    check : bool
        Solve again on a second lattice (``check_h_m``, ``check_radius``) and
        report the difference as the discretisation bound.
    check_h_m : float
        Spacing of the check lattice, m.
    check_radius : int
        Stencil radius of the check lattice.
    check_spacing_m : float
        Vertex spacing of the check run's polish, m.
    refine : bool
        Try the casadi planner (through the registry) warm-started from the
        result; keep its path only if valid and faster (it adds the depth
        dimension; see the module docstring).
    refine_spec : str
        Registry spec of the refining planner ("casadi:n_nlp=100,obj_scale=1,end_turns=false": the
        settings the reference was checked with against an independent level-set
        solver; the casadi planner's own defaults are tuned for the chain's CPU).
    time_dependent : str
        "auto" (evolving field or moving obstacles), "yes" or "no": which
        Dijkstra the lattice uses.
    step_m : float
        Sample spacing of the returned path, m.
    max_nodes : int
        The work (and memory) budget: lattice nodes per lattice; a box that
        would need more gets a coarser spacing (``info["h_m"]``).
    """

    name = "reference"
    summary = ("near-exact time-optimal path: lattice Dijkstra (time-dependent if needed) + SLSQP polish "
               "+ casadi 3-D refinement")
    notes = ("2-D at the start's depth (depth linear along the track; a depth-layered field is only seen at "
             "that depth by the lattice); the lattice picks the corridor, the polish is local to it; "
             "info['bound_rel'] is an estimate from two resolutions, not a proof; moving obstacles: the "
             "polish keeps clear of them where they are at the lattice path's arrival times; "
             "only the casadi refinement (refine=true, default) uses depth to pass spherical obstacles")

    def __init__(self, h_m: float = 25.0, radius: int = 4, sub_m: float = 25.0, margin_m: float = 2.0,
                 polish: bool = True, polish_spacing_m: float = 20.0, polish_work: int = 0,
                 check: bool = True,
                 check_h_m: float = 35.0, check_radius: int = 5, check_spacing_m: float = 30.0,
                 refine: bool = True,
                 refine_spec: str = REFINE_SPEC, time_dependent: str = "auto", step_m: float = 5.0,
                 max_nodes: int = 250_000):
        self.h_m = h_m
        self.radius = radius
        self.sub_m = sub_m
        self.margin_m = margin_m
        self.polish = polish
        self.polish_spacing_m = polish_spacing_m
        self.polish_work = polish_work
        self.check = check
        self.check_h_m = check_h_m
        self.check_radius = check_radius
        self.check_spacing_m = check_spacing_m
        self.refine = refine
        self.refine_spec = refine_spec
        self.time_dependent = time_dependent
        self.step_m = step_m
        self.max_nodes = max_nodes

    work_unit = "lattice nodes"
    work_param = "max_nodes"
    evaluation_unit = "polish evaluations"
    params = {
        "h_m": Param("float", 0.5, 1e5, doc="lattice spacing, m"),
        "radius": Param("int", 1, 8, doc="stencil radius (4: 48 moves)"),
        "sub_m": Param("float", 0.1, 1e5, doc="longest sub-piece of an edge's time quadrature, m"),
        "margin_m": Param("float", 0.0, 1e4, doc="clearance kept beyond the problem's, m"),
        "polish": Param("bool", doc="polish the lattice path with SLSQP"),
        "polish_spacing_m": Param("float", 0.5, 1e5, doc="vertex spacing of the polished polyline, m"),
        "polish_work": Param("int", 0, 10**12, doc="the polish's work budget per lattice: SLSQP iterations "
                                                   "x variables^2 (0: none)"),
        "check": Param("bool", doc="solve again on a second lattice (the discretisation bound)"),
        "check_h_m": Param("float", 0.5, 1e5, doc="spacing of the check lattice, m"),
        "check_radius": Param("int", 1, 8, doc="stencil radius of the check lattice"),
        "check_spacing_m": Param("float", 0.5, 1e5, doc="vertex spacing of the check run's polish, m"),
        "refine": Param("bool", doc="refine with the refine_spec planner (casadi)"),
        "refine_spec": Param("str", doc="path planner spec of the refinement"),
        "time_dependent": Param("str", choices=("auto", "yes", "no"), doc="time-dependent Dijkstra"),
        "step_m": Param("float", 0.1, 1e4, doc="sample spacing of the returned path, m"),
        "max_nodes": Param("int", 100, 100_000_000, doc="lattice nodes per lattice: the work and memory budget "
                                                         "(a bigger box gets a coarser spacing)"),
    }

    def _check_param_rules(self):
        if self.refine:
            from planners.registry import SpecError, make

            try:
                make("path", self.refine_spec)
            except SpecError as exc:
                return "refine_spec", str(exc)
        return None

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _fits(term, seconds: float) -> bool:
        """May an optional stage run? In real-time mode when ``seconds`` of the
        deadline are left; otherwise always, unless the cap has been reached."""
        return term.remaining() > seconds if term.realtime else not term.expired()

    def _track(self, problem, xy, radius_m):
        """Dense 3-D samples of a 2-D polyline with rounded corners."""
        return to_3d(fillet_polyline(xy, radius_m, step_m=self.step_m), problem.start[2], problem.goal[2])

    def _judge(self, problem, xy, radius_m):
        """(samples, the value that ranks them: the time, or in the energy-optimal
        mode the objective at the best speeds (s), violation)."""
        S = self._track(problem, xy, radius_m)
        if _objective_mode(problem):
            res = path_result(problem, S)
            return S, res.cost - DEFAULT_PENALTY_S_PER_M * res.violation, res.violation
        ev = evaluate_paths(problem, S[None])
        return S, float(ev.time_s[0]), float(ev.violation[0])

    def _solve_one(self, problem, h, radius, spacing, free, turn_r, deadline, td, lead=None):
        """Lattice + polish on one lattice: dict with the candidates. ``lead``:
        (the problem from the end of a straight lead-in along the vehicle's
        heading, the lead-in's start (2,)): the lattice and the polish plan
        from its end, and every candidate is judged from the start with it."""
        out = {"h_m": h, "radius": radius, "polish_spacing_m": spacing}
        search, head = (problem, None) if lead is None else lead
        with_lead = (lambda xy: xy) if head is None else (lambda xy: np.vstack([head, xy]))  # noqa: E731
        lp = lattice_shortest_path(search, h=h, radius=radius, sub_m=self.sub_m, margin_m=self.margin_m,
                                   deadline=deadline, time_dependent=td)
        if lp is None:
            return None
        S, T, viol = self._judge(problem, with_lead(lp.points), turn_r)
        out.update(lattice=lp, lattice_samples=S, lattice_time_s=T, lattice_violation=viol,
                   lattice_seconds=lp.seconds, angular_bound=lp.angular_bound, nodes=lp.n_nodes,
                   edges=lp.n_edges)
        out["best"] = (S, T, viol, "lattice")
        if self.polish and self._fits(deadline, 1.0):
            t1 = time.perf_counter()
            xy, pinfo = polish_multilevel(search, lp.points, free, spacing, deadline=deadline,
                                          max_work=self.polish_work or None)
            Sp, Tq, vp = self._judge(problem, with_lead(xy), turn_r)
            out.update(polish_seconds=time.perf_counter() - t1, polish=pinfo,
                       polished_time_s=Tq, polished_violation=vp)
            if vp <= PathResult.VALID_TOL and (Tq < T or viol > PathResult.VALID_TOL):
                out["best"] = (Sp, Tq, vp, "polished")
        return out

    # ------------------------------------------------------------------ plan
    def _straight(self, problem, status: Status, message: str, deadline=None) -> PathResult:
        """The straight line start -> goal, judged honestly by the shared
        evaluation: ``status`` when it is invalid, valid when it is."""
        S = to_3d(np.array([problem.start[:2], problem.goal[:2]]), problem.start[2], problem.goal[2])
        res = path_result(problem, S)  # its message: the straight line's own verdict
        if not res.valid:
            res.status = status
        res.message = f"{message} ({'valid' if res.valid else res.message})"
        if deadline is not None and deadline.cap_hit:
            res.stopped_by = "wall_clock"
        return res

    def _lattice_h(self, problem, h: float, node_limit: int) -> float:
        """The lattice spacing (m): ``h``, enlarged when the box would need
        more than ``node_limit`` nodes (the work and memory bound)."""
        (x0, x1), (y0, y1) = problem.bounds[0], problem.bounds[1]
        n = (math.floor((x1 - x0) / h) + 1) * (math.floor((y1 - y0) / h) + 1)
        if node_limit <= 0 or n <= node_limit:
            return h
        return h * math.sqrt(n / node_limit) * 1.01

    def _plan(self, problem, deadline, rng, seed, warm_start):
        zs = (min(problem.start[2], problem.goal[2]), max(problem.start[2], problem.goal[2]))
        free = FreeSpace(problem, margin_m=self.margin_m, z_lo=zs[0], z_hi=zs[1])
        bare = FreeSpace(problem, margin_m=0.0, z_lo=zs[0], z_hi=zs[1])
        for nm in ("start", "goal"):
            p = getattr(problem, nm)
            if not bare.points_free(p[None, :2])[0]:
                return self._straight(problem, Status.INFEASIBLE,
                                      f"the {nm} lies inside the clearance of land or an obstacle")
        td = {"auto": None, "yes": True, "no": False}[self.time_dependent]
        h_main, h_check, turn_r, info = self._setup(problem, deadline)
        lead = heading_lead_in(problem, bare, turn_r)
        if lead is not None:
            info["lead_in_m"] = math.dist(lead[0].start, problem.start)
        if deadline.expired():
            return self._straight(problem, Status.TIMEOUT, "the wall-clock cap ended the set-up; straight line "
                                  "attached", deadline)
        try:
            main = self._solve_one(problem, h_main, self.radius, self.polish_spacing_m, free, turn_r, deadline,
                                   td, lead)
        except TimeoutError as exc:
            return self._straight(problem, Status.TIMEOUT, f"{exc}; straight line attached", deadline)
        if main is None:
            return self._straight(problem, Status.INFEASIBLE,
                                  "no lattice path reaches the goal (enclosed by land/obstacles, or a current "
                                  "the vehicle cannot beat); straight line attached", deadline)
        runs, timed_out = self._with_check(problem, main, h_check, free, turn_r, deadline, td, lead)
        S, T, viol, stage = self._best_candidate(runs, info)
        bound = self._discretisation_bound(runs, info, T, stage)
        gain = 0.0
        if self.refine and self._fits(deadline, 1.0):
            info["refine"] = self._refine(problem, S, T, viol, deadline, seed)
            if info["refine"].get("kept"):
                T_ref = info["refine"]["time_s"]
                gain = (T - T_ref) / T
                S, T, viol, stage = info["refine"].pop("samples"), T_ref, 0.0, "refined"
                info["refine_gain_rel"] = gain
                bound = gain if not math.isfinite(bound) else max(bound, gain)
                info["bound_rel"] = bound
        info["stage"] = stage
        if timed_out:
            deadline.cap_hit = True
        return self._result(problem, runs, S, T, viol, stage, gain, bound, timed_out, info, deadline)

    def _setup(self, problem, deadline):
        """(main lattice spacing m, check lattice spacing m, turn radius m,
        info): the spacings within the node budget, the memory the lattice
        takes checked, the fastest current on it bounding the turn radius."""
        V = problem.vehicle.speed
        node_limit = deadline.work_limit(self.max_nodes)
        h_main = self._lattice_h(problem, self.h_m, node_limit)
        h_check = self._lattice_h(problem, self.check_h_m, node_limit)
        grid = Grid.over(problem.bounds, h_main, float(problem.start[2]))
        check_memory(f"{self.name}.max_nodes", f"a lattice of {grid.n} nodes", grid.n * _BYTES_PER_NODE,
                     "lower max_nodes (the lattice then gets a coarser spacing)")
        c_max = current_speed_bound(problem.current, grid, (problem.start_time_s,
                                                            problem.start_time_s + 4 * problem.distance_m / V))
        turn_r = min_turn_radius(V + problem.corner_margin_m_s, c_max, problem.vehicle.max_yaw_rate)
        return h_main, h_check, turn_r, {"turn_radius_m": turn_r, "c_max_mps": c_max, "h_m": h_main,
                                         "check_h_m": h_check}

    def _with_check(self, problem, main: dict, h_check: float, free, turn_r, deadline, td, lead):
        """(the runs: the main one and, when ``check`` and time allow, the
        check lattice's; whether the check was skipped for lack of time)."""
        runs = [main]
        if not self.check:
            return runs, False
        if not self._fits(deadline, 2.0):
            return runs, True
        try:
            chk = self._solve_one(problem, h_check, self.check_radius, self.check_spacing_m, free,
                                  turn_r, deadline, td, lead)
        except TimeoutError:
            return runs, True
        if chk is not None:
            runs.append(chk)
        return runs, False

    @staticmethod
    def _best_candidate(runs: list, info: dict):
        """(samples, time s, violation, stage) of the best candidate of all
        runs (valid first, then time + 1000 x violation); the runs' figures
        go to ``info``."""
        cands = [r["best"] for r in runs]
        cands.sort(key=lambda c: (c[2] > PathResult.VALID_TOL, c[1] + 1e3 * c[2]))
        info.update({f"run{i}": {k: v for k, v in r.items() if k not in ("lattice", "lattice_samples", "best")}
                     for i, r in enumerate(runs)})
        return cands[0]

    @staticmethod
    def _discretisation_bound(runs: list, info: dict, T: float, stage: str) -> float:
        """The relative bound on the answer's distance from the optimum (nan:
        the budget left no second resolution): from the two lattices and the
        polish's two finest spacings when the polish ran, else the stencil's
        angular bound and the two lattices."""
        main = runs[0]
        info["lattice_time_s"] = main["lattice_time_s"]
        info["angular_bound_rel"] = main["angular_bound"]
        if len(runs) == 2:
            a, b = main["best"][1], runs[1]["best"][1]
            info["resolution_diff_rel"] = abs(a - b) / min(a, b)
            info["lattice_diff_rel"] = abs(main["lattice_time_s"] - runs[1]["lattice_time_s"]) / \
                min(main["lattice_time_s"], runs[1]["lattice_time_s"])
        polished = "polished_time_s" in main and main.get("polished_violation", 1.0) <= PathResult.VALID_TOL
        if polished:
            # the polish ran: its two finest spacings and the second solution bound the answer;
            # if the lattice path won, the polish could not improve on it (a local optimum)
            info["level_diff_rel"] = main.get("polish", {}).get("level_diff_rel", math.nan)
            evidence = [info.get("resolution_diff_rel", math.nan), info["level_diff_rel"]]
            if stage == "lattice":
                evidence.append(abs(main["polished_time_s"] - T) / T)
        else:
            evidence = [main["angular_bound"], info.get("lattice_diff_rel", math.nan)]
        evidence = [e for e in evidence if math.isfinite(e)]
        bound = max(evidence) if evidence else math.nan  # nan: the budget left no second resolution
        info["bound_rel"] = bound
        return bound

    def _result(self, problem, runs, S, T, viol, stage, gain, bound, timed_out, info, deadline) -> PathResult:
        """The answer judged by the shared evaluation, with a message naming
        its stage, the lattice, the refinement and the bound."""
        main = runs[0]
        lat = main["lattice"]
        msg = (f"{stage} path {T:.2f} s; lattice {lat.info['stencil']}-neighbour h={lat.h:g} m ({lat.mode}) "
               f"{main['lattice_time_s']:.2f} s; "
               + (f"{self.refine_spec} refinement -{100 * gain:.3g} %; " if stage == "refined" else "")
               + (f"discretisation bound {100 * bound:.3g} %" if math.isfinite(bound)
                  else "discretisation bound unknown (no second resolution within the budget)")
               + ("" if viol <= PathResult.VALID_TOL else "; the path violates a constraint")
               + ("; check lattice skipped (time budget)" if timed_out else ""))
        res = path_result(problem, S, message=msg, info=info,
                          evaluations=sum(r.get("polish", {}).get("evaluations", 0) for r in runs))
        if not res.valid and deadline.cap_hit:
            res.status = Status.TIMEOUT
        res.work_done = int(sum(r.get("nodes", 0) for r in runs))
        return res

    def _refine(self, problem, S, T, viol, deadline, seed) -> dict:
        """Run the refining planner warm-started from samples S; robust to its failure."""
        try:
            from planners.registry import make

            warm = path_result(problem, S)
            p = make("path", self.refine_spec)
            cap = max(deadline.remaining() - (0.5 if deadline.realtime else 0.0), 0.05)
            res = p.plan(problem, deadline.stage(cap), seed=seed, warm_start=warm)
            value = res.cost - DEFAULT_PENALTY_S_PER_M * res.violation if _objective_mode(problem) else \
                res.travel_time_s  # what ranks the candidates (see _judge)
            out = {"spec": self.refine_spec, "status": str(res.status), "time_s": value,
                   "valid": res.valid, "message": res.message}
            if res.valid and value < T - 1e-6 and res.samples is not None:
                out.update(kept=True, samples=np.asarray(res.samples))
            else:
                out["kept"] = False
            return out
        except Exception as exc:  # the refining planner is optional
            return {"spec": self.refine_spec, "kept": False, "error": f"{type(exc).__name__}: {exc}"}
