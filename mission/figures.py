"""The mission's pictures (PNG), each a Figure builder plus a writer.

- :func:`mission_figure` / :func:`plot_mission` (``mission.png``, the paper's
  Fig. 2 and 10): the flown route over the vector coastline and the true
  current at a stated time (mid-mission by default), one colour per route
  plan on a sequential colour map with its colour bar, task legs solid and
  transit legs dotted, the visited waypoints labelled (labels moved apart,
  never overlapping), the tasks not done drawn lightly where they do not
  cross land, the obstacles as planned with (static, moving, uncertainty),
  the re-plans and any route cut marked; with a sea floor, a second panel:
  the depth flown along the track over the sea floor;
- :func:`time_management_figure` / :func:`plot_time_management`
  (``time_management.png``, the paper's Fig. 15): per leg (integer axis) the
  remaining time, and the overrun T_path - T_eps in % of T_eps as bars, with
  the re-plan rule's threshold, the legs after which TOM-P re-planned (by
  cause: an overrun beyond the rule, or a rest that no longer fitted), the
  home leg and any route cut marked; several records share the axes;
- :func:`leg_adaptation_figure` / :func:`plot_leg_adaptation`
  (``leg_adaptation.png``, Fig. 7-10): one leg re-planned at successive world
  updates, up to four panels that differ, on one colour scale and one arrow
  scale, with the obstacles whole.

Every mark is named in a legend or a colour bar (tests check the Figure
objects). Records are read with ``.get`` where a key may be missing (older
records, or records other suites assemble).
"""
from __future__ import annotations

import numpy as np

from mission.maps import (
    MOVING_COLOUR,
    current_colourbar,
    draw_current,
    draw_land,
    draw_obstacles,
    label_points,
    map_figsize,
    set_map_axes,
    set_map_title,
    unique_legend,
    view_box,
)
from mission.palette import PLAN_COLOURS, plan_colour

__all__ = ["mission_figure", "plot_mission", "time_management_figure", "plot_time_management",
           "leg_adaptation_figure", "plot_leg_adaptation", "plan_colours", "plan_labels", "mission_elapsed_s",
           "route_cut", "replan_marks"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    from mission.io import atomic_savefig

    plt = _plt()
    try:
        return atomic_savefig(fig, path)
    finally:
        plt.close(fig)


def plan_colours(n_plans: int):
    """(cmap, norm) of the route plans 1..n: the qualitative
    :data:`mission.palette.PLAN_COLOURS` in turn, one colour each (they
    repeat beyond eight plans; the map then labels each plan on its track)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    n = max(int(n_plans), 1)
    cmap = ListedColormap([plan_colour(k) for k in range(1, n + 1)], name="route_plans")
    return cmap, BoundaryNorm(np.arange(0.5, n + 1.5), cmap.N)


def plan_labels(rec: dict) -> list[tuple[np.ndarray, str, str]]:
    """Where the map names each route plan on its track, when the plans'
    colours repeat (more plans than :data:`PLAN_COLOURS`): [(point (2,) m,
    "M_SEQ-k", colour)] at the middle of each plan's first flown leg; [] else."""
    n = len(rec.get("route_plans") or [])
    if n <= len(PLAN_COLOURS):
        return []
    out, seen = [], set()
    for pts, k, _ in _flown_segments(rec):
        if k not in seen:
            seen.add(k)
            out.append((pts[len(pts) // 2], f"M_SEQ-{k}", plan_colour(k)))
    return out


def mission_elapsed_s(rec: dict) -> float:
    """Mission time used, s (the budget less what is left; the flown legs' sum without a budget)."""
    legs = rec.get("legs") or []
    if rec.get("time_budget_s") is not None and rec.get("remaining_time_s") is not None:
        return max(float(rec["time_budget_s"]) - float(rec["remaining_time_s"]), 0.0)
    return float(sum(leg.get("t_path_s", 0.0) for leg in legs))


def route_cut(rec: dict):
    """(cut, reason) of a record: the lead's ``route_cut`` / ``route_cut_reason``
    when present, else an abort (``aborted_reason``) counts as a cut."""
    if "route_cut" in rec:
        return bool(rec.get("route_cut")), rec.get("route_cut_reason") or ""
    reason = rec.get("aborted_reason")
    return bool(reason), reason or ""


# =========================================================================== mission.png


def _task_lines(rec, terrain):
    """Tasks not done: [(a (3,), b (3,), weight)] whose straight edge stays in water; and how many cross land."""
    wp = np.asarray(rec["network"]["waypoints"], float)
    seq = rec.get("flown_sequence") or []
    done = {tuple(sorted(e)) for e in zip(seq[:-1], seq[1:])}
    lines, crossing = [], 0
    for t in rec["network"].get("tasks") or []:
        i, j = t["edge"]
        if tuple(sorted((i, j))) in done:
            continue
        a, b = wp[i - 1], wp[j - 1]
        if terrain is not None and terrain.has_land and bool(terrain.segment_hits_land(a[:2], b[:2])):
            crossing += 1
            continue
        lines.append((a, b, float(t.get("weight", 1.0))))
    return lines, crossing


def _flown_segments(rec):
    """Per leg: (points (K, 2), plan number 1.., has a task)."""
    net = rec["network"]
    task_edges = {tuple(sorted(t["edge"])) for t in net.get("tasks") or []}
    out = []
    for leg in rec.get("legs") or []:
        p = np.asarray(leg.get("path") or [], float).reshape(-1, 3)
        if len(p) >= 2:
            out.append((p[:, :2], int(leg.get("plan", 0)) + 1, tuple(sorted(leg["edge"])) in task_edges))
    return out


def _draw_route(ax, rec, cmap, norm):
    """The flown legs as two LineCollections (task legs solid, transit dotted), coloured by plan."""
    from matplotlib.collections import LineCollection

    segs = _flown_segments(rec)
    made = []
    for has_task, ls, lw, label in ((True, "solid", 2.4, "flown leg with a task (colour: route plan)"),
                                    (False, (0, (1.2, 1.2)), 2.0, "flown transit leg, no task")):
        sel = [s for s in segs if s[2] == has_task]
        if not sel:
            continue
        lc = LineCollection([s[0] for s in sel], cmap=cmap, norm=norm, linewidths=lw, linestyles=ls, zorder=6,
                            capstyle="round", label=label)
        lc.set_array(np.array([s[1] for s in sel], float))
        lc.update_scalarmappable()  # the legend shows a plan's colour, not the default
        ax.add_collection(lc)
        made.append(lc)
    return made


def _depth_panel(ax, rec, scenario) -> None:
    """Depth flown along the track over the sea floor (scenarios with a bathymetry)."""
    bathy = scenario.bathymetry()
    track = [np.asarray(leg.get("path") or [], float).reshape(-1, 3) for leg in rec.get("legs") or []]
    track = [t for t in track if len(t)]
    if not track:
        return
    P = np.vstack(track)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1))] / 1000.0
    floor = np.asarray(bathy.seafloor_depth(P[:, :2]), float)
    clearance = float(scenario.config["bathymetry"]["clearance_m"])
    bottom = max(float(np.nanmax(floor)) * 1.08, float(P[:, 2].max()) + 5.0)
    ax.fill_between(s, floor, bottom, color="#8d6e63", alpha=0.6, lw=0, label="sea floor")
    ax.plot(s, floor - clearance, "--", color="#4e342e", lw=1.0, label=f"deepest allowed: floor - {clearance:g} m")
    ax.plot(s, P[:, 2], "-", color="#b71c1c", lw=1.6, label="depth flown")
    ax.set_ylim(bottom, 0.0)
    ax.set_xlim(s[0], s[-1])
    ax.set_xlabel("distance along the flown track (km)")
    ax.set_ylabel("depth (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title("depth along the track", fontsize=9, loc="left")


def mission_figure(rec: dict, scenario, t_s: float | None = None):
    """The ``mission.png`` Figure (see the module docstring). ``t_s``: the
    time of the current map and the obstacles, s (default mid-mission)."""
    plt = _plt()
    from matplotlib.lines import Line2D

    xr, yr = scenario.x_range, scenario.y_range
    elapsed = mission_elapsed_s(rec)
    t = 0.5 * elapsed if t_s is None else float(t_s)
    wp = np.asarray(rec["network"]["waypoints"], float)
    bathy = scenario.bathymetry()
    w, h = map_figsize(xr, yr, width_in=9.0, extra_h_in=2.6 + (1.8 if bathy is not None else 0.0))
    if bathy is not None:
        fig, (ax, axd) = plt.subplots(2, 1, figsize=(w, h), layout="constrained",
                                      gridspec_kw={"height_ratios": [h - 2.6 - 1.8, 1.8]})
    else:
        fig, ax = plt.subplots(figsize=(w, h), layout="constrained")
        axd = None
    terrain = scenario.terrain()
    depth = float(np.round(np.median(wp[:, 2]))) if len(wp) else 10.0
    _draw_world(fig, ax, scenario, terrain, bathy, t, depth)
    lines, crossing, task_label = _draw_tasks_not_done(ax, rec, terrain)
    _draw_obstacles_over_time(ax, scenario.obstacles(), t, elapsed)
    _draw_survey_areas(ax, scenario)
    n_plans = max(len(rec.get("route_plans") or []), 1)
    _draw_route_by_plan(fig, ax, rec, n_plans)
    visited = _draw_waypoints(ax, rec, wp)
    set_map_axes(ax, xr, yr)
    pl = rec.get("planners") or {}
    outcome = "arrived" if rec.get("arrived") else "did not arrive"
    title = (f"{pl.get('route', '?')} + {pl.get('path', '?')}: {outcome}, {len(rec.get('legs') or [])} legs, "
             f"{n_plans} route plans; current and obstacles at t = {t:.0f} s (mid-mission)" if t_s is None else
             f"{pl.get('route', '?')} + {pl.get('path', '?')}: {outcome}; current and obstacles at t = {t:.0f} s")
    # tasks not done of which none is drawn (all cross land): said in the title, the legend names what is drawn
    set_map_title(ax, title + (f"\n{task_label}" if crossing and not lines else ""))
    extra = []
    if bathy is not None:
        import matplotlib.patheffects as pe

        extra.append(Line2D([], [], color="#4e342e", lw=0.9, label="sea floor depth contours (m)",
                            path_effects=[pe.withStroke(linewidth=2.6, foreground="white")]))
        _depth_panel(axd, rec, scenario)
    unique_legend(fig, extra=extra, loc="outside lower center", ncol=3)
    track = np.vstack([s_[0] for s_ in _flown_segments(rec)] or [wp[:, :2]])
    step = max(1, len(track) // 400)
    names = rec["network"].get("names") or []
    texts = [f"{k + 1} {names[k]}" if k < len(names) and names[k] and names[k] != str(k + 1) else str(k + 1)
             for k in visited]
    plans = plan_labels(rec)
    points = np.vstack([wp[visited, :2]] + [p[None] for p, _, _ in plans])
    label_points(ax, points, texts + [t for _, t, _ in plans], avoid_xy=track[::step],
                 edge_colours=["0.45"] * len(texts) + [c for _, _, c in plans])
    return fig


def _draw_survey_areas(ax, scenario) -> None:
    """The scenario's survey areas: each polygon's outline, dashed (their patterns are the flown survey legs)."""
    import shapely

    for area in scenario.survey_areas():
        for part in shapely.get_parts(area.geometry):
            x, y = part.exterior.xy
            ax.plot(x, y, ls="--", lw=1.0, color="#00695c", zorder=3, label="survey area (polygon)")


def _draw_world(fig, ax, scenario, terrain, bathy, t: float, depth: float) -> None:
    """The true current at time ``t`` (s) and ``depth`` (m) with its colour bar, land, the sea floor's contours."""
    layer = draw_current(ax, scenario.current(), scenario.x_range, scenario.y_range, t, depth, terrain=terrain)
    current_colourbar(fig, ax, layer, what="true current speed")
    draw_land(ax, terrain)
    if bathy is not None:
        levels = np.unique(np.round(np.linspace(*bathy.depth_range, 7)[1:-1], 0))
        import matplotlib.patheffects as pe

        halo = [pe.withStroke(linewidth=2.6, foreground="white")]
        cs = ax.contour(bathy.x, bathy.y, bathy.depth, levels=levels, colors="#4e342e", linewidths=0.9, zorder=3.2)
        cs.set(path_effects=halo)  # dark lines with a white halo: seen on light and dark water alike
        for label in ax.clabel(cs, fmt="%g m", fontsize=8, inline_spacing=6):
            label.set(zorder=3.4, color="#3e2723", bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none",
                                                         "alpha": 0.85})
        cs.set_label("sea floor depth contours (m)")


def _draw_tasks_not_done(ax, rec, terrain):
    """The tasks not done as grey lines (width: weight); (lines, how many cross land, their legend label)."""
    lines, crossing = _task_lines(rec, terrain)
    task_label = ("task not done (width: weight)" + (f"; {crossing} more across land not drawn" if crossing else "")
                  if lines else f"task not done: {crossing} across land, not drawn")
    for a, b, wgt in lines:
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="0.3", alpha=0.3, lw=0.3 + 0.15 * wgt, zorder=2.5,
                label=task_label)
    return lines, crossing, task_label


def _draw_obstacles_over_time(ax, obs, t: float, elapsed: float) -> None:
    """The obstacles as planned at time ``t`` (s), and the moving ones' drift over the mission."""
    if not len(obs):
        return
    st = obs.at(t)
    draw_obstacles(ax, st.centres, st.radius, st.sigma, obs.moving, 3.0, when=f" (as planned) at t = {t:.0f} s")
    if obs.any_moving:  # at the drift's own tabulated times: the track stays in water as the drift does
        ts = np.r_[np.arange(0.0, max(elapsed, 1.0), obs.dt_s), max(elapsed, 1.0)]
        tr = obs.at(ts)
        for k in np.flatnonzero(obs.moving):
            ax.plot(tr.centres[:, k, 0], tr.centres[:, k, 1], "-", color=MOVING_COLOUR, lw=0.8, alpha=0.7,
                    zorder=4, label=f"moving obstacle drift, t = 0 to {elapsed:.0f} s")


def _draw_route_by_plan(fig, ax, rec, n_plans: int) -> None:
    """The flown legs coloured by route plan, with the plans' colour bar."""
    plt = _plt()
    cmap, norm = plan_colours(n_plans)
    _draw_route(ax, rec, cmap, norm)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, location="bottom", shrink=0.6, pad=0.01, aspect=40)
    cb.set_label("route plan M_SEQ-k (colour of the flown legs)")
    cb.set_ticks(np.arange(1, n_plans + 1) if n_plans <= 15 else np.unique(np.linspace(1, n_plans, 8).round()))


def _draw_waypoints(ax, rec, wp) -> list[int]:
    """Waypoints visited and not, the route re-plans, the route cut, start and destination; the visited ones."""
    seq = rec.get("flown_sequence") or []
    visited = sorted({v - 1 for v in seq})
    others = [k for k in range(len(wp)) if k not in set(visited)]
    if others:
        ax.plot(wp[others, 0], wp[others, 1], "o", ms=4, mfc="white", mec="0.35", mew=0.8, zorder=5,
                label="waypoint not visited")
    ax.plot(wp[visited, 0], wp[visited, 1], "o", ms=5, color="black", zorder=7, label="waypoint visited (number)")
    legs = rec.get("legs") or []
    for cause, what, at in replan_marks(rec):
        colour, size = REPLAN_STYLE[cause]
        at = [legs[i]["edge"][1] - 1 for i in at]
        ax.plot(wp[at, 0], wp[at, 1], "o", ms=size, mfc="none", mec=colour, mew=1.6, zorder=7,
                label=f"route re-planned here: {what}")
    cut, why = route_cut(rec)
    if cut and legs:
        end = np.asarray(legs[-1].get("path") or [wp[legs[-1]["edge"][1] - 1]], float)[-1]
        ax.plot(end[0], end[1], "X", ms=12, color="#b71c1c", mec="white", zorder=8,
                label="route cut" + (f": {why[:60]}" if why else ""))
    s, e = rec["network"]["start"] - 1, rec["network"]["end"] - 1
    ax.plot(*wp[s, :2], "^", ms=12, color="#2e7d32", mec="white", zorder=8, label=f"start (waypoint {s + 1})")
    ax.plot(*wp[e, :2], "s", ms=11, color="#6a1b9a", mec="white", zorder=8, label=f"destination (waypoint {e + 1})")
    return visited


#: how each cause of a route re-plan is marked: ring colour and size (points)
REPLAN_STYLE = {"overrun": ("#1565c0", 11.0), "rest does not fit": ("#00838f", 15.0), "": ("#1565c0", 11.0)}


def replan_marks(rec: dict) -> list[tuple[str, str, list[int]]]:
    """The route re-plans by cause: [(cause, what happened, [indices of the
    legs after which TOM-P re-planned])]; cause "overrun" (the leg overran
    beyond the re-plan rule, with the record's tolerances), "rest does not
    fit" (the rest of the route no longer fitted the battery), or "" in a
    record without causes."""
    rule = rec.get("replan_rule")
    words = {"overrun": "the leg overran the re-plan rule" + (
                 f" (T_path > T_eps x (1 + {100 * rule['overrun_tolerance']:g} %) + {rule['overrun_tolerance_s']:g} s)"
                 if rule else " (T_path > T_eps with the tolerance)"),
             "rest does not fit": "the rest of the route no longer fitted the battery",
             "": "the leg overran or the rest no longer fitted"}
    out: dict[str, list[int]] = {}
    for i, leg in enumerate(rec.get("legs") or []):
        if leg.get("replan"):
            cause = leg.get("replan_reason") or ""
            out.setdefault(cause if cause in words else "", []).append(i)
    return [(cause, words[cause], legs) for cause, legs in out.items()]


def plot_mission(rec: dict, scenario, path, t_s: float | None = None):
    """Write ``mission.png`` (:func:`mission_figure`); returns the path."""
    return _save(mission_figure(rec, scenario, t_s), path)


# =========================================================================== time_management.png


def _budget(rec: dict) -> tuple:
    """What the battery is counted in: ("time", "s", "T", the budget, the legs'
    keys of what is left, flown and expected), or on an energy battery
    ("energy", "Wh", "E", ...) (issue 28)."""
    energy = rec.get("energy")
    if energy is None:
        return "time", "s", "T", rec.get("time_budget_s", np.nan), "remaining_s", "t_path_s", "t_eps_s"
    return "energy", "Wh", "E", energy.get("budget_wh", np.nan), "energy_left_wh", "e_path_wh", "e_eps_wh"


def _values(legs, key: str) -> np.ndarray:
    return np.array([np.nan if leg.get(key) is None else leg[key] for leg in legs], float)


def _overrun_pct(legs, flown: str = "t_path_s", expected: str = "t_eps_s") -> np.ndarray:
    t_path = _values(legs, flown)
    t_eps = _values(legs, expected)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(t_eps > 0, 100.0 * (t_path - t_eps) / t_eps, np.nan)


def _replan_threshold_pct(rec: dict, legs, sym: str = "T") -> np.ndarray | None:
    """Per leg, the overrun (% of T_eps) beyond which TOM-P re-plans (the
    record's re-plan rule); None without a rule or with a zero tolerance. On
    an energy battery (``sym`` "E") the share of E_eps, drawn only when the
    rule has no seconds (their energy depends on the vehicle's power)."""
    rule = rec.get("replan_rule")
    if not rule or not (rule.get("overrun_tolerance") or rule.get("overrun_tolerance_s")):
        return None
    if sym != "T":
        share = float(rule.get("overrun_tolerance", 0.0))
        return None if rule.get("overrun_tolerance_s") else np.full(len(legs), 100.0 * share)
    t_eps = np.array([leg["t_eps_s"] for leg in legs], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * float(rule.get("overrun_tolerance", 0.0)) + 100.0 * float(
            rule.get("overrun_tolerance_s", 0.0)) / np.where(t_eps > 0, t_eps, np.nan)


def _time_marks(a1, a2, rec: dict, n, left, over, x, width: float, many: bool, sym: str = "T") -> None:
    """One record's re-plans (by cause), home leg, route cut and re-plan threshold on the two panels."""
    legs = rec["legs"]
    for cause, what, idx in replan_marks(rec):
        colour = REPLAN_STYLE[cause][0]
        idx = np.asarray(idx, int)
        for a, y in ((a1, left[1:][idx]), (a2, np.maximum(over[idx], 0))):
            a.plot(n[idx] if a is a1 else x[idx], y, "v", ms=8, color=colour, mec="black", mew=0.5, zorder=5,
                   label=f"route re-planned after the leg: {what}")
    ab = np.array([i for i, leg in enumerate(legs) if leg.get("abort")], int)
    if ab.size:
        a2.bar(x[ab], over[ab], width=width, facecolor="none", edgecolor="black", hatch="///", zorder=4,
               label="home leg after the route cut")
    cut, why = route_cut(rec)
    if cut:
        at = (int(ab[0]) if ab.size else len(legs)) + 0.5  # before the first leg home (a cut route may fly several)
        for a in (a1, a2):
            a.axvline(at, color="#6a1b9a", ls="--", lw=1.2,
                      label="route cut" + (f": {why[:70]}" if why and not many else ""))
    threshold = None if many else _replan_threshold_pct(rec, legs, sym)
    if threshold is not None:
        rule = rec["replan_rule"]
        a2.plot(x, threshold, "_", ms=14, mew=1.6, color="black", zorder=5,
                label=f"re-plan threshold: {sym}_eps x (1 + {100 * rule['overrun_tolerance']:g} %)" + (
                    f" + {rule['overrun_tolerance_s']:g} s" if sym == "T" else ""))


def time_management_figure(records, labels=None):
    """The ``time_management.png`` Figure for one record (a dict) or several:
    the remaining time after each leg, and each leg's overrun with the
    re-plans by cause and, for one record, the re-plan rule's threshold."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    if isinstance(records, dict):
        records = [records]
    many = len(records) > 1
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9.5, 7.2), sharex=True, layout="constrained")
    colours = plt.get_cmap("tab10").colors
    width = 0.8 / len(records)
    if not many and records[0].get("legs"):
        plan = np.array([leg.get("plan", 0) for leg in records[0]["legs"]])
        for p in np.unique(plan)[1::2]:  # every other route plan's legs shaded
            legs_p = np.flatnonzero(plan == p) + 1
            for a in (a1, a2):
                a.axvspan(legs_p[0] - 0.5, legs_p[-1] + 0.5, color="0.92", zorder=0,
                          label="legs of every other route plan (shaded)")
    for k, rec in enumerate(records):
        legs = rec.get("legs") or []
        if not legs:
            continue
        lab = labels[k] if labels else (f"mission {k + 1}" if many else "")
        col = colours[k % len(colours)] if many else "#37474f"
        n = np.arange(1, len(legs) + 1)
        what, unit, sym, budget, left_key, flown_key, eps_key = _budget(rec)
        left = np.r_[budget, _values(legs, left_key)]
        a1.plot(np.r_[0, n], left, "-o", ms=3.5, lw=1.0, color=col,
                label=f"{lab}: remaining {what} after the leg" if lab else f"remaining {what} after the leg")
        over = _overrun_pct(legs, flown_key, eps_key)
        x = n - 0.4 + width * (k + 0.5)
        if many:
            a2.bar(x, over, width=width, color=col, alpha=0.85, label=f"{lab}: overrun")
        else:
            a2.bar(x[over > 0], over[over > 0], width=width, color="#c62828", alpha=0.85,
                   label=f"overrun: {sym}_path > {sym}_eps")
            a2.bar(x[over <= 0], over[over <= 0], width=width, color="#78909c", alpha=0.85,
                   label=f"ahead of the estimate: {sym}_path <= {sym}_eps")
        _time_marks(a1, a2, rec, n, left, over, x, width, many, sym)
    what, unit, sym, *_ = _budget(records[0]) if records else _budget({})
    a1.axhline(0, color="black", lw=0.8, label=f"battery empty (0 {unit} left)")
    a2.axhline(0, color="black", lw=0.8, label=f"no overrun: {sym}_path = {sym}_eps")
    a1.set_ylabel(f"remaining {what} ({unit})")
    a1.set_title(f"remaining {what} after each leg", fontsize=10, loc="left")
    a2.set_ylabel(f"overrun ({sym}_path - {sym}_eps) / {sym}_eps (%)")
    a2.set_xlabel("leg (LOP-P leg number, in flight order)")
    a2.set_title(f"overrun of each leg against TOM-P's estimate {sym}_eps (beyond the re-plan rule, TOM-P "
                 "re-plans)", fontsize=10, loc="left")
    n_max = max((len(r.get("legs") or []) for r in records), default=1)
    for a in (a1, a2):
        if n_max <= 30:
            a.set_xticks(np.arange(0, n_max + 1))
        else:
            a.xaxis.set_major_locator(MaxNLocator(integer=True))
        a.grid(True, axis="y", alpha=0.3)
    a2.set_xlim(-0.4, n_max + 0.6)
    unique_legend(fig, fontsize=8, loc="outside lower center", ncol=2)  # under the panels: it covers no bar
    return fig


def plot_time_management(records, path, labels=None):
    """Write ``time_management.png`` (:func:`time_management_figure`); returns the path."""
    return _save(time_management_figure(records, labels), path)


# =========================================================================== leg_adaptation.png


#: a re-planned path differs from the one before when it strays from it by more than this share of the
#: leg's extent, and at least _STRAY_MIN_M (m): smaller changes would look the same in a panel
_STRAY_SHARE = 0.04
_STRAY_MIN_M = 20.0


def _stray_m(new, old) -> float:
    """How far (m) the path ``new`` strays from ``old``: its farthest sample from old's samples."""
    A, B = np.asarray(new, float)[:, :2], np.asarray(old, float)[:, :2]
    return float(np.linalg.norm(A[:, None] - B[None], axis=-1).min(1).max())


def _changes(snaps) -> list[tuple[float, int]]:
    """(stray m, index) of each re-plan of a leg that differs from the path before it (:data:`_STRAY_SHARE`)."""
    if len(snaps) < 2:
        return []
    extent = float(np.ptp(np.vstack([np.asarray(s[2], float)[:, :2] for s in snaps]), axis=0).max())
    need = max(_STRAY_SHARE * extent, _STRAY_MIN_M)
    strays = [(_stray_m(snaps[k][2], snaps[k - 1][2]), k) for k in range(1, len(snaps))]
    return [(v, k) for v, k in strays if v > need]


def _distinct_snapshots(snaps, n: int = 4) -> list:
    """Indices of up to ``n`` snapshots that differ: the first plan, then the
    re-plans whose path strays farthest from the one before (beyond
    :data:`_STRAY_SHARE` of the leg's extent; a kept old path is the previous
    path's remainder and strays by 0), in time order."""
    return [0] + sorted(k for _, k in sorted(_changes(snaps), reverse=True)[: n - 1])


def _most_adapted_leg(adaptation: dict):
    """The leg whose re-plans changed its path most (the largest stray of a
    re-plan, then the most re-plans that changed it, then the earliest); None
    when no re-plan changed a path visibly."""
    best, key = None, None
    for k, snaps in adaptation.items():
        changes = _changes(snaps)
        if not changes:
            continue
        kk = (max(v for v, _ in changes), len(changes), -k)
        if key is None or kk > key:
            best, key = k, kk
    return best


def leg_adaptation_figure(rec: dict, adaptation: dict, scenario, leg: int | None = None):
    """The ``leg_adaptation.png`` Figure, or None without a leg whose path a
    re-plan changed visibly (:func:`_changes`). ``adaptation``: leg index ->
    [(t s, believed current, path samples (K, 3) m, new path kept)]; ``leg``
    defaults to the leg whose re-plans changed its path most."""
    plt = _plt()

    if leg is None:
        leg = _most_adapted_leg(adaptation)
        if leg is None:
            return None
    snaps_all = adaptation[leg]
    idx = _distinct_snapshots(snaps_all)
    snaps = [snaps_all[i] for i in idx]
    obs = scenario.obstacles()
    k_sigma = 3.0
    allp = np.vstack([np.asarray(s[2], float) for s in snaps_all])
    discs = None
    if len(obs):
        sts = [obs.at(s[0]) for s in snaps]
        discs = (np.vstack([st.centres for st in sts]), np.concatenate([st.inflated_radius(k_sigma) for st in sts]))
    L = float(np.ptp(allp[:, :2], axis=0).max())
    xr, yr = view_box(allp, (scenario.x_range, scenario.y_range), margin_m=max(0.12 * L, 150.0), discs=discs,
                      min_size_m=0.5 * L)
    depth = float(np.asarray(snaps[0][2])[0, 2])
    vmax = max(float(np.nanmax([_max_speed(s[1], xr, yr, s[0], depth) for s in snaps])), 1e-6)
    ncol = len(snaps)
    w, h = map_figsize(xr, yr, width_in=4.4 * ncol + 1.2, extra_h_in=2.2, ncols=ncol)
    fig, axes = plt.subplots(1, ncol, figsize=(w, h), squeeze=False, layout="constrained")
    axes = axes[0]
    plan_cmap = plt.get_cmap("viridis")
    colours = [plan_cmap(v) for v in np.linspace(0.0, 0.85, len(snaps))]
    edge = ((rec.get("legs") or [{}])[leg] if leg < len(rec.get("legs") or []) else {}).get("edge")
    terrain = scenario.terrain()
    scale = None
    goal = np.asarray(snaps[0][2], float)[-1]
    for k, (ax, (t, field, samples, kept)) in enumerate(zip(axes, snaps)):
        layer = draw_current(ax, field, xr, yr, t, depth, vmax=vmax, scale=scale, n_arrows=14, terrain=terrain)
        scale = layer.scale
        draw_land(ax, terrain, view=(xr, yr))
        if len(obs):
            st = obs.at(t)
            draw_obstacles(ax, st.centres, st.radius, st.sigma, obs.moving, k_sigma, when=" at the panel's time")
        for j in range(k):
            S = np.asarray(snaps[j][2], float)
            ax.plot(S[:, 0], S[:, 1], "-", color=colours[j], lw=1.0, alpha=0.6, zorder=5,
                    label="earlier plans (their panel's colour)")
        S = np.asarray(samples, float)
        what = "first plan" if k == 0 else ("re-plan: new path kept" if kept else "re-plan: old path kept")
        ax.plot(S[:, 0], S[:, 1], "-" if kept else "--", color=colours[k], lw=2.4, zorder=6,
                label=f"panel {k + 1}: {what}, t = {t:.0f} s")
        ax.plot(*S[0, :2], "o", color=colours[k], mec="white", ms=8, zorder=7, label="vehicle at the update")
        ax.plot(*goal[:2], "*", color="white", mec="black", ms=13, zorder=7, label="goal waypoint")
        set_map_axes(ax, xr, yr)
        if k:
            ax.set_ylabel("")
        set_map_title(ax, f"{k + 1}. t = {t:.0f} s: {what}", fontsize=9)
    cb = fig.colorbar(layer.image, ax=list(axes), shrink=0.9, pad=0.01, aspect=30)
    cb.set_label(f"believed current speed (m/s), {depth:.0f} m depth, at each panel's time")
    if edge:
        fig.suptitle(f"leg {edge[0]}-{edge[1]}: LOP-P re-planning at world updates "
                     f"({len(snaps)} of {len(snaps_all)} plans shown, those that differ most)", fontsize=10)
    unique_legend(fig, loc="outside lower center", ncol=3)
    return fig


def _max_speed(field, xr, yr, t, depth) -> float:
    from mission.maps import speed_limits

    return speed_limits(field, xr, yr, [t], depth, n=40)


def plot_leg_adaptation(rec: dict, adaptation: dict, scenario, path, leg: int | None = None):
    """Write ``leg_adaptation.png`` (:func:`leg_adaptation_figure`); returns
    the path, or None without any re-plan."""
    fig = leg_adaptation_figure(rec, adaptation, scenario, leg)
    if fig is None:
        return None
    return _save(fig, path)

