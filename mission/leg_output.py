"""What ``synchron path ... --out DIR`` writes: the planned leg as data and as a picture.

- ``leg.csv``: one row per path sample: ``sample`` (0-based), ``time_s``
  (mission time at the sample, s, by the travel-time law in the planner's
  current), ``x_m``, ``y_m`` (local frame, m east / north of the scenario's
  origin), ``depth_m`` (m, positive down), ``lat_deg``, ``lon_deg`` (WGS84,
  through the scenario's frame, :class:`models.geo.LocalFrame`);
- ``leg.geojson``: an RFC 7946 FeatureCollection: the path as a LineString
  (positions ``[lon, lat, -depth]``; properties: planner, status, travel time,
  length, violation, the sample times and the local coordinates) and the start
  and goal as Points;
- ``leg.png``: the path over the current (speed colour map and arrows at the
  leg's start time and depth), the obstacles at that time with their
  uncertainty (moving ones also where they are when the vehicle arrives), the
  coast, start and goal;
- where the planner chose the speeds (issue 28): a ``speed_m_s`` column in
  ``leg.csv`` (the through-water speed of the piece leaving each sample; the
  last sample repeats the last piece's) and ``speeds_m_s`` and ``energy_wh``
  in the GeoJSON's properties; ``pareto.png`` (energy against time for the
  leg across speeds, :mod:`mission.energy_figures`) where the speed is a
  decision or the objective weighs energy; with a departure window,
  ``departure.png`` (the objective against the departure time) and the
  chosen ``start_time_s`` in the GeoJSON.

:func:`leg_samples` is the same table as a list of dicts (the ``samples`` of
``synchron path --json``). Every file is written atomically.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from mission.exporters.common import geo, lonlat_alt
from mission.io import atomic_savefig, atomic_write_json, atomic_write_text

__all__ = ["leg_samples", "sample_speeds", "write_leg_outputs", "leg_figure", "CSV_COLUMNS", "LEG_FILES"]

CSV_COLUMNS = ("sample", "time_s", "x_m", "y_m", "depth_m", "lat_deg", "lon_deg")
#: the files :func:`write_leg_outputs` writes into its folder
LEG_FILES = ("leg.csv", "leg.geojson", "leg.png")
#: and where they apply (issue 28): the energy-time Pareto figure, the departure window's curve
PARETO_FILE, DEPARTURE_FILE = "pareto.png", "departure.png"


def sample_speeds(result) -> np.ndarray | None:
    """The through-water speed at each sample (m/s): the piece leaving it, the
    last sample the last piece's; None where the planner did not choose them."""
    V = getattr(result, "speeds", None)
    if V is None or result.samples is None or len(V) == 0:
        return None
    return np.r_[np.asarray(V, float), float(V[-1])]


def leg_samples(result, frame) -> list[dict]:
    """The path's samples as rows (see ``leg.csv`` in the module docstring);
    [] when the planner returned no path."""
    if result.samples is None:
        return []
    S = np.asarray(result.samples, float)
    times = np.asarray(result.sample_times if result.sample_times is not None else np.full(len(S), np.nan), float)
    lat, lon, _ = geo(frame, S)
    rows = [{"sample": k, "time_s": float(t), "x_m": float(p[0]), "y_m": float(p[1]), "depth_m": float(p[2]),
             "lat_deg": float(la), "lon_deg": float(lo)}
            for k, (p, t, la, lo) in enumerate(zip(S, times, lat, lon))]
    V = sample_speeds(result)
    if V is not None:
        for r, v in zip(rows, V):
            r["speed_m_s"] = float(v)
    return rows


def _csv_text(rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = CSV_COLUMNS + (("speed_m_s",) if rows and "speed_m_s" in rows[0] else ())
    w.writerow(cols)
    fmt = {"sample": "{:d}", "time_s": "{:.3f}", "x_m": "{:.3f}", "y_m": "{:.3f}", "depth_m": "{:.3f}",
           "lat_deg": "{:.9f}", "lon_deg": "{:.9f}", "speed_m_s": "{:.4f}"}
    for r in rows:
        w.writerow([fmt[c].format(r[c]) for c in cols])
    return buf.getvalue()


def _geojson(rows, problem, result, frame) -> dict:
    coords = [lonlat_alt(r["lat_deg"], r["lon_deg"], r["depth_m"]) for r in rows]
    props = {"kind": "planned_path", "planner": result.planner, "status": result.status.value,
             "valid": bool(result.valid), "travel_time_s": result.travel_time_s, "length_m": result.length_m,
             "violation": result.violation, "start_time_s": problem.start_time_s,
             "times_s": [round(r["time_s"], 3) for r in rows],
             "local_xyz_m": [[round(r["x_m"], 3), round(r["y_m"], 3), round(r["depth_m"], 3)] for r in rows],
             "altitude": "third coordinate = -depth (m, negative below sea level)",
             "origin": [frame.origin_lat, frame.origin_lon]}
    if rows and "speed_m_s" in rows[0]:  # the speeds the planner chose (issue 28)
        props["speeds_m_s"] = [round(r["speed_m_s"], 4) for r in rows]
    if result.energy_wh is not None and getattr(result, "speeds", None) is not None:
        props["energy_wh"] = result.energy_wh
    feats = [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": props}]
    for name, p in (("start", problem.start), ("goal", problem.goal)):
        la, lo, d = (v[0] for v in geo(frame, p[None, :]))
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": lonlat_alt(la, lo, d)},
                      "properties": {"kind": name, "local_xyz_m": [float(v) for v in p]}})
    return {"type": "FeatureCollection", "features": feats}


def leg_figure(problem, result, title: str = ""):
    """The leg over the current with obstacles and coast (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.maps import (
        MOVING_COLOUR,
        current_colourbar,
        draw_current,
        draw_land,
        draw_obstacles,
        map_figsize,
        set_map_axes,
        set_map_title,
        unique_legend,
        view_box,
    )

    S = np.asarray(result.samples, float)
    t0 = float(problem.start_time_s)
    t1 = float(result.sample_times[-1]) if result.sample_times is not None else t0
    obs = problem.obstacles
    st0 = obs.at(t0) if obs is not None and len(obs) else None
    st1 = obs.at(t1) if st0 is not None and obs.any_moving else None
    reach = None if st0 is None else (st0.centres, st0.inflated_radius(problem.k_sigma))
    shown = [S, problem.start[None], problem.goal[None]]
    if st1 is not None:  # the moving ones where they are at arrival are in view too, whole
        mv = obs.moving
        shown.append(st1.centres[mv])
        reach = (np.vstack([reach[0], st1.centres[mv]]), np.r_[reach[1], st1.inflated_radius(problem.k_sigma)[mv]])
    (bx, by, _) = problem.bounds
    L = math.dist(problem.goal[:2], problem.start[:2])
    xr, yr = view_box(np.vstack(shown), (bx, by), margin_m=0.15 * L + 100.0, discs=reach, min_size_m=0.4 * L)
    fig, ax = plt.subplots(figsize=map_figsize(xr, yr), layout="constrained")
    layer = draw_current(ax, problem.current, xr, yr, t0, float(problem.start[2]), terrain=problem.terrain)
    current_colourbar(fig, ax, layer, what="believed current speed")
    draw_land(ax, problem.terrain, view=(xr, yr))
    if st0 is not None:
        draw_obstacles(ax, st0.centres, st0.radius, st0.sigma, obs.moving, problem.k_sigma,
                       when=f" at t = {t0:.0f} s")
        if st1 is not None:
            mv = obs.moving
            draw_obstacles(ax, st1.centres[mv], st1.radius[mv], st1.sigma[mv], mv[mv], problem.k_sigma,
                           when=f" at arrival, t = {t1:.0f} s", filled=False)
            drift = obs.at(np.r_[np.arange(t0, t1, obs.dt_s), t1]).centres[:, mv]
            for k in range(drift.shape[1]):
                ax.plot(drift[:, k, 0], drift[:, k, 1], "-", color=MOVING_COLOUR, lw=0.9, alpha=0.8, zorder=4,
                        label=f"moving obstacle drift, t = {t0:.0f} to {t1:.0f} s")
    ax.plot(S[:, 0], S[:, 1], "-", color="#e65100", lw=2.2, zorder=6,
            label=f"{result.planner} path: {result.travel_time_s:.0f} s, {result.length_m:.0f} m"
                  f"{'' if result.valid else ', NOT VALID'}")
    ax.plot(*problem.start[:2], "o", color="white", mec="black", ms=8, zorder=7, label="start")
    ax.plot(*problem.goal[:2], "*", color="white", mec="black", ms=14, zorder=7, label="goal")
    set_map_axes(ax, xr, yr)
    fmt = lambda v: "(" + ", ".join(f"{c:.0f}" for c in v) + ")"  # noqa: E731
    set_map_title(ax, title or f"{result.planner}: leg {fmt(problem.start)} -> {fmt(problem.goal)} m, "
                               f"from t = {t0:.0f} s")
    unique_legend(fig, loc="outside lower center", ncol=2)
    return fig


def write_leg_outputs(out_dir, problem, result, frame, title: str = "", departure=None) -> dict[str, Path]:
    """Write ``leg.csv``, ``leg.geojson`` and ``leg.png`` of a planned leg into
    ``out_dir`` (created), and ``pareto.png`` / ``departure.png`` where they
    apply (the module docstring; ``departure``: the departure search's curve,
    :func:`mission.departure.best_leg_departure`); returns {"csv", "geojson",
    "png", ...} -> path. Nothing is written when the planner returned no path
    (returns {})."""
    if result.samples is None:
        return {}
    csv_path, geojson_path, png_path = (Path(out_dir) / name for name in LEG_FILES)
    rows = leg_samples(result, frame)
    gj = _geojson(rows, problem, result, frame)
    if departure is not None:
        gj["features"][0]["properties"]["departure"] = {k: departure[k] for k in ("window_s", "step_s", "depart_s")}
    files = {"csv": atomic_write_text(csv_path, _csv_text(rows)), "geojson": atomic_write_json(geojson_path, gj)}
    files["png"] = _save(leg_figure(problem, result, title), png_path)
    veh, obj = problem.vehicle, problem.objective
    if veh.energy is not None and (veh.decides_speed or (obj is not None and not obj.is_time)):
        from mission.energy_figures import leg_pareto, pareto_figure

        files["pareto_png"] = _save(pareto_figure(leg_pareto(problem, result)), Path(out_dir) / PARETO_FILE)
    if departure is not None:
        from mission.departure import write_departure_figure

        files["departure_png"] = write_departure_figure(departure, Path(out_dir) / DEPARTURE_FILE)
    return files


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    try:
        return atomic_savefig(fig, path)
    finally:
        plt.close(fig)
