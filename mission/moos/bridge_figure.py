"""The picture of a live-bridge mission: the track the real helm flew against the paths synchron planned.

:func:`plot_bridge` writes a PNG (synchron's local frame, m; mission seconds):

1. left, the mission: land, the obstacles as the planners believed them at
   the start, every path the helm was handed as planned (each leg's first
   path and each path re-plan), the navigation track flown by pHelmIvP and
   uSimMarineV22 in the drift of the true current, the visited waypoints, and
   where the vehicle was when the helm took a route re-plan or a path re-plan;
2. right, top: a close-up of the first waypoint where the helm took a route
   re-plan: the vehicle keeping station while the planners work, then the
   new route's first path;
3. right, middle: depth against time, flown (NAV_DEPTH) and commanded (the
   planned depth the bridge posted, looked ahead along the path);
4. right, bottom: the distance of each fix from the path the helm flew, with
   the times the helm took a route or a path re-plan.
"""
from __future__ import annotations

import numpy as np

__all__ = ["plot_bridge", "CLOSE_UP_M"]

#: half the width (m) of the close-up
CLOSE_UP_M = 150.0
_ROLE_STYLE = {"route": ("^", "tab:green", "route re-plan taken (first path of the new route)"),
               "path": ("D", "tab:purple", "path re-plan taken (LOP-P, mid-leg)")}


def _plans(record: dict) -> list[np.ndarray]:
    """Every planned path (K, 3) the vehicle followed: each leg's first, and each re-plan kept."""
    return [np.asarray(p["path"], float).reshape(-1, 3) for leg in record.get("legs") or []
            for j, p in enumerate(leg.get("plans") or []) if j == 0 or p.get("kept_new")]


def _taken(record: dict, t: np.ndarray, P: np.ndarray) -> dict:
    """role -> (times (K,), positions (K, 2)) of the vehicle when the helm acknowledged a hand-over of that role."""
    out: dict = {}
    for h in record["moos"]["handovers"]:
        if h.get("role") in _ROLE_STYLE and h.get("acked_s") is not None and len(t):
            k = min(int(np.searchsorted(t, h["acked_s"])), len(t) - 1)
            out.setdefault(h["role"], []).append((h["acked_s"], P[k, 0], P[k, 1]))
    return {r: (np.array(v)[:, 0], np.array(v)[:, 1:]) for r, v in out.items()}


def _plan_view(ax, record, scenario, P, taken, view=None) -> None:
    from matplotlib.patches import Circle

    from mission.maps import draw_land

    terrain = scenario.terrain()
    if terrain is not None and terrain.has_land:
        draw_land(ax, terrain, view=view)
    obs = scenario.obstacles()
    for c, r in zip(np.asarray(obs.centres, float).reshape(-1, 3), np.atleast_1d(obs.radius)):
        ax.add_patch(Circle(c[:2], float(r), fc="0.85", ec="0.5", lw=0.6, label="obstacle (belief at the start)"))
    for p in _plans(record):
        ax.plot(p[:, 0], p[:, 1], "-", color="0.35", lw=2.2, alpha=0.7, label="path handed to the helm (as planned)")
    ax.plot(P[:, 0], P[:, 1], "-", color="tab:orange", lw=1.0, label="flown: pHelmIvP + uSimMarineV22 in the drift")
    wp = np.asarray(record["network"]["waypoints"], float)
    seq = [int(s) - 1 for s in record.get("flown_sequence") or []]
    ax.plot(wp[seq, 0], wp[seq, 1], "o", ms=5, mfc="white", mec="k", label="waypoints visited")
    for role, (_, xy) in taken.items():
        mk, col, lab = _ROLE_STYLE[role]
        ax.plot(xy[:, 0], xy[:, 1], mk, color=col, ms=8, mec="k", label=lab)
    ax.grid(alpha=0.3)
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")


def _limits(P: np.ndarray, margin_m: float) -> tuple:
    return (np.nanmin(P[:, 0]) - margin_m, np.nanmax(P[:, 0]) + margin_m), \
        (np.nanmin(P[:, 1]) - margin_m, np.nanmax(P[:, 1]) + margin_m)


def _time_panels(ax_z, ax_off, record, taken) -> None:
    nav = record["moos"]["nav"]
    t = np.asarray(nav["t_s"], float)
    cmd = np.array([np.nan if v is None else v for v in nav.get("depth_commanded") or []], float)
    off = np.array([np.nan if v is None else v for v in nav.get("off_path_m") or []], float)
    ax_z.plot(t, nav["depth"], "-", color="tab:blue", lw=1.0, label="flown depth NAV_DEPTH")
    if len(cmd) == len(t):
        ax_z.plot(t, cmd, "-", color="0.35", lw=1.8, alpha=0.7, label="commanded: planned depth 10 m ahead")
    ax_z.invert_yaxis()
    ax_z.set_ylabel("depth (m)")
    ax_z.legend(loc="best", fontsize=8)
    ax_z.grid(alpha=0.3)
    if len(off) == len(t):
        ax_off.plot(t, off, "-", color="tab:orange", lw=1.0, label="distance from the path flown (m)")
    for role, (ts, _) in taken.items():
        mk, col, lab = _ROLE_STYLE[role]
        ax_off.plot(ts, np.zeros(len(ts)), mk, color=col, ms=7, mec="k", clip_on=False, label=lab)
    ax_off.set_xlabel("mission time (s; the vehicle's clock)")
    ax_off.set_ylabel("m")
    ax_off.legend(loc="upper right", fontsize=8)
    ax_off.grid(alpha=0.3)


def plot_bridge(record: dict, scenario, out_png):
    """Write the picture (see the module docstring) to ``out_png``; its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig
    from mission.maps import unique_legend

    nav = record["moos"]["nav"]
    t = np.asarray(nav["t_s"], float)
    P = np.column_stack([nav["x"], nav["y"], nav["depth"]])
    taken = _taken(record, t, P)
    fig = plt.figure(figsize=(16, 9.5), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.2, 1], height_ratios=[1.6, 1, 1])
    ax = fig.add_subplot(grid[:, 0])
    _plan_view(ax, record, scenario, P, taken)
    (x0, x1), (y0, y1) = _limits(P, 300.0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    mo, h = record["moos"], record["moos"]["helm"]
    ax.set_title(f"synchron moos at MOOSTimeWarp {mo['time_warp']:g}: "
                 f"{'arrived' if record.get('arrived') else 'did not arrive'}, {record.get('collisions', 0)} "
                 f"collisions in the truth; the helm took {h['route_taken']} route and {h['path_taken']} path re-plans",
                 fontsize=10)
    unique_legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, fontsize=9)
    zoom = fig.add_subplot(grid[0, 1])
    if "route" in taken:
        c = taken["route"][1][0]
        box = ((c[0] - CLOSE_UP_M, c[0] + CLOSE_UP_M), (c[1] - CLOSE_UP_M, c[1] + CLOSE_UP_M))
        _plan_view(zoom, record, scenario, P, taken, view=box)
        zoom.set_xlim(*box[0])
        zoom.set_ylim(*box[1])
        zoom.set_aspect("equal", adjustable="box")
        zoom.set_title("close-up: the first route re-plan the helm took (station kept while the planners work)",
                       fontsize=9)
    else:
        zoom.set_axis_off()
    _time_panels(fig.add_subplot(grid[1, 1]), fig.add_subplot(grid[2, 1]), record, taken)
    out = atomic_savefig(fig, out_png, dpi=110)
    plt.close(fig)
    return out
