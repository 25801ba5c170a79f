"""Statuses named for what they promise: one table (STATUS_MEANINGS) printed by `synchron planners` and in
docs/statuses.md, settled the same way for every planner, read back from records and stores of earlier
versions, and used the same way by the comparisons."""
from pathlib import Path

import pytest

from planners.problems import (
    LEGACY_STATUS,
    STATUS_MEANINGS,
    PathResult,
    RouteResult,
    Status,
    settled_status,
)
from planners.status_table import status_markdown
from synchron.cli import main


def test_the_table_names_every_status_once_and_says_which_carry_a_valid_answer():
    assert [s for s, _, _ in STATUS_MEANINGS] == list(Status)
    assert {s.value for s, has, _ in STATUS_MEANINGS if has == "yes"} == {"optimal", "valid"}
    assert {s for s in Status if s.has_valid_answer} == {Status.OPTIMAL, Status.VALID}


def test_synchron_planners_prints_the_table_and_the_docs_hold_it(capsys):
    assert main(["planners"]) == 0
    out = capsys.readouterr().out
    table = out[out.index("statuses (valid answer attached?"):]
    for status, has, _ in STATUS_MEANINGS:
        assert f"  {status.value:<13}  {has:<3}  " in table
    doc = Path(__file__).resolve().parents[1] / "docs" / "statuses.md"
    assert doc.read_text(encoding="utf-8") == status_markdown(), (
        "docs/statuses.md is stale: run python -m planners.status_table docs/statuses.md")


def test_a_proven_route_is_optimal_and_an_unproven_one_valid():
    proven = RouteResult(status=Status.VALID, sequence=[0, 2], score=5.0, feasible=True, bound=5.0)
    gap = RouteResult(status=Status.VALID, sequence=[0, 2], score=4.0, feasible=True, bound=5.0)
    heuristic = RouteResult(status=Status.VALID, sequence=[0, 2], score=5.0, feasible=True)
    assert settled_status(proven) == Status.OPTIMAL
    assert settled_status(gap) == settled_status(heuristic) == Status.VALID


@pytest.mark.parametrize("stopped_by, expect", [("wall_clock", Status.TIMEOUT), ("work_budget", Status.VIOLATING),
                                                ("evaluation_budget", Status.VIOLATING),
                                                ("converged", Status.VIOLATING)])
def test_a_search_without_a_valid_answer_is_timeout_only_when_the_cap_ended_it(stopped_by, expect):
    for status in (Status.VIOLATING, Status.TIMEOUT):
        assert settled_status(PathResult(status=status, stopped_by=stopped_by)) == expect
    valid = PathResult(status=Status.VALID, stopped_by="wall_clock")  # the cap ended it with a valid answer
    assert settled_status(valid) == Status.VALID


def test_names_of_earlier_versions_are_read_and_unknown_ones_refused_by_name():
    assert Status.parse("exact") == Status.VALID and Status.parse("approximate") == Status.VIOLATING
    assert LEGACY_STATUS == {"exact": "valid", "approximate": "violating"}
    assert all(Status.parse(s.value) is s and Status.parse(s) is s for s in Status)
    with pytest.raises(ValueError, match=r"unknown planner status 'exactish' \(known: optimal, valid, "):
        Status.parse("exactish")


def test_comparison_rows_succeed_on_a_valid_answer_and_read_old_names():
    from comparisons.report import _row_status
    from comparisons.runner import _settle_status

    for given, status, success in (("exact", "valid", True), ("optimal", "optimal", True),
                                   ("timeout", "timeout", False), ("approximate", "violating", False)):
        row = {"status": given}
        _settle_status(row)
        assert (row["status"], row["success"]) == (status, success)
        assert _row_status({"status": given}) == status
    row = {"status": "done"}  # a status no version knows: an error row saying so
    _settle_status(row)
    assert row["status"] == "error" and not row["success"] and "unknown planner status 'done'" in row["message"]
