"""docs/scenario.md is the validator's own schema, complete and up to date."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from models.scenario import ScenarioError, load_scenario, reference_markdown
from models.scenario.schema import CURRENT_KINDS, schema_tables

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"


def test_the_reference_is_up_to_date():
    assert DOC.read_text(encoding="utf-8") == reference_markdown(), (
        "docs/scenario.md is stale: run python -m models.scenario --reference docs/scenario.md")


def _documented() -> dict[str, list[tuple[str, str]]]:
    """section -> [(key, meaning)] of the document's tables."""
    out, section = {}, None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        h = re.match(r"^## (?:Top level|\[\[(.+)\]\]|\[(.+)\])$", line)
        if h:
            section = "" if line == "## Top level" else (f"{h.group(1)}[]" if h.group(1) else h.group(2))
            out[section] = []
            continue
        row = re.match(r"^\| `([^`]+)` \|(.*)\|$", line)
        if row and section is not None:
            out[section].append((row.group(1), row.group(2).split("|")[-1].strip()))
    return out


def _known_to_the_validator(text: str) -> set[str]:
    """The keys the validator lists when it refuses an unknown one."""
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=text)
    return set(str(e.value).split("known keys: ", 1)[1].split(", "))


def test_the_reference_lists_every_key_the_validator_knows():
    doc = _documented()
    keys = {s: {k for k, _ in rows} for s, rows in doc.items()}
    assert sum(len(v) for v in keys.values()) > 80
    for table in ("area", "vehicle", "random_obstacles", "coast", "bathymetry", "network", "mission", "uncertainty",
                  "planners", "leg"):
        assert keys[table] == _known_to_the_validator(f"[{table}]\nzz_unknown = 1\n"), table
    for kind in CURRENT_KINDS:
        known = _known_to_the_validator(f'[current]\nkind = "{kind}"\nzz_unknown = 1\n')
        rows = {k for k, meaning in doc["current"] if meaning.endswith(f"(kind = {kind})")} | {"kind"}
        assert rows == known, kind
    assert keys["obstacles[]"] == _known_to_the_validator("[[obstacles]]\nzz_unknown = 1\n")
    assert keys["current.vortices[]"] == _known_to_the_validator(
        '[current]\nkind = "lamb"\nvortices = [{zz_unknown = 1}]\n')
    assert keys[""] == {"base", "seed"}


def test_every_key_has_a_meaning_and_a_unit_where_it_has_one():
    for table, rows in schema_tables():
        for k, spec, _ in rows:
            assert spec.doc.strip(), f"{table}.{k} has no doc"
            for suffix, unit in (("_deg_s", "deg/s"), ("_m_s", "m/s"), ("_deg", "deg"), ("_m", "m"), ("_s", "s")):
                if k.endswith(suffix):
                    assert spec.unit == unit, f"{table}.{k} needs its unit {unit}"
                    break


def test_the_reference_is_printed_by_the_module(capsys):
    from models.scenario.reference import main

    assert main(["--reference"]) == 0
    assert capsys.readouterr().out == reference_markdown()
