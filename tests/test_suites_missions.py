"""The mission-level comparison suites end to end (quick versions)."""
import json

import pytest

from synchron.cli import main


@pytest.mark.parametrize("suite,planner,figure", [
    ("path-adaptation", "firefly:fireflies=30,iterations=30", "adaptation_leg-0.png"),
    ("paper-table2", "greedy+straight", "fig15_time_management_greedy_straight.png"),
])
@pytest.mark.slow
def test_mission_suites_run_end_to_end(tmp_path, capsys, suite, planner, figure):
    out = tmp_path / suite
    code = main(["compare", suite, "--quick", "--planners", planner, "--executor", "serial", "--out", str(out),
                 "--no-progress"])
    capsys.readouterr()
    assert code == 0
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 2 and all(r["status"] != "error" for r in rows)
    assert (out / figure).stat().st_size > 5000
    if suite == "path-adaptation":
        assert all(r["replans"] >= 1 and r["t_online_s"] > 0 and r["t_offline_s"] > 0 for r in rows)
    else:
        assert all(r["arrived"] in (True, False) and "remaining_time_s" in r for r in rows)
        assert (out / "table2" / "greedy_straight.txt").read_text().count("M_SEQ-1") == 2


def test_a_mission_spec_needs_route_and_path(tmp_path, capsys):
    code = main(["compare", "paper-table2", "--quick", "--planners", "aco", "--out", str(tmp_path / "x")])
    assert code == 2 and "ROUTE+PATH" in capsys.readouterr().err
