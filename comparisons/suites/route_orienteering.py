"""``route-orienteering`` and ``route-oplib``: the orienteering benchmark sets
with known values.

- ``route-orienteering``: the classic sets in ``classic/`` (Tsiligirides sets
  1 and 2, Chao's 64-node diamond set; 43 instances); the reference is the
  proven optimum of ``classic_known_values.csv``.
- ``route-oplib``: OPLib (Kobeaga, Merino & Lozano; 69 instances up to 400
  nodes); the reference is the score of the published EA4OP solution
  (``oplib_known_values.csv``), a strong best-known value;
- ``route-oplib-large``: the 24 OPLib graphs of 417-724 nodes
  (``oplib_large_known_values.csv``: the EA4OP route's score recomputed from
  its route), 30 s per run.

Metrics: the score (collected prizes), ``ratio = score / reference`` and
``gap = (reference - score) / reference`` (0 is optimal), the route's use of
the distance budget, CPU time. Distances follow the files' own rules
(:mod:`planners.route.instances`), so the scores are comparable with the
published ones.

Options: ``--option names=A,B`` runs only these instances (file stems, e.g.
``rd400-gen2-50``), ``--option max_nodes=N`` only those with at most N nodes.

Data folder: ``--data DIR``, else ``$SYNCHRON_DATA``, else
``../shared/data/orienteering`` next to the repository, else the planners'
own default (:data:`planners.route.instances.DATA_ROOT`). A folder that
holds an ``orienteering/`` subfolder is accepted too.
"""
from __future__ import annotations

from pathlib import Path

from comparisons.suites import (
    Case,
    Suite,
    SuiteInputError,
    cached_problem,
    ratio,
    register_suite,
)
from comparisons.suites.common import route_metrics

__all__ = ["RouteOrienteering", "RouteOPLib", "RouteOPLibLarge", "find_data_root"]

def _candidates(given: str | None) -> list[Path]:
    from planners.route.instances import data_roots

    return ([Path(given).expanduser()] if given else []) + data_roots()


def find_data_root(given: str | None, subdir: str) -> Path:
    """The orienteering data folder that holds ``subdir`` (``classic`` or ``oplib``).

    ``given`` (``--data``) must work if set; otherwise the first of
    :func:`planners.route.instances.data_roots` that does. Raises
    SuiteInputError naming what was tried."""
    tried = []
    for root in (_candidates(given)[:1] if given else _candidates(None)):
        for d in (root, root / "orienteering"):
            tried.append(str(d))
            if (d / subdir).is_dir():
                return d.resolve()
    how = "--data" if given else "--data DIR or set SYNCHRON_DATA"
    raise SuiteInputError(f"orienteering data ('{subdir}/') not found in {', '.join(dict.fromkeys(tried))}; "
                          f"use {how} (the folder with classic/ and oplib/)")


@register_suite
class RouteOrienteering(Suite):
    name = "route-orienteering"
    kind = "route"
    description = ("The classic orienteering benchmark sets (Tsiligirides 1984 sets 1-2, Chao et al. 1996 "
                   "diamond set): score / the proven optimum, gap, CPU time.")
    default_planners = ("aco", "aco:variant=paper", "greedy", "milp")
    quick_planners = ("aco", "greedy")
    runs = 3
    budget_s = 5.0
    quick_runs = 2
    quick_budget_s = 1.0
    quality = "score"
    higher_is_better = True
    metrics = ("gap", "score", "budget_used")
    ratio_label = "score / known optimum"
    reference_label = "known optimum"
    reference_budget_s = 5.0
    quick_reference_budget_s = 5.0
    subdir = "classic"
    #: the --quick cases: names (file stems) of a few instances
    quick_names = ("tsiligirides_problem_1_budget_40", "tsiligirides_problem_2_budget_30",
                   "set_64_1_45")
    size_axis = None
    options_read = {"names": "A,B,...: only these instances (file stems)",
                    "max_nodes": "only instances of at most this many nodes"}

    def _files(self, root: Path) -> list[Path]:
        from planners.route.instances import classic_instances

        return classic_instances(root)

    def cases(self) -> list[Case]:
        from planners.route.instances import load_instance

        root = find_data_root(self.options.data, self.subdir)
        files = self._files(root)
        if not files:
            raise SuiteInputError(f"no instance files under {root / self.subdir}")
        if self.options.quick:
            chosen = [f for f in files if f.stem in self.quick_names]
            files = chosen or files[:3]
        ex = self.options.extra
        if ex.get("names"):  # --option names=A,B: only these instances (file stems)
            want = [w.strip() for w in str(ex["names"]).replace(";", ",").split(",") if w.strip()]
            unknown = sorted(set(want) - {f.stem for f in files})
            if unknown:
                raise SuiteInputError(f"option names: no instance {', '.join(unknown)} in {root / self.subdir}")
            files = [f for f in files if f.stem in want]
        max_nodes = self.option("max_nodes", None, int, 2)
        out = []
        for i, f in enumerate(files):
            n = load_instance(f).n
            if max_nodes is None or n <= max_nodes:
                out.append(Case(f.stem, {"file": str(f), "set": f.parent.name}, float(n), i))
        return out

    def problem(self, case: Case):
        from planners.route.instances import load_instance

        return cached_problem((self.name, case.params["file"]), lambda: load_instance(case.params["file"]))

    def reference(self, case: Case, *, seed: int, budget_s: float) -> dict:
        from planners.route.instances import known_value

        kv = known_value(case.params["file"])
        if kv is None:
            return {"value": None, "status": "error", "message": "no known value for this instance"}
        proven = kv.optimum is not None  # a proven optimum, else a published heuristic's score
        return {"value": kv.value, "optimum": kv.optimum, "status": "optimal" if proven else "valid",
                "value_type": kv.kind, "nodes": self.problem(case).n}

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        from planners.registry import make

        prob = self.problem(case)
        res = make(self.kind, planner).plan(prob, self.budget(budget_s), seed=seed)
        m = route_metrics(res, prob)
        m["set"] = case.params["set"]
        return m

    def derive(self, metrics: dict, reference: dict | None) -> dict:
        ref = (reference or {}).get("value")
        r = ratio(metrics.get(self.quality), ref)
        return {"reference": ref, "ratio": r, "gap": None if r is None else 1.0 - r}


@register_suite
class RouteOPLib(RouteOrienteering):
    name = "route-oplib"
    description = ("OPLib (Kobeaga, Merino & Lozano), TSPLIB-derived instances up to 400 nodes, closed tours: "
                   "score / the EA4OP best-known score, gap, CPU time.")
    #: ``aco`` at its default work (100 iterations, TOM-P's budget) and with a work budget that
    #: takes at most about 7 s of CPU on any size (2000 iterations, stopping after 300 without
    #: improvement, scaled by (100 / n)^2 above 100 nodes; 60 on the graphs above 150 nodes, whose
    #: iterations are mostly kicks: 1.4-6.6 s), so that it ends on its work, not on the 10-s cap:
    #: same seed, same result, however busy the machine
    default_planners = ("aco", "aco:iterations=2000,stop_after=300,scale_nodes=100,large_iterations=60",
                        "aco:variant=paper", "greedy")
    ratio_label = "score / EA4OP score"
    reference_label = "EA4OP best-known score"
    subdir = "oplib"
    budget_s = 10.0
    quick_budget_s = 1.0
    quick_names = ("berlin52-gen1-50", "eil76-gen2-50", "brazil58-gen3-50")
    size_axis = "nodes"

    #: the CSV listing this suite's instances (its ``file`` column)
    listed_in = "oplib_known_values.csv"

    def _files(self, root: Path) -> list[Path]:
        import csv

        from planners.route.instances import oplib_instances

        listing = root / self.listed_in
        if not listing.is_file():
            raise SuiteInputError(f"no {self.listed_in} in {root}")
        with open(listing, newline="") as fh:
            listed = {Path(r["file"]).name for r in csv.DictReader(fh)}
        return [f for f in oplib_instances(root) if f.name in listed]


@register_suite
class RouteOPLibLarge(RouteOPLib):
    name = "route-oplib-large"
    description = ("OPLib's 24 graphs of 417-724 nodes (8 TSPLIB graphs x 3 generations), closed tours: "
                   "score / the EA4OP route's recomputed score, gap, CPU time.")
    #: ``aco`` at its default work (100 iterations) and with a work budget scaled by size (160
    #: iterations up to 500 nodes, 76 on 724: 13-36 s of CPU, median 19 s), so that the work, not the 30-s cap,
    #: ends the run on an idle core; on large graphs aco does not stop when it converges
    default_planners = ("aco", "aco:iterations=160,scale_nodes=500", "greedy")
    quick_planners = ("aco", "greedy")
    listed_in = "oplib_large_known_values.csv"
    budget_s = 30.0
    quick_budget_s = 5.0
    reference_budget_s = 30.0
    quick_reference_budget_s = 30.0
    quick_names = ("fl417-gen1-50", "pr439-gen2-50", "u724-gen1-50")
