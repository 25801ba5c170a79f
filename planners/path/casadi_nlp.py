"""Time-optimal refinement of a B-spline path: a nonlinear programme solved
with IPOPT through casadi.

Decision variables: the interior control points of a clamped cubic B-spline
(``n_ctrl``, default 12; start and goal fixed) and, lifted, the path's
``n_nlp`` samples, all in search-box units (``x = lo + w (hi - lo)``,
w in [0, 1]: the box and the depth band are simple bounds, and the spline
stays inside them by the convex-hull property). Linear equalities tie the
samples to the spline, ``P = B C``; every nonlinear term involves a few
neighbouring samples only, so IPOPT's exact Hessian is sparse and cheap.

For each piece ``d = P_{k+1} - P_k``, with the current ``c`` taken at its
midpoint (the symbolic field ``casadi_velocity``), the shared travel-time
law with crabbing reads

    c_par = c.d / |d|,  c_perp^2 = |c|^2 - c_par^2,
    dt = |d| / (c_par + sqrt(V^2 - c_perp^2))
       = |d|^2 / (c.d + sqrt((V^2 - |c|^2) |d|^2 + (c.d)^2))      (no sqrt of |d|)

Objective: the travel time ``sum dt`` (steady fields). Time-varying fields:
one time variable per sample, ``t_{k+1} = t_k + dt_k`` with the current of
piece k taken at its midpoint time ``(t_k + t_{k+1}) / 2`` (equality
constraints), objective ``t_end - t_0``. Moving obstacles are taken where
they are at the initial guess's arrival times (fixed per sample).

Speed as a decision (issue 28; a vehicle with a speed range): one more
variable per piece, its through-water speed V_k within [v_min, v_max] (box
units), which the law above crabs with; the objective is then the problem's
(:class:`models.energy.Objective`): ``a T + b sum P(V_k) dt_k / P_ref``,
the power law or table as casadi expressions. The answer's speeds are
polished for its geometry (:func:`planners.path.evaluation.best_speeds`).

Constraints (with the margins ``crab_margin``, ``yaw_margin``,
``pitch_margin`` and ``safety_m`` so the judge at the problem's own
sampling agrees):

- crabbing possible: ``c_perp <= crab_margin V`` and ground speed
  ``>= 0.1 V`` (the law's crawl floor is 0.05 V); left out when the fastest
  current on the box cannot violate them;
- sample spacing within [min_spacing, max_spacing] times the average;
- obstacles, at samples and chord midpoints (those that start near obstacle j):
  ``|P - o_j| >= sqrt(R_j^2 + (s_max / 4)^2) + safety_m`` with
  ``R_j = radius_j + k_sigma sigma_j + clearance_m`` and s_max the longest
  allowed chord, so no chord between checked points enters ``R_j``;
- coast, at the same points: ``terrain.casadi_signed_distance()(x, y) >=
  clearance_m + safety_m + s_max / 10``;
- yaw rate: the turn between consecutive pieces (atan2) at most
  ``yaw_margin * max_yaw_rate`` times the time between their midpoints (the
  judge's discrete yaw rate);
- pitch ``|dz| <= tan(pitch_margin * max_pitch) * horizontal length`` per piece;
- depth band and search box: bounds on the control points and samples.

The initial guess is the warm start's remainder (from ``problem.start``)
re-fitted by least squares onto the NLP's basis (``firefly>casadi`` is the
refinement chain), or, without one, the best of a few straight and bowed
paths by the shared evaluation. IPOPT's wall/CPU limits come from the time
budget; its return status maps onto Status (see :func:`ipopt_status`). The final
answer is re-judged by :func:`evaluate_paths` at the problem's sampling (the
shared verdict: the NLP's own constraints are only a means); if it is not
better (:func:`planners.base.better`: invalid, or slower), the better of the
input paths (the warm start, its fit onto the NLP's spline) is returned with
its own status, ``info["source"]`` says which and the message why.

Determinism: IPOPT stops on its iteration budget (``max_iter``) under the
wall-clock cap, so the same problem and settings give the same answer on one
machine whatever its load (unless the cap binds). Outside our control: IPOPT's
linear solver (MUMPS) and the BLAS it calls (casadi's own OpenBLAS, whose
kernels are picked per CPU: ``OPENBLAS_CORETYPE``), and the C library's
``exp``/``atan2``/``sqrt`` in casadi's expression evaluation, may round
differently on another CPU or build, and IPOPT's iterates can amplify such a
last-bit difference (another local solution in rare cases); the answer is
always re-judged by the shared evaluation, whose bits are fixed.
"""
from __future__ import annotations

import math
import time
from collections import OrderedDict

import numpy as np

from models import linalg
from models.spline import basis_matrix
from planners.base import (
    Param,
    PathPlannerBase,
    PathProblem,
    PathResult,
    Status,
    better,
)
from planners.path.candidates import (
    path_family,
    pin_start_heading,
    search_box,
    start_heading,
)
from planners.path.evaluation import evaluate_paths, path_result
from planners.path.infeasibility import labelled_if_evidently_infeasible
from planners.path.warm_start import fit_control_points, warm_start_candidate

__all__ = ["CasadiPlanner", "ipopt_status", "ipopt_stopped_by"]

#: IPOPT return status -> how the search ended.
_CONVERGED = {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Feasible_Point_Found",
              "Search_Direction_Becomes_Too_Small"}
_TIME_LIMIT = {"Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded"}
_BUDGET = _TIME_LIMIT | {"Maximum_Iterations_Exceeded"}
_INFEASIBLE = {"Infeasible_Problem_Detected"}


def ipopt_status(return_status: str, valid: bool) -> Status:
    """Status of an answer given IPOPT's return status and whether the shared
    evaluation finds the answer valid: a valid answer is valid whatever
    stopped IPOPT; an invalid one is a timeout when a time limit stopped
    IPOPT, infeasible on local infeasibility, else violating (restoration
    failed, the iteration limit, evaluation errors, ...)."""
    if valid:
        return Status.VALID
    if return_status in _TIME_LIMIT:
        return Status.TIMEOUT
    if return_status in _INFEASIBLE:
        return Status.INFEASIBLE
    return Status.VIOLATING


def ipopt_stopped_by(return_status: str) -> str:
    """What ended IPOPT's search (a ``planners.base.STOP_REASONS`` value)."""
    if return_status in _TIME_LIMIT:
        return "wall_clock"
    if return_status == "Maximum_Iterations_Exceeded":
        return "work_budget"
    return "converged"


#: The evaluation that sets the NLP up (the initial guess, its arrival times and time scale). IPOPT's
#: iterates depend on the last bits of its starting point (a 1e-13 change of the guess's arrival times
#: can lead it to another local solution), so the set-up uses the reference evaluation: the same
#: numbers as before the compiled evaluation, for a handful of paths per call.
_SETUP_BACKEND = "numpy"

#: Running estimate of the NLP's set-up wall time per sample, s (builds and the
#: first call's set-up grow with n_nlp); decides whether a budget is too short.
_BUILD_S_PER_SAMPLE = [0.008]


def _deadline_callback_class():
    import casadi as ca

    class DeadlineCallback(ca.Callback):
        """IPOPT iteration callback: asks IPOPT to stop (User_Requested_Stop)
        when the planner's deadline is less than ``reserve_s`` plus two
        iterations (as long as the last one took) away, or when the solve has
        run for its budget (wall-clock or CPU seconds: IPOPT's max_wall_time and
        max_cpu_time, which cannot change once a solver is built). Armed before
        every solve (:meth:`arm`)."""

        def __init__(self, nx: int, ng: int, reserve_s: float = 0.05):
            ca.Callback.__init__(self)
            self.nx, self.ng, self.reserve_s = nx, ng, reserve_s
            self.arm(None, math.inf)
            self.construct("deadline", {})

        def arm(self, deadline, budget_s: float) -> None:
            self.deadline, self.budget_s = deadline, max(float(budget_s), 1e-2)
            self.fired = False
            self.last = None
            self.wall0, self.cpu0 = time.perf_counter(), time.process_time()

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(self.nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(self.ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            over = (time.perf_counter() - self.wall0 >= self.budget_s
                    or time.process_time() - self.cpu0 >= self.budget_s)
            if self.deadline is not None:
                now = self.deadline.elapsed()
                step = 0.0 if self.last is None else now - self.last
                self.last = now
                over = over or self.deadline.remaining() < self.reserve_s + 2.0 * step
            self.fired = over
            return [1 if self.fired else 0]

    return DeadlineCallback


def _DeadlineCallback(nx, ng):  # noqa: N802 (a factory: casadi is imported lazily)
    return _deadline_callback_class()(nx, ng)


#: Built NLP solvers by structure (CasadiPlanner._structure_key), least recently used first: the
#: legs and re-plans of a mission that share a structure reuse one solver with new parameters.
_SOLVERS: OrderedDict = OrderedDict()
_SOLVER_CACHE_SIZE = 8


def _piece_function(velocity, speed, t_window, n_field: int = 0):
    """casadi Function ``(a (3), b (3), t, f) -> (dt (s), (c_perp / V)^2, g / V)`` of one path
    piece a -> b (m) by the crabbing law, the current taken at the midpoint at time t (s);
    ``velocity(x, y, z, t, t_window, f)`` is the field's symbolic current, f its ``n_field``
    parameters. ``speed`` None: the speed V (m/s) is a fifth input ``v`` (a speed per piece)."""
    import casadi as ca

    a = ca.SX.sym("a", 3)
    b = ca.SX.sym("b", 3)
    t = ca.SX.sym("t")
    f = ca.SX.sym("f", n_field)
    ins, names = [a, b, t, f], ["a", "b", "t", "f"]
    if speed is None:
        speed = ca.SX.sym("v")
        ins, names = ins + [speed], names + ["v"]
    d = b - a
    m = 0.5 * (a + b)
    c = velocity(m[0], m[1], m[2], t, t_window, f)
    V2 = speed * speed
    cd = ca.dot(c, d)
    dd = ca.dot(d, d) + 1e-12
    cc = ca.dot(c, c)
    arg = ca.fmax((V2 - cc) * dd + cd * cd, 1e-9 * V2 * dd)
    den = cd + ca.sqrt(arg)  # = g |d|
    outs = [dd / ca.fmax(den, 1e-9), (cc * dd - cd * cd) / (V2 * dd), den / (speed * ca.sqrt(dd))]
    return ca.Function("piece", ins, outs, names, ["dt", "crab", "g"])


def _lamb_template(field, cx, cy, g, r):
    """A steady LambVortexField with the layers of ``field`` whose vortex numbers are the
    casadi symbols (or numbers) cx, cy, g, r: its ``casadi_velocity`` is the field's
    expression with those numbers as parameters."""
    from models.ocean import LambVortexField

    tpl = object.__new__(LambVortexField)
    for name in ("gamma", "depth_range", "n_layers", "depth_variation", "update_rate", "centre_step_m",
                 "radius_step_m", "strength_step", "peak_speed_cap", "seed"):
        object.__setattr__(tpl, name, getattr(field, name))
    n = len(cx)
    centres = np.empty((n, 2), dtype=object)
    centres[:, 0], centres[:, 1] = cx, cy
    object.__setattr__(tpl, "centres", centres)
    object.__setattr__(tpl, "strengths", np.array(g, dtype=object))
    object.__setattr__(tpl, "radii", np.array(r, dtype=object))
    object.__setattr__(tpl, "evolve", False)
    object.__setattr__(tpl, "_snapshots", [])
    object.__setattr__(tpl, "_snapshots_table", [])
    if field.layered:  # the layer structure stays the field's own (numbers of the expressions)
        tpl.__dict__["layer_depths"] = field.layer_depths
        tpl.__dict__["_layer_offsets"] = field._layer_offsets
    return tpl


def _frozen_lamb_numbers(base, t: float):
    """The vortex numbers (cx, cy, g, r lists) LambVortexField.casadi_velocity blends for a
    field frozen at time t (its time window (t, t)), computed as it computes them."""
    import casadi as ca

    n = len(base.radii)
    if not base.evolve:
        return (list(base.centres[:, 0]), list(base.centres[:, 1]), list(base.strengths), list(base.radii))
    period = base.update_period_s
    k_lo = int(math.floor(max(t, 0.0) / period))
    k_hi = int(math.floor(max(t, 0.0) / period)) + 1
    s = ca.fmin(ca.fmax(ca.fmax(t, 0) / period, k_lo), k_hi)
    cx, cy, g, r = [0] * n, [0] * n, [0] * n, [0] * n
    for k in range(k_lo, k_hi + 1):
        Ck, Gk, Rk = base._snapshot(k)
        wk = ca.fmax(0, 1 - ca.fabs(s - k))
        for i in range(n):
            cx[i] += wk * Ck[i, 0]
            cy[i] += wk * Ck[i, 1]
            g[i] += wk * Gk[i]
            r[i] += wk * Rk[i]
    return tuple([float(v) for v in lst] for lst in (cx, cy, g, r))


def _field_parameters(field):
    """How the NLP sees the current: ``(key, velocity(x, y, z, t, t_window, f), values)``.

    A steady Lamb-Oseen field, or a snapshot (FrozenField) of any Lamb-Oseen
    field — the belief after a current update — enters with its vortex
    numbers (and the snapshot's gain and bias) as parameters, so that a new
    snapshot of the same field keeps the NLP's structure; any other field
    enters with its own numbers as constants (its key is the object itself)."""

    from models.ocean import FrozenField, LambVortexField

    if type(field) is FrozenField and type(field.base) is LambVortexField and len(field.base.radii):
        base = field.base
        n = len(base.radii)
        cx, cy, g, r = _frozen_lamb_numbers(base, float(field.t_freeze))

        def velocity(x, y, z, t, t_window, f):
            tpl = _lamb_template(base, [f[i] for i in range(n)], [f[n + i] for i in range(n)],
                                 [f[2 * n + i] for i in range(n)], [f[3 * n + i] for i in range(n)])
            c = tpl.casadi_velocity(x, y, z, t, None)
            return f[4 * n] * c + f[4 * n + 1:4 * n + 4]  # FrozenField: scale * c + bias

        values = np.concatenate([cx, cy, g, r, [float(field.scale)], np.asarray(field.bias, float)])
        key = ("frozen-lamb", id(base) if base.layered else None, n, base.layered, float(base.gamma))
        return key, velocity, values, base
    if type(field) is LambVortexField and not field.evolve and len(field.radii):
        n = len(field.radii)

        def velocity(x, y, z, t, t_window, f):
            tpl = _lamb_template(field, [f[i] for i in range(n)], [f[n + i] for i in range(n)],
                                 [f[2 * n + i] for i in range(n)], [f[3 * n + i] for i in range(n)])
            return tpl.casadi_velocity(x, y, z, t, None)

        values = np.concatenate([field.centres[:, 0], field.centres[:, 1], field.strengths, field.radii])
        key = ("lamb", id(field) if field.layered else None, n, field.layered, float(field.gamma))
        return key, velocity, values, field

    def constant(x, y, z, t, t_window, f):
        return field.casadi_velocity(x, y, z, t, t_window)

    return ("field", id(field)), constant, np.zeros(0), field


class _Constraints:
    """The NLP's constraint rows g (casadi expressions) with their bounds, in the order added."""

    def __init__(self):
        self.g, self.lbg, self.ubg = [], [], []

    def add(self, expr, lb: float, ub: float) -> None:
        import casadi as ca

        e = ca.vec(expr)
        self.g.append(e)
        self.lbg.extend([lb] * e.numel())
        self.ubg.extend([ub] * e.numel())


class CasadiPlanner(PathPlannerBase):
    """IPOPT (casadi) refinement of a B-spline path: minimum time in the
    current under obstacle, coast, yaw-rate, pitch, depth and box constraints.

    Parameters
    ----------
    n_ctrl : control points of the NLP's spline, start and goal included (12).
    n_nlp : samples along the path inside the NLP (64; the build of the NLP and each
        iteration grow with it: 64 reaches the reference within 0.03 % on the held-out legs,
        100 within 0.01 % at about 1.6 times the CPU).
    max_iter : IPOPT iteration limit (300).
    tol : IPOPT tolerance on the scaled problem (1e-8).
    safety_m : extra clearance kept from obstacles and land inside the NLP, m (2).
    crab_margin : c_perp <= crab_margin * V (0.98).
    yaw_margin, pitch_margin : fractions of the limits the NLP may use (0.9, 0.95).
    min_spacing, max_spacing : bounds of the NLP's sample spacing as fractions of the
        average (0.2, 2.5): no hooks of the spline hidden between samples, no long
        chords cutting obstacles (their radii grow by the chord's half-length).
    obstacle_reach : an obstacle constrains the samples whose initial guess lies within
        its inflated radius + this fraction of the start-goal distance (0.3).
    mu_init : IPOPT's initial barrier parameter (0.1).
    obj_scale : IPOPT's objective scaling factor (3): the objective (the travel time over
        the time scale T0, about 1) against the barrier terms of some 500 inequality rows;
        at 1 IPOPT's first iterations follow the barrier far from a good warm start.
    end_turns : limit the turn inside the first and last pieces, which the turns between
        pieces do not see: the spline's end tangent against the end piece's chord (True).
    hessian : "exact" or "limited-memory" (IPOPT's hessian_approximation).
    penalty_s_per_m : eq. 15 weight used when comparing with the warm start (1000).
    warm_multipliers : a re-plan of a leg this planner solved before (same goal,
        same NLP structure, a warm start given) starts IPOPT from that solve's
        multipliers (``warm_start_init_point``) instead of its own estimates (True).

    The NLP is built once per structure (``_structure_key``: the settings,
    the vehicle, the field and terrain objects, which points each obstacle
    constrains) with every other number a casadi parameter, and cached: legs
    and re-plans of one structure only set new parameters.
    """

    name = "casadi"
    summary = "B-spline NLP solved by IPOPT (casadi): time-optimal refinement"
    notes = ("local method: refines its warm start (firefly>casadi) or the best straight/bowed path; "
             "time-varying fields: one time variable per sample; moving obstacles frozen at the "
             "initial guess's arrival times")
    #: share of a chain's budget in real-time mode (firefly>casadi: firefly 0.6, casadi the rest)
    budget_share = 0.4
    work_unit = "IPOPT iterations"
    work_param = "max_iter"
    evaluation_unit = "IPOPT iterations"
    params = {
        "n_ctrl": Param("int", 4, 500, doc="control points of the NLP's spline (start and goal included)"),
        "n_nlp": Param("int", 4, 10_000, doc="samples along the path inside the NLP"),
        "max_iter": Param("int", 0, 1_000_000, doc="IPOPT iterations: the work budget"),
        "tol": Param("float", 0.0, 1.0, lo_open=True, doc="IPOPT tolerance on the scaled problem"),
        "safety_m": Param("float", 0.0, 1e4, doc="extra clearance inside the NLP, m"),
        "crab_margin": Param("float", 0.0, 1.0, lo_open=True, doc="c_perp <= crab_margin * V"),
        "yaw_margin": Param("float", 0.0, 1.0, lo_open=True, doc="fraction of the yaw-rate limit the NLP may use"),
        "pitch_margin": Param("float", 0.0, 1.0, lo_open=True, doc="fraction of the pitch limit the NLP may use"),
        "min_spacing": Param("float", 0.0, 1.0, lo_open=True, doc="smallest sample spacing / average"),
        "max_spacing": Param("float", 1.0, 100.0, doc="largest sample spacing / average"),
        "obstacle_reach": Param("float", 0.0, 100.0, doc="obstacle constraint reach / leg length"),
        "mu_init": Param("float", 0.0, 1e6, lo_open=True, doc="IPOPT's initial barrier parameter"),
        "obj_scale": Param("float", 0.0, 1e6, lo_open=True, doc="IPOPT's objective scaling factor"),
        "end_turns": Param("bool", doc="limit the turn inside the first and last pieces (the spline's end "
                                       "tangents against the end chords)"),
        "hessian": Param("str", choices=("exact", "limited-memory"), doc="IPOPT's hessian_approximation"),
        "penalty_s_per_m": Param("float", 0.0, 1e12, lo_open=True, doc="eq. 15 weight of the violations, s/m"),
        "warm_multipliers": Param("bool", doc="a re-plan of the same leg and NLP structure starts IPOPT from the "
                                               "last solve's multipliers"),
    }

    def __init__(self, n_ctrl: int = 12, n_nlp: int = 64, max_iter: int = 300, tol: float = 1e-8,
                 safety_m: float = 2.0, crab_margin: float = 0.98, yaw_margin: float = 0.9,
                 pitch_margin: float = 0.95, min_spacing: float = 0.2, max_spacing: float = 2.5,
                 obstacle_reach: float = 0.3,
                 mu_init: float = 0.1, obj_scale: float = 3.0, end_turns: bool = True, hessian: str = "exact",
                 penalty_s_per_m: float = 1000.0,
                 warm_multipliers: bool = True):
        self.n_ctrl = n_ctrl
        self.n_nlp = n_nlp
        self.max_iter = max_iter
        self.tol = tol
        self.safety_m = safety_m
        self.crab_margin = crab_margin
        self.yaw_margin = yaw_margin
        self.pitch_margin = pitch_margin
        self.min_spacing = min_spacing
        self.max_spacing = max_spacing
        self.obstacle_reach = obstacle_reach
        self.mu_init = mu_init
        self.obj_scale = obj_scale
        self.end_turns = end_turns
        self.hessian = hessian
        self.penalty_s_per_m = penalty_s_per_m
        self.warm_multipliers = warm_multipliers
        self._memory: OrderedDict = OrderedDict()  # structure key -> the last solve's (goal, lam_x, lam_g)

    # ------------------------------------------------------------------ initial guess
    def _initial_guess(self, problem: PathProblem, warm: PathResult | None, rng) -> np.ndarray:
        """Control points (n_ctrl, 3) m to start from."""
        lo, hi = search_box(problem)
        if warm is not None:
            C = fit_control_points(warm.samples, self.n_ctrl, problem.start, problem.goal)
            return pin_start_heading(problem, np.clip(C, lo, hi))
        C = pin_start_heading(problem, path_family(problem, self.n_ctrl, 16, rng, uniform_fraction=0.0))
        S = linalg.matmul(basis_matrix(self.n_ctrl, problem.n_samples), C)
        ev = evaluate_paths(problem, S, self.penalty_s_per_m, backend=_SETUP_BACKEND)
        return C[int(np.argmin(np.where(np.isfinite(ev.cost), ev.cost, np.inf)))]

    # ------------------------------------------------------------------ the NLP
    def _build(self, problem: PathProblem, C0: np.ndarray, budget_s: float, deadline=None, max_iter: int = 300,
               warm_from=None):
        """The NLP of ``problem`` from control points C0: ``(solver, args,
        unpack, key)``; ``args`` holds this problem's numbers (the parameter
        vector ``p``, bounds, initial guess) and the solver comes from the
        cache when one of the same structure (``key``) was built before. With a
        warm start (``warm_from``) and a remembered solve of this structure and
        goal, the warm-start solver starts from that solve's multipliers.

        Lifted formulation: besides the control points w, the NLP's samples p
        (box units) are variables tied to the spline by linear equalities
        ``p = (B C(w) - lo) / span``; every nonlinear term then involves a few
        neighbouring samples only, so the exact Hessian is sparse and cheap."""
        d = self._nlp_data(problem, C0)
        key = self._structure_key(problem, d, max_iter)
        warm = self._memory.get(key) if warm_from is not None and self.warm_multipliers else None
        if warm is not None and not np.array_equal(warm[0], problem.goal):
            warm = None
        skey = key + (("warm",) if warm is not None else ())
        entry = _SOLVERS.get(skey)
        if entry is None:
            entry = self._make_solver(problem, d, max_iter, warm=warm is not None)
            _SOLVERS[skey] = entry
            while len(_SOLVERS) > _SOLVER_CACHE_SIZE:
                _SOLVERS.popitem(last=False)
        else:
            _SOLVERS.move_to_end(skey)
        solver, lbg, ubg, stop = entry[:4]
        if stop is not None:
            stop.arm(deadline, budget_s)
        solver._stop_callback = stop
        lo, span, N, n_in = d["lo"], d["span"], self.n_nlp, self.n_ctrl - 2
        fixed = (d["hi"] - lo) <= 0
        w0 = np.clip((C0[1:-1] - lo) / span, 0.0, 1.0)
        p0 = np.clip((d["P0"] - lo) / span, 0.0, 1.0)
        lbw, ubw = np.zeros_like(w0), np.ones_like(w0)
        lbp, ubp = np.zeros_like(p0), np.ones_like(p0)
        lbw[:, fixed] = ubw[:, fixed] = w0[:, fixed]
        lbp[:, fixed] = ubp[:, fixed] = p0[:, fixed]
        lbp[[0, -1]] = ubp[[0, -1]] = p0[[0, -1]]  # start and goal
        flat = lambda a_: a_.reshape(-1, order="F")  # noqa: E731 (casadi's vec is column-major)
        lbx, ubx, x0 = [flat(lbw), flat(lbp)], [flat(ubw), flat(ubp)], [flat(w0), flat(p0)]
        if not d["steady"]:
            lbx.append(np.full(N - 1, d["t0"] / d["T0"]))
            ubx.append(np.full(N - 1, math.inf))
            x0.append(d["t_guess"][1:] / d["T0"])
        if d["speeds"] is not None:  # the pieces' speeds, box units over the speed range
            lbx.append(np.zeros(N - 1))
            ubx.append(np.ones(N - 1))
            x0.append(d["speeds"])
        args = {"x0": np.concatenate(x0), "lbx": np.concatenate(lbx), "ubx": np.concatenate(ubx),
                "lbg": lbg, "ubg": ubg, "p": d["params"]}
        if warm is not None:
            args["lam_x0"], args["lam_g0"] = warm[1], warm[2]

        def unpack(xopt) -> np.ndarray:
            wv = np.asarray(xopt).reshape(-1)[: n_in * 3].reshape(n_in, 3, order="F")
            wv = np.clip(wv, 0.0, 1.0)  # IPOPT may relax bounds by ~1e-8
            return np.concatenate([problem.start[None], lo + wv * span, problem.goal[None]], axis=0)

        def unpack_speeds(xopt):
            """The NLP's speeds at the problem's sampling (m/s per piece), or None (a fixed speed)."""
            if d["speeds"] is None:
                return None
            v_lo, v_hi = problem.vehicle.speed_bounds
            vv = np.clip(np.asarray(xopt).reshape(-1)[-(N - 1):], 0.0, 1.0)
            at = ((np.arange(problem.n_samples - 1) + 0.5) / (problem.n_samples - 1) * (N - 1)).astype(int)
            return v_lo + vv[np.minimum(at, N - 2)] * (v_hi - v_lo)

        unpack.speeds = unpack_speeds
        return solver, args, unpack, key

    def _nlp_data(self, problem: PathProblem, C0: np.ndarray) -> dict:
        """The numbers of one problem's NLP: the initial guess at the NLP's
        samples and its arrival times, the time and length scales, which
        points each obstacle constrains and where it is then, and the
        parameter vector (every number the NLP's expressions read)."""
        veh = problem.vehicle
        V = float(veh.speed)
        lo, hi = search_box(problem)
        span = np.where(hi - lo > 0, hi - lo, 1.0)
        N = self.n_nlp
        P0 = linalg.matmul(basis_matrix(self.n_ctrl, N), C0)
        speeds0 = self._initial_speeds(problem, N)  # box units per NLP piece, or None (a fixed speed)
        V0 = None if speeds0 is None else veh.speed_bounds[0] + speeds0 * np.diff(veh.speed_bounds)[0]
        ev0 = evaluate_paths(problem, P0[None], self.penalty_s_per_m, backend=_SETUP_BACKEND,
                             speeds=None if V0 is None else V0[None])
        t_guess = ev0.arrival_s[0]
        T0 = max(float(ev0.time_s[0]), problem.distance_m / V, 1.0)
        Lh = max(problem.distance_m, 1.0)
        steady = bool(getattr(problem.current, "steady", True))
        t0 = float(problem.start_time_s)
        (bx0, bx1), (by0, by1), _ = problem.bounds
        c_max = problem.current.max_speed((bx0, bx1), (by0, by1), (lo[2], hi[2]), (t0, t0 + 2.0 * T0), n=40)
        c_max = c_max if math.isfinite(c_max) else math.inf
        h = max(Lh, float(ev0.length_m[0])) / (N - 1)  # average spacing, m
        s_max = self.max_spacing * h
        Q0 = np.concatenate([P0, 0.5 * (P0[1:] + P0[:-1])])
        tq = np.concatenate([t_guess, 0.5 * (t_guess[1:] + t_guess[:-1])])
        # obstacles where they are at the initial guess's arrival times, radius grown so that no chord
        # (<= s_max / 2 from a checked point) enters it, at the points whose initial guess is within
        # R + obstacle_reach * distance of the obstacle
        pattern, cen_rows, R2_rows = [], [], []
        obs = problem.obstacles
        if obs is not None and len(obs):
            st = obs.at(tq)
            cen = np.asarray(st.centres)  # (2N-1, K, 3)
            R = np.asarray(st.inflated_radius(problem.k_sigma)) + problem.clearance_m
            R = np.sqrt(R * R + (0.25 * s_max) ** 2) + self.safety_m
            near = np.linalg.norm(Q0[:, None, :] - cen, axis=-1) < R + self.obstacle_reach * Lh
            for j in range(len(obs)):
                ks = tuple(np.nonzero(near[:, j])[0].tolist())
                pattern.append(ks)
                if ks:
                    cen_rows.append(cen[list(ks), j, :].reshape(-1, order="F"))
                    R2_rows.append(R[list(ks), j] ** 2)
        ter = problem.terrain
        land = ter is not None and getattr(ter, "has_land", True)
        field_key, velocity, field_values, field_ref = _field_parameters(problem.current)
        # a path begun on the move: its heading and how far along it the second control point lies at least
        heading = start_heading(problem)
        turn_room = [] if heading is None else [  # the heading, the least lead along it (m), the approach
            heading[0], heading[1], max(0.5 * problem.distance_m / (self.n_ctrl - 1), 1.0),
            float(np.hypot(*problem.start_velocity[:2])), min(float(problem.start_run_m), 1e7)]
        params = np.concatenate([problem.start, problem.goal, lo, span,
                                 [T0, t0, t0 / T0, h * h, Lh * Lh, Lh,
                                  problem.clearance_m + self.safety_m + 0.1 * s_max], field_values]
                                + [v for pair in zip(cen_rows, R2_rows) for v in pair] + [turn_room])
        v_slow = veh.speed_bounds[0]
        return {"lo": lo, "hi": hi, "span": span, "P0": P0, "t_guess": t_guess, "T0": T0, "t0": t0,
                "speeds": speeds0, "steady": steady, "crab": c_max >= min(self.crab_margin, 0.9) * v_slow,
                "pattern": tuple(pattern),
                "land": land, "params": params, "field": (field_key, velocity, field_values.size, field_ref),
                "heading": heading is not None}

    def _initial_speeds(self, problem: PathProblem, N: int):
        """The NLP's first speeds (N - 1,) in box units over the speed range:
        the warm start's (:meth:`_plan` keeps them in ``self._warm_speeds``), else the
        objective's best constant speed in still water; None where the speed is fixed."""
        veh = problem.vehicle
        if not veh.decides_speed:
            return None
        lo, hi = veh.speed_bounds
        warm = getattr(self, "_warm_speeds", None)
        if warm is not None and len(warm):
            at = ((np.arange(N - 1) + 0.5) / (N - 1) * len(warm)).astype(int)
            return np.clip((np.asarray(warm, float)[np.minimum(at, len(warm) - 1)] - lo) / (hi - lo), 0.0, 1.0)
        from models.energy import best_constant_speed

        obj = problem.objective
        v0 = hi if obj is None or not obj.uses_energy else best_constant_speed(veh.energy, obj, veh.cruise_power_w,
                                                                             (lo, hi))
        return np.full(N - 1, (v0 - lo) / (hi - lo))

    def _structure_key(self, problem: PathProblem, d: dict, max_iter: int) -> tuple:
        """What the NLP's expressions are built from, besides its parameters: the
        planner's settings, the vehicle, the current field and the terrain (as
        objects: their numbers are the expressions' constants), the time window
        of a time-varying field, which points each obstacle constrains."""
        veh = problem.vehicle
        window = None if d["steady"] else (d["t0"], d["t0"] + 3.0 * d["T0"])
        return (self.n_ctrl, self.n_nlp, self.tol, self.safety_m, self.crab_margin, self.yaw_margin,
                self.pitch_margin, self.min_spacing, self.max_spacing, self.mu_init, self.obj_scale, self.end_turns,
                self.hessian, int(max_iter),
                float(veh.speed), float(veh.max_yaw_rate), float(veh.max_pitch), d["steady"], d["crab"],
                d["field"][0], window, id(problem.terrain) if d["land"] else None, d["pattern"], d["heading"]) + (
            () if d["speeds"] is None else ("speeds", veh.speed_bounds, veh.energy, problem.objective))

    def _make_solver(self, problem: PathProblem, d: dict, max_iter: int, warm: bool = False):
        """The nlpsol of one structure with every problem number a parameter:
        ``(solver, lbg, ubg, deadline callback, objects kept alive)``; ``warm``:
        IPOPT starts from given multipliers (and a small barrier parameter).

        The variables: the interior control points w and the samples p (box
        units), and in a time-varying field the arrival times tau; the
        constraints, in this order: the samples on the spline, the travel-time
        law (:meth:`_travel_time`), the kinematics (:meth:`_kinematics`), the
        obstacles and the coast (:meth:`_clearance`)."""
        import casadi as ca

        n, N = self.n_ctrl, self.n_nlp
        n_in = n - 2
        prm = ca.SX.sym("prm", d["params"].size)
        start_r, goal_r, lo_r, span_r = prm[0:3].T, prm[3:6].T, prm[6:9].T, prm[9:12].T
        w = ca.SX.sym("w", n_in, 3)
        p = ca.SX.sym("p", N, 3)
        C = ca.vertcat(start_r, ca.repmat(lo_r, n_in, 1) + w * ca.repmat(span_r, n_in, 1), goal_r)  # (n, 3) m
        P = ca.repmat(lo_r, N, 1) + p * ca.repmat(span_r, N, 1)  # (N, 3) m
        x_vars = [ca.vec(w), ca.vec(p)]
        cons = _Constraints()
        cons.add((ca.mtimes(ca.DM(basis_matrix(n, N)), C) - P) / ca.repmat(span_r, N, 1), 0.0, 0.0)  # on the spline
        obj, dt = self._travel_time(problem, d, prm, P, x_vars, cons)
        self._kinematics(problem, d, prm, C, P, dt, cons)
        self._clearance(problem, d, prm, P, cons)
        nlp = {"x": ca.vertcat(*x_vars), "f": obj, "g": ca.vertcat(*cons.g), "p": prm}
        opts = self._ipopt_options(max_iter, warm)
        # the wall-clock and CPU limits of a solve are the deadline callback's (armed per solve): options
        # are fixed when the solver is built, and the solver serves many calls
        stop = _DeadlineCallback(nlp["x"].numel(), nlp["g"].numel())
        opts["iteration_callback"] = stop
        solver = ca.nlpsol("path_nlp", "ipopt", nlp, opts)
        return solver, np.array(cons.lbg), np.array(cons.ubg), stop, (d["field"][3], problem.terrain)

    def _travel_time(self, problem: PathProblem, d: dict, prm, P, x_vars: list, cons: "_Constraints"):
        """The travel-time law per piece (the current at its midpoint, at its
        time): ``(objective, dt)``, the objective the time scaled by T0 and dt
        (N-1, 1) s the pieces' times. A time-varying field adds the arrival
        times tau to ``x_vars`` and ties them to dt; where the current can be
        strong, crabbing must be possible and the ground speed well above the
        crawl floor (both hold everywhere, and are left out, when the fastest
        current on the box is below min(crab_margin, 0.9) V)."""
        import casadi as ca

        N = self.n_nlp
        T0, t0, t0_T0 = prm[12], prm[13], prm[14]
        _, velocity, n_field, _ = d["field"]
        if d["steady"]:
            t_mid = ca.DM.ones(1, N - 1) * t0
            tau = None
            window = None
        else:
            tau = ca.SX.sym("tau", N - 1)  # arrival time / T0 at samples 1..N-1
            x_vars.append(tau)
            tt = ca.vertcat(t0_T0, tau) * T0
            t_mid = (0.5 * (tt[1:] + tt[:-1])).T
            window = (d["t0"], d["t0"] + 3.0 * d["T0"])
        if d["speeds"] is None:
            piece = _piece_function(velocity, float(problem.vehicle.speed), window, n_field).map(N - 1)
            dt, crab, gfrac = (o.T for o in piece(P[:-1, :].T, P[1:, :].T, t_mid, prm[19:19 + n_field]))  # (N-1, 1)
        else:  # a speed per piece, box units over the range
            v_lo, v_hi = problem.vehicle.speed_bounds
            vv = ca.SX.sym("vv", N - 1)
            x_vars.append(vv)
            V = v_lo + vv * (v_hi - v_lo)
            piece = _piece_function(velocity, None, window, n_field).map(N - 1)
            dt, crab, gfrac = (o.T for o in piece(P[:-1, :].T, P[1:, :].T, t_mid, prm[19:19 + n_field], V.T))
        if d["steady"]:
            obj = ca.sum1(dt) / T0
        else:
            cons.add(tau - ca.vertcat(t0_T0, tau[:-1]) - dt / T0, 0.0, 0.0)
            obj = tau[-1] - t0_T0
        objective = problem.objective
        if d["speeds"] is not None and objective is not None and not objective.is_time:
            veh = problem.vehicle
            energy = ca.sum1(veh.energy.casadi_power(V) * dt)  # J
            obj = objective.time * obj + objective.energy * energy / (veh.cruise_power_w * T0)
        if d["crab"]:
            cons.add(crab - self.crab_margin ** 2, -math.inf, 0.0)
            cons.add(gfrac - 0.1, 0.0, math.inf)
        return obj, dt

    def _kinematics(self, problem: PathProblem, d: dict, prm, C, P, dt, cons: "_Constraints") -> None:
        """The sample spacing, the yaw rate at interior samples, the turn onto a
        path begun on the move, the pitch per piece."""
        import casadi as ca

        veh = problem.vehicle
        N = self.n_nlp
        hh, Lh = prm[15], prm[17]
        dd = P[1:, :] - P[:-1, :]
        dh2 = dd[:, 0] ** 2 + dd[:, 1] ** 2
        # sample spacing in [min_spacing, max_spacing] x average: no bunched samples (they would hide
        # sharp hooks of the spline), no long chords (they would cut corners of obstacles and coast)
        cons.add((dh2 + dd[:, 2] ** 2) / hh, self.min_spacing ** 2, self.max_spacing ** 2)
        # yaw rate at interior samples: |turn angle| <= yaw_margin * max_yaw_rate * (time between pieces)
        cross = dd[:-1, 0] * dd[1:, 1] - dd[:-1, 1] * dd[1:, 0]
        dot = dd[:-1, 0] * dd[1:, 0] + dd[:-1, 1] * dd[1:, 1]
        turn = ca.atan2(cross, dot)
        t_turn = 0.5 * (dt[:-1] + dt[1:]) * self.yaw_margin * veh.max_yaw_rate
        cons.add((turn * turn - t_turn * t_turn) * (N * N), -math.inf, 0.0)
        if d["heading"]:
            # a path begun on the move leaves along the vehicle's heading: the second control point on
            # the heading ray (linear), so that the spline's own curvature, held by the constraints
            # above, is the turn (a limit on the first piece's turn alone would depend on the sampling)
            # (at least half the control spacing along it: a shorter lead hides a hook between the
            # first samples), and the turn onto the first piece limited as at any sample
            hx, hy, least = prm[-5], prm[-4], prm[-3]
            lead = C[1, :] - prm[0:3].T
            cons.add((lead[0] * hy - lead[1] * hx) / Lh, 0.0, 0.0)
            cons.add((lead[0] * hx + lead[1] * hy - least) / Lh, 0.0, math.inf)
            # (the verdict's corner rule: ground speed g (the larger of the approach's and the first
            # piece's) times tan(theta / 2) = cross / (l + dot) over half the shorter run, within the limit)
            gb, run_b = prm[-2], prm[-1]
            l0 = ca.sqrt(dh2[0] + 1e-12)
            cross0 = hx * dd[0, 1] - hy * dd[0, 0]
            dot0 = hx * dd[0, 0] + hy * dd[0, 1]
            g0 = ca.fmax(gb, l0 / dt[0])
            room = self.yaw_margin * veh.max_yaw_rate * 0.5 * ca.fmin(run_b, l0) * (l0 + dot0)
            cons.add(((g0 * cross0) ** 2 - room ** 2) / hh, -math.inf, 0.0)
            cons.add((l0 + dot0) / Lh, 0.0, math.inf)
        # the ends: the turn inside the first and last pieces hides from the turns between pieces (a
        # spline leaving its start sideways or backwards and turning round within the first piece). The
        # spline's end tangent (its first or last control leg) against the end piece's chord: an arc turns
        # twice its tangent-chord angle, so that angle within half the turn the limit allows over the
        # piece's time (sin(angle) <= angle: sin^2 |t|^2 |c|^2 = cross^2), the tangent along the chord
        ends = [(C[-1, :] - C[-2, :], dd[-1, :], dt[-1])] if self.end_turns else []
        if self.end_turns and not d["heading"]:  # (a path begun on the move has its own rule above)
            ends.append((C[1, :] - C[0, :], dd[0, :], dt[0]))
        for tangent, chord, dt_end in ends:
            cr = tangent[0] * chord[1] - tangent[1] * chord[0]
            room = 0.5 * self.yaw_margin * veh.max_yaw_rate * dt_end  # rad
            t2, c2 = tangent[0] ** 2 + tangent[1] ** 2, chord[0] ** 2 + chord[1] ** 2
            cons.add((tangent[0] * chord[0] + tangent[1] * chord[1]) / (Lh * ca.sqrt(hh)), 0.0, math.inf)
            cons.add((cr * cr - room * room * t2 * c2) / (Lh * Lh * hh), -math.inf, 0.0)
        # pitch per piece
        tp = math.tan(self.pitch_margin * veh.max_pitch)
        cons.add((dd[:, 2] ** 2 - tp * tp * dh2) / hh, -math.inf, 0.0)

    def _clearance(self, problem: PathProblem, d: dict, prm, P, cons: "_Constraints") -> None:
        """Obstacles (where they are at the initial guess's arrival times) and
        the coast (the terrain's smooth signed-distance interpolant), at the
        samples and chord midpoints; the obstacles' centres and radii^2 come
        from the parameters, the points each constrains from the structure."""
        import casadi as ca

        N = self.n_nlp
        Lh2, Lh, coast_margin = prm[16], prm[17], prm[18]
        Q = ca.vertcat(P, 0.5 * (P[1:, :] + P[:-1, :]))  # samples and chord midpoints
        at = 19 + d["field"][2]
        for ks in d["pattern"]:
            if ks:
                k = len(ks)
                cen = ca.reshape(prm[at:at + 3 * k], k, 3)
                R2 = prm[at + 3 * k:at + 4 * k]
                at += 4 * k
                diff = Q[list(ks), :] - cen
                cons.add((ca.sum2(diff * diff) - R2) / Lh2, 0.0, math.inf)
        if d["land"]:
            sd = problem.terrain.casadi_signed_distance()
            keep = [k for k in range(Q.shape[0]) if k not in (0, N - 1)]
            dist = sd.map(len(keep))(Q[keep, 0].T, Q[keep, 1].T).T
            cons.add((dist - coast_margin) / Lh, 0.0, math.inf)

    def _ipopt_options(self, max_iter: int, warm: bool) -> dict:
        """nlpsol's options: IPOPT quiet, its iteration limit and tolerances;
        ``warm``: from given multipliers with a small barrier parameter."""
        opts = {
            "print_time": False,
            "error_on_fail": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": int(max_iter),
                "tol": float(self.tol),
                "acceptable_tol": 1e-6,
                "acceptable_iter": 5,
                "hessian_approximation": self.hessian,
                "mu_strategy": "adaptive",
                "mu_init": float(self.mu_init),
            },
        }
        if self.obj_scale != 1.0:
            opts["ipopt"]["obj_scaling_factor"] = float(self.obj_scale)
        if warm:
            opts["ipopt"].update({"warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-6,
                                  "warm_start_slack_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6})
        return opts

    # ------------------------------------------------------------------ plan
    @staticmethod
    def _no_time(fallback: PathResult, from_warm: bool) -> PathResult:
        """Too little of the wall-clock cap left to build the NLP: the starting path."""
        if not fallback.valid:
            fallback.status = Status.TIMEOUT
        fallback.stopped_by = "wall_clock"
        fallback.message = (f"no time to build and solve the NLP within the cap; returned the "
                            f"{'warm start' if from_warm else 'initial guess'}'s path ({fallback.message})")
        fallback.info = {**fallback.info, "source": "warm_start" if from_warm else "initial_guess"}
        return fallback

    def _plan(self, problem, deadline, rng, seed, warm_start):
        return labelled_if_evidently_infeasible(problem, self._solve(problem, deadline, rng, warm_start))

    def _solve(self, problem, deadline, rng, warm_start):
        """The NLP's answer (or the starting path when there is no time to build it)."""
        warm = warm_start_candidate(problem, warm_start)
        self._warm_speeds = None if warm is None else warm.speeds
        C0 = self._initial_guess(problem, warm, rng)
        guess = path_result(problem, linalg.matmul(basis_matrix(self.n_ctrl, problem.n_samples), C0),
                            control_points=C0, penalty_s_per_m=self.penalty_s_per_m)
        # what is returned when the NLP's answer is not better by the shared verdict: the better of the
        # input paths (the warm start as given, and its fit onto the NLP's spline, the NLP's start)
        from_warm = warm is not None and not better(guess, warm)
        fallback = warm if from_warm else guess
        if deadline.remaining() < 1.5 * _BUILD_S_PER_SAMPLE[0] * self.n_nlp + 0.05:
            deadline.cap_hit = True
            return self._no_time(fallback, from_warm)
        budget = max(0.9 * deadline.remaining(), 1e-2)
        t_build = deadline.elapsed()
        max_iter = deadline.work_limit(self.max_iter)
        solver, args, unpack, key = self._build(problem, C0, budget, deadline, max_iter, warm_from=warm)
        _BUILD_S_PER_SAMPLE[0] = 0.5 * _BUILD_S_PER_SAMPLE[0] + 0.5 * (deadline.elapsed() - t_build) / self.n_nlp
        sol = solver(**args)
        stats = solver.stats()
        ipopt = str(stats.get("return_status", "unknown"))
        if ipopt == "User_Requested_Stop" and solver._stop_callback is not None and solver._stop_callback.fired:
            ipopt = "Maximum_WallTime_Exceeded"  # our deadline callback stopped it
        if ipopt in _TIME_LIMIT:
            deadline.cap_hit = True
        if ipopt in _CONVERGED:  # the multipliers a re-plan of this leg may start from
            self._memory[key] = (problem.goal.copy(), np.asarray(sol["lam_x"]).ravel(),
                                 np.asarray(sol["lam_g"]).ravel())
            self._memory.move_to_end(key)
            while len(self._memory) > 4:
                self._memory.popitem(last=False)
        C = unpack(sol["x"])
        samples = linalg.matmul(basis_matrix(self.n_ctrl, problem.n_samples), C)
        info = {"ipopt_status": ipopt, "ipopt_iterations": int(stats.get("iter_count", -1)),
                "n_ctrl": self.n_ctrl, "n_nlp": self.n_nlp, "budget_s": budget,
                "initial_cost": guess.cost, "source": "nlp", "warm_multipliers": "lam_x0" in args,
                "time_model": ("steady field" if getattr(problem.current, "steady", True)
                               else "one time variable per sample")}
        res = path_result(problem, samples, control_points=C, evaluations=int(stats.get("iter_count", 0)) + 1,
                          info=info, penalty_s_per_m=self.penalty_s_per_m, speed_hint=unpack.speeds(sol["x"]))
        res.status = ipopt_status(ipopt, res.valid)
        res.stopped_by = ipopt_stopped_by(ipopt)
        res.work_done = int(stats.get("iter_count", 0))
        res.message = f"IPOPT: {ipopt}; " + res.message
        res.history = [guess.cost, res.cost]

        # the shared law is the judge: never return something worse than what we started from
        if better(fallback, res):
            name = ("warm start's" if from_warm else "initial guess's" if warm is None
                    else "initial guess's (the warm start fitted onto the NLP's spline)")
            kept = fallback
            kept.info = {**info, "source": "warm_start" if from_warm else "initial_guess",
                         "nlp_cost": res.cost, "nlp_valid": res.valid}
            kept.evaluations = res.evaluations
            kept.history = res.history
            kept.stopped_by, kept.work_done = res.stopped_by, res.work_done
            kept.status = ipopt_status(ipopt, kept.valid)
            kept.message = (f"IPOPT: {ipopt}; its answer (cost {res.cost:.2f} s, "
                            f"{'valid' if res.valid else 'invalid'}) was not better: returned the {name} path "
                            f"(cost {kept.cost:.2f} s)")
            res = kept
        return res
