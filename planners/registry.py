"""The planner registry: register, make and list planners by name.

A *spec* names a planner and its parameters: ``NAME[:key=value,...]``, e.g.
``aco:ants=40,iterations=200``. A *chain* ``A>B`` runs A, then B warm-started
from A's result (``firefly>casadi`` is the refinement chain); a chain is a
planner like any other (:class:`Chain`), its stages share its termination.

Built-in planners are registered by import path, so that ``make`` imports only
the module it needs (OMPL, casadi and cvxpy are heavy). Third-party planners
join through the ``synchron.planners`` entry-point group: each entry point
names a Planner subclass (with ``name`` and ``kind`` class attributes).
"""
from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from models.errors import InputError
from planners.base import (
    MIN_CAP_S,
    PathResult,
    Planner,
    ProblemError,
    RouteResult,
    Status,
    Termination,
    better,
)

__all__ = ["register", "make", "available", "describe", "Chain", "SpecError", "parse_spec"]

KINDS = ("route", "path")

# name -> (kind, "module:Class")
_BUILTIN = {
    ("route", "aco"): "planners.route.aco:ACOPlanner",
    ("route", "milp"): "planners.route.milp:MILPPlanner",
    ("route", "greedy"): "planners.route.greedy:GreedyPlanner",
    ("path", "straight"): "planners.path.straight:StraightPlanner",
    ("path", "firefly"): "planners.path.firefly:FireflyPlanner",
    ("path", "casadi"): "planners.path.casadi_nlp:CasadiPlanner",
    ("path", "ompl"): "planners.path.ompl_sampling:OMPLPlanner",
    ("path", "reference"): "planners.path.reference:ReferencePlanner",
}

_REGISTRY: dict[tuple[str, str], object] = {}
_ENTRY_POINTS_LOADED = False


class SpecError(InputError):
    """A spec that names an unknown planner or parameter, or a bad value."""


def register(cls=None, *, name: str | None = None, kind: str | None = None):
    """Register a Planner subclass (usable as a class decorator)."""

    def _do(c):
        k = kind or getattr(c, "kind", "")
        nm = name or getattr(c, "name", "")
        if k not in KINDS or not nm:
            raise ValueError(f"planner {c!r} needs a kind in {KINDS} and a name")
        _REGISTRY[(k, nm)] = c
        return c

    return _do(cls) if cls is not None else _do


def _load_entry_points():
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in entry_points(group="synchron.planners"):
        try:
            register(ep.load())
        except Exception as exc:  # a broken plug-in must not break the tool
            _REGISTRY[("broken", ep.name)] = f"{type(exc).__name__}: {exc}"


def _resolve(kind: str, name: str):
    _load_entry_points()
    key = (kind, name)
    if key in _REGISTRY:
        return _REGISTRY[key]
    if key in _BUILTIN:
        mod, cls = _BUILTIN[key].split(":")
        c = getattr(importlib.import_module(mod), cls)
        _REGISTRY[key] = c
        return c
    raise SpecError(f"unknown {kind} planner '{name}'; known: {', '.join(available(kind))}")


def available(kind: str) -> list[str]:
    """Names of the planners of a kind."""
    _load_entry_points()
    names = {n for (k, n) in _BUILTIN if k == kind} | {n for (k, n) in _REGISTRY if k == kind}
    return sorted(names)


def _parse_value(text: str, spec) -> object:
    """A spec's text value as the parameter's kind (:class:`planners.base.Param`)."""
    t = text.strip()
    if spec.none_ok and t.lower() in ("none", ""):
        return None
    if spec.kind == "bool":
        if t.lower() in ("1", "true", "yes", "on"):
            return True
        if t.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError("expected true or false")
    try:
        if spec.kind == "int":
            try:
                return int(t)
            except ValueError:
                v = float(t)  # '1e3' is an integer too; 'nan' and '2.5' are refused by the range check
                return int(v) if v == v and v not in (float("inf"), float("-inf")) and v.is_integer() else v
        if spec.kind == "float":
            return float(t)
    except ValueError:
        raise ValueError("must be " + ("an integer" if spec.kind == "int" else "a number")) from None
    return t


def parse_spec(spec: str) -> list[tuple[str, dict[str, str]]]:
    """``"a:k=v,k2=v2>b"`` -> ``[("a", {"k": "v", "k2": "v2"}), ("b", {})]``."""
    stages = []
    for part in spec.split(">"):
        part = part.strip()
        if not part:
            raise SpecError(f"empty stage in planner spec '{spec}'")
        name, _, rest = part.partition(":")
        params = {}
        if rest.strip():
            for kv in rest.split(","):
                k, eq, v = kv.partition("=")
                if not eq or not k.strip():
                    raise SpecError(f"planner spec '{part}': parameters are key=value, got '{kv}'")
                params[k.strip()] = v
        stages.append((name.strip(), params))
    return stages


def make(kind: str, spec: str):
    """Build a planner (or a chain) from a spec string; a name, parameter or
    value it does not accept raises :class:`SpecError` naming it."""
    if kind not in KINDS:
        raise SpecError(f"unknown planner kind '{kind}'; known: {', '.join(KINDS)}")
    if not isinstance(spec, str) or not spec.strip():
        raise SpecError(f"empty {kind} planner spec")
    built = []
    for name, params in parse_spec(spec):
        cls = _resolve(kind, name)
        defaults = cls.param_defaults()
        kwargs = {}
        for k, v in params.items():
            if k not in defaults:
                known = ", ".join(f"{p}={d!r}" for p, d in defaults.items()) or "none"
                raise SpecError(f"{kind} planner '{name}' has no parameter '{k}'; known: {known}")
            pspec = cls.param_spec(k)
            shown = v.strip() if len(v.strip()) <= 40 else v.strip()[:37] + "..."
            try:
                kwargs[k] = pspec.check(k, _parse_value(v, pspec))
            except ValueError as exc:
                msg = str(exc) if str(exc).startswith(f"{k}=") else f"{k}={shown}: {exc} (allowed: {pspec.describe()})"
                raise SpecError(f"{kind} planner '{name}': {msg}") from None
        try:
            planner = cls(**kwargs)
            planner.validate_params()
        except ProblemError as exc:
            raise SpecError(f"{kind} planner '{name}': {exc.detail} ({exc.field})") from None
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{kind} planner '{name}': {exc}") from None
        built.append(planner)
    return built[0] if len(built) == 1 else Chain(built)


def describe(kind: str | None = None) -> list[dict]:
    """Every registered planner with its kind, parameters and defaults."""
    rows = []
    for k in (kind,) if kind else KINDS:
        for n in available(k):
            try:
                cls = _resolve(k, n)
                rows.append({"kind": k, "name": n, "summary": cls.summary, "notes": cls.notes,
                             "params": cls.param_defaults(),
                             "allowed": {p: cls.param_spec(p).describe() for p in cls.param_defaults()},
                             "docs": {p: cls.param_spec(p).doc for p in cls.param_defaults()},
                             "work_unit": cls.work_unit, "work_param": cls.work_param})
            except Exception as exc:  # missing optional dependency etc.
                rows.append({"kind": k, "name": n, "summary": "unavailable", "notes": str(exc), "params": {},
                             "allowed": {}, "docs": {}, "work_unit": "", "work_param": None})
    return rows


class Chain(Planner):
    """Planners in sequence, each warm-started from the previous result.

    Termination: every stage runs on its own work budget (its parameters)
    under what is left of the chain's wall-clock cap and evaluation budget (a
    work budget for the whole chain is refused: give each stage's in its
    spec). In real-time mode (``Termination(realtime=True)``) the time left is
    split by the remaining stages' ``budget_share`` (a :class:`Planner` class
    attribute, default 1), so time a stage leaves unused passes on. The chain
    returns the best result of its stages (:func:`planners.base.better`; on a
    tie the earlier stage's); ``info["stages"]`` lists each
    stage, ``history`` joins theirs, its work is counted in stages. The
    record of the call (CPU, wall, spec, what stopped it, evaluations, the
    budget) is :meth:`Planner.plan`'s, as for any planner.
    """

    work_unit = "stages"

    def __init__(self, planners):
        self.planners = list(planners)
        kinds = {p.kind for p in self.planners}
        if len(kinds) != 1:
            raise SpecError("a chain mixes route and path planners")
        self.kind = kinds.pop()
        self.name = ">".join(p.name for p in self.planners)
        self.result_type = PathResult if self.kind == "path" else RouteResult

    @property
    def spec(self) -> str:
        return ">".join(p.spec for p in self.planners)

    def get_params(self):
        return {"stages": [p.spec for p in self.planners]}

    def validate_params(self) -> None:
        """Nothing to check here: each stage checks its own parameters when it
        runs (a stage's invalid_input result ends the chain)."""

    def __repr__(self):
        return f"Chain({self.planners!r})"

    def _prepare(self) -> None:
        for p in self.planners:
            p._prepare()

    def _prepare_for(self, problem) -> None:
        for p in self.planners:
            p._prepare_for(problem)

    def _check_termination(self, termination: Termination):
        if termination.work is not None:
            return "work", ("a chain runs each stage on its own work budget; give the work in each stage's spec "
                            "(e.g. firefly:iterations=50>casadi:max_iter=100)")
        return None

    @staticmethod
    def _stage_row(res) -> dict:
        """What ``info["stages"]`` records of a stage's result."""
        return {"planner": res.planner, "status": str(res.status), "cpu_s": res.cpu_s, "message": res.message,
                "stopped_by": res.stopped_by, "work_done": res.work_done, "work_unit": res.work_unit,
                **({"cost": res.cost, "valid": res.valid} if isinstance(res, PathResult)
                   else {"score": res.score, "feasible": res.feasible})}

    def _plan(self, problem, term, rng, seed, warm_start):
        shares = [float(p.budget_share) for p in self.planners]
        best = res = None
        prev = warm_start
        stages, history = [], []
        stopped = ""
        for i, p in enumerate(self.planners):
            if term.expired():
                break
            left = term.remaining()
            cap = left * shares[i] / sum(shares[i:]) if term.realtime else left
            res = p.plan(problem, term | Termination(max(cap, MIN_CAP_S)), seed=seed, warm_start=prev)
            term.count(res.evaluations)
            stages.append(self._stage_row(res))
            history.extend(res.history)
            if res.stopped_by == "wall_clock":
                stopped = "wall_clock"
            if res.status not in (Status.ERROR, Status.INVALID_INPUT) and (best is None or better(res, best)):
                best = res
            if res.status == Status.INVALID_INPUT:
                best = res
                break
            if (isinstance(res, PathResult) and res.samples is not None) or (
                    isinstance(res, RouteResult) and res.sequence):
                prev = res
        if best is None:
            best = res if stages else self.result_type(status=Status.TIMEOUT, message="no time left for any stage")
        best.info = {**best.info, "stages": stages}
        best.history = history
        best.stopped_by = stopped or (stages[-1]["stopped_by"] if stages else "wall_clock")
        best.work_done = len(stages)
        return best
