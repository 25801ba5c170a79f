"""Bad input ends with exit 2 and one line naming the key, before any long
work; values that would run away are refused with the limit named; output
folders are checked first; interrupted runs leave no debris and end with 130."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from mission.io import (
    OutputError,
    atomic_write_text,
    check_output_dir,
    remove_stale_temporaries,
)
from models import limits
from models.limits import MemoryLimitError, check_memory, memory_limit_bytes
from models.scenario import MAX_WORLD_UPDATES, ScenarioError, load_scenario
from planners.route.instances import InstanceError, load_instance
from synchron.cli import main

REPO = Path(__file__).resolve().parents[1]


def run_cli(*argv) -> tuple[int, str]:
    """(exit code, stderr) of ``synchron ARGV`` in this process, argparse's errors included."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's errors (one line, exit 2)
            code = exc.code
    return code, err.getvalue()


@pytest.fixture
def small_memory(monkeypatch):
    """A 20 MB memory limit, so that guards can be tested with small inputs."""
    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", "0.02")
    assert memory_limit_bytes() == pytest.approx(2e7)


# ----------------------------------------------------------------------- the limit itself


def test_memory_limit_is_a_share_of_the_machine_at_most_1_5_gb(monkeypatch):
    monkeypatch.delenv("SYNCHRON_MEMORY_LIMIT_GB", raising=False)
    total = limits.total_memory_bytes()
    assert total and total > 1e8
    assert memory_limit_bytes() == pytest.approx(min(limits.MAX_BYTES, limits.MEMORY_SHARE * total))
    with pytest.raises(MemoryLimitError, match=r"^coast\.resolution_m: .*2e\+03 GB, over the memory limit"):
        check_memory("coast.resolution_m", "a raster", 2e12)
    check_memory("coast.resolution_m", "a raster", 1e6)  # fits
    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", "nonsense")  # ignored
    assert memory_limit_bytes() == pytest.approx(min(limits.MAX_BYTES, limits.MEMORY_SHARE * total))


# ----------------------------------------------------------------------- run-away values

GULF = 'base = "none"\n[area]\norigin_lat = -35.10\norigin_lon = 138.42\n[coast]\nsource = "gulf-st-vincent"\n'


def test_a_1_m_coast_raster_is_refused_before_allocating():
    scen = load_scenario(text=GULF + "resolution_m = 1\n")
    tracemalloc.start()
    try:
        with pytest.raises(ScenarioError) as e:
            scen.terrain()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert e.value.key == "coast.resolution_m"
    assert "16000 x 16000 cells" in str(e.value) and "memory limit" in str(e.value)
    assert peak < 50e6  # refused before the raster (16 GB) was built


def test_the_coast_raster_at_the_default_resolution_fits():
    t = load_scenario(text=GULF).terrain()
    assert 0.05 < t.land_fraction < 0.5
    assert t.raster.values.nbytes < memory_limit_bytes() / 10


def test_2000_waypoints_are_refused_with_the_limit():
    with pytest.raises(ScenarioError, match=r"^network\.waypoints: must be <= 300, got 2000"):
        load_scenario(text="[network]\nwaypoints = 2000\n")
    rows = "\n".join(f"[{i}.0, 0.0, 10.0]," for i in range(301))
    with pytest.raises(ScenarioError, match=r"^network\.positions: needs 2 to 300 waypoints"):
        load_scenario(text=f"base = \"none\"\n[area]\nx = [0, 1000]\n[network]\npositions = [{rows}]\n")


def test_edge_estimates_are_refused_when_they_would_not_fit(small_memory):
    from mission.estimates import estimate_edges
    from models.ocean import UniformCurrent

    rng = np.random.default_rng(1)
    small = rng.uniform(0, 5000, (20, 3))
    est = estimate_edges(small, 2.5, UniformCurrent(0.2, 0.0), None, "straight-forecast")
    assert np.isfinite(est.times).all()
    with pytest.raises(MemoryLimitError) as e:  # 100 waypoints: 9900 edges x 40 samples x 300 B = 119 MB
        estimate_edges(rng.uniform(0, 5000, (100, 3)), 2.5, UniformCurrent(0.2, 0.0), None, "straight-forecast")
    assert e.value.key == "network.waypoints" and "9900 directed edges" in str(e.value)


def test_too_many_world_updates_are_refused_before_the_mission_starts(monkeypatch):
    import mission.synchron as ms

    called = []
    monkeypatch.setattr(ms._Mission, "plan_route", lambda self, warm: called.append(1))
    scen = load_scenario(text="[planners]\nreplan_every_s = 0.001\nroute = \"greedy\"\npath = \"straight\"\n")
    with pytest.raises(ScenarioError) as e:
        ms.run_mission(scen)
    assert e.value.key == "planners.replan_every_s"
    assert "10800000 updates" in str(e.value) and f"at most {MAX_WORLD_UPDATES}" in str(e.value)
    assert not called
    ms.check_update_count(scen, 10800.0 / MAX_WORLD_UPDATES, 10800.0)  # exactly the limit: allowed
    with pytest.raises(ScenarioError, match="mission.time_budget_s"):
        ms.check_update_count(load_scenario(text=""), 600.0, 600.0 * (MAX_WORLD_UPDATES + 1))


def test_an_evolving_field_too_fine_for_its_horizon_is_refused():
    text = '[current]\nkind = "lamb"\nevolve = true\nupdate_rate = 3600\n[leg]\nstart_time = 1e9\n'
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=text)
    assert e.value.key == "current.update_rate" and "random-walk steps" in str(e.value)
    load_scenario(text=text.replace("1e9", "0"))  # 10 800 steps over the mission: fine


def test_the_evolving_field_keeps_its_steps_within_the_limit(small_memory):
    from models.ocean import LambVortexField

    f = LambVortexField(np.array([[0.0, 0.0]]), np.array([500.0]), np.array([300.0]), evolve=True,
                        update_rate=3600.0, depth_variation=0.2, n_layers=3)
    v = f.velocity(np.array([[100.0, 0.0, 5.0]]), 3600.0)  # 3600 steps: about 2 MB
    assert np.isfinite(v).all()
    assert len(f._snapshots) <= memory_limit_bytes() / 610 + 1
    with pytest.raises(MemoryLimitError, match="current.update_rate"):
        f.velocity(np.array([[100.0, 0.0, 5.0]]), 1e6)  # a million steps: 610 MB


def test_a_large_map_image_and_a_fine_bathymetry_are_refused(small_memory, tmp_path):
    from PIL import Image

    img = tmp_path / "map.png"
    Image.new("RGB", (400, 400), (0, 0, 255)).save(img)  # 160 000 px x 160 B = 26 MB
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=f'[coast]\nsource = "image:{img}"\n').terrain()
    assert e.value.key == "coast.source" and "400 x 400 pixels" in str(e.value)
    with pytest.raises(ScenarioError) as e:
        load_scenario(text='[bathymetry]\nsource = "synthetic"\nresolution_m = 10\n').bathymetry()
    assert e.value.key == "bathymetry.resolution_m"
    assert load_scenario(text='[bathymetry]\nsource = "synthetic"\nresolution_m = 200\n').bathymetry() is not None


def test_a_huge_instance_dimension_is_refused_before_reading_the_nodes(tmp_path):
    p = tmp_path / "big.oplib"
    p.write_text("NAME: big\nDIMENSION: 1000000\nCOST_LIMIT: 5\nNODE_COORD_SECTION\n1 0 0\n")
    with pytest.raises(InstanceError) as e:
        load_instance(p)
    assert e.value.key == "DIMENSION" and "1000000 x 1000000 distance matrix" in str(e.value)


# ----------------------------------------------------------------------- messages

@pytest.mark.parametrize("text,key,fragment", [
    ('[area]\norigin_lat = 0\n[coast]\nsource = "gulf-st-vincent"\n', "area", "outside the Gulf St Vincent"),
    ('[area]\norigin_lat = -34.95\norigin_lon = 138.25\nx = [-60000, 60000]\ny = [-60000, 60000]\n'
     '[coast]\nsource = "gulf-st-vincent"\n', "area", "coastline data"),
    ("[area]\nx = [0, 0]\n", "area.x", "min must be below max"),
    ("[area]\nx = [0, 1e12]\n", "area.x", "must be <= 1000000, got 1000000000000"),
    ("seed = " + "[" * 500 + "]" * 500 + "\n", "", "nested too deeply"),
    ('[current]\nknd = "lamb"\ndepth_variation = 0.2\n', "current.knd", "did you mean 'kind'"),
    ('[current]\nkind = "uniform"\ndepth_variation = 0.2\n', "current.depth_variation", "kind = lamb"),
    ('[current]\nkind = "lam"\n', "current.kind", "did you mean 'lamb'"),
    ('[planners]\nroute = ""\n', "planners.route", "must name a route planner"),
    ("[network]\nweight_range = [1e308, 1e308]\n", "network.weight_range", "must be integers"),
    ("[network]\nweight_range = [2.5, 10]\n", "network.weight_range", "must be integers"),
    ('[current]\nkind = "lamb"\nn_vortices = [2.0, 4]\n', "current.n_vortices", "must be integers"),
    ("[network]\ntask_edges = [[1, 2, 3]]\n", "network.task_edges", "needs network.positions"),
    ('[network]\npositions = [[0, 0, 10], [100, 0, 10]]\nwaypoints = 7\n', "network.waypoints", "random network"),
    ('[network]\npositions = [[0, 0, 10], [100, 0, 10]]\ntask_edges = [[1, 2, 3], [2, 1, 4]]\n',
     "network.task_edges[1]", "a second task"),
    ('[bathymetry]\nsource = "synthetic"\nshallow_m = 300\ndeep_m = 200\n', "bathymetry.shallow_m", "deeper than"),
    ('[bathymetry]\nsource = "synthetic"\nresolution_m = 0.001\n', "bathymetry.resolution_m", "at least 1 m"),
    ('[coast]\nsource = "image:"\n', "coast.source", "needs the image file's path"),
    ('[current]\nkind = "lamb"\nvortices = []\n', "current.vortices", "is empty"),
    ("[area]\nx = [0, 0.5]\n", "area.x", "at least 1 m wide"),
    ("[random_obstacles]\ncount = 1000\nradius_range = [50000, 100000]\n", "random_obstacles.count",
     "only 0 of 1000 obstacles fit"),
])
def test_bad_scenarios_name_the_key(text, key, fragment):
    with pytest.raises(ScenarioError) as e:
        s = load_scenario(text=text)
        s.terrain(), s.network(), s.obstacles()
    assert e.value.key == key, str(e.value)
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text,key,fragment", [
    ('[planners]\npath = "fireflyy"\n', "planners.path", "did you mean 'firefly'"),
    ('[planners]\nroute = "aco>"\n', "planners.route", "empty stage"),
])
def test_bad_planner_specs_name_the_key_where_the_planners_are_known(text, key, fragment, tmp_path):
    """The world floor loads the spec; the mission floor (which knows the planners) refuses it, and each
    command answers exit 2 with that one line before any work."""
    from mission.problems import check_planner_specs

    s = load_scenario(text=text)
    with pytest.raises(ScenarioError) as e:
        check_planner_specs(s)
    assert e.value.key == key, str(e.value)
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)
    f = tmp_path / "bad.toml"
    f.write_text(text)
    for argv in (["run", str(f), "--out", str(tmp_path / "out")], ["path", str(f)], ["route", str(f)]):
        code, err = run_cli(*argv)
        assert code == 2 and err.strip() == f"synchron: error: {e.value}", (argv, err)


def test_a_layered_field_over_a_zero_width_depth_band_is_one_layer():
    s = load_scenario(text='base = "none"\n[area]\ndepth = [50, 50]\n[current]\nkind = "lamb"\ndepth_variation = 0.5\n'
                           '[leg]\nstart = [0, 0, 50]\ngoal = [3000, 0, 50]\n')
    f = s.current()
    assert not f.layered
    assert np.isfinite(f.velocity(np.array([[1000.0, 500.0, 50.0]]))).all()


def test_long_values_are_cut_in_messages():
    from mission.problems import check_planner_specs

    with pytest.raises(ScenarioError) as e:
        check_planner_specs(load_scenario(text='[planners]\nroute = "' + "x" * 1_000_000 + '"\n'))
    assert len(str(e.value)) < 300 and "..." in str(e.value)
    with pytest.raises(ScenarioError) as e:
        load_scenario(text='[vehicle]\nspeed = "' + "y" * 10_000 + '"\n')
    assert len(str(e.value)) < 200


@pytest.mark.parametrize("name,content", [
    ("garbage.png", os.urandom(300)), ("empty.png", b""), ("toml.png", b"[area]\nx = [0, 1]\n"),
])
def test_bad_map_images_are_exit_2(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=f'[coast]\nsource = "image:{p}"\n').terrain()
    assert e.value.key == "coast.source" and "cannot read" in str(e.value)


def test_map_image_paths_that_are_not_images(tmp_path):
    from PIL import Image

    for src, fragment in (("/dev/null", "not a file"), (str(tmp_path), "not a file"),
                          (str(tmp_path / "nothing.png"), "not found")):
        with pytest.raises(ScenarioError, match=fragment) as e:
            load_scenario(text=f'[coast]\nsource = "image:{src}"\n').terrain()
        assert e.value.key == "coast.source"
    one = tmp_path / "one.png"
    Image.new("RGB", (1, 1), (0, 0, 255)).save(one)
    with pytest.raises(ScenarioError, match="1 x 1 pixels; at least 2 x 2"):
        load_scenario(text=f'[coast]\nsource = "image:{one}"\n').terrain()


def test_files_that_are_not_scenarios_get_one_line(tmp_path):
    readme = REPO / "README.md"
    code, err = run_cli("path", str(readme), "--planner", "straight")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "not valid TOML" in err
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    code, err = run_cli("path", str(binary), "--planner", "straight")
    assert code == 2 and "not a text (UTF-8) file" in err and len(err.strip().splitlines()) == 1
    code, err = run_cli("path", str(tmp_path), "--planner", "straight")
    assert code == 2 and "not a scenario file" in err


# ----------------------------------------------------------------------- instances

OPLIB = textwrap.dedent("""\
    NAME: x
    TYPE: OP
    DIMENSION: 3
    COST_LIMIT: 5
    EDGE_WEIGHT_TYPE: EUC_2D
    NODE_COORD_SECTION
    1 0 0
    2 1 0
    3 0 1
    NODE_SCORE_SECTION
    1 0
    2 1
    3 1
    DEPOT_SECTION
    1
    -1
    EOF
    """)


@pytest.mark.parametrize("edit,key,fragment", [
    (lambda t: "NAME: x\n", "DIMENSION", "missing"),
    (lambda t: t.replace("COST_LIMIT: 5\n", ""), "COST_LIMIT", "missing"),
    (lambda t: t.replace("COST_LIMIT: 5", "COST_LIMIT : nan"), "COST_LIMIT", "not finite"),
    (lambda t: t.replace("EUC_2D", "EXPLICIT"), "EDGE_WEIGHT_SECTION", "missing"),
    (lambda t: t.replace("3 1\nDEPOT", "9 1\nDEPOT"), "NODE_SCORE_SECTION, line 13", "node 9 is not one of"),
    (lambda t: t.replace("DEPOT_SECTION\n1\n", "DEPOT_SECTION\n7\n"), "DEPOT_SECTION", "node 7 is not one of"),
    (lambda t: t.replace("2 1 0", "1 1 0"), "NODE_COORD_SECTION", "listed twice"),
    (lambda t: t.replace("DIMENSION: 3", "DIMENSION: 0"), "DIMENSION", "at least 2 nodes"),
    (lambda t: t.replace("DIMENSION: 3", "DIMENSION: 1"), "DIMENSION", "at least 2 nodes"),
    (lambda t: t.replace("DIMENSION: 3", "DIMENSION: 2"), "NODE_COORD_SECTION", "3 nodes for DIMENSION 2"),
    (lambda t: t.replace("DIMENSION: 3", "DIMENSION: 9"), "NODE_COORD_SECTION", "truncated"),
    (lambda t: t[:120], "line 10", "neither 'KEY : value' nor a section"),
    (lambda t: t.split("3 1\nDEPOT_SECTION")[0], "NODE_SCORE_SECTION", "2 scores for DIMENSION 3"),
    (lambda t: t.split("DEPOT_SECTION")[0], "DEPOT_SECTION", "missing"),
    (lambda t: t.replace("DEPOT_SECTION\n1\n", "DEPOT_SECTION\n1 2\n"), "DEPOT_SECTION", "one depot expected"),
    (lambda t: t.replace("\n-1\n", "\n"), "DEPOT_SECTION", "must end with -1"),
    (lambda t: t.replace("2 1 0", "2 inf 0"), "NODE_COORD_SECTION, line 8", "not finite"),
    (lambda t: t.replace("EUC_2D", "XRAY_2D"), "EDGE_WEIGHT_TYPE", "not supported"),
])
def test_malformed_oplib_files_name_the_key(tmp_path, edit, key, fragment):
    p = tmp_path / "x.oplib"
    p.write_text(edit(OPLIB))
    with pytest.raises(InstanceError) as e:
        load_instance(p)
    assert e.value.key == key, str(e.value)
    assert fragment in str(e.value)
    code, err = run_cli("route", str(p), "--planner", "greedy", "--time-budget", "0.2")
    assert code == 2 and f"{p}: {key}" in err and len(err.strip().splitlines()) == 1


def test_the_valid_oplib_file_plans(tmp_path):
    p = tmp_path / "x.oplib"
    p.write_text(OPLIB)
    prob = load_instance(p)
    assert prob.n == 3 and prob.time_budget_s == 5 and list(prob.node_prize) == [0, 1, 1]


@pytest.mark.parametrize("text,key", [
    ("15 1\n1 2\n3 4\n", "line 2"),
    ("15 1\n1 2 3\n", ""),
    ("15 1\n1 2 3\n4 5 nan\n", "line 3"),
    ("-4 1\n1 2 3\n4 5 6\n", "line 1"),
    ("15 1 2 3\n1 2 3\n4 5 6\n", "line 1"),
])
def test_malformed_classic_files_name_the_line(tmp_path, text, key):
    p = tmp_path / "c.txt"
    p.write_text(text)
    with pytest.raises(InstanceError) as e:
        load_instance(p)
    assert e.value.key == key


# ----------------------------------------------------------------------- output folders


@pytest.fixture
def never_plans(monkeypatch):
    import mission.synchron

    def fail(*a, **k):
        raise AssertionError("planning started before the output folder was checked")

    monkeypatch.setattr(mission.synchron, "run_mission", fail)


@pytest.mark.parametrize("make,fragment", [
    (lambda d: "", "empty path"),
    (lambda d: (d / "file").write_text("x") and d / "file", "is not a folder"),
    (lambda d: (d / "file").write_text("x") and d / "file" / "sub", "lies below"),
    (lambda d: "/proc/x", "cannot create the folder"),
])
def test_unusable_output_folders_are_exit_2_before_planning(tmp_path, never_plans, make, fragment):
    out = make(tmp_path)
    code, err = run_cli("run", "--out", str(out), "--quiet", "--no-plots")
    assert code == 2 and err.startswith("synchron: error: --out: ") and fragment in err
    with pytest.raises(OutputError, match=fragment):
        check_output_dir(out)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into read-only folders")
def test_a_read_only_output_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="cannot write into"):
            check_output_dir(ro)
    finally:
        ro.chmod(0o755)


def test_compare_checks_its_output_folder_first(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, err = run_cli("compare", "path-zermelo", "--quick", "--out", str(f))
    assert code == 2 and "--out" in err and "is not a folder" in err


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_temporaries_of_killed_writers_are_removed_at_the_next_write(tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".mission.png.synchron-tmp-{dead}-abcd1234.png"
    other = tmp_path / f".record.json.synchron-tmp-{dead}-efgh5678.tmp"
    mine = tmp_path / f".mission.png.synchron-tmp-{os.getpid()}-ijkl9012.png"
    user = tmp_path / ".mission.png.notours"
    for f in (stale, other, mine, user):
        f.write_bytes(b"")
    atomic_write_text(tmp_path / "mission.png", "x")
    assert not stale.exists() and other.exists() and mine.exists() and user.exists()
    check_output_dir(tmp_path)  # a run's start removes every stale one
    assert not other.exists() and mine.exists() and user.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([mine.name, user.name, "mission.png"])
    assert remove_stale_temporaries(tmp_path) == []


_INTERRUPTED = textwrap.dedent("""
    import os, signal, sys
    import mission.plan_commands as plan_commands
    import synchron.cli as cli

    TWICE = sys.argv[1] == "twice"

    class Stderr:  # a second Ctrl-C arrives while the first interrupt is reported
        def write(self, text):
            if "interrupted" in text and "again" not in text:
                os.kill(os.getpid(), signal.SIGINT)
            sys.__stderr__.write(text)
        def flush(self):
            sys.__stderr__.flush()

    def interrupted(args):
        if TWICE:
            sys.stderr = Stderr()
        os.kill(os.getpid(), signal.SIGINT)
        signal.pause()

    plan_commands.planners_command = interrupted
    sys.argv[1:] = ["planners"]
    cli.entry()
""")


@pytest.mark.parametrize("times", ["once", "twice"])
def test_interrupts_end_with_130(times):
    """Ctrl-C, and Ctrl-C again while the first is being handled: status 130, not -SIGINT."""
    r = subprocess.run([sys.executable, "-c", _INTERRUPTED, times], cwd=REPO, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    assert r.returncode == 130, r.stderr
    assert "synchron: interrupted" in r.stderr
    assert ("interrupted again" in r.stderr) == (times == "twice")
