"""Writes only ever replace a regular file; every output path is checked before
any work; a failed write is exit 2 naming the file, with nothing half-written
left behind; a standard output that cannot be written is exit 2, not a traceback."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from test_export import make_record
from test_input_limits import REPO, run_cli

from mission.io import OutputError, atomic_write_text, check_output_file

ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _special_files(d: Path) -> dict[str, Path]:
    """A folder, a FIFO, a socket and (as root) a character device, in ``d``."""
    made = {"folder": d / "folder.geojson", "fifo": d / "fifo.geojson", "socket": d / "socket.geojson"}
    made["folder"].mkdir()
    os.mkfifo(made["fifo"])
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(made["socket"]))
    sock.close()
    if os.geteuid() == 0:
        made["device"] = d / "null.geojson"
        os.mknod(made["device"], 0o666 | 0o020000, os.makedev(1, 3))  # a /dev/null of our own
    return made


@pytest.fixture
def never_works(monkeypatch):
    """Fail the test if any planning, mission or export work starts."""
    import mission.exporters as exporters
    import mission.problems
    import mission.synchron

    def fail(*a, **k):
        raise AssertionError("work started before the output paths were checked")

    monkeypatch.setattr(mission.synchron, "run_mission", fail)
    monkeypatch.setattr(mission.problems, "leg_problem", fail)
    monkeypatch.setattr(exporters, "export_files", fail)


def test_export_refuses_targets_that_are_not_regular_files(tmp_path, never_works):
    rec = tmp_path / "record.json"
    atomic_write_text(rec, __import__("json").dumps(make_record()))
    for what, target in _special_files(tmp_path).items():
        before = os.lstat(target)
        code, err = run_cli("export", str(rec), "--format", "geojson", "--out", str(target), "--waypoints-only")
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, (what, err)
        assert lines[0].startswith(f"synchron: error: --out: {target} is ") and \
            lines[0].endswith("; only a regular file is replaced"), err
        after = os.lstat(target)
        assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino), f"{what} was replaced"


def test_a_link_is_followed_to_the_file_it_points_to(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "to_fifo").symlink_to(fifo)
    with pytest.raises(OutputError, match=r"to_fifo \(a link to .*fifo\) is a FIFO"):
        atomic_write_text(tmp_path / "to_fifo", "x")
    assert Path(fifo).exists() and not Path(fifo).is_file()


@pytest.mark.parametrize("argv,blocked,option", [
    (["path", "--planner", "straight"], "leg.png", "--out"),
    (["run", "--quiet", "--route", "greedy", "--path", "straight"], "record.json", "--out"),
    (["run", "--quiet", "--route", "greedy", "--path", "straight"], "time_management.png", "--out"),
    (["run", "--quiet", "--no-plots", "--animate"], "mission.gif", "--animate"),
    (["run", "--quiet", "--no-plots", "--export", "moos"], "mission.moos_origin", "--export"),
    (["run", "--quiet", "--no-plots", "--export", "qgc"], "mission.plan", "--export"),
])
def test_every_output_file_is_checked_before_any_work(tmp_path, never_works, monkeypatch, argv, blocked, option):
    if blocked == "mission.gif":  # the animation's name depends on ffmpeg: make it the GIF either way
        import matplotlib.animation

        monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    out = tmp_path / "out"
    (out / blocked).mkdir(parents=True)
    code, err = run_cli(*argv, "--out", str(out))
    assert code == 2, err
    assert err.strip() == f"synchron: error: {option}: {out / blocked} is a folder; only a regular file is replaced"


def test_names_too_long_and_paths_below_files_are_refused_first(tmp_path, never_works):
    long_dir = tmp_path / ("x" * 300)
    code, err = run_cli("run", "--quiet", "--out", str(long_dir))
    assert code == 2 and "File name too long" in err and len(err.strip().splitlines()) == 1, err
    name = tmp_path / ("y" * 240 + ".geojson")  # fits, but its temporary file's name would not
    rec = tmp_path / "record.json"
    rec.write_text("{}")
    code, err = run_cli("export", str(rec), "--format", "geojson", "--out", str(name))
    assert code == 2 and f"--out: cannot write {name}: File name too long" in err, err
    code, err = run_cli("export", str(rec), "--format", "geojson", "--out", str(rec / "x.geojson"))
    assert code == 2 and f"{rec} exists and is not a folder" in err, err
    code, err = run_cli("export", str(rec), "--format", "geojson", "--out", "/proc/synchron/x.geojson")
    assert code == 2 and "--out: cannot write /proc/synchron/x.geojson" in err, err


def test_a_full_disk_at_write_time_is_exit_2_naming_the_file_with_nothing_left(tmp_path):
    """RLIMIT_FSIZE makes every write past 2 kB fail (EFBIG), as a full disk would (ENOSPC)."""
    rec = tmp_path / "record.json"
    rec.write_text(__import__("json").dumps(make_record()))
    out = tmp_path / "new.geojson"
    script = ("import resource, sys\nresource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))\n"
              "from synchron.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    r = subprocess.run([sys.executable, "-c", script, "export", str(rec), "--format", "geojson", "--out", str(out),
                        "--waypoints-only"], capture_output=True, text=True, env=ENV, cwd=tmp_path, timeout=300)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [f"synchron: error: cannot write {out}: File too large"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]  # no partial or temporary file


def test_a_store_that_cannot_take_a_row_is_exit_2(tmp_path, monkeypatch):
    import errno

    from comparisons.store import Store

    store = Store(tmp_path / "store.jsonl", fsync=False)

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("comparisons.store.os.write", full)
    with pytest.raises(OutputError, match=f"^cannot write {tmp_path / 'store.jsonl'}: No space left on device$"):
        store.append({"suite": "s", "case": "c", "planner": "p", "run": 0, "seed": 0, "status": "exact"})
    store.close()


def test_a_store_or_report_file_that_is_a_folder_is_exit_2_before_any_run(tmp_path):
    for name in ("store.jsonl", "store.jsonl.lock", "summary.md", "results.csv"):
        out = tmp_path / name.replace(".", "_")
        (out / name).mkdir(parents=True)
        code, err = run_cli("compare", "path-zermelo", "--quick", "--out", str(out))
        assert code == 2 and err.strip() == (f"synchron: error: --out: {out / name} is a folder; only a regular "
                                             "file is replaced"), err
        assert not (out / "results.jsonl").exists()
    fifo = tmp_path / "fifo_store"
    fifo.mkdir()
    os.mkfifo(fifo / "store.jsonl")  # opening it would block the sweep
    from comparisons.store import Store

    with pytest.raises(OutputError, match="is a FIFO"):
        Store(fifo / "store.jsonl")


@pytest.mark.parametrize("argv", [["planners"], ["--help"], ["planners", "--json"], []])
def test_a_standard_output_that_cannot_be_written_is_exit_2(argv):
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "synchron", *argv], stdout=full, stderr=subprocess.PIPE,
                           text=True, env=ENV, cwd=REPO, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines()[-1] == ("synchron: error: cannot write to the standard output: "
                                                 "No space left on device")
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr


def test_check_output_file_refuses_read_only_and_empty_targets(tmp_path):
    with pytest.raises(OutputError, match="^--x: must name a file"):
        check_output_file("", "--x")
    ro = tmp_path / "ro.txt"
    ro.write_text("keep")
    ro.chmod(0o444)
    if os.geteuid() != 0:  # root may write anything
        with pytest.raises(OutputError, match="is read-only"):
            check_output_file(ro)
    assert check_output_file(tmp_path / "new" / "a.txt") == tmp_path / "new" / "a.txt"
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == []  # the probe left nothing
