"""The picture of a MOOS-IvP flight: the flown track against the plan, depth against the planned profile.

:func:`plot_flight` writes a PNG with three panels (MOOS local frame, metres;
simulated seconds since deploy):

1. left, plan view: the planned path (the record's legs), the track the real
   helm and simulator flew (NAV_X, NAV_Y), the leg ends, the start and the end;
2. right, top: depth against time: the flown NAV_DEPTH and the planned depth
   at the point of the leg's plan nearest the vehicle (depth axis pointing down);
3. right, bottom: cross-track distance and |pitch| against time, with the
   vehicle's pitch limit (and the check's summary above it).
"""
from __future__ import annotations

import numpy as np

from mission.moos.alog import Alog
from mission.moos.check import FlightCheck, _fixes, _window, match_track, planned_legs

__all__ = ["plot_flight"]


def plot_flight(record: dict, alog: Alog, out_png, check: FlightCheck | None = None, title: str = ""):
    """Write the flight picture to ``out_png`` (see the module docstring); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig

    plan = planned_legs(record)
    start, done_t = _window(alog)
    end = done_t if done_t is not None else max(e[-1][0] for e in alog.entries.values() if e)
    t, x, y, z = _fixes(alog, start, end)
    tl, legs = alog.series("SYNCHRON_LEG")
    leg_of_fix = legs[np.clip(np.searchsorted(tl, t, side="right") - 1, 0, None)].astype(int)
    dist, zplan = match_track(plan, leg_of_fix, np.column_stack([x, y]))
    tp, p = alog.series("NAV_PITCH")
    sel = (tp >= start) & (tp <= end)
    limit = float((record.get("vehicle") or {}).get("max_pitch_deg", np.nan))

    fig = plt.figure(figsize=(15, 8.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1, 1.35])
    ax = fig.add_subplot(grid[:, 0])
    allp = np.vstack(plan)
    ax.plot(allp[:, 0], allp[:, 1], "-", color="0.35", lw=2.5, label="planned path (record)")
    ax.plot(x, y, "-", color="tab:orange", lw=1.0, label="flown: pHelmIvP + uSimMarineV22")
    ends = np.array([p_[-1, :2] for p_ in plan])
    ax.plot(ends[:, 0], ends[:, 1], "o", ms=5, mfc="white", mec="k", label="leg ends (waypoints)")
    ax.plot(*allp[0, :2], "^", color="tab:green", ms=10, label="start")
    ax.plot(*allp[-1, :2], "s", color="tab:red", ms=9, label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m, MOOS local)")
    ax.set_ylabel("y north (m, MOOS local)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, fontsize=9)
    ax.grid(alpha=0.3)
    ax.set_title(title or "MOOS-IvP flight of the export")

    td = t - start
    ax2 = fig.add_subplot(grid[0, 1])
    ax2.plot(td, zplan, "-", color="0.35", lw=2.5, label="planned depth at the nearest point (m)")
    ax2.plot(td, z, "-", color="tab:blue", lw=1.0, label="flown depth NAV_DEPTH (m)")
    ax2.invert_yaxis()
    ax2.set_xlabel("time since deploy (s, simulated)")
    ax2.set_ylabel("depth (m)")
    ax2.legend(loc="best", fontsize=9)
    ax2.grid(alpha=0.3)

    ax3 = fig.add_subplot(grid[1, 1])
    ax3.plot(td, dist, "-", color="tab:orange", lw=1.0, label="cross-track distance to the plan (m)")
    ax3.plot(tp[sel] - start, np.degrees(np.abs(p[sel])), "-", color="tab:purple", lw=0.8, label="|pitch| (deg)")
    ax3.axhline(limit, color="tab:red", ls="--", lw=1.0, label=f"pitch limit {limit:g} deg")
    ax3.set_xlabel("time since deploy (s, simulated)")
    ax3.set_ylabel("m  /  deg")
    ax3.legend(loc="upper right", fontsize=9)
    ax3.grid(alpha=0.3)
    if check is not None:
        ax3.set_title(check.summary(), fontsize=7, wrap=True, loc="left")
    out = atomic_savefig(fig, out_png, dpi=110)
    plt.close(fig)
    return out
