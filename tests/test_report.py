"""Table 2 and its legend; the mission pictures inspected as Figure objects:
every mark is named in a legend or a colour bar, waypoint labels never
overlap, the coast is a vector outline, legs are integers, overruns are in %,
obstacles are never cut off; the animation; the comparison figures."""
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mission.figures import (  # noqa: E402
    leg_adaptation_figure,
    mission_figure,
    plan_colours,
    time_management_figure,
)
from mission.maps import unnamed_marks  # noqa: E402
from mission.report import (  # noqa: E402
    ENERGY_COLUMNS,
    TABLE2_COLUMNS,
    search_outcome,
    table2,
    table2_legend,
)
from mission.synchron import run_mission  # noqa: E402
from models.scenario import load_scenario  # noqa: E402
from synchron.cli import main  # noqa: E402

SCENARIO = """
base = "none"
seed = 2
[area]
x = [0, 10000]
y = [0, 10000]
depth = [0, 50]
origin_lat = -35.15
origin_lon = 137.70
[coast]
source = "gulf-st-vincent"
resolution_m = 50
[current]
kind = "uniform"
u = 0.35
v = 0.25
[forecast]
kind = "none"
[network]
positions = [[6500, 1500, 10], [8500, 2500, 10], [8000, 5000, 10], [6500, 6500, 10], [8500, 8000, 10],
             [6800, 9000, 10], [4500, 9000, 10]]
task_edges = [[1, 2, 5], [2, 3, 4], [3, 4, 6], [4, 5, 3], [7, 1, 8]]
[[obstacles]]
x = 7300
y = 3900
radius = 60
sigma = 10
[[obstacles]]
x = 9500
y = 6200
radius = 50
sigma = 8
moving = true
[mission]
start = 1
end = 6
time_budget_s = 6000
[planners]
route = "greedy"
path = "straight"
"""


@pytest.fixture(scope="module")
def mission():
    scen = load_scenario(text=SCENARIO)
    rec = run_mission(scen)
    return scen, rec, rec.to_dict()


def close(fig):
    plt.close(fig)


# --------------------------------------------------------------------------- Table 2


def test_table2_columns_are_all_defined_in_the_legend(mission):
    _, _, d = mission
    text = table2(d)
    legend = table2_legend(d)
    headers = set()
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("N_Tsk") or s.startswith("PP"):
            headers |= set(s.replace("path C", "path_C").split()[:10])
    defined = {c.replace(" ", "_") for c, _, _ in TABLE2_COLUMNS}
    assert headers and headers <= defined
    for col, unit, _ in TABLE2_COLUMNS:
        if (col, unit, _) in ENERGY_COLUMNS:  # a time budget prints (and defines) no energy columns
            assert f"  {col} " not in legend
            continue
        assert col in legend and (not unit or f"[{unit}]" in legend)
    # the overrun column is the leg's (T_path - T_eps) / T_eps in %
    leg = d["legs"][0]
    over = 100 * (leg["t_path_s"] - leg["t_eps_s"]) / leg["t_eps_s"]
    assert f"{over:+.1f}" in text


def test_readme_defines_every_column_with_its_unit():
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme[readme.index("## Table 2"):]
    section = section[: section.index("\n## ", 5)]
    for col, unit, _ in TABLE2_COLUMNS:
        if (col, unit, _) in ENERGY_COLUMNS:  # a battery's columns: docs/table2.md (tests/test_table2.py)
            continue
        assert (f"| `{col}` | {unit} |" if unit else f"| `{col}` | |") in section, col


def test_search_outcome_reads_the_new_fields_and_falls_back_to_the_status():
    assert search_outcome({"status": "valid"}) == "status valid"
    assert search_outcome({"stopped_by": "converged", "optimal": True}) == "stopped by converged; optimal (proven)"
    s = search_outcome({"stopped_by": "wall_clock", "optimal": False, "gap": 0.0321})
    assert s == "stopped by wall clock; not proven optimal, gap 3.21%"
    s = search_outcome({"stopped_by": "work_budget", "optimal": None})
    assert s == "stopped by work budget; optimality unknown"


def test_route_cut_is_shown(mission):
    _, _, d = mission
    cut = dict(d, route_cut=True, route_cut_reason="no route reaches waypoint 6 in time")
    assert "ROUTE CUT: no route reaches waypoint 6 in time" in table2(cut)
    assert "Route cut: no route reaches waypoint 6 in time" in table2_legend(cut)
    assert "Route cut" not in table2_legend(dict(d, route_cut=False))


def test_run_prints_the_legend_unless_quiet(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO)
    assert main(["run", str(p), "--out", str(tmp_path / "a"), "--no-plots"]) in (0, 1)
    assert "Table 2 columns" in capsys.readouterr().out
    assert main(["run", str(p), "--out", str(tmp_path / "b"), "--no-plots", "--quiet"]) in (0, 1)
    out = capsys.readouterr().out
    assert "Table 2 columns" not in out and "M_SEQ-1" in out


# --------------------------------------------------------------------------- the legend check itself


def test_an_unlabelled_mark_is_reported():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="named")
    ax.plot([0, 1], [1, 0])
    ax.legend()
    bad = unnamed_marks(fig)
    close(fig)
    assert len(bad) == 1 and "Line2D" in bad[0]


# --------------------------------------------------------------------------- mission.png


def _overlaps(texts, renderer) -> int:
    boxes = [t.get_window_extent(renderer) for t in texts]
    return sum(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_mission_figure(mission):
    scen, _, d = mission
    fig = mission_figure(d, scen)
    try:
        assert unnamed_marks(fig) == []
        ax = fig.axes[0]
        # the coastline is the terrain's polygons, not the raster
        from matplotlib.patches import PathPatch

        land = [p for p in ax.patches if isinstance(p, PathPatch) and p.get_label() == "land"]
        assert len(land) == 1
        v = land[0].get_path().vertices
        dx = scen.terrain().cell_size[0]
        off_grid = np.abs(np.round((v[:, 0] - scen.terrain().raster.x0) / dx) * dx
                          + scen.terrain().raster.x0 - v[:, 0]) > 1.0
        assert off_grid.mean() > 0.5
        # visited waypoints are labelled, and no two labels overlap
        labels = [t for t in ax.texts if t.get_bbox_patch() is not None]
        visited = sorted(set(d["flown_sequence"]))
        assert sorted(int(t.get_text().split()[0]) for t in labels) == visited
        fig.canvas.draw()
        assert _overlaps(labels, fig.canvas.get_renderer()) == 0
        # the current is shown at mid-mission, with an arrow key
        elapsed = d["time_budget_s"] - d["remaining_time_s"]
        assert f"t = {0.5 * elapsed:.0f} s (mid-mission)" in ax.get_title(loc="left")
        from matplotlib.quiver import QuiverKey

        assert any(isinstance(a, QuiverKey) for a in ax.get_children())
        # route plans: one colour each from a sequential map, with a colour bar
        from matplotlib.collections import LineCollection

        lcs = [c for c in ax.collections if isinstance(c, LineCollection) and "flown" in c.get_label()]
        plans = sorted({int(v) for c in lcs for v in c.get_array()})
        assert plans == sorted({leg["plan"] + 1 for leg in d["legs"]})
        cmap, norm = plan_colours(len(d["route_plans"]))
        colours = {tuple(np.round(cmap(norm(p)), 4)) for p in range(1, len(d["route_plans"]) + 1)}
        assert len(colours) == len(d["route_plans"])
        assert any("route plan" in (a.get_ylabel() + a.get_xlabel()) for a in fig.axes if hasattr(a, "_colorbar"))
        # tasks not done are drawn lightly where their edge stays in water; the legend counts the others
        names = [t.get_text() for t in fig.legends[0].get_texts()]
        wp = np.asarray(d["network"]["waypoints"])
        seq = d["flown_sequence"]
        done = {tuple(sorted(e)) for e in zip(seq[:-1], seq[1:])}
        todo = [t["edge"] for t in d["network"]["tasks"] if tuple(sorted(t["edge"])) not in done]
        across = sum(bool(scen.terrain().segment_hits_land(wp[i - 1, :2], wp[j - 1, :2])) for i, j in todo)
        drawn = [ln for ln in ax.lines if ln.get_label().startswith("task not done")]
        assert len(drawn) == len(todo) - across and across
        title = ax.get_title(loc="left")
        assert across == 0 or any(f"{across} more across land not drawn" in n for n in names) or (
            not drawn and f"{across} across land, not drawn" in title)
        assert any(n.startswith("static obstacle") for n in names)
        assert any(n.startswith("moving obstacle") for n in names)
        assert any(n.startswith("uncertainty") for n in names)
    finally:
        close(fig)


def sea_floor_mission(keys: str):
    """The figures' mission without the coast, over a synthetic sea floor of ``keys`` ([bathymetry] lines)."""
    text = SCENARIO.replace('[coast]\nsource = "gulf-st-vincent"\nresolution_m = 50\n', "") + (
        '[bathymetry]\nsource = "synthetic"\n' + keys)
    scen = load_scenario(text=text)
    return scen, run_mission(scen).to_dict()


def test_mission_figure_depth_panel_with_a_sea_floor(tmp_path):
    scen, d = sea_floor_mission('kind = "slope"\nshallow_m = 30\ndeep_m = 60\n')
    fig = mission_figure(d, scen)
    try:
        assert unnamed_marks(fig) == []
        depth_ax = [a for a in fig.axes if a.get_ylabel() == "depth (m)"]
        assert len(depth_ax) == 1
        assert depth_ax[0].get_ylim()[0] > depth_ax[0].get_ylim()[1]  # depth grows downwards
        assert {ln.get_label() for ln in depth_ax[0].lines} >= {"depth flown", "deepest allowed: floor - 10 m"}
    finally:
        close(fig)


# --------------------------------------------------------------------------- time_management.png


def _record(legs, **kw):
    return {"time_budget_s": 5000.0, "legs": legs, **kw}


def _leg(t_path, t_eps, left, replan=False, abort=False, plan=0):
    return {"t_path_s": t_path, "t_eps_s": t_eps, "remaining_s": left, "replan": replan, "abort": abort,
            "plan": plan}


def test_time_management_integer_legs_overrun_percent_replans_and_cut():
    legs = [_leg(1100, 1000, 3900, replan=True), _leg(450, 500, 3450, plan=1), _leg(2600, 2000, 850, replan=True,
                                                                                     plan=1),
            _leg(700, 800, 150, abort=True, plan=2)]
    fig = time_management_figure(_record(legs, aborted_reason="no route reaches waypoint 9 in time"))
    try:
        assert unnamed_marks(fig) == []
        a1, a2 = fig.axes[:2]
        assert all(float(t).is_integer() for t in a2.get_xticks())
        bars = [p for c in a2.containers if not c.get_label().startswith("home leg") for p in c]
        heights = sorted(round(b.get_height(), 6) for b in bars)
        assert heights == sorted(round(v, 6) for v in (10.0, -10.0, 30.0, -12.5))
        replan_marks = [ln for ln in a2.lines if ln.get_label().startswith("route re-planned after the leg")]
        assert len(replan_marks) == 1 and list(replan_marks[0].get_xdata()) == [1.0, 3.0]
        cut = [ln for ln in a2.lines if ln.get_label().startswith("route cut")]
        assert len(cut) == 1 and "no route reaches waypoint 9" in cut[0].get_label()
        assert "%" in a2.get_ylabel()
        hatched = [p for c in a2.containers if c.get_label().startswith("home leg") for p in c]
        assert len(hatched) == 1
    finally:
        close(fig)


def test_time_management_several_records_share_the_axes():
    recs = [_record([_leg(1100, 1000, 3900), _leg(900, 1000, 3000)]), _record([_leg(500, 400, 4500)])]
    fig = time_management_figure(recs, labels=["case a", "case b"])
    try:
        assert unnamed_marks(fig) == []
        names = {t.get_text() for t in fig.legends[0].get_texts()}
        assert {"case a: overrun", "case b: overrun"} <= names
    finally:
        close(fig)


# --------------------------------------------------------------------------- leg_adaptation.png


def test_leg_adaptation_panels_differ_share_scales_and_keep_obstacles_whole():
    from models.ocean import UniformCurrent

    scen = load_scenario(text="""
base = "none"
[area]
x = [0, 6000]
y = [0, 6000]
[current]
kind = "uniform"
u = 0.4
[[obstacles]]
x = 3000
y = 2300
radius = 200
sigma = 20
[network]
positions = [[1000, 3000, 10], [5000, 3000, 10]]
""")
    def line(a, b, bow):
        return np.column_stack([np.linspace(a, b, 30), 3000 + bow * np.sin(np.linspace(0, np.pi, 30)), np.full(30, 10.0)])

    field = UniformCurrent(0.4, 0.0, 0.0)
    p1, p2, p3, p4 = line(1000, 5000, 400), line(2000, 5000, -300), line(3000, 5000, 250), line(3500, 5000, -200)
    # a kept old path is the rest of the previous one: nothing new to show
    snaps = [(0.0, field, p1, True), (600.0, field, p1[5:], False), (1200.0, field, p2, True),
             (1800.0, field, p2[8:], False), (2400.0, field, p3, True), (3000.0, field, p3[10:], False),
             (3600.0, field, p4, True)]
    fig = leg_adaptation_figure({"legs": [{"edge": [1, 2]}]}, {0: snaps}, scen)
    try:
        assert unnamed_marks(fig) == []
        maps = [a for a in fig.axes if a.get_xlabel() == "x east (m)"]
        assert len(maps) == 4  # the first plan and the three re-plans that moved the path most
        titles = [a.get_title(loc="left") for a in maps]
        assert titles[0].startswith("1. t = 0 s: first plan")
        assert all("new path kept" in t for t in titles[1:])
        # one colour scale for all panels, one colour bar
        clims = {a.images[0].get_clim() for a in maps}
        assert len(clims) == 1
        assert sum(hasattr(a, "_colorbar") for a in fig.axes) == 1
        # the obstacle (inflated by 3 sigma) lies inside every panel
        for a in maps:
            (x0, x1), (y0, y1) = a.get_xlim(), a.get_ylim()
            assert x0 <= 3000 - 260 and x1 >= 3000 + 260 and y0 <= 2300 - 260 and y1 >= 2300 + 260
    finally:
        close(fig)


def test_no_adaptation_figure_without_a_replan():
    assert leg_adaptation_figure({"legs": []}, {0: [(0.0, None, np.zeros((2, 3)), True)]}, None) is None


# --------------------------------------------------------------------------- animation


def test_animation_frames_and_marks(mission, tmp_path):
    from PIL import Image

    from mission.animation import MissionAnimator, vehicle_track

    scen, _, d = mission
    anim = MissionAnimator(d, scen, n_frames=4, dpi=40)
    try:
        t_mid = float(anim.times[len(anim.times) // 2])
        anim.draw(t_mid)
        assert unnamed_marks(anim.fig) == []
        tt, pp = vehicle_track(d)
        x, y = anim.vehicle.get_data()
        assert x[0] == pytest.approx(np.interp(t_mid, tt, pp[:, 0]))
        # every LOP-P plan's moment is a frame, so no re-plan is skipped
        plan_times = [p["t_s"] for leg in d["legs"] for p in leg["plans"]]
        assert set(np.round(plan_times, 6)) <= set(np.round(anim.times, 6))
        path = anim.save(tmp_path / "mission")
    finally:
        anim.close()
    assert path.suffix in (".gif", ".mp4")
    if path.suffix == ".gif":
        with Image.open(path) as im:
            assert im.n_frames == len(anim.times)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left


# --------------------------------------------------------------------------- comparison figures


def test_comparison_box_plots_and_convergence_figures():
    from comparisons.plots import (
        box_plot,
        convergence_plot,
        metric_label,
        relative_error_series,
    )

    assert metric_label("travel_time_s") == "travel time (s)"
    assert metric_label("fuel_used_km") == "fuel used (km)"
    fig = box_plot([{"groups": {"a": [1.0, 1.01, 1.02], "b": [1.1, 1.2]}, "ylabel": "time / reference",
                     "hline": 1.0, "hline_label": "equal to the reference"},
                    {"by_case": {"leg 1": {"a": [100, 101], "b": [110, 111]}, "leg 2": {"a": [300], "b": [290, 295]}},
                     "ylabel": "travel time (s)"}])
    try:
        assert unnamed_marks(fig) == []
        by_case = fig.axes[1]
        assert by_case.get_xlabel() == "case"
        assert [t.get_text() for t in by_case.get_xticklabels()] == ["leg 1", "leg 2"]
        assert len([p for p in by_case.patches if "box" in p.get_label()]) == 4  # 2 cases x 2 planners
    finally:
        close(fig)
    err = relative_error_series([1.2, 1.1, 1.0], 1.0)
    assert err == pytest.approx([0.2, 0.1, 1e-6])
    fig = convergence_plot({"firefly": [err, [0.3, 0.01, 0.001]]}, "relative error (-)", logy=True, floor=1e-6)
    try:
        assert unnamed_marks(fig) == []
        assert fig.axes[0].get_yscale() == "log"
    finally:
        close(fig)


def test_path_map_figure_names_every_mark(tmp_path, monkeypatch):
    from comparisons import plots
    from planners.base import PathProblem

    scen = load_scenario(text=SCENARIO)
    prob = PathProblem(start=[6500, 1500, 10], goal=[8500, 2500, 10], current=scen.current(),
                       terrain=scen.terrain(), obstacles=scen.obstacles(), bounds=((5000, 10000), (0, 5000), (0, 50)))
    captured = {}
    monkeypatch.setattr(plots, "save", lambda fig, path: captured.setdefault("fig", fig))
    plots.path_map_figure(prob, [{"label": "straight", "samples": np.array([prob.start, prob.goal])}],
                          tmp_path / "x.png", title="t")
    fig = captured["fig"]
    try:
        assert unnamed_marks(fig) == []
    finally:
        close(fig)


def test_record_json_round_trip_keeps_the_figures_working(mission, tmp_path):
    scen, _, d = mission
    back = json.loads(json.dumps(d))
    fig = time_management_figure(back)
    try:
        assert unnamed_marks(fig) == []
    finally:
        close(fig)
