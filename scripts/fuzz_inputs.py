"""Re-fuzz the command line's inputs with new seeds and count the outcomes.

    PYTHONPATH=. python scripts/fuzz_inputs.py [--seed S] [--scenarios N] [--runs N] [--instances N]
                                                [--loader N] [--ranges N] [--outputs N] [--records N]
                                                [--compare N] [--env N] [--show K]

Uses the generators of tests/fuzz_cases.py, tests/scenario_ranges.py and
tests/fuzz_edges.py (the suite's fuzz and range tests run them briefly and
derandomised): ``--loader`` scenario texts through ``load_scenario`` and the
world builders, ``--scenarios`` through ``synchron path`` and ``synchron
route``, ``--runs`` through ``synchron run`` (tiny budgets, no plots) and
``--instances`` instance files through ``synchron route``; ``--ranges``
scenarios with every value inside its documented range through ``path``
(straight, firefly), ``route`` and ``run`` in child processes (peak memory
and wall time measured); ``--outputs`` output paths that are devices, FIFOs,
sockets, folders, links, names too long or paths below files, through
every command that writes (a special file found replaced counts as bad);
``--records`` hand-edited records through ``synchron export``;
``--compare`` odd ``synchron compare`` options; ``--env`` odd environment
variables and a standard output on /dev/full. Prints the count of exits 0 /
1 / 2 / 3, of tracebacks and of exit-2 messages that name nothing, and the
first ``--show`` bad cases.
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(_ROOT), str(_ROOT / "tests")]

from fuzz_cases import (  # noqa: E402
    BASE_SCENARIO,
    instance_files,
    names_a_key,
    scenario_texts,
    to_toml,
)
from fuzz_edges import (  # noqa: E402
    OUTPUT_COMMANDS,
    TARGET_KINDS,
    compare_argv,
    edit_record,
    env_values,
    make_target,
    record_edits,
    untouched,
)
from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from scenario_ranges import ranged_texts  # noqa: E402


class Tally:
    def __init__(self, name: str):
        self.name = name
        self.codes = collections.Counter()
        self.tracebacks = 0
        self.unnamed = 0
        self.bad: list[str] = []
        self.t0 = None
        self.t1 = None
        self.slowest = (0.0, "")
        self.peak_rss = 0

    def record(self, code, err: str, path: str, case: str, wall_s: float = 0.0, rss: int = 0, named=None) -> None:
        """Count one case; ``named(message)`` says whether an exit-2 message names what it
        blames (default: a scenario key, the file ``path`` or a key of ``case``)."""
        self.t1 = time.perf_counter()
        self.t0 = self.t0 or self.t1
        self.codes[code] += 1
        if wall_s > self.slowest[0]:
            self.slowest = (wall_s, case)
        self.peak_rss = max(self.peak_rss, rss)
        tb = "Traceback" in err
        self.tracebacks += tb
        unnamed = False
        if code == 2:
            lines = err.strip().splitlines()
            message = lines[0].removeprefix("synchron: error: ") if lines else ""
            unnamed = len(lines) != 1 or not (named(message) if named else names_a_key(message, path, case))
            self.unnamed += unnamed
        if code not in (0, 1, 2) or tb or unnamed:
            self.bad.append(f"[{self.name}] exit {code}: {err.strip()[:400]}\n--- case:\n{case[:1500]}")

    def line(self) -> str:
        n = sum(self.codes.values())
        c = " ".join(f"{k}:{self.codes.get(k, 0)}" for k in (0, 1, 2, 3))
        other = sum(v for k, v in self.codes.items() if k not in (0, 1, 2, 3))
        extra = f", slowest {self.slowest[0]:.1f} s" if self.slowest[0] else ""
        extra += f", peak RSS {self.peak_rss / 1e6:.0f} MB" if self.peak_rss else ""
        return (f"{self.name:<10} {n:5d} cases  exits {c}{f' other:{other}' if other else ''}  "
                f"tracebacks {self.tracebacks}  unnamed exit-2 {self.unnamed}  "
                f"({(self.t1 or 0) - (self.t0 or 0):.0f} s{extra})")


def _cli(argv):
    from synchron.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: a bad option (its usage line and message), or --help
            code = exc.code
    return code, err.getvalue()


def _timed_cli(argv) -> tuple[int, str, float]:
    """:func:`_cli` and its wall time: (exit code, stderr, s)."""
    t0 = time.perf_counter()
    code, err = _cli(argv)
    return code, err, time.perf_counter() - t0


def _cli_process(argv, timeout_s: float, stdout=None, env=None):
    """``python -m synchron ARGV`` in a child process (stdout to ``stdout``, a
    file, default /dev/null; ``env``: variables to set): (exit code or 'timeout',
    stderr, wall s, peak RSS bytes)."""
    import os
    import subprocess

    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        p = subprocess.Popen([sys.executable, "-m", "synchron", *argv], stdout=stdout or subprocess.DEVNULL,
                             stderr=err, env={**os.environ, "PYTHONPATH": str(_ROOT), **(env or {})})
        deadline = t0 + timeout_s
        while True:
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                p.kill()
                pid, status, usage = os.wait4(p.pid, 0)
                status = None
                break
            time.sleep(0.05)
        p.returncode = 0  # reaped by wait4
        err.seek(0)
        text = err.read().decode("utf-8", "replace")
    code = "timeout" if status is None else os.waitstatus_to_exitcode(status)
    return code, text, time.perf_counter() - t0, usage.ru_maxrss * 1024


def _loader(text: str, path: Path):
    """load_scenario and every world builder; (2, message) on ScenarioError."""
    from mission.problems import check_planner_specs, leg_problem
    from models.limits import MemoryLimitError
    from models.scenario import ScenarioError, load_scenario
    from planners.base import ProblemError

    try:
        s = load_scenario(path)
        check_planner_specs(s)
        s.terrain(), s.network(), s.obstacles(), s.bathymetry(), s.current(), s.forecast(), leg_problem(s)
        return 0, ""
    except (ScenarioError, ProblemError, MemoryLimitError) as exc:
        return 2, f"synchron: error: {exc}"
    except Exception as exc:  # noqa: BLE001 - what the fuzz looks for
        import traceback

        return 3, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"


def _search(n: int, seed_value: int, body, **strategies) -> None:
    """Run ``body(**drawn)`` on ``n`` seeded hypothesis draws of ``strategies`` (none when ``n`` is 0)."""
    if n:
        seed(seed_value)(_settings(n)(given(**strategies)(body)))()


def _settings(n: int):
    return settings(max_examples=max(n, 1), deadline=None, database=None, suppress_health_check=list(HealthCheck))


def _arguments(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=20261216)
    ap.add_argument("--loader", type=int, default=1000)
    ap.add_argument("--scenarios", type=int, default=400)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--instances", type=int, default=500)
    ap.add_argument("--ranges", type=int, default=0, help="in-range scenarios through path/route/run (child processes)")
    ap.add_argument("--outputs", type=int, default=0, help="odd output paths through the commands that write")
    ap.add_argument("--records", type=int, default=0, help="hand-edited records through synchron export")
    ap.add_argument("--compare", type=int, default=0, help="odd synchron compare options")
    ap.add_argument("--env", type=int, default=0, help="odd environment variables, stdout on /dev/full")
    ap.add_argument("--show", type=int, default=5)
    ap.add_argument("--processes", action="store_true",
                    help="run the 'run' cases in child processes, measuring their peak memory")
    ap.add_argument("--timeout", type=float, default=300.0, help="per child process, s")
    return ap.parse_args(argv)


def _scenario_file(work: Path, text: str, name: str = "case.toml") -> Path:
    p = work / name
    p.write_text(text, encoding="utf-8")
    return p


def main(argv=None) -> int:
    args = _arguments(argv)
    work = Path(tempfile.mkdtemp(prefix="synchron-fuzz-"))
    tallies = [_fuzz_loader(args, work), _fuzz_cli(args, work, "path"), _fuzz_cli(args, work, "route"),
               _fuzz_runs(args, work), _fuzz_instances(args, work), _fuzz_ranges(args, work),
               _fuzz_outputs(args, work), _fuzz_records(args, work), _fuzz_compare(args, work), _fuzz_env(args, work)]
    return _report(tallies, args.show)


def _fuzz_loader(args, work: Path) -> Tally:
    """``--loader`` scenario texts through load_scenario and the world builders."""
    t = Tally("loader")

    def loader(text):
        p = _scenario_file(work, text)
        t0 = time.perf_counter()
        code, err = _loader(text, p)
        t.record(code, err, str(p), text, time.perf_counter() - t0)

    _search(args.loader, args.seed, loader, text=scenario_texts())
    return t


def _fuzz_cli(args, work: Path, command: str) -> Tally:
    """``--scenarios`` / 2 scenario texts through ``synchron path`` or ``synchron route``."""
    tc = Tally(command)

    def cli_case(text):
        p = _scenario_file(work, text)
        planner = "straight" if command == "path" else "greedy"
        code, err, wall = _timed_cli([command, str(p), "--planner", planner, "--time-budget", "0.2"])
        tc.record(code, err, str(p), text, wall)

    _search(args.scenarios // 2, args.seed + (1 if command == "path" else 11), cli_case, text=scenario_texts())
    return tc


def _fuzz_runs(args, work: Path) -> Tally:
    """``--runs`` scenario texts through ``synchron run`` (tiny budgets, no plots, good and bad --out)."""
    tr = Tally("run")

    def run_case(text, out):
        p = _scenario_file(work, text)
        target = {"ok": work / "out", "": "", "file": p, "below-file": p / "x"}[out]
        argv = ["run", str(p), "--out", str(target), "--route", "greedy", "--path", "straight", "--no-plots",
                "--quiet"]
        if args.processes:
            code, err, wall, rss = _cli_process(argv, args.timeout)
        else:
            (code, err, wall), rss = _timed_cli(argv), 0
        tr.record(code, err, str(p), f"--out {target!s}\n{text}", wall, rss)
        if rss > 2e9 or code == "timeout":
            tr.bad.append(f"[run] {code}, {wall:.0f} s, {rss / 1e9:.2f} GB:\n{text[:1500]}")

    _search(args.runs, args.seed + 2, run_case,
            text=scenario_texts(), out=st.sampled_from(["ok"] * 7 + ["", "file", "below-file"]))
    return tr


def _fuzz_instances(args, work: Path) -> Tally:
    """``--instances`` orienteering instance files through ``synchron route``."""
    ti = Tally("instances")

    def instance_case(case, planner):
        suffix, text = case
        p = work / f"case{suffix}"
        p.write_text(text, encoding="utf-8")
        code, err, wall = _timed_cli(["route", str(p), "--planner", planner, "--time-budget", "0.3"])
        ti.record(code, err, str(p), text, wall)

    _search(args.instances, args.seed + 3, instance_case,
            case=instance_files(), planner=st.sampled_from(["greedy", "aco:iterations=5", "milp"]))
    return ti


_RANGE_COMMANDS = (("path", "straight"), ("path", "straight"), ("path", "firefly"), ("route", "greedy"),
                   ("run", "greedy+straight"))


def _fuzz_ranges(args, work: Path) -> Tally:
    """``--ranges`` in-range scenarios through path/route/run in child processes:
    exits, peak memory (bad above 2 GB) and wall time (bad above the cap's limit plus 60 s)."""
    from caps import cap_limit_s

    t = Tally("ranges")
    cap = 1.0

    def range_case(text, how):
        command, planner = how
        p = _scenario_file(work, text)
        if command == "run":
            route, path = planner.split("+")
            argv = ["run", str(p), "--route", route, "--path", path, "--no-plots", "--quiet", "--out",
                    str(work / "out")]
        else:
            argv = [command, str(p), "--planner", planner, "--time-budget", str(cap)]
        code, err, wall, rss = _cli_process(argv, args.timeout)
        t.record(code, err, str(p), f"{' '.join(argv[:1] + argv[2:])}\n{text}", wall, rss)
        if rss > 2e9 or code == "timeout" or (command != "run" and wall > cap_limit_s(cap) + 60.0):
            t.bad.append(f"[ranges] {code}, {wall:.0f} s, {rss / 1e9:.2f} GB: {' '.join(argv)}\n{text[:1500]}")

    _search(args.ranges, args.seed + 4, range_case, text=ranged_texts(), how=st.sampled_from(_RANGE_COMMANDS))
    return t


def _small_record(work: Path) -> Path:
    """A record of a tiny mission (the fuzz's base scenario), written once."""
    out = work / "mission"
    if not (out / "record.json").exists():
        scen = _scenario_file(work, to_toml(BASE_SCENARIO), "base.toml")
        code, err = _cli(["run", str(scen), "--out", str(out), "--no-plots", "--quiet"])
        assert code in (0, 1), err
    return out / "record.json"


def _output_argv(command: str, target: str, work: Path, record: Path) -> list[str]:
    """The command line of ``command`` (:data:`fuzz_edges.OUTPUT_COMMANDS`) writing to ``target``."""
    scen = str(work / "base.toml")
    quick = ["--route", "greedy", "--path", "straight", "--quiet"]
    return {
        "export": ["export", str(record), "--format", "geojson", "--out", target],
        "export-default": ["export", target, "--format", "kml"],
        "run-out": ["run", scen, "--out", target, "--no-plots", *quick],
        "run-inner": ["run", scen, "--out", str(Path(target).parent), *quick],
        "run-animate": ["run", scen, "--out", str(Path(target).parent), "--no-plots", "--animate", *quick],
        "run-export": ["run", scen, "--out", str(Path(target).parent), "--no-plots", "--export", "moos", *quick],
        "path-out": ["path", scen, "--planner", "straight", "--out", target],
        "path-inner": ["path", scen, "--planner", "straight", "--out", str(Path(target).parent)],
        "compare-out": ["compare", "path-zermelo", "--quick", "--report-only", "--no-figures", "--out", target],
        "compare-store": ["compare", "path-zermelo", "--quick", "--report-only", "--no-figures", "--out",
                          str(Path(target).parent)],
    }[command]


_INNER_NAMES = {"run-inner": "record.json", "run-animate": "mission.gif", "run-export": "mission.bhv",
                "path-inner": "leg.png", "compare-store": "store.jsonl"}


def _fuzz_outputs(args, work: Path) -> Tally:
    """``--outputs`` odd output paths through every command that writes; bad: exit 3, a traceback,
    an exit 2 naming neither the option nor the file, a special file replaced."""
    import shutil

    t = Tally("outputs")
    record = _small_record(work)
    _scenario_file(work, to_toml(BASE_SCENARIO), "base.toml")

    def output_case(kind, command):
        case_dir = work / "case"
        if case_dir.exists():
            _chmod_all(case_dir)
            shutil.rmtree(case_dir)
        case_dir.mkdir()
        if command == "export-default":  # the default output, mission.kml next to the record, is the target
            keep = make_target(kind, case_dir, "mission.kml")[1]
            target = str(case_dir / "record.json")
            Path(target).write_text(record.read_text())
        else:
            target, keep = make_target(kind, case_dir, _INNER_NAMES.get(command, "target.out"))
        argv = _output_argv(command, target, work, record)
        code, err, wall = _timed_cli(argv)
        names = (lambda m: any(o in m for o in ("--out", "--animate", "--export", "cannot write", target or "@")))
        t.record(code, err, target, f"{kind}: {' '.join(argv)}", wall, named=names)
        replaced = untouched(keep)
        if replaced:
            t.bad.append(f"[outputs] {kind}: {' '.join(argv)}: replaced {replaced}")

    _search(args.outputs, args.seed + 5, output_case,
            kind=st.sampled_from(TARGET_KINDS), command=st.sampled_from(OUTPUT_COMMANDS))
    return t


def _chmod_all(folder: Path) -> None:
    import os

    for root, dirs, _ in os.walk(folder):
        for d in dirs:
            try:
                os.chmod(os.path.join(root, d), 0o755)
            except OSError:
                pass


def _fuzz_records(args, work: Path) -> Tally:
    """``--records`` hand-edited records through ``synchron export`` (every format, waypoints only or not)."""
    import json

    t = Tally("records")
    base = json.loads(_small_record(work).read_text())

    def record_case(edits, fmt, only):
        p = work / "edited.json"
        p.write_text(json.dumps(edit_record(base, edits), allow_nan=True))
        argv = ["export", str(p), "--format", fmt, "--out", str(work / f"edited.{fmt}")]
        if only:
            argv.append("--waypoints-only")
        code, err, wall = _timed_cli(argv)
        t.record(code, err, str(p), f"{edits}", wall)

    _search(args.records, args.seed + 6, record_case,
            edits=record_edits(), fmt=st.sampled_from(["geojson", "kml", "qgc", "moos"]), only=st.booleans())
    return t


def _fuzz_compare(args, work: Path) -> Tally:
    """``--compare`` odd options of ``synchron compare`` (``--report-only``: checked, nothing runs)."""
    t = Tally("compare")

    def compare_case(argv):
        argv = argv + ["--out", str(work / "compare")]
        code, err, wall = _timed_cli(argv)
        names = (lambda m: m.startswith(("--", "argument --", "unknown suite")) or m.split(": ")[0] in argv)
        t.record(code, err, "", " ".join(argv), wall, named=names)

    _search(args.compare, args.seed + 7, compare_case, argv=compare_argv())
    return t


def _fuzz_env(args, work: Path) -> Tally:
    """``--env`` odd environment variables (child processes), half with stdout on /dev/full."""
    t = Tally("env")
    scen = _scenario_file(work, to_toml(BASE_SCENARIO), "base.toml")

    def env_case(var, full, command):
        name, value = var
        argv = command + ([str(scen)] if command[0] == "path" else [])
        with open("/dev/full" if full else "/dev/null", "w") as out:
            code, err, wall, rss = _cli_process(argv, args.timeout, stdout=out, env={name: value})
        names = (lambda m: name in m or "standard output" in m)
        t.record(code, err, "", f"{name}={value!r} {' '.join(argv)}{' > /dev/full' if full else ''}", wall, rss,
                 named=names)

    _search(args.env, args.seed + 8, env_case,
            var=env_values(), full=st.booleans(),
            command=st.sampled_from([["planners"], ["--help"], ["path", "--planner", "straight"]]))
    return t


def _report(tallies: list[Tally], show: int) -> int:
    """Print the counts, the slowest cases and the first ``show`` bad cases; 1 if any was bad."""
    for tl in tallies:
        print(tl.line())
    for tl in tallies:
        if tl.slowest[0] > 30:
            print(f"\nslowest {tl.name} case ({tl.slowest[0]:.0f} s):\n{tl.slowest[1][:1500]}")
    total = sum(sum(tl.codes.values()) for tl in tallies)
    bad = [b for tl in tallies for b in tl.bad]
    print(f"total {total} cases, {len(bad)} bad")
    for b in bad[:show]:
        print("\n" + b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
