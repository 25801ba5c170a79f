"""The planner contract's data: problems, results and status values.

A *problem* (:class:`RouteProblem`, :class:`PathProblem`) holds an instance; a
*result* (:class:`RouteResult`, :class:`PathResult`) is one uniform object with
a :class:`Status` (see :mod:`planners.base` for what each status means and
for the planners and their budgets); :func:`better` is the one rule that
ranks results. This module sits below the shared path
evaluation, which judges PathResults, and below the planner base classes,
which use the evaluation: nothing here imports a planner.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any, ClassVar

import numpy as np

from models.errors import InputError

__all__ = ["Status", "STATUS_MEANINGS", "LEGACY_STATUS", "settled_status", "ProblemError", "RouteProblem",
           "RouteResult", "PathProblem", "PathResult", "to_jsonable", "better", "rank", "path_rank"]


class Status(str, Enum):
    """What a planner's answer is: one value per result, named for what it
    promises (:data:`STATUS_MEANINGS`, printed by ``synchron planners``)."""

    OPTIMAL = "optimal"
    VALID = "valid"
    VIOLATING = "violating"
    TIMEOUT = "timeout"
    INFEASIBLE = "infeasible"
    INVALID_INPUT = "invalid_input"
    ERROR = "error"

    def __str__(self) -> str:  # print as the plain value
        return self.value

    @property
    def has_valid_answer(self) -> bool:
        """A valid answer is attached (``optimal`` or ``valid``)."""
        return self in (Status.OPTIMAL, Status.VALID)

    @classmethod
    def parse(cls, value) -> "Status":
        """The status named ``value``: today's names, or a name of an earlier
        version (:data:`LEGACY_STATUS`: ``exact`` is ``valid``, ``approximate``
        ``violating``); ValueError naming the known ones for anything else."""
        text = str(value.value if isinstance(value, Enum) else value)
        text = LEGACY_STATUS.get(text, text)
        try:
            return cls(text)
        except ValueError:
            known = ", ".join(s.value for s in cls)
            raise ValueError(f"unknown planner status {value!r} (known: {known}; from earlier versions: "
                             f"{', '.join(LEGACY_STATUS)})") from None


#: status names of earlier versions, as read back from old records and result stores: ``exact`` promised a
#: valid answer without a proof of optimality, ``approximate`` an answer that breaks a constraint
LEGACY_STATUS = {"exact": "valid", "approximate": "violating"}

#: (status, is a valid answer attached, what it promises): the one table of the statuses, printed by
#: ``synchron planners`` and in the README; :func:`settled_status` applies the rules it states
STATUS_MEANINGS = (
    (Status.OPTIMAL, "yes", "proven optimal: the route's weight meets a proven bound (milp with its gap closed)"),
    (Status.VALID, "yes", "satisfies every constraint (a route within its time budget; a path clear of land, "
                          "obstacles and the vehicle's limits in the planner's belief), with no proof of "
                          "optimality (heuristics; milp with a gap > 0: see its gap)"),
    (Status.VIOLATING, "no", "the search ended (converged, or its work or evaluation budget was spent: stopped_by "
                             "says which) without a valid answer; its best effort, attached when there is one, "
                             "breaks a constraint (a path with a violation, a route over its budget): never to be "
                             "flown"),
    (Status.TIMEOUT, "no", "the wall-clock cap ended the search before a valid answer was found; the best effort so "
                           "far, which breaks a constraint, is attached when there is one (a valid answer found "
                           "before the cap is valid, with stopped_by wall_clock)"),
    (Status.INFEASIBLE, "no", "no valid answer exists (proven, or evident: the goal on land, no route within the "
                              "budget)"),
    (Status.INVALID_INPUT, "no", "the problem, the termination or a parameter is malformed (the message names the "
                                 "field)"),
    (Status.ERROR, "no", "the planner failed unexpectedly (the message says how)"),
)


def settled_status(res) -> Status:
    """The status a finished search states (:data:`STATUS_MEANINGS`): a valid
    route with a proven bound met is ``optimal``; a search without a valid
    answer is ``timeout`` when the wall-clock cap ended it
    (``res.stopped_by``), else ``violating``; others as given."""
    status = Status.parse(res.status)
    if status == Status.VALID and getattr(res, "optimal", None) is True:
        return Status.OPTIMAL
    if status in (Status.VIOLATING, Status.TIMEOUT):
        return Status.TIMEOUT if res.stopped_by == "wall_clock" else Status.VIOLATING
    return status


class ProblemError(InputError):
    """A malformed problem; ``field`` names what is wrong."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name
        self.detail = message


def to_jsonable(v):
    """numpy scalars/arrays, enums, tuples, paths and non-finite floats -> JSON-able values."""
    if isinstance(v, Enum):
        return v.value
    if isinstance(v, np.ndarray):
        return to_jsonable(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return to_jsonable(v.item())
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): to_jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, set, frozenset)):
        return [to_jsonable(x) for x in v]
    if hasattr(v, "__fspath__"):
        return str(v)
    return v


# =========================================================================== route


@dataclass(frozen=True)
class RouteProblem:
    """An orienteering-type routing instance.

    travel_time : (n, n) expected time of each directed edge i -> j, s
        (``inf``: no edge). May be asymmetric (currents).
    time_budget_s : the route's time must not exceed this, s.
    start, end : 0-based nodes. ``start == end`` asks for a closed tour.
    edge_weight : (n, n) symmetric weight collected when an edge is traversed
        (the paper: task weight, 1 for edges without a task). Default zeros.
    node_prize : (n,) prize collected once when a node is visited (classic
        orienteering). Default zeros.
    used_edges : undirected edges (i, j) already travelled: they may not be
        used again (and are never collected twice).
    positions : (n, 2 or 3) node coordinates, m, or None (explicit instances).
    labels : display numbers of the nodes (default 1..n).
    name : the instance's name.

    A route is an elementary node sequence ``[start, ..., end]`` (a closed tour
    ``[start, ..., start]``; ``[start]`` alone is the empty tour).
    """

    travel_time: np.ndarray
    time_budget_s: float
    start: int = 0
    end: int = -1
    edge_weight: np.ndarray | None = None
    node_prize: np.ndarray | None = None
    used_edges: frozenset = frozenset()
    positions: np.ndarray | None = None
    labels: tuple | None = None
    name: str = ""

    def __post_init__(self):
        T = np.array(self.travel_time, dtype=float)
        n = T.shape[0] if T.ndim == 2 else 0
        object.__setattr__(self, "travel_time", T)
        object.__setattr__(self, "edge_weight",
                           np.zeros((n, n)) if self.edge_weight is None else np.array(self.edge_weight, float))
        object.__setattr__(self, "node_prize",
                           np.zeros(n) if self.node_prize is None else np.array(self.node_prize, float).reshape(-1))
        object.__setattr__(self, "used_edges", frozenset(tuple(sorted(map(int, e))) for e in self.used_edges))
        if n and self.end < 0:
            object.__setattr__(self, "end", self.end + n)
        if self.labels is None:
            object.__setattr__(self, "labels", tuple(range(1, n + 1)))

    # ------------------------------------------------------------------ basics
    @property
    def n(self) -> int:
        return self.travel_time.shape[0]

    @property
    def closed(self) -> bool:
        return self.start == self.end

    def validate(self) -> None:
        """Raise :class:`ProblemError` naming the first malformed field."""
        T = self.travel_time
        if T.ndim != 2 or T.shape[0] != T.shape[1] or T.shape[0] < 1:
            raise ProblemError("travel_time", f"must be a square (n, n) matrix, got shape {T.shape}")
        n = self.n
        if np.isnan(T).any():
            raise ProblemError("travel_time", "contains NaN")
        off = T[~np.eye(n, dtype=bool)]
        if (off < 0).any():
            raise ProblemError("travel_time", "contains negative times")
        if self.edge_weight.shape != (n, n) or not np.isfinite(self.edge_weight).all():
            raise ProblemError("edge_weight", f"must be a finite ({n}, {n}) matrix")
        if self.node_prize.shape != (n,) or not np.isfinite(self.node_prize).all():
            raise ProblemError("node_prize", f"must be {n} finite values")
        if not (isinstance(self.time_budget_s, (int, float, np.floating)) and math.isfinite(self.time_budget_s)):
            raise ProblemError("time_budget_s", "must be a finite number of seconds")
        if self.time_budget_s < 0:
            raise ProblemError("time_budget_s", "must not be negative")
        for nm in ("start", "end"):
            v = getattr(self, nm)
            if not (0 <= v < n):
                raise ProblemError(nm, f"must be a node index in 0..{n - 1}, got {v}")
        for e in self.used_edges:
            if not (0 <= e[0] < n and 0 <= e[1] < n):
                raise ProblemError("used_edges", f"edge {e} is not between nodes of the problem")

    @property
    def allowed(self) -> np.ndarray:
        """(n, n) bool: the directed edges a route may use."""
        A = np.isfinite(self.travel_time) & ~np.eye(self.n, dtype=bool)
        for i, j in self.used_edges:
            A[i, j] = A[j, i] = False
        return A

    # ------------------------------------------------------------------ evaluation
    def route_time(self, seq) -> float:
        """Time of a node sequence (s); inf if it uses a missing edge."""
        seq = list(seq)
        if len(seq) < 2:
            return 0.0
        idx = np.asarray(seq)
        return float(self.travel_time[idx[:-1], idx[1:]].sum())

    def route_score(self, seq) -> float:
        """Collected edge weights plus the prizes of the distinct visited nodes."""
        seq = list(seq)
        score = float(self.node_prize[np.unique(seq)].sum()) if seq else 0.0
        if len(seq) >= 2:
            idx = np.asarray(seq)
            score += float(self.edge_weight[idx[:-1], idx[1:]].sum())
        return score

    def check_route(self, seq, tol_s: float = 1e-6) -> str | None:
        """None if ``seq`` is a valid route, else the reason it is not."""
        seq = [int(v) for v in seq]
        if not seq:
            return "empty sequence"
        if seq[0] != self.start:
            return f"does not start at node {self.labels[self.start]}"
        if seq[-1] != self.end:
            return f"does not end at node {self.labels[self.end]}"
        inner = seq[:-1] if (self.closed and len(seq) > 1) else seq
        if len(set(inner)) != len(inner):
            return "visits a node twice"
        if len(seq) == 1 and not self.closed:
            return "a route with start != end needs at least two nodes"
        A = self.allowed
        for a, b in zip(seq[:-1], seq[1:]):
            if not A[a, b]:
                used = tuple(sorted((a, b))) in self.used_edges
                return (f"uses edge {self.labels[a]}-{self.labels[b]}, "
                        + ("already travelled" if used else "which does not exist"))
        t = self.route_time(seq)
        if t > self.time_budget_s + tol_s:
            return f"takes {t:.3f} s, over the budget of {self.time_budget_s:.3f} s"
        return None

    def describe(self) -> dict:
        return {"name": self.name, "n": self.n, "start": self.labels[self.start], "end": self.labels[self.end],
                "time_budget_s": self.time_budget_s, "used_edges": sorted(self.used_edges)}


@dataclass
class _SearchResult:
    """What every result records about the search besides its answer (see
    :class:`RouteResult` and :class:`PathResult`)."""

    status: Status
    message: str = ""
    cpu_s: float = 0.0
    wall_s: float = 0.0
    evaluations: int = 0
    history: list = field(default_factory=list)
    planner: str = ""
    info: dict = field(default_factory=dict)
    stopped_by: str = ""
    work_done: int = 0
    work_unit: str = ""
    budget: dict = field(default_factory=dict)


@dataclass
class RouteResult(_SearchResult):
    """Uniform result of a route planner (see the module docstring for status).

    sequence : 0-based nodes of the route (empty if none).
    score : collected weight of the route.
    time_s : its time, s.
    feasible : the route satisfies every constraint.
    bound : a proven upper bound on the optimal score, when the planner has one.
    cpu_s : process CPU time of the call, s; wall_s its wall-clock time, s.
    evaluations : routes evaluated (planner-specific unit, stated in ``info``).
    history : best score after each iteration (for convergence plots).
    stopped_by : what ended the search (one of :data:`STOP_REASONS`).
    work_done, work_unit : the work spent, in the planner's unit.
    budget : the limits it ran under (:meth:`planners.base.Termination.describe`).
    """

    sequence: list = field(default_factory=list)
    score: float = 0.0
    time_s: float = 0.0
    feasible: bool = False
    bound: float | None = None

    #: a route is proven optimal when its score is within this of its bound
    OPTIMAL_TOL: ClassVar[float] = 1e-6

    @property
    def success(self) -> bool:
        return self.feasible and bool(self.sequence)

    @property
    def gap(self) -> float | None:
        """Relative gap (bound - score) / bound, or None without a bound."""
        if self.bound is None:
            return None
        if self.bound <= 0:
            return 0.0
        return max(0.0, (self.bound - self.score) / self.bound)

    def labelled_sequence(self, problem: RouteProblem) -> list:
        return [problem.labels[i] for i in self.sequence]

    @property
    def optimal(self) -> bool | None:
        """True when the route is proven optimal (its score meets a proven
        bound), False when a bound leaves a gap, None without a bound."""
        if self.bound is None or not self.feasible:
            return None
        return bool(self.score >= self.bound - self.OPTIMAL_TOL * max(1.0, abs(self.bound)))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["gap"] = self.gap
        d["optimal"] = self.optimal
        return to_jsonable(d)


# =========================================================================== path


@dataclass(frozen=True)
class PathProblem:
    """One leg: fly from ``start`` to ``goal`` as fast as possible, safely.

    start, goal : (3,) m (x east, y north, z depth down).
    start_time_s : mission time at the start, s (time-varying fields).
    current : the CurrentField the planner believes (a forecast).
    vehicle : VehicleLimits.
    terrain : models.terrain.Terrain or None (open water).
    obstacles : models.obstacles.Obstacles or None (their belief, with sigma).
    bathymetry : models.bathymetry.Bathymetry or None: the vehicle keeps
        ``bathymetry_clearance_m`` above the sea floor.
    bounds : ((x0, x1), (y0, y1), (z0, z1)) search box, m; default: the box
        around start and goal grown by half their distance (depth: the
        vehicle's band).
    k_sigma : obstacles must be cleared by radius + k_sigma * sigma; corners
        are judged at the ground speed plus k_sigma * ``current_error_m_s``.
    current_error_m_s : one standard deviation (m/s) of the believed
        current's error along a track (LOP-P sets it from the world's
        uncertainty, :meth:`models.uncertainty.Uncertainty.current_error_m_s`;
        0: the current is taken as exact, as ``synchron path`` does). A
        corner's yaw rate is its ground speed over its radius, and the vehicle
        flies in the true current, so the verdict judges every corner (and the
        turn onto a path begun on the move) at the ground speed plus
        :attr:`corner_margin_m_s`, as it keeps obstacles k_sigma sigma away.
    clearance_m : extra distance kept from land and obstacles, m.
    n_samples : samples along a path for evaluation.
    start_velocity : (3,) m/s or None: the vehicle's ground velocity at the
        start when the path begins on the move (a re-plan mid-leg); the turn
        from its heading onto the path is then judged like any corner of the
        path (:func:`planners.path.verdict.start_turn`). None (a leg begun at
        a waypoint, or after holding station): any heading.
    start_run_m : the straight run, m, the vehicle flew on that heading
        before the start (the turn's arc fits within half of it and of the
        path's first run); inf: a long straight approach.
    objective : :class:`models.energy.Objective`, what the planners minimise
        (the time, the energy or a weighted sum, in seconds); None: the time.
        With a speed range on the vehicle (``vehicle.decides_speed``) the
        through-water speed along the path is a decision too.
    """

    start: np.ndarray
    goal: np.ndarray
    current: Any
    vehicle: Any = None
    terrain: Any = None
    obstacles: Any = None
    bathymetry: Any = None
    bathymetry_clearance_m: float = 10.0
    start_time_s: float = 0.0
    bounds: tuple | None = None
    k_sigma: float = 3.0
    clearance_m: float = 10.0
    n_samples: int = 200
    name: str = ""
    start_velocity: Any = None
    start_run_m: float = math.inf
    objective: Any = None
    current_error_m_s: float = 0.0

    def __post_init__(self):
        from models.vehicle import VehicleLimits

        object.__setattr__(self, "start", np.asarray(self.start, float).reshape(-1))
        object.__setattr__(self, "goal", np.asarray(self.goal, float).reshape(-1))
        if self.start_velocity is not None:
            object.__setattr__(self, "start_velocity", np.asarray(self.start_velocity, float).reshape(-1))
        if self.vehicle is None:
            object.__setattr__(self, "vehicle", VehicleLimits())
        if self.bounds is None and self.start.shape == (3,) and self.goal.shape == (3,):
            lo = np.minimum(self.start, self.goal)
            hi = np.maximum(self.start, self.goal)
            m = 0.5 * math.hypot(*(self.goal[:2] - self.start[:2])) + 100.0
            zr = tuple(float(v) for v in self.vehicle.depth_range)
            object.__setattr__(self, "bounds", ((lo[0] - m, hi[0] + m), (lo[1] - m, hi[1] + m), zr))
        elif self.bounds is not None:
            object.__setattr__(self, "bounds", tuple(tuple(float(v) for v in b) for b in self.bounds))

    @property
    def distance_m(self) -> float:
        return math.dist(self.goal, self.start)

    @property
    def corner_margin_m_s(self) -> float:
        """The ground speed (m/s) added to every corner's before its yaw rate
        is judged: ``k_sigma * current_error_m_s`` (0 when the current is
        taken as exact)."""
        return float(self.k_sigma) * float(self.current_error_m_s) if self.current_error_m_s > 0 else 0.0

    def validate(self) -> None:
        """Raise :class:`ProblemError` naming the first malformed field."""
        for nm in ("start", "goal"):
            v = getattr(self, nm)
            if v.shape != (3,):
                raise ProblemError(nm, f"must be 3 coordinates (x, y, z) in m, got shape {v.shape}")
            if not np.isfinite(v).all():
                raise ProblemError(nm, "contains NaN or infinity")
        if not math.isfinite(self.start_time_s):
            raise ProblemError("start_time_s", "must be finite")
        if self.current is None or not hasattr(self.current, "velocity"):
            raise ProblemError("current", "must be a current field")
        if self.n_samples < 2:
            raise ProblemError("n_samples", "must be at least 2")
        if self.start_velocity is not None:
            if self.start_velocity.shape != (3,) or not np.isfinite(self.start_velocity).all():
                raise ProblemError("start_velocity", "must be 3 finite components (m/s) or None")
        if not (math.isfinite(self.current_error_m_s) and self.current_error_m_s >= 0):
            raise ProblemError("current_error_m_s", f"must be a finite speed >= 0 in m/s, got {self.current_error_m_s}")
        if self.current_error_m_s > 0 and not (math.isfinite(self.k_sigma) and self.k_sigma >= 0):
            raise ProblemError("k_sigma", f"must be a finite number >= 0, got {self.k_sigma}")
        if not (self.start_run_m > 0):  # NaN fails too
            raise ProblemError("start_run_m", f"must be a positive length in m (inf: a long approach), "
                                              f"got {self.start_run_m}")
        if self.objective is not None and self.objective.uses_energy and getattr(self.vehicle, "energy", None) is None:
            raise ProblemError("objective", "an energy objective needs the vehicle's energy model (vehicle.energy)")
        b = self.bounds
        if len(b) != 3 or any(len(r) != 2 or not (r[0] <= r[1]) for r in b):
            raise ProblemError("bounds", "must be ((x0, x1), (y0, y1), (z0, z1)) with x0 <= x1 ...")
        for nm in ("start", "goal"):
            v = getattr(self, nm)
            if self.terrain is not None and bool(self.terrain.is_land(v[None, :2])[0]):
                raise ProblemError(nm, f"({v[0]:.0f}, {v[1]:.0f}) m is on land")
            if any(not (r[0] - 1e-6 <= c <= r[1] + 1e-6) for c, r in zip(v, b)):
                raise ProblemError(nm, "lies outside the search bounds")


@dataclass
class PathResult(_SearchResult):
    """Uniform result of a path planner.

    samples : (m, 3) dense points of the path, m; sample_times (m,) mission time at
        each, s (from the travel-time law in the planner's current field).
    control_points : (k, 3) B-spline control points, or None for other paths.
    travel_time_s, length_m : of the samples.
    violations : named non-negative terms (``collision``, ``yaw_rate``,
        ``pitch``, ``depth``, ``bounds``, ``current``), each the path integral of
        a normalised excess, m; ``violation`` is their sum; ``valid`` when 0.
    cost : the objective (the travel time unless the problem says otherwise)
        plus the weighted violation (the paper's eq. 15), s.
    speeds : (m - 1,) through-water speed of each piece of the samples, m/s,
        when the planner chose them (a speed range); None: the vehicle's speed.
    energy_wh : the path's energy at its speeds, Wh (with an energy model), else None.
    stopped_by, work_done, work_unit, budget : as for :class:`RouteResult`.
    """

    samples: np.ndarray | None = None
    sample_times: np.ndarray | None = None
    control_points: np.ndarray | None = None
    travel_time_s: float = math.inf
    length_m: float = 0.0
    violation: float = math.inf
    violations: dict = field(default_factory=dict)
    cost: float = math.inf
    speeds: np.ndarray | None = None
    energy_wh: float | None = None

    VALID_TOL: ClassVar[float] = 1e-9

    @property
    def valid(self) -> bool:
        return self.samples is not None and self.violation <= self.VALID_TOL

    @property
    def success(self) -> bool:
        return self.valid

    def to_dict(self, with_samples: bool = True) -> dict:
        d = asdict(self)
        if not with_samples:
            d.pop("samples")
            d.pop("sample_times")
            d.pop("speeds")
        for k in ("speeds", "energy_wh"):  # a result without them is written as before they existed
            if d.get(k, 0) is None:
                d.pop(k)
        d["valid"] = self.valid
        return to_jsonable(d)


# =========================================================================== ranking


def path_rank(valid: bool, cost: float) -> tuple:
    """The rank of a path answer (smaller is better): valid before invalid,
    then lower cost (s); a cost that is not finite ranks last."""
    return (not valid, cost if math.isfinite(cost) else math.inf)


def rank(result) -> tuple:
    """The rank of a result (smaller is better): a path's :func:`path_rank`;
    a route: feasible before infeasible, then higher score."""
    if isinstance(result, PathResult):
        return path_rank(result.valid, result.cost)
    return (not result.feasible, -result.score)


def better(a, b) -> bool:
    """Is result ``a`` better than result ``b`` (:func:`rank`)? Strictly: on a
    tie ``b``, the one already held, stays."""
    return rank(a) < rank(b)
