"""Cut a mission record down to what the MOOS-IvP export and its check read, for test data.

Keeps ``frame``, ``vehicle``, ``network`` (waypoints, start, end, tasks),
``flown_sequence``, ``seed``, ``arrived`` and per leg ``edge``, ``path`` and
``times`` (rounded to 1 mm and 1 ms) and ``t_path_s``; ``scenario`` is set to
the scenario file's name (the test loads it itself). Writes atomically.

Run:  python scripts/moos_test_record.py RECORD.json OUT.json --scenario small.toml

tests/data/moos/small_record.json was made with

    synchron run tests/data/moos/small.toml --quiet --no-plots --out /tmp/small
    python scripts/moos_test_record.py /tmp/small/record.json tests/data/moos/small_record.json --scenario small.toml
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def cut(record: dict, scenario: str) -> dict:
    legs = [{"edge": leg["edge"], "path": [[round(v, 3) for v in p] for p in leg["path"]],
             "times": [round(t, 3) for t in leg["times"]], "t_path_s": round(float(leg["t_path_s"]), 3)}
            for leg in record["legs"]]
    net = record["network"]
    return {"scenario": scenario, "seed": record["seed"], "frame": record["frame"], "vehicle": record["vehicle"],
            "network": {k: net[k] for k in ("waypoints", "start", "end", "tasks")},
            "flown_sequence": record["flown_sequence"], "arrived": record["arrived"], "legs": legs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("record")
    ap.add_argument("out")
    ap.add_argument("--scenario", required=True, help="the scenario file's name to record")
    args = ap.parse_args(argv)
    from mission.io import atomic_write_json

    rec = json.loads(Path(args.record).read_text(encoding="utf-8"))
    atomic_write_json(Path(args.out), cut(rec, args.scenario), indent=None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
