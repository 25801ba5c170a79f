"""Every picture checked on its artists: each legend entry is a mark drawn in view (and each mark drawn is
named), no label overlaps another label or a marker, the route plans' colours are told apart by a colour
difference, the box plots' legend tells box, whiskers and median apart and covers no data."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mission.figures import (  # noqa: E402
    leg_adaptation_figure,
    mission_figure,
    plan_colours,
    plan_labels,
    time_management_figure,
)
from mission.maps import in_view, unnamed_marks  # noqa: E402
from mission.palette import MIN_PLAN_DIFFERENCE, PLAN_COLOURS, colour_difference, lab  # noqa: E402
from models.scenario import load_scenario  # noqa: E402
from tests.test_report import mission, sea_floor_mission  # noqa: E402,F401 (the figures' mission, a fixture)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


# --------------------------------------------------------------------------- the checks


def _legend_entries(fig) -> set[str]:
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None] + list(fig.legends)
    return {t.get_text() for leg in legends for t in leg.get_texts()}


def _drawn_in_view(fig) -> set[str]:
    """The labels of the marks drawn with some part inside their axes."""
    out = set()
    for ax in fig.axes:
        marks = list(ax.lines) + list(ax.collections) + list(ax.patches) + list(ax.images)
        out |= {a.get_label() for a in marks if a.get_visible() and in_view(a, ax)}
        out |= {c.get_label() for c in ax.containers}
    return out


def assert_legend_matches_drawn(fig, proxies=()):
    """Every legend entry names a mark drawn in view (or a stated proxy), and every mark drawn is named."""
    fig.canvas.draw()  # the layout and the axes' limits as they are written
    entries = _legend_entries(fig)
    missing = entries - _drawn_in_view(fig) - set(proxies)
    assert not missing, f"legend entries with nothing drawn in view: {sorted(missing)}"
    assert unnamed_marks(fig) == []


def _marker_boxes(ax):
    """Each marker of the lines of ``ax`` as a display box (the test's own reckoning of marker size)."""
    from matplotlib.transforms import Bbox

    out = []
    for ln in ax.lines:
        if ln.get_marker() in (None, "", " ", "None", "none") or not ln.get_visible():
            continue
        half = 0.5 * ln.get_markersize() * ax.figure.dpi / 72.0
        for x, y in ax.transData.transform(np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float)):
            out.append(Bbox.from_extents(x - half, y - half, x + half, y + half))
    return out


def assert_labels_clear(ax, boxed_only: bool = True):
    """No boxed label (every label, ``boxed_only=False``) overlaps another label or any marker of the axes."""
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = [t for t in ax.texts if (t.get_bbox_patch() is not None or not boxed_only) and t.get_text()]
    boxes = [(t.get_bbox_patch() or t).get_window_extent(renderer) for t in labels]
    for i, a in enumerate(boxes):
        for j, b in enumerate(boxes[i + 1:], i + 1):
            assert not a.overlaps(b), f"labels {labels[i].get_text()!r} and {labels[j].get_text()!r} overlap"
        for m in _marker_boxes(ax):
            assert not a.overlaps(m), f"label {labels[i].get_text()!r} covers a marker at {m.bounds}"
    return labels


# --------------------------------------------------------------------------- colours


def test_the_route_plan_palette_is_pairwise_distinguishable():
    assert lab("white") == pytest.approx([100.0, 0.0, 0.0], abs=0.01)
    assert colour_difference("#000000", "#ffffff") == pytest.approx(100.0, abs=0.01)
    cmap, norm = plan_colours(len(PLAN_COLOURS))
    colours = [cmap(norm(k)) for k in range(1, len(PLAN_COLOURS) + 1)]
    for i, a in enumerate(colours):
        for b in colours[i + 1:]:
            assert colour_difference(a, b) >= MIN_PLAN_DIFFERENCE
        # and from the current's colour map (light to mid blue) and the moving obstacles' magenta
        for other in ("#f7fbff", "#6baed6", "#2b7bba", "#c2185b"):
            assert colour_difference(a, other) >= MIN_PLAN_DIFFERENCE


# --------------------------------------------------------------------------- mission.png


def test_mission_figure_names_what_it_draws_labels_clear_and_plans_apart(mission):
    scen, _, d = mission
    fig = mission_figure(d, scen)
    try:
        assert_legend_matches_drawn(fig, proxies={"sea floor depth contours (m)"})
        ax = fig.axes[0]
        labels = assert_labels_clear(ax)
        assert sorted(int(t.get_text()) for t in labels) == sorted(set(d["flown_sequence"]))
        from matplotlib.collections import LineCollection

        drawn = {}
        for lc in (c for c in ax.collections if isinstance(c, LineCollection) and "flown" in c.get_label()):
            for k, rgba in zip(lc.get_array(), lc.get_colors()):
                drawn.setdefault(int(k), tuple(rgba))
        assert len(drawn) == len({leg["plan"] for leg in d["legs"]}) >= 2
        for i, a in enumerate(drawn.values()):
            for b in list(drawn.values())[i + 1:]:
                assert colour_difference(a, b) >= MIN_PLAN_DIFFERENCE
        rings = [ln for ln in ax.lines if ln.get_label().startswith("route re-planned here")]
        assert len(rings) == len({leg.get("replan_reason") for leg in d["legs"] if leg["replan"]})
    finally:
        plt.close(fig)


def test_mission_figure_labels_each_plan_on_its_track_when_colours_repeat(mission):
    scen, _, d = mission
    many = json.loads(json.dumps(d))
    many["route_plans"] = [d["route_plans"][0]] * 10
    for i, leg in enumerate(many["legs"]):
        leg["plan"] = 2 * i  # plans 1, 3, 5, 7, 9: plan 9 has plan 1's colour
    assert PLAN_COLOURS[0] == PLAN_COLOURS[8 % len(PLAN_COLOURS)]
    fig = mission_figure(many, scen)
    try:
        texts = [t.get_text() for t in assert_labels_clear(fig.axes[0])]
        assert {f"M_SEQ-{2 * i + 1}" for i in range(len(many["legs"]))} <= set(texts)
        assert [t for _, t, _ in plan_labels(d)] == []  # few plans: the colours alone tell them apart
    finally:
        plt.close(fig)


def test_the_seamount_contours_are_labelled_readably():
    scen, d = sea_floor_mission('kind = "seamount"\ndeep_m = 50\nresolution_m = 100\n')
    fig = mission_figure(d, scen)
    try:
        assert_legend_matches_drawn(fig, proxies={"sea floor depth contours (m)"})
        ax = fig.axes[0]
        contour_labels = [t for t in ax.texts if t.get_text().endswith(" m")]  # "27 m"; waypoints are numbers
        assert contour_labels
        arrows = max(q.get_zorder() for q in ax.collections if type(q).__name__ == "Quiver")
        for t in contour_labels:  # on a white box, above the current arrows
            box = t.get_bbox_patch()
            assert box is not None and box.get_facecolor()[:3] == (1.0, 1.0, 1.0) and t.get_zorder() > arrows
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------- time_management.png


def _leg(t_path, t_eps, left, plan=0, reason=""):
    return {"t_path_s": t_path, "t_eps_s": t_eps, "remaining_s": left, "replan": bool(reason), "abort": False,
            "plan": plan, "replan_reason": reason}


def test_time_management_marks_the_rule_and_each_cause_and_its_legend_covers_no_bar():
    rule = {"overrun_tolerance": 0.02, "overrun_tolerance_s": 10.0}
    legs = [_leg(1100, 1000, 3900, 0, "overrun"), _leg(505, 500, 3395, 1), _leg(700, 800, 2695, 1,
                                                                                 "rest does not fit"),
            _leg(450, 400, 2245, 2)]
    fig = time_management_figure({"time_budget_s": 5000.0, "legs": legs, "replan_rule": rule})
    try:
        assert_legend_matches_drawn(fig)
        a1, a2 = fig.axes[:2]
        threshold = [ln for ln in a2.lines if ln.get_label().startswith("re-plan threshold")]
        assert len(threshold) == 1 and "T_eps x (1 + 2 %) + 10 s" in threshold[0].get_label()
        assert list(threshold[0].get_ydata()) == pytest.approx([2 + 1000 / t for t in (1000, 500, 800, 400)])
        causes = [ln for ln in a2.lines if ln.get_label().startswith("route re-planned after the leg")]
        assert len(causes) == 2 and causes[0].get_color() != causes[1].get_color()
        assert any("(T_path > T_eps x (1 + 2 %) + 10 s)" in c.get_label() for c in causes)
        assert any("no longer fitted" in c.get_label() for c in causes)
        fig.canvas.draw()
        legend = fig.legends[0].get_window_extent()
        assert not any(legend.overlaps(a.get_window_extent()) for a in (a1, a2))
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------- leg_adaptation.png


def _snaps(field, bows, shift: float = 700.0):
    """A leg's plans at successive updates (600 s apart): arcs from x = 1000 + k shift to x = 5000 at y = 3000
    bowed by ``bows`` (m)."""
    def arc(a, bow):
        s = np.linspace(0, np.pi, 30)
        return np.column_stack([np.linspace(a, 5000, 30), 3000 + bow * np.sin(s), np.full(30, 10.0)])
    return [(600.0 * k, field, arc(1000 + shift * k, bow), True) for k, bow in enumerate(bows)]


def test_leg_adaptation_shows_panels_that_differ_and_lists_only_what_it_draws():
    from models.ocean import UniformCurrent

    scen = load_scenario(text='base = "none"\n[area]\nx = [0, 20000]\ny = [0, 20000]\n[current]\nkind = "uniform"\n'
                              'u = 0.4\n[[obstacles]]\nx = 15000\ny = 15000\nradius = 200\nsigma = 20\n')
    field = UniformCurrent(0.4, 0.0, 0.0)
    # leg 0 re-planned twice onto nearly the same arc (strays of 2 m); leg 1 re-planned onto other arcs
    same = _snaps(field, [300, 302, 298], shift=0.0)
    moved = _snaps(field, [400, -300, 250])
    fig = leg_adaptation_figure({"legs": [{"edge": [1, 2]}, {"edge": [2, 3]}]}, {0: same, 1: moved}, scen)
    try:
        assert "leg 2-3" in fig._suptitle.get_text()  # the leg whose re-plans changed its path
        assert_legend_matches_drawn(fig)
        names = _legend_entries(fig)
        assert not any("obstacle" in n or "uncertainty" in n for n in names)  # the obstacle lies far off the view
        maps = [a for a in fig.axes if a.get_xlabel() == "x east (m)"]
        assert len(maps) == 3
        shown = [np.column_stack(max((ln for ln in a.lines if ln.get_label().startswith("panel")),
                                     key=lambda ln: ln.get_linewidth()).get_data()) for a in maps]
        for new, old in zip(shown[1:], shown[:-1]):  # each panel's plan strays visibly from the one before
            stray = np.linalg.norm(new[:, None] - old[None], axis=-1).min(1).max()
            assert stray > 0.04 * 4000
    finally:
        plt.close(fig)
    assert leg_adaptation_figure({"legs": [{"edge": [1, 2]}]}, {0: same}, scen) is None


# --------------------------------------------------------------------------- synchron path: leg.png


def _straight_leg_figure(name: str):
    from mission.leg_output import leg_figure
    from mission.problems import leg_problem
    from planners.base import Termination
    from planners.registry import make

    scen = load_scenario(EXAMPLES / name)
    problem = leg_problem(scen)
    result = make("path", "straight").plan(problem, Termination(wall_s=10.0), seed=1)
    return problem, leg_figure(problem, result)


def test_the_open_water_leg_shows_the_moving_obstacle_it_names():
    problem, fig = _straight_leg_figure("open_water_leg.toml")
    try:
        assert_legend_matches_drawn(fig)
        names = _legend_entries(fig)
        assert any(n.startswith("moving obstacle at arrival") for n in names)
        ax = fig.axes[0]
        at_arrival = [c for c in ax.collections if c.get_label().startswith("moving obstacle at arrival")]
        assert problem.obstacles.any_moving and len(at_arrival) == 1 and in_view(at_arrival[0], ax)
    finally:
        plt.close(fig)


def test_the_netcdf_leg_names_the_fields_masked_cells():
    _, fig = _straight_leg_figure("netcdf_current.toml")
    try:
        assert_legend_matches_drawn(fig)
        masked = [p for p in fig.axes[0].patches if p.get_label().startswith("no current data")]
        assert len(masked) == 1 and masked[0].get_hatch()
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------- comparison box plots


def test_box_plot_legend_tells_box_whiskers_median_apart_and_covers_no_panel():
    from comparisons.plots import box_plot

    rng = np.random.default_rng(3)
    panels = [{"groups": {"aco+firefly": rng.normal(60, 8, 20)}, "ylabel": "weight", "title": "weight"},
              {"groups": {"aco+firefly": rng.normal(7, 2, 20)}, "ylabel": "tasks", "title": "tasks"},
              {"groups": {"aco+firefly": rng.normal(10300, 200, 20)}, "ylabel": "time (s)", "title": "time"}]
    fig = box_plot(panels, title="three panels")
    try:
        assert_legend_matches_drawn(fig)
        assert all(a.get_legend() is None for a in fig.axes)  # one legend for all panels
        legend = fig.legends[0]
        handles = dict(zip([t.get_text() for t in legend.get_texts()], legend.legend_handles))

        def look(h):
            face = tuple(np.round(h.get_facecolor(), 3)) if hasattr(h, "get_facecolor") else None
            colour = h.get_color() if hasattr(h, "get_color") else tuple(np.round(h.get_edgecolor(), 3))
            return type(h).__name__, face, str(colour), str(h.get_linestyle()), round(h.get_linewidth(), 2)
        kinds = [look(handles[n]) for n in ("interquartile range (box)", "whiskers: 1.5 IQR", "median")]
        assert len(set(kinds)) == 3
        fig.canvas.draw()
        box = legend.get_window_extent()
        assert not any(box.overlaps(a.get_window_extent()) for a in fig.axes if a.get_visible())
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------- the suites' and the flight's figures


@pytest.fixture
def saved(monkeypatch):
    """The figures the comparison helpers would write, kept open (``comparisons.plots.save`` captured)."""
    import comparisons.plots as plots

    figs = []
    monkeypatch.setattr(plots, "save", lambda fig, path: figs.append(fig) or Path(path))
    yield figs
    for fig in figs:
        plt.close(fig)


def test_convergence_plot_names_its_bands_reference_and_floor():
    from comparisons.plots import convergence_plot

    rng = np.random.default_rng(1)
    curves = {p: [list(np.minimum.accumulate(rng.uniform(0.01, 1.0, 30))) for _ in range(5)] for p in ("aco", "milp")}
    fig = convergence_plot(curves, "relative error", hline=0.05, floor=0.01, hline_label="5 % of the optimum")
    try:
        assert_legend_matches_drawn(fig)
        entries = _legend_entries(fig)
        assert {"aco: median (n=5)", "milp: median (n=5)", "5 % of the optimum", "0.01: at or below (exact)",
                "interquartile range over runs (band)"} <= entries
    finally:
        plt.close(fig)


def test_scaling_figure_names_each_planners_medians(saved):
    from comparisons.plots import scaling_figure

    scaling_figure({"aco": [(20, 1.0), (20, 1.2), (50, 2.0)], "milp": [(20, 3.0), (50, 9.0), (50, 8.0)]}, "x.png",
                   "nodes", "CPU time (s)")
    (fig,) = saved
    assert_legend_matches_drawn(fig)
    assert _legend_entries(fig) == {"aco", "milp"}


def test_path_map_figure_names_its_paths_and_marks(saved):
    from comparisons.cases import zermelo_problem
    from comparisons.plots import path_map_figure

    prob = zermelo_problem()
    line = np.linspace(prob.start, prob.goal, 20)
    bowed = line + np.c_[np.zeros(20), 300 * np.sin(np.linspace(0, np.pi, 20)), np.zeros(20)]
    path_map_figure(prob, [{"label": "straight", "samples": line}, {"label": "bowed", "samples": bowed}], "x.png",
                    title="two paths")
    (fig,) = saved
    assert_legend_matches_drawn(fig)
    assert {"straight", "bowed", "start", "goal"} <= _legend_entries(fig)
    assert_labels_clear(fig.axes[0])


def test_kinematics_figure_names_its_boxes_means_and_limits(saved):
    from comparisons.plots import kinematics_figure

    rng = np.random.default_rng(2)

    def rows(scale):
        out = []
        for _ in range(12):
            v = np.sort(rng.normal(0, scale, 50))
            out.append(list(np.percentile(v, [0, 5, 25, 50, 75, 95, 100])) + [float(v.mean())])
        return out

    kinematics_figure({"yaw_rate": rows(0.05), "pitch": rows(0.1)}, {"yaw_rate": (-0.1, 0.1), "pitch": (None, 0.3)},
                      "x.png", labels={"yaw_rate": "yaw rate (rad/s)", "pitch": "pitch (rad)"})
    (fig,) = saved
    assert_legend_matches_drawn(fig)
    entries = _legend_entries(fig)
    assert {"limit", "mean (cross)", "median"} <= entries and any("quartiles" in e for e in entries)


def test_calibration_figure_names_its_bins_and_counts_clear(saved):
    from comparisons.calibration import calibration_figure

    table = [{"mean_predicted": p, "observed": o, "low": o - 0.05, "high": min(o + 0.03, 1.0), "n": n, "within": w}
             for p, o, n, w in ((0.9, 0.88, 12, True), (0.99, 0.95, 30, False), (0.999, 1.0, 80, True))]
    calibration_figure(table, "x.png")
    (fig,) = saved
    assert_legend_matches_drawn(fig)
    entries = _legend_entries(fig)
    assert any("within" in e and "bin" in e for e in entries) and any("outside" in e for e in entries)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert len(texts) == len(set(texts)) == 2 + 2  # one entry per kind of bin (two are within), the line, the band
    counts = assert_labels_clear(fig.axes[0], boxed_only=False)  # the plans per bin, under each interval
    assert sorted(t.get_text() for t in counts) == ["12 plans", "30 plans", "80 plans"]


def _synthetic_flight(record: dict):
    """An Alog of a vehicle that flies the record's export plan exactly (NAV_* along the planned legs)."""
    from mission.moos.alog import Alog
    from mission.moos.check import planned_legs

    entries = {"DEPLOY": [(0.0, "pMarineViewer", "true")]}
    t = 1.0
    for k, leg in enumerate(planned_legs(record), 1):
        entries.setdefault("SYNCHRON_LEG", []).append((t, "pHelmIvP", str(k)))
        for x, y, z in leg:
            for name, v in (("NAV_X", x), ("NAV_Y", y), ("NAV_DEPTH", z), ("NAV_PITCH", 0.05)):
                entries.setdefault(name, []).append((t, "uSimMarineV22", f"{v:.3f}"))
            t += 10.0
    entries["SYNCHRON_DONE"] = [(t, "pHelmIvP", "true")]
    return Alog(0.0, entries)


def test_the_moos_flight_figure_names_what_it_draws(monkeypatch, tmp_path):
    import mission.io
    from mission.moos.figure import plot_flight

    record = json.loads((Path(__file__).parent / "data" / "moos" / "small_record.json").read_text())
    figs = []
    monkeypatch.setattr(mission.io, "atomic_savefig", lambda fig, path, **kw: figs.append(fig) or Path(path))
    monkeypatch.setattr(plt, "close", lambda fig=None: None)  # keep it open for the checks
    plot_flight(record, _synthetic_flight(record), tmp_path / "flight.png")
    (fig,) = figs
    try:
        assert_legend_matches_drawn(fig)
        assert {"planned path (record)", "start", "end", "leg ends (waypoints)"} <= _legend_entries(fig)
    finally:
        monkeypatch.undo()
        plt.close(fig)


def test_error_bars_of_identical_runs_draw(tmp_path):
    """Runs that agree to the last bit: their mean can round below their
    minimum (0.7 thrice: -1.1e-16), which matplotlib refuses as a negative
    error bar; the figures clip it."""
    from comparisons.plots import convergence_figure, scaling_figure

    runs = [[0.1, 0.7, 0.7]] * 3
    assert convergence_figure({"firefly": runs}, tmp_path / "c.png", ylabel="cost, s").exists()
    assert scaling_figure({"aco": [(10, 0.7)] * 3 + [(20, 0.1)] * 3}, tmp_path / "s.png", "waypoints",
                          "CPU, s").exists()
