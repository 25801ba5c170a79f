"""The planner contract: one entry, one termination condition, one result.

In the spirit of OMPL's ``solve(ptc)`` and scipy's one ``OptimizeResult``:

    result = planner.plan(problem, termination=None, *, seed=0, warm_start=None)

is the only entry of every planner, chains of planners included.

- The *problem* (:class:`RouteProblem`, :class:`PathProblem`) holds the
  instance; ``plan`` validates it first.
- The *planner* is configured by explicit constructor keywords (the paper's
  values as defaults, no work in ``__init__``): the constructor's signature
  is the parameter list, ``params`` says what each accepts (:class:`Param`).
- The *termination* (:class:`Termination`, OMPL's planner termination
  condition) says when to stop: a work budget in the planner's own unit
  (``Planner.work_unit``: iterations, IPOPT iterations, lattice nodes, MILP
  nodes ...; None: the planner's own parameter), an evaluation budget, a
  wall-clock cap (set-up included) and the realtime flag, whichever ends
  first; ``a | b`` ends when either would. None: the planner's own work
  budget under a cap of :data:`DEFAULT_CAP_S`. By default nothing a planner
  decides depends on the clock except stopping at the cap, so a seed gives
  the same answer on any machine; ``Termination(realtime=True)`` is the
  on-board mode where the deadline rules (planners then skip stages that
  would not fit and chains split their time by ``budget_share``).
- ``seed`` makes the answer deterministic; ``warm_start`` is a previous
  result (an old path, an old route) to start from.
- The *result* (:class:`RouteResult`, :class:`PathResult`) is one uniform
  object with a :class:`Status` and the record of the search, filled here
  once for every planner: ``cpu_s``, ``wall_s``, ``planner`` (the spec that
  rebuilds it), ``stopped_by``, ``work_done`` / ``work_unit``,
  ``evaluations`` and ``budget`` (:meth:`Termination.describe`). Which of
  two results is better is one rule, :func:`better`: valid (a route:
  feasible) first, then the lower cost (a route: the higher score).

Status values (what the attached answer is, in the spirit of OMPL's
PlannerStatus; the one table is :data:`planners.problems.STATUS_MEANINGS`,
printed by ``synchron planners``):

- ``optimal``: a valid answer, proven optimal (a route whose weight meets a
  proven bound: milp with its gap closed); no path planner proves optimality;
- ``valid``: an answer satisfying every constraint (a route within the
  budget, a valid path), with no proof of optimality (``RouteResult.gap``
  says how far a bound leaves it);
- ``violating``: the search ended (converged, or its work or evaluation
  budget was spent) without a valid answer; the best effort attached, if
  any, breaks a constraint (a path with a violation, a route over the
  budget);
- ``timeout``: the wall-clock cap ended the search before any valid answer
  was found; the best effort so far is attached if any (a valid answer
  found before the cap is ``valid``, with ``stopped_by`` ``wall_clock``);
- ``infeasible``: the instance has no valid answer (proven, or evident);
- ``invalid_input``: the problem, the termination or a parameter is
  malformed (the message names the field);
- ``error``: the planner failed unexpectedly (the message says how).

Planners state ``valid`` or ``violating`` for an answer they judged;
:meth:`Planner.plan` settles it (:func:`planners.problems.settled_status`):
``optimal`` where a bound is met; without a valid answer, ``timeout`` when
the cap ended the search, else ``violating``. Records of earlier versions named ``valid``
``exact`` and ``violating`` ``approximate``: :meth:`Status.parse` reads both.

What stopped the search is a separate field, ``stopped_by`` (see
:data:`STOP_REASONS`): the method's own end (``converged``), its work budget
(``work_budget``), the evaluation budget (``evaluation_budget``) or the
wall-clock cap (``wall_clock``).

A planner never raises on a hard instance: :meth:`Planner.plan` catches and
returns a status. A subclass implements ``_plan(problem, term, rng, seed,
warm_start)``, where ``term`` is the running :class:`Termination`.
"""
from __future__ import annotations

import inspect
import math
import time
import traceback
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from models._startup import resume_collection
from models.errors import InputError
from planners.problems import (  # noqa: F401 (the contract's data, re-exported here)
    STATUS_MEANINGS,
    PathProblem,
    PathResult,
    ProblemError,
    RouteProblem,
    RouteResult,
    Status,
    better,
    settled_status,
    to_jsonable,
)

__all__ = [
    "Status",
    "STATUS_MEANINGS",
    "ProblemError",
    "Termination",
    "Param",
    "STOP_REASONS",
    "DEFAULT_CAP_S",
    "MIN_CAP_S",
    "RouteProblem",
    "RouteResult",
    "PathProblem",
    "PathResult",
    "better",
    "Planner",
    "RoutePlannerBase",
    "PathPlannerBase",
    "to_jsonable",
]


#: What can end a search (``result.stopped_by``).
STOP_REASONS = ("converged", "work_budget", "evaluation_budget", "wall_clock")

#: The wall-clock cap when no termination is given, s.
DEFAULT_CAP_S = 60.0

#: The shortest cap a derived condition gets (a stage, what is left of a clock), s.
MIN_CAP_S = 1e-3


def _tighter(a: int | None, b: int | None) -> int | None:
    """The tighter of two limits (None: no limit)."""
    return b if a is None else a if b is None else min(a, b)


class Termination:
    """When a planner stops (OMPL's planner termination condition): a work
    budget in the planner's own unit, an evaluation budget and a wall-clock
    cap, whichever ends first (set-up included).

    wall_s : the wall-clock cap, s. In the default (deterministic) mode it is
        a safety net only: it should lie far above the time the work takes.
    work : work units in the planner's own unit (``Planner.work_unit``, e.g.
        firefly or ACO iterations, IPOPT iterations, lattice nodes, MILP
        nodes); None: the planner's own parameter (its default).
    evaluations : at most this many shared evaluations (paths or routes
        judged, ``Planner.evaluation_unit``), so that planners can be compared
        at equal evaluations; None: no limit.
    realtime : the on-board mode: the deadline rules and planners may trade
        work for time (stop before an iteration that would not fit, skip an
        optional stage, split a chain's time by shares). Off (the default),
        nothing a planner does depends on the clock except stopping at the cap.

    A condition is a value until it is started: :meth:`Planner.plan` starts a
    copy (:meth:`start`) once the input is checked, and that running copy is
    what ``_plan`` receives: ``expired()`` is the cap (it remembers that it
    fired, ``cap_hit``), ``work_limit(default)`` the work limit,
    ``count(n)`` books n shared evaluations and ``evaluations_left()`` says
    how many the budget still allows.

    ``a | b`` (OMPL's ``plannerOrTerminationCondition``) is the condition that
    ends as soon as either would: each limit the tighter of the two, realtime
    if either is. A running condition takes part with what is left of it when
    combined (its remaining time, at least 1 ms, and its evaluations left), so
    ``budget | clock`` is ``budget`` cut to what ``clock`` has left.
    """

    __slots__ = ("wall_s", "work", "evaluations", "realtime", "spent", "cap_hit", "_t0")

    def __init__(self, wall_s: float = DEFAULT_CAP_S, *, work: int | None = None, evaluations: int | None = None,
                 realtime: bool = False):
        self.wall_s = wall_s
        self.work = work
        self.evaluations = evaluations
        self.realtime = realtime
        self.spent = 0  # evaluations booked so far (running)
        self.cap_hit = False  # the cap fired (running)
        self._t0 = None  # perf_counter at the start (running)

    # ------------------------------------------------------------------ the limits
    @property
    def mode(self) -> str:
        return "wall" if self.realtime else "work"

    def validate(self) -> None:
        """Raise :class:`ProblemError` naming the first limit that is not allowed."""
        if not (isinstance(self.wall_s, (int, float)) and math.isfinite(self.wall_s) and self.wall_s > 0):
            raise ProblemError("termination.wall_s",
                               "the wall-clock cap must be a positive finite number of seconds")
        for nm in ("work", "evaluations"):
            v = getattr(self, nm)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0):
                raise ProblemError(f"termination.{nm}", f"must be a non-negative integer or None, got {v!r}")

    def describe(self) -> dict:
        """The limits, as results record them (``result.budget``)."""
        return {"mode": self.mode, "wall_s": self.wall_s, "work": self.work, "evaluations": self.evaluations}

    def __or__(self, other: "Termination") -> "Termination":
        if not isinstance(other, Termination):
            return NotImplemented
        (wa, ea), (wb, eb) = self._left(), other._left()
        return Termination(min(wa, wb), work=_tighter(self.work, other.work), evaluations=_tighter(ea, eb),
                           realtime=bool(self.realtime or other.realtime))

    def _left(self) -> tuple:
        """(cap s, evaluation limit) this condition leaves: all of it before
        the start; once running, what remains of it."""
        if self._t0 is None:
            return self.wall_s, self.evaluations
        ev = None if self.evaluations is None else max(self.evaluations - self.spent, 0)
        return max(self.remaining(), MIN_CAP_S), ev

    def __eq__(self, other) -> bool:
        if not isinstance(other, Termination):
            return NotImplemented
        return self.describe() == other.describe()

    __hash__ = None

    def __repr__(self) -> str:
        state = "" if self._t0 is None else f", running {self.elapsed():.3f} s"
        return (f"Termination(wall_s={self.wall_s!r}, work={self.work!r}, evaluations={self.evaluations!r}, "
                f"realtime={self.realtime!r}{state})")

    # ------------------------------------------------------------------ running
    def start(self) -> "Termination":
        """A running copy of this condition, its clock started now (of a
        condition already running: what is left of it)."""
        wall_s, evaluations = self._left()
        t = Termination(wall_s, work=self.work, evaluations=evaluations, realtime=bool(self.realtime))
        t._t0 = time.perf_counter()
        return t

    def elapsed(self) -> float:
        """Seconds since the start."""
        if self._t0 is None:
            raise RuntimeError("this termination condition has not been started (Termination.start)")
        return time.perf_counter() - self._t0

    def remaining(self) -> float:
        """Seconds left of the cap (negative once it is over)."""
        return self.wall_s - self.elapsed()

    def expired(self) -> bool:
        """Has the wall-clock cap been reached? (It then stays so: ``cap_hit``.)"""
        if self.elapsed() >= self.wall_s:
            self.cap_hit = True
        return self.cap_hit

    def work_limit(self, default: int) -> int:
        """The work limit: ``work`` when given, else the planner's own ``default``."""
        return int(default) if self.work is None else int(self.work)

    def count(self, n: int = 1) -> None:
        """Book ``n`` shared evaluations."""
        self.spent += int(n)

    def evaluations_left(self) -> float:
        """How many more evaluations the budget allows (inf: no limit)."""
        return math.inf if self.evaluations is None else max(self.evaluations - self.spent, 0)

    def stage(self, cap_s: float | None = None) -> "Termination":
        """The condition of a planner run inside this one (an incumbent, a
        refinement): its own work budget, the same mode, a cap of at most
        what is left of this one (``cap_s`` when smaller)."""
        left = max(self.remaining(), MIN_CAP_S)
        return Termination(left if cap_s is None else max(min(cap_s, left), MIN_CAP_S),
                           realtime=bool(self.realtime))


@dataclass(frozen=True)
class Param:
    """What a planner parameter accepts (the registry checks specs against it).

    kind : "int", "float", "bool" or "str". lo, hi : inclusive bounds (None:
    open); lo_open / hi_open make a bound exclusive. choices : the allowed
    strings. none_ok : None is allowed. doc : one line, with the unit.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    none_ok: bool = False
    doc: str = ""

    def describe(self) -> str:
        """The allowed values in words: ``int in [1, 10000]``, ``one of a, b``."""
        if self.choices:
            text = "one of " + ", ".join(map(str, self.choices))
        elif self.kind in ("int", "float") and (self.lo is not None or self.hi is not None):
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            text = f"{self.kind} in {'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}" \
                   f"{')' if self.hi_open or self.hi is None else ']'}"
        else:
            text = self.kind
        return text + (" or none" if self.none_ok else "")

    def check(self, name: str, value):
        """The value if it is allowed, else ValueError naming the parameter."""
        def bad(why):
            shown = repr(value)
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            return ValueError(f"{name}={shown}: {why} (allowed: {self.describe()})")

        if value is None:
            if self.none_ok:
                return None
            raise bad("a value is required")
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise bad("must be true or false")
            return bool(value)
        if self.kind == "str":
            if not isinstance(value, str):
                raise bad("must be a string")
            if self.choices and value not in self.choices:
                raise bad("unknown choice")
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise bad(f"must be a number ({self.kind})")
        if self.kind == "int":
            if not (isinstance(value, (int, np.integer)) or (math.isfinite(value) and float(value).is_integer())):
                raise bad("must be an integer")
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise bad("must be finite")
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise bad("too small")
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            raise bad("too large")
        return value


# =========================================================================== planners


class Planner:
    """Common machinery (like scikit-learn's BaseEstimator): parameters are the
    constructor's keywords, stored as attributes of the same name; ``plan``
    validates the problem and the parameters, times the call and turns
    exceptions into a status; subclasses implement
    ``_plan(problem, term, rng, seed, warm_start)`` where ``term`` is the
    running :class:`Termination`."""

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""
    #: one line for ``synchron planners``
    summary: ClassVar[str] = ""
    #: what does not work / caveats, shown by the registry
    notes: ClassVar[str] = ""
    result_type: ClassVar[type] = RouteResult
    #: the unit of the planner's work budget, and the parameter holding its default
    work_unit: ClassVar[str] = "iterations"
    work_param: ClassVar[str | None] = None
    #: what ``evaluations`` counts
    evaluation_unit: ClassVar[str] = "evaluations"
    #: the share of a chain's time this planner gets as a stage in real-time mode
    #: (the chain splits what is left by its remaining stages' shares)
    budget_share: ClassVar[float] = 1.0
    #: what each constructor parameter accepts (:class:`Param`); parameters not
    #: listed are checked by their default's type only
    params: ClassVar[dict] = {}

    @classmethod
    def param_spec(cls, name: str) -> Param:
        """The :class:`Param` of a constructor parameter (from its default's type when not declared)."""
        if name in cls.params:
            return cls.params[name]
        d = cls.param_defaults().get(name)
        kind = {bool: "bool", int: "int", float: "float", str: "str"}.get(type(d), "str")
        return Param(kind, none_ok=d is None)

    def validate_params(self) -> None:
        """Raise ProblemError naming the first parameter outside what it accepts
        (also the rules between parameters, :meth:`_check_param_rules`)."""
        for name in self.param_defaults():
            try:
                setattr(self, name, self.param_spec(name).check(name, getattr(self, name)))
            except ValueError as exc:
                raise ProblemError(f"{self.name}.{name}", str(exc).split(": ", 1)[-1]) from None
        why = self._check_param_rules()
        if why:
            raise ProblemError(f"{self.name}.{why[0]}", why[1])

    def _check_param_rules(self):
        """(parameter, message) when parameters contradict each other, else None."""
        return None

    @classmethod
    def param_defaults(cls) -> dict:
        sig = inspect.signature(cls.__init__)
        return {k: p.default for k, p in sig.parameters.items()
                if k != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}

    def get_params(self) -> dict:
        return {k: getattr(self, k) for k in self.param_defaults()}

    @property
    def spec(self) -> str:
        """The registry spec that rebuilds this planner: ``name:k=v,...`` (non-defaults)."""
        diff = {k: v for k, v in self.get_params().items() if v != self.param_defaults()[k]}
        return self.name + (":" + ",".join(f"{k}={v}" for k, v in diff.items()) if diff else "")

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def default_work(self) -> int | None:
        """The work budget the planner's own parameters set (None: unbounded)."""
        return None if self.work_param is None else getattr(self, self.work_param)

    def plan(self, problem, termination: Termination | None = None, *, seed: int = 0, warm_start=None):
        """Plan ``problem`` until ``termination`` ends the search (None: the
        planner's own work budget under a cap of :data:`DEFAULT_CAP_S`),
        deterministic in ``seed``; ``warm_start`` a previous result. Returns
        the result with the record of the search filled in (see the module
        docstring); never raises on a hard instance.

        One-time preparation (compiling the numba kernels on the first call
        of a process) happens before the clock starts: it is not planning
        work, and a budget must mean the same on the first call as on the next."""
        self._prepare_for(problem)
        resume_collection()  # the process's start-up is over (models._startup)
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        R = self.result_type
        limits = Termination() if termination is None else termination
        term = None
        try:
            if not isinstance(limits, Termination):
                raise ProblemError("termination", f"must be a planners.base.Termination or None, "
                                                  f"got {type(limits).__name__}")
            limits.validate()
            why = self._check_termination(limits)
            if why:
                raise ProblemError(f"termination.{why[0]}", why[1])
            self.validate_params()
            problem.validate()
        except ProblemError as exc:
            res = R(status=Status.INVALID_INPUT, message=str(exc))
        else:
            term = limits.start()
            try:
                res = self._trivial(problem)
                if res is None:
                    res = self._plan(problem, term, np.random.default_rng(seed), seed, warm_start)
            except InputError as exc:  # found while planning: a value the machine cannot take (memory)
                res = R(status=Status.INVALID_INPUT, message=str(exc))
            except Exception as exc:  # a planner never raises on a hard instance
                res = R(status=Status.ERROR, message=f"{type(exc).__name__}: {exc}",
                        info={"traceback": traceback.format_exc(limit=6)})
        res.cpu_s = time.process_time() - cpu0
        res.wall_s = time.perf_counter() - wall0
        res.planner = self.spec
        res.work_unit = self.work_unit
        if term is not None:
            if term.cap_hit:  # the planner saw the cap and stopped on it
                res.stopped_by = "wall_clock"
            elif not res.stopped_by:
                res.stopped_by = "converged"
            if term.spent:  # the planner booked its evaluations on the termination
                res.evaluations = term.spent
        res.budget = limits.describe() if isinstance(limits, Termination) else {}
        res.status = settled_status(res)
        return res

    def _check_termination(self, termination: Termination):
        """(limit, message) when this planner cannot run under ``termination``, else None."""
        return None

    def _trivial(self, problem):
        """The answer of a trivial instance without searching, or None."""
        return None

    @classmethod
    def _prepare(cls) -> None:
        """Once per process: compile or load what the planner's hot loops need."""

    def _prepare_for(self, problem) -> None:
        """What :meth:`plan` calls before its clock: compile or load what the
        hot loops need for ``problem`` (default: :meth:`_prepare`, everything)."""
        self._prepare()

    def _plan(self, problem, term: Termination, rng: np.random.Generator, seed: int, warm_start):
        """The search: the answer to ``problem`` as a result of ``result_type``,
        stopping when the running ``term`` says so."""
        raise NotImplementedError


class RoutePlannerBase(Planner):
    kind: ClassVar[str] = "route"
    result_type: ClassVar[type] = RouteResult

    @classmethod
    def _prepare(cls) -> None:
        """The compiled local-search moves (numba: compiled once per install, then loaded from its cache)."""
        from planners.route import moves

        moves.warm_up()

    def _prepare_for(self, problem) -> None:
        """The local search's default kernels (:func:`planners.route.moves.local_search`: no granular moves)."""
        from planners.route import moves

        moves.warm_up(moves.local_search_kernels())


class PathPlannerBase(Planner):
    kind: ClassVar[str] = "path"
    result_type: ClassVar[type] = PathResult

    @classmethod
    def _prepare(cls) -> None:
        """The compiled shared evaluation (numba: compiled once per install, then loaded from its cache)."""
        from planners.path import _compiled_evaluation

        _compiled_evaluation.warm_up_once()

    def _prepare_for(self, problem) -> None:
        """The compiled evaluation's kernels for the features of ``problem``'s world only."""
        from planners.path import _compiled_evaluation

        _compiled_evaluation.warm_up_for(problem)

    def _trivial(self, problem):
        """A zero-length leg (start = goal): the path of its one point, judged
        by the shared evaluation like any other."""
        if problem.distance_m >= 1e-6:
            return None
        from planners.path.evaluation import (
            path_result,  # (below this module: it judges PathResults)
        )

        res = path_result(problem, np.array([problem.start, problem.goal]),
                          message="start equals goal: the trivial path")
        res.stopped_by = "converged"
        return res
