"""Instance readers (classic Tsiligirides/Chao text, OPLib) and known values."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from planners.route.instances import (
    DATA_ROOT,
    _explicit_matrix,
    classic_instances,
    known_value,
    load_instance,
    oplib_instances,
    tsplib_distances,
)

pytestmark = pytest.mark.skipif(not DATA_ROOT.is_dir(), reason="benchmark data not available")

OPLIB = DATA_ROOT / "oplib" / "instances"
CLASSIC = DATA_ROOT / "classic"


def _csv(name):
    with open(DATA_ROOT / name, newline="") as fh:
        return list(csv.DictReader(fh))


# ----------------------------------------------------------------------- classic


def test_classic_reader_basics():
    p = load_instance(CLASSIC / "tsiligirides/set1/tsiligirides_problem_1_budget_05.txt")
    assert p.n == 32 and p.time_budget_s == 5.0
    assert (p.start, p.end) == (0, 1) and not p.closed
    assert p.labels == tuple(range(1, 33))
    # nodes 1 and 2: (10.5, 14.4), (11.2, 14.1); real Euclidean, no rounding
    assert p.travel_time[0, 1] == pytest.approx(math.hypot(0.7, 0.3), abs=1e-12)
    assert p.node_prize[0] == 0 and p.node_prize[1] == 0 and p.node_prize[2] == 10
    assert not p.edge_weight.any()


def test_every_classic_file_matches_its_csv_row():
    rows = _csv("classic_known_values.csv")
    assert len(rows) == len(classic_instances()) == 43
    for r in rows:
        p = load_instance(DATA_ROOT / r["instance_file"])
        assert p.n == int(r["n_nodes"]), r["instance_file"]
        assert p.time_budget_s == float(r["tmax"])


def test_classic_known_values():
    kv = known_value(CLASSIC / "tsiligirides/set2/tsiligirides_problem_2_budget_38.txt")
    assert kv.value == 360 and kv.optimum == 360
    kv = known_value(CLASSIC / "chao/set_64_1/set_64_1_30.txt")
    assert kv.value == 474 and kv.optimum is None  # best published, not proven


# ----------------------------------------------------------------------- OPLib


def test_oplib_euc_2d():
    p = load_instance(OPLIB / "gen1/berlin52-gen1-50.oplib")
    assert p.n == 52 and p.time_budget_s == 3771 and p.closed and p.start == 0
    # nodes 1 (565, 575) and 2 (25, 185): nint(666.108) = 666
    assert p.travel_time[0, 1] == 666
    assert p.node_prize.sum() == 52 and p.positions.shape == (52, 2)


def test_oplib_explicit_lower_diag_row():
    p = load_instance(OPLIB / "gen1/gr48-gen1-50.oplib")  # 0 / 593 0 / 409 258 0 / ...
    assert p.n == 48 and p.time_budget_s == 2523
    assert p.travel_time[1, 0] == p.travel_time[0, 1] == 593
    assert p.travel_time[2, 0] == 409 and p.travel_time[2, 1] == 258


def test_oplib_explicit_upper_row():
    p = load_instance(OPLIB / "gen2/brazil58-gen2-50.oplib")  # row 1: 2635 2713 2437 ...
    assert p.n == 58 and p.time_budget_s == 12698
    assert p.travel_time[0, 1] == 2635 and p.travel_time[0, 2] == 2713 and p.travel_time[2, 0] == 2713
    assert p.node_prize[:3].tolist() == [74, 15, 56]


def test_oplib_geo():
    p = load_instance(OPLIB / "gen1/gr202-gen1-50.oplib")
    # nodes 1 (37.44, -25.40), 2 (38.43, -9.08): TSPLIB GEO, computed by hand
    assert p.n == 202 and p.travel_time[0, 1] == 1449
    # node 8 (37.53, -4.46): the degrees are truncated, not rounded (rounding would give 1844)
    assert p.travel_time[0, 7] == 1835


def test_oplib_display_data_gives_positions():
    p = load_instance(OPLIB / "gen1/gr120-gen1-50.oplib")
    assert p.positions.shape == (120, 2) and p.positions[0].tolist() == [8.0, 124.0]


def test_every_oplib_file_matches_its_csv_row():
    rows = _csv("oplib_known_values.csv")
    if len(oplib_instances()) < 69:
        pytest.skip("the shipped subset of OPLib: the full set is not available here")
    # the folder holds the 69 graphs of up to 400 nodes of oplib_known_values.csv, and where the large set is
    # there too (oplib_large_known_values.csv: 417-724 nodes), those; nothing else
    large = _csv("oplib_large_known_values.csv") if (DATA_ROOT / "oplib_large_known_values.csv").exists() else []
    files = {DATA_ROOT / r["file"] for r in rows + large}
    assert len(rows) == 69 and set(oplib_instances()) == files
    assert all(int(r["n_nodes"]) <= 400 for r in rows) and all(int(r["n_nodes"]) > 400 for r in large)
    kinds = set()
    for r in rows:
        p = load_instance(DATA_ROOT / r["file"])
        assert p.n == int(r["n_nodes"]) and p.time_budget_s == float(r["cost_limit"])
        assert float(r["ea4op_route_cost"]) <= p.time_budget_s
        assert np.allclose(p.travel_time, p.travel_time.T) and (np.diag(p.travel_time) == 0).all()
        assert p.node_prize.sum() >= float(r["ea4op_route_score_recomputed"])
        kinds.add(r["edge_weight_type"])
    assert kinds == {"EUC_2D", "EXPLICIT", "GEO"}


def test_oplib_known_values():
    # the data folder ships no EA4OP solution files, so the look-up is what can be tested
    assert not list(DATA_ROOT.rglob("*.sol")) and not list(DATA_ROOT.rglob("*.tour"))
    kv = known_value(OPLIB / "gen2/gr48-gen2-50.oplib")
    assert kv.value == 1749 and kv.optimum == 1761  # an exact solve beat EA4OP here
    kv = known_value(OPLIB / "gen3/rd400-gen3-50.oplib")
    assert kv.value == 13088 and kv.optimum is None
    assert known_value(DATA_ROOT / "README.md") is None


# ----------------------------------------------------------------------- TSPLIB rules


def test_tsplib_rules():
    c = np.array([[0.0, 0.0], [10.0, 0.0], [1.0, 1.0]])
    att = tsplib_distances(c, "ATT")  # r = sqrt(100/10) = 3.16, nint 3 < r -> 4
    assert att[0, 1] == 4
    assert tsplib_distances(c, "CEIL_2D")[0, 2] == 2  # ceil(1.414)
    assert tsplib_distances(c, "EUC_2D")[0, 2] == 1  # nint(1.414)
    assert tsplib_distances(np.array([[0.0, 0.0], [0.5, 0.0]]), "EUC_2D")[0, 1] == 1  # nint rounds half up
    with pytest.raises(ValueError):
        tsplib_distances(c, "XRAY1")


# 4 nodes: the row-wise upper triangle 1..6 and the row-wise lower triangle 1..6 differ
_UPPER = np.array([[0, 1, 2, 3], [1, 0, 4, 5], [2, 4, 0, 6], [3, 5, 6, 0]], float)
_LOWER = np.array([[0, 1, 2, 4], [1, 0, 3, 5], [2, 3, 0, 6], [4, 5, 6, 0]], float)


@pytest.mark.parametrize("fmt,values,expected", [
    ("FULL_MATRIX", _UPPER.ravel().tolist(), _UPPER),
    ("UPPER_ROW", [1, 2, 3, 4, 5, 6], _UPPER),
    ("LOWER_COL", [1, 2, 3, 4, 5, 6], _UPPER),
    ("LOWER_ROW", [1, 2, 3, 4, 5, 6], _LOWER),
    ("UPPER_COL", [1, 2, 3, 4, 5, 6], _LOWER),
    ("UPPER_DIAG_ROW", [0, 1, 2, 3, 0, 4, 5, 0, 6, 0], _UPPER),
    ("LOWER_DIAG_ROW", [0, 1, 0, 2, 3, 0, 4, 5, 6, 0], _LOWER),
])
def test_explicit_formats(fmt, values, expected):
    assert np.array_equal(_explicit_matrix(values, 4, fmt), expected)
    with pytest.raises(ValueError):
        _explicit_matrix(values + [9], 4, fmt)


def test_known_value_of_a_large_oplib_graph_is_its_routes_recomputed_score(tmp_path):
    (tmp_path / "oplib" / "gen1").mkdir(parents=True)
    f = tmp_path / "oplib" / "gen1" / "u724-gen1-50.oplib"
    f.write_text("NAME : u724-gen1-50\n")
    (tmp_path / "oplib_large_known_values.csv").write_text(
        "generation,instance,file,n_nodes,cost_limit,edge_weight_type,ea4op_route_score,ea4op_route_cost,"
        "score_recomputed_from_route\ngen1,u724-gen1-50,oplib/instances/gen1/u724-gen1-50.oplib,724,20919,EUC_2D,"
        "430,20900,429\n")
    kv = known_value(f)
    assert kv is not None and kv.value == 429.0 and kv.optimum is None and kv.kind == "ea4op"
