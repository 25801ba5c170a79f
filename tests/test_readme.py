"""The README cannot drift: its worked example is the output of the command it names.

The README's "What a run prints" block is an excerpt of what `synchron run` prints on the embedded default
scenario; every line of it (but `...`) must appear in the real output. CPU times are the only numbers
allowed to differ (they depend on the machine): the T_CPU column of Table 2 and the CPU summary (TOM-P, LOP-P,
the battery guard) are masked.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from synchron.cli import main

README = Path(__file__).resolve().parent.parent / "README.md"


def worked_example_block() -> list[str]:
    text = README.read_text(encoding="utf-8")
    section = text.split("## What a run prints", 1)[1].split("\n## ", 1)[0]
    block = section.split("```", 2)[1]
    return [ln for ln in block.splitlines()[1:] if ln.strip()]


def mask_cpu(lines: list[str]) -> list[str]:
    """Lines with the CPU columns and CPU figures replaced by '*'."""
    out, col = [], None
    for ln in lines:
        tokens = ln.replace("path C", "path_C").split()  # one header token per column
        if "T_CPU" in tokens:
            col = tokens.index("T_CPU")
        elif col is not None and tokens and re.fullmatch(r"[-+.\d]+", tokens[0]) and len(tokens) > col:
            tokens[col] = "*"
            ln = " ".join(tokens)
        elif not tokens or not re.fullmatch(r"[-+.\d]+", tokens[0]):
            col = None if "T_CPU" not in tokens else col
        ln = re.sub(r"CPU TOM-P [\d.]+ s, LOP-P [\d.]+ s", "CPU TOM-P * s, LOP-P * s", ln)
        ln = re.sub(r", guard [\d.]+ s \(", ", guard * s (", ln)
        out.append(" ".join(ln.split()))
    return out


@pytest.mark.slow
def test_the_worked_example_is_what_synchron_run_prints(capsys, tmp_path):
    block = worked_example_block()
    assert any("arrived" in ln for ln in block), "the README's worked example shows no mission summary"
    code = main(["run", "--quiet", "--no-plots", "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert code == 0
    printed = mask_cpu(out.splitlines())
    shown = mask_cpu([ln for ln in block if ln.strip() != "..."])
    missing = [ln for ln in shown if ln not in printed]
    assert not missing, "README lines not printed by `synchron run` (update the README from its output):\n" + \
        "\n".join(missing)


# --------------------------------------------------------------------------- the commands as written
ROOT = README.parent


def quick_start_commands() -> list[str]:
    section = README.read_text(encoding="utf-8").split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [ln.strip() for ln in section.split("```", 2)[1].splitlines()[1:] if ln.strip()]


def test_the_quick_start_is_two_commands_that_leave_synchron_usable():
    first, second = quick_start_commands()  # exactly two
    for cmd in (first, second):
        assert cmd.startswith("python3 -m venv .venv && . .venv/bin/activate && pip install ")
    assert first.endswith("&& synchron run") and second.endswith("&& python -m pytest")
    assert 'pip install ".[test]"' in second
    assert "python -m pytest" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def readme_commands() -> list[str]:
    """Every `synchron ...` command the README shows (code blocks and inline code), as written; the
    synopsis block of "## Commands" (its [options]) excepted."""
    text = README.read_text(encoding="utf-8")
    cmds = []
    for i, block in enumerate(text.split("```")):
        lines = block.splitlines()[1:] if i % 2 else []
        cmds += [ln.split("#")[0].strip() for ln in lines if ln.startswith("synchron ") and "[" not in ln]
    inline = re.findall(r"`(synchron (?:run|path|route|field|export|compare|planners|moos)\b[^`]*)`", text)
    cmds += [c for c in inline if len(c.split()) > 2 or c.split()[1] in ("run", "planners")]  # not a bare name
    return sorted({c for c in cmds if "SCENARIO" not in c and "RECORD" not in c and "SUITE" not in c
                   and "INSTANCE" not in c and "COMMAND" not in c})


def test_every_readme_command_parses_and_names_files_that_exist():
    import shlex

    from synchron.cli import build_parser

    cmds = readme_commands()
    assert len(cmds) >= 8, cmds
    parser = build_parser()
    for cmd in cmds:
        argv = shlex.split(cmd)[1:]
        try:
            parser.parse_args(argv)
        except SystemExit as exc:
            pytest.fail(f"README command does not parse: {cmd} (exit {exc.code})")
        for arg in argv:
            if re.search(r"\.(toml|csv|geojson|nc)$", arg):
                assert (ROOT / arg).is_file(), f"README command names a missing file: {cmd}"


@pytest.mark.parametrize("cmd", [c for c in readme_commands() if c.split()[1] in ("field", "planners")])
def test_the_quick_readme_commands_run_as_written(cmd, capsys, monkeypatch):
    import shlex

    monkeypatch.chdir(ROOT)
    assert main(shlex.split(cmd)[1:]) == 0
    assert capsys.readouterr().out.strip()
