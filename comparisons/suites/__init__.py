"""Comparison suites: what is compared, on which cases, against which reference.

A suite is one small module that subclasses :class:`Suite` and registers
itself by name (:func:`register_suite`; built-in suites are listed in
``_BUILTIN`` so that only the suite that runs is imported). The runner
(:mod:`comparisons.runner`) does everything else: seeds, executors, the
store, resume, progress, the report.

The interface (class attributes declare, methods compute)::

    class MySuite(Suite):
        name = "my-suite"
        kind = "path"                      # planner kind the specs are built with
        description = "one line for the report"
        default_planners = ("straight", "firefly")
        quick_planners = ("straight",)     # optional: the --quick version's planners
        runs, budget_s = 5, 5.0             # seeded runs per (case, planner); per-run budget, s
        quick_runs, quick_budget_s = 2, 0.5
        quality = "travel_time_s"          # the metric compared with the reference
        higher_is_better = False
        metrics = ("travel_time_s", "length_m", "violation")   # summarised per planner
        summary = (("collided", "count_true"), ("hit_pieces", "sum"))  # optional: over all runs
        reference_label = "closed form"    # "" when the suite has no reference
        size_axis = None                   # e.g. "nodes": Case.size is then a scaling axis

        def cases(self) -> list[Case]: ...              # uses self.options (quick, data, ...)
        def run(self, case, planner, *, seed, budget_s) -> dict: ...   # one run: a flat dict of metrics
        def reference(self, case, *, seed, budget_s) -> dict | None: ... # {"value": ..., ...}
        def figures(self, report, out_dir) -> list[Path]: ...          # suite-specific PNGs
        def findings(self, report) -> list[str]: ...                    # suite-specific markdown lines
        def check_planner(self, spec) -> None: ...                      # default: registry.make(kind, spec)
        options_read = {"cases": "how many cases"}  # the --option keys it reads (self.option(...))

- ``run`` returns a *flat* dict of metrics (numbers, bools, short strings).
  It should set ``status`` (a :class:`planners.base.Status` value),
  ``success`` (bool: counted in the success rate), ``cpu_s`` and ``wall_s``
  (the runner fills the last two from its own clock if missing). Non-flat
  data for figures (convergence series, path samples) go under the single
  key ``"extra"`` (a JSON-able dict); they are kept in the store, not in
  ``results.csv``. A suite whose run calls a whole mission simply returns
  many metrics; ``planner`` is an opaque spec string the suite interprets.
- ``summary`` (optional) lists ``(metric, aggregate)`` pairs reported per
  planner over *all* its runs (``metrics`` are over successful runs), with
  an aggregate of :data:`comparisons.stats.AGGREGATES`: ``count_true``
  (how many runs say yes, of those that report it), ``sum``, ``median``,
  ``min``. A suite without it reports as before.
- ``reference`` runs once per case (in a worker, like a run) and is cached in
  the store, so an expensive reference (an exact MILP, a fine lattice) is
  never recomputed on resume. It returns ``{"value": float | None, ...}``
  (more keys are kept and shown); ``value`` is what ``quality`` is divided by.
- :meth:`Suite.derive` joins a run with its case's reference at report time
  (default: ``ratio = quality / value``); override it to add e.g. a gap.
- ``--option KEY=VALUE`` options are read with :meth:`Suite.option`
  (parsed, range-checked, the key named when bad); ``options_read`` lists
  the keys a suite reads, and any other key is refused before any run.
- Exceptions inside ``run`` / ``reference`` become error rows; they never
  stop a sweep.

Everything a worker needs travels with the job (the suite instance is
pickled), so a suite must be importable in the worker processes.
"""
from __future__ import annotations

import importlib
import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from models.errors import InputError

__all__ = [
    "MAX_CASES",
    "Case",
    "SuiteOptions",
    "Suite",
    "SuiteInputError",
    "register_suite",
    "get_suite",
    "suite_names",
    "cached_problem",
]


class SuiteInputError(InputError):
    """Bad input for a suite (missing data folder, bad option): the CLI exits 2."""


#: the most cases an option (``cases``, ``missions``) may ask a suite for
MAX_CASES = 10_000


@dataclass(frozen=True)
class Case:
    """One problem instance of a suite.

    name : stable identifier (part of the store key and of the run seeds).
    params : JSON-able values that rebuild the problem in any worker.
    size : value on the suite's size axis (e.g. number of nodes), or None.
    index : position in the suite's case list (figures draw the first few).
    """

    name: str
    params: dict = field(default_factory=dict, hash=False, compare=False)
    size: float | None = None
    index: int = 0


@dataclass(frozen=True)
class SuiteOptions:
    """What the command line passes to a suite.

    quick : the small version (few cases, short budgets) for smoke tests.
    data : a data folder given with ``--data`` (suites that read files).
    extra : further ``key=value`` options (strings), suite-specific.
    realtime : planners run on deadlines (``budget_s``) instead of their work
        budgets under the cap ``budget_s`` (the default: deterministic).
    """

    quick: bool = False
    data: str | None = None
    extra: dict = field(default_factory=dict, hash=False)
    realtime: bool = False


class Suite:
    """Base class of a comparison suite (see the module docstring)."""

    name: ClassVar[str] = ""
    kind: ClassVar[str] = "route"
    description: ClassVar[str] = ""
    default_planners: ClassVar[tuple] = ()
    #: planners of the ``--quick`` version (default: ``default_planners``)
    quick_planners: ClassVar[tuple] = ()
    runs: ClassVar[int] = 5
    budget_s: ClassVar[float] = 10.0
    quick_runs: ClassVar[int] = 2
    quick_budget_s: ClassVar[float] = 1.0
    #: budget of the reference computation (per case), s
    reference_budget_s: ClassVar[float] = 60.0
    quick_reference_budget_s: ClassVar[float] = 10.0
    quality: ClassVar[str] = ""
    higher_is_better: ClassVar[bool] = True
    metrics: ClassVar[tuple] = ()
    #: (metric, aggregate) pairs summarised over all runs (see the module docstring)
    summary: ClassVar[tuple] = ()
    #: what the ratio means, for table headers ("score / optimum")
    ratio_label: ClassVar[str] = "ratio"
    reference_label: ClassVar[str] = ""
    size_axis: ClassVar[str | None] = None
    #: the ``--option`` keys the suite reads, each with what it sets (any other key is refused)
    options_read: ClassVar[dict] = {}

    def __init__(self, options: SuiteOptions | None = None):
        self.options = options or SuiteOptions()

    # ------------------------------------------------------------------ options
    def check_options(self) -> None:
        """Refuse an ``--option`` key the suite does not read (SuiteInputError naming it and the known ones)."""
        for key in self.options.extra:
            if key not in self.options_read:
                from models.errors import did_you_mean, shown

                known = (f"its options: {', '.join(f'{k} ({v})' for k, v in self.options_read.items())}"
                         if self.options_read else "it takes none")
                raise SuiteInputError(f"--option {shown(key)}: no such option"
                                      f"{did_you_mean(key, self.options_read)}; {known}")

    def option(self, key: str, default, parse=int, lo=None, hi=None):
        """Option ``key`` (``--option key=value``) parsed by ``parse``, or
        ``default``; every number it gives must be finite and within
        ``lo``..``hi`` (SuiteInputError naming the key otherwise)."""
        raw = self.options.extra.get(key)
        if raw is None:
            return default
        from models.errors import shown_number, shown_value

        try:
            value = parse(raw)
        except (TypeError, ValueError):
            raise SuiteInputError(f"--option {key}: {shown_value(raw)} is not valid") from None
        for v in (value if isinstance(value, tuple) else (value,)):
            if isinstance(v, float) and not math.isfinite(v) or (lo is not None and v < lo) \
                    or (hi is not None and v > hi):
                bounds = f"in [{shown_number(lo)}, {shown_number(hi)}]" if hi is not None else \
                    f">= {shown_number(lo)}"
                raise SuiteInputError(f"--option {key}: must be {bounds}, got {shown_value(raw)}")
        return value

    # ------------------------------------------------------------------ declared by subclasses
    def cases(self) -> list[Case]:
        raise NotImplementedError

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        raise NotImplementedError

    def reference(self, case: Case, *, seed: int, budget_s: float) -> dict | None:
        """The case's reference (``{"value": ...}``), or None without one."""
        return None

    def findings(self, report) -> list[str]:
        """Markdown lines of what the suite finds over the whole sweep (its
        "Findings" section of summary.md); none by default."""
        return []

    def figures(self, report, out_dir: Path) -> list[Path]:
        """Suite-specific PNGs (the generic ones are drawn by the report)."""
        return []

    def check_planner(self, spec: str) -> None:
        """Raise (SpecError, ImportError...) if ``spec`` cannot run here; called
        once per spec before the sweep. Default: build it with the registry.
        A suite whose specs are not registry specs (a mission suite's
        ``route+path`` pair, say) overrides this."""
        from planners.registry import make

        make(self.kind, spec)

    # ------------------------------------------------------------------ defaults
    @property
    def has_reference(self) -> bool:
        return bool(self.reference_label)

    def planner_defaults(self) -> tuple:
        return (self.quick_planners or self.default_planners) if self.options.quick else self.default_planners

    def run_count(self) -> int:
        return self.quick_runs if self.options.quick else self.runs

    def run_budget_s(self) -> float:
        return self.quick_budget_s if self.options.quick else self.budget_s

    def budget(self, budget_s: float):
        """The planners' :class:`planners.base.Termination` of one run: their
        work budgets under the wall-clock cap ``budget_s`` (s), or, with
        ``--realtime``, the deadline ``budget_s``."""
        from planners.base import Termination

        return Termination(float(budget_s), realtime=bool(self.options.realtime))

    def reference_budget(self) -> float:
        return self.quick_reference_budget_s if self.options.quick else self.reference_budget_s

    def derive(self, metrics: dict, reference: dict | None) -> dict:
        """Metrics that need the reference: by default ``ratio = quality / value``
        (None when either is missing or not finite)."""
        return {"reference": _ref_value(reference), "ratio": ratio(metrics.get(self.quality), _ref_value(reference))}

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.kind, "description": self.description,
                "quality": self.quality, "higher_is_better": self.higher_is_better,
                "reference": self.reference_label or None, "ratio": self.ratio_label,
                "metrics": list(self.metrics), "size_axis": self.size_axis,
                "default_planners": list(self.default_planners),
                **({"summary": [list(pair) for pair in self.summary]} if self.summary else {})}

    def __repr__(self):
        return f"{type(self).__name__}({self.options!r})"


def _ref_value(reference: dict | None):
    if not reference:
        return None
    v = reference.get("value")
    return v if _finite(v) else None


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def ratio(value, reference) -> float | None:
    """value / reference, or None when either is missing, not finite, or reference is 0."""
    if not (_finite(value) and _finite(reference)) or reference == 0:
        return None
    return float(value) / float(reference)


# =========================================================================== registry

_BUILTIN = {
    "route-orienteering": "comparisons.suites.route_orienteering:RouteOrienteering",
    "route-oplib": "comparisons.suites.route_orienteering:RouteOPLib",
    "route-oplib-large": "comparisons.suites.route_orienteering:RouteOPLibLarge",
    "route-missions": "comparisons.suites.route_missions:RouteMissions",
    "route-scaling": "comparisons.suites.route_scaling:RouteScaling",
    "path-zermelo": "comparisons.suites.path_zermelo:PathZermelo",
    "path-vortex": "comparisons.suites.path_vortex:PathVortex",
    "path-vortex-coast": "comparisons.suites.path_vortex:PathVortexCoast",
    "path-adaptation": "comparisons.suites.path_adaptation:PathAdaptation",
    "mission-montecarlo": "comparisons.suites.mission_montecarlo:MissionMonteCarlo",
    "mission-stress": "comparisons.suites.mission_stress:MissionStress",
    "paper-table2": "comparisons.suites.paper_table2:PaperTable2",
}

_REGISTRY: dict[str, type] = {}


def register_suite(cls=None, *, name: str | None = None):
    """Register a Suite subclass under its ``name`` (usable as a decorator)."""

    def _do(c):
        nm = name or c.name
        if not nm:
            raise ValueError(f"suite {c!r} needs a name")
        _REGISTRY[nm] = c
        return c

    return _do(cls) if cls is not None else _do


def _importable(target: str) -> bool:
    mod = target.split(":")[0]
    try:
        return importlib.util.find_spec(mod) is not None
    except (ImportError, ValueError):
        return False


def suite_names() -> list[str]:
    """Names of the suites that can be run (registered, or built in and present)."""
    names = set(_REGISTRY) | {n for n, t in _BUILTIN.items() if _importable(t)}
    return sorted(names)


def get_suite(name: str) -> type:
    """The Suite class of ``name``; KeyError (with the known names) if unknown."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in _BUILTIN and _importable(_BUILTIN[name]):
        mod, cls = _BUILTIN[name].split(":")
        c = getattr(importlib.import_module(mod), cls)
        _REGISTRY[name] = c
        return c
    raise KeyError(f"unknown suite '{name}'; known suites: {', '.join(suite_names())}")


# =========================================================================== per-process problem cache

_PROBLEMS: dict[tuple, Any] = {}
_PROBLEMS_MAX = 16


def cached_problem(key: tuple, build):
    """``build()`` once per worker process and key (cases are rebuilt by pure
    functions of their parameters, so caching never changes a result)."""
    if key in _PROBLEMS:
        return _PROBLEMS[key]
    if len(_PROBLEMS) >= _PROBLEMS_MAX:
        _PROBLEMS.pop(next(iter(_PROBLEMS)))
    value = build()
    _PROBLEMS[key] = value
    return value
