"""Mission records for people: the paper's Table 2 as text, and the plots.

- :func:`table2` prints every route plan (M_SEQ, N_Tsk, W_M, Valid, MC, T_CPU,
  T_M, T_Total) followed by its legs (PP, E_G, violation, path cost, T_CPU,
  T_path, T_eps, T_Total left, FM_re).
- :func:`plot_mission` draws the network and the flown route over the
  coastline and the current (the paper's Fig. 2 and 10).
- :func:`plot_leg_adaptation` draws one leg re-planned at successive
  current updates, each path over the current map it was planned in (the
  paper's Fig. 7-10).
- :func:`plot_time_management` draws the remaining time and T_path against
  T_eps per leg (the paper's Fig. 15); it takes one or several records.
"""
from __future__ import annotations

import numpy as np

__all__ = ["table2", "summary_line", "plot_mission", "plot_time_management", "plot_leg_adaptation",
           "current_map"]


def _fmt_seq(seq) -> str:
    return "{ " + "-".join(str(s) for s in seq) + " }"


def table2(rec: dict) -> str:
    """The record as the paper's Table 2 (text)."""
    out = []
    legs = rec["legs"]
    for p_idx, plan in enumerate(rec["route_plans"]):
        out.append(f"M_SEQ-{p_idx + 1}: {_fmt_seq(plan['sequence']) if plan['sequence'] else '(none)'}")
        out.append(f"  {'N_Tsk':>5} {'W_M':>6} {'Valid':>5} {'MC':>7} {'T_CPU':>7} {'T_M':>8} {'T_Total':>8}"
                   f"  {plan['planner']} ({plan['status']}, {plan['estimator']})")
        mc = plan["mission_cost"]
        out.append(f"  {plan['n_tasks']:>5d} {plan['weight']:>6.0f} {int(plan['valid']):>5d} "
                   f"{(mc if mc is not None else float('nan')):>7.3f} {plan['cpu_s']:>7.2f} {plan['t_m_s']:>8.0f} "
                   f"{plan['t_total_s']:>8.0f}")
        mine = [leg for leg in legs if leg["plan"] == p_idx]
        if mine:
            out.append(f"  {'PP':>3} {'E_G':>7} {'viol':>8} {'path C':>8} {'T_CPU':>6} {'T_path':>8} {'T_eps':>8} "
                       f"{'T_Total':>8} {'FM_re':>5}")
        for k, leg in enumerate(mine):
            last = leg is legs[-1]
            flag = "done" if (last and rec["arrived"]) else ("abort" if leg["abort"] else str(int(leg["replan"])))
            edge = f"{leg['edge'][0]}-{leg['edge'][1]}"
            out.append(f"  {k + 1:>3} {edge:>7} {leg['violation']:>8.4f} {leg['path_cost']:>8.1f} {leg['cpu_s']:>6.2f} "
                       f"{leg['t_path_s']:>8.1f} {leg['t_eps_s']:>8.1f} {leg['remaining_s']:>8.1f} {flag:>5}")
        out.append("")
    out.append(summary_line(rec))
    return "\n".join(out)


def summary_line(rec: dict) -> str:
    state = "arrived" if rec["arrived"] else "did not arrive"
    s = (f"{state} with {rec['remaining_time_s']:.1f} s left; weight {rec['weight_collected']:.0f} from "
         f"{rec['n_tasks_done']} tasks over {rec['distance_m'] / 1000:.1f} km; {len(rec['route_plans'])} route plans, "
         f"{len(rec['legs'])} legs, {rec['collisions']} collisions in the truth; CPU TOM-P {rec['cpu_route_s']:.1f} s, "
         f"LOP-P {rec['cpu_path_s']:.1f} s")
    if rec.get("aborted_reason"):
        s += f"\nABORTED: {rec['aborted_reason']}"
    if rec["collisions"]:
        s += f"\nUNSAFE: the flown track entered land or an obstacle {rec['collisions']} times (mission failed)"
    return s


def current_map(ax, field, x_range, y_range, t: float = 0.0, z: float = 10.0, n_arrows: int = 25,
                cmap: str = "viridis"):
    """Draw a current field's magnitude (colour map) and arrows on ``ax``."""
    xs = np.linspace(*x_range, 160)
    ys = np.linspace(*y_range, 160)
    X, Y = np.meshgrid(xs, ys)
    c = field.velocity(np.stack([X, Y, np.full_like(X, z)], -1), t)
    mag = np.hypot(c[..., 0], c[..., 1])
    im = ax.imshow(mag, origin="lower", extent=[*x_range, *y_range], cmap=cmap, alpha=0.85, aspect="equal")
    xa = np.linspace(*x_range, n_arrows)
    ya = np.linspace(*y_range, n_arrows)
    XA, YA = np.meshgrid(xa, ya)
    ca = field.velocity(np.stack([XA, YA, np.full_like(XA, z)], -1), t)
    if np.nanmax(np.abs(ca[..., :2])) > 0:
        ax.quiver(XA, YA, ca[..., 0], ca[..., 1], color="white", alpha=0.7, width=0.002)
    return im


def _land(ax, terrain, x_range, y_range):
    if terrain is not None and terrain.has_land:
        land = np.ma.masked_where(~terrain.forbidden_grid, np.ones(terrain.forbidden_grid.shape))
        ax.imshow(land, origin="lower", extent=[*x_range, *y_range], cmap="Greys", vmin=0, vmax=1.6,
                  aspect="equal", zorder=2)


def plot_mission(rec: dict, scenario, path):
    """The network and the flown route over the coastline and current (Fig. 2 / 10)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig

    xr, yr = scenario.x_range, scenario.y_range
    fig, ax = plt.subplots(figsize=(8.5, 8))
    im = current_map(ax, scenario.current(), xr, yr, 0.0)
    fig.colorbar(im, ax=ax, shrink=0.75, label="current speed at t = 0, 10 m depth (m/s)")
    _land(ax, scenario.terrain(), xr, yr)
    wp = np.asarray(rec["network"]["waypoints"])
    for t in rec["network"]["tasks"]:
        i, j = t["edge"]
        a, b = wp[i - 1], wp[j - 1]
        ax.plot([a[0], b[0]], [a[1], b[1]], color="orange", lw=0.4 + 0.15 * t["weight"], alpha=0.6, zorder=3)
    ax.scatter(wp[:, 0], wp[:, 1], s=14, c="black", zorder=4)
    for k, p in enumerate(wp):
        ax.annotate(str(k + 1), p[:2], fontsize=6, xytext=(2, 2), textcoords="offset points", zorder=5)
    obs = scenario.obstacles()
    for c, r, m in zip(obs.centres, obs.radius, obs.moving):
        ax.add_patch(plt.Circle(c[:2], r, color="magenta" if m else "black", alpha=0.6, zorder=4))
    colours = plt.cm.tab10(np.linspace(0, 1, 10))
    for leg in rec["legs"]:
        tr = np.asarray(leg["path"])
        if len(tr):
            ax.plot(tr[:, 0], tr[:, 1], color=colours[leg["plan"] % 10], lw=1.8, zorder=6)
    s, e = rec["network"]["start"] - 1, rec["network"]["end"] - 1
    ax.plot(*wp[s, :2], "g^", ms=11, zorder=7, label=f"start {s + 1}")
    ax.plot(*wp[e, :2], "rs", ms=10, zorder=7, label=f"destination {e + 1}")
    ax.set_xlim(*xr)
    ax.set_ylim(*yr)
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(f"{rec['planners']['route']} + {rec['planners']['path']}: flown route (colour = route plan), "
                 f"tasks in orange", fontsize=9)
    ax.legend(loc="lower left", fontsize=8)
    atomic_savefig(fig, path)
    plt.close(fig)
    return path


def plot_time_management(records, path, labels=None):
    """Remaining time and T_path vs T_eps per leg (Fig. 15) for one or more records."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig

    if isinstance(records, dict):
        records = [records]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=False)
    colours = plt.get_cmap("tab10").colors
    many = len(records) > 1
    top = 0.0
    for k, rec in enumerate(records):
        legs = rec["legs"]
        lab = labels[k] if labels else f"mission {k + 1}"
        col = colours[k % len(colours)]
        n = np.arange(1, len(legs) + 1)
        a1.plot(np.r_[0, n], np.r_[rec["time_budget_s"], [leg["remaining_s"] for leg in legs]], "-o", ms=3,
                color=col, label=lab)
        t_path = np.array([leg["t_path_s"] for leg in legs], float)
        t_eps = np.array([leg["t_eps_s"] for leg in legs], float)
        if many:
            # ten missions' legs as one picture: flown against expected, the diagonal is "on time"
            a2.plot(t_eps, t_path, "o", ms=4, color=col, alpha=0.8, label=lab)
            top = max(top, np.nanmax(np.r_[t_eps, t_path, 0.0]))
        else:
            a2.plot(n, t_path, "-", lw=1.2, color=col, label="T_path (flown)")
            a2.plot(n, t_eps, "--", lw=1.0, color="0.3", label="T_eps (expected)")
        rp = [i + 1 for i, leg in enumerate(legs) if leg["replan"]]
        a1.plot(rp, [legs[i - 1]["remaining_s"] for i in rp], "rx", ms=7)
    a1.axhline(0, color="k", lw=0.8)
    a1.set_ylabel("remaining time (s)")
    a1.set_title("remaining time after each leg (red x: route re-planned)")
    a1.set_xlabel("leg (LOP-P call)")
    if many:
        a2.plot([0, 1.05 * top], [0, 1.05 * top], "k-", lw=0.8, label="T_path = T_eps")
        a2.set_xlabel("T_eps, expected leg time (s)")
        a2.set_ylabel("T_path, flown leg time (s)")
        a2.set_title("every leg: flown vs expected (above the line: overrun, route re-planned)")
    else:
        a2.set_xlabel("leg (LOP-P call)")
        a2.set_ylabel("time (s)")
        a2.set_title("T_path (flown) vs T_eps (expected)")
    a1.legend(fontsize=7, ncol=2)
    a2.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    atomic_savefig(fig, path)
    plt.close(fig)
    return path


def plot_leg_adaptation(rec: dict, adaptation: dict, scenario, path, leg: int | None = None):
    """A leg re-planned at each world update (Fig. 7-10): one panel per
    update, the believed current map of that moment, the path followed from
    there (solid: the new plan was kept; dashed: the old one was kept), the
    earlier plans faded, and the obstacles. ``leg`` defaults to the leg with
    the most updates. Returns the PNG path, or None without any re-plan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.io import atomic_savefig

    if leg is None:
        counts = {k: len(v) for k, v in adaptation.items()}
        if not counts or max(counts.values()) < 2:
            return None
        leg = max(counts, key=lambda k: (counts[k], -k))
    snaps = adaptation[leg][:4]
    allp = np.vstack([s[2] for s in snaps])
    pad = 400.0
    xr = (max(scenario.x_range[0], allp[:, 0].min() - pad), min(scenario.x_range[1], allp[:, 0].max() + pad))
    yr = (max(scenario.y_range[0], allp[:, 1].min() - pad), min(scenario.y_range[1], allp[:, 1].max() + pad))
    colours = ["tab:blue", "tab:green", "tab:purple", "tab:red"]
    fig, axes = plt.subplots(1, len(snaps), figsize=(4.6 * len(snaps), 4.8), squeeze=False)
    obs = scenario.obstacles()
    edge = rec["legs"][leg]["edge"]
    for k, (ax, (t, field, samples, kept)) in enumerate(zip(axes[0], snaps)):
        current_map(ax, field, xr, yr, t, float(samples[0, 2]), n_arrows=18)
        _land(ax, scenario.terrain(), scenario.x_range, scenario.y_range)
        state = obs.at(t)
        for c, r, sg in zip(state.centres, state.radius, state.sigma):
            ax.add_patch(plt.Circle(c[:2], r, color="black", alpha=0.55, zorder=4))
            ax.add_patch(plt.Circle(c[:2], r + 3 * sg, fill=False, ls=":", color="black", zorder=4))
        for j in range(k):
            ax.plot(snaps[j][2][:, 0], snaps[j][2][:, 1], color=colours[j], lw=1.0, alpha=0.45, zorder=5)
        ax.plot(samples[:, 0], samples[:, 1], color=colours[k], lw=2.2, ls="-" if kept else "--", zorder=6)
        ax.plot(*samples[0, :2], "o", color=colours[k], ms=6, zorder=7)
        ax.set_xlim(*xr)
        ax.set_ylim(*yr)
        what = "first plan" if k == 0 else ("re-planned, new path kept" if kept else "re-planned, old path kept")
        ax.set_title(f"t = {t:.0f} s: {what}", fontsize=9)
        ax.set_xlabel("x east (m)")
    axes[0][0].set_ylabel("y north (m)")
    fig.suptitle(f"leg {edge[0]}-{edge[1]}: LOP-P at each current update (colour map: believed current speed)",
                 fontsize=10)
    atomic_savefig(fig, path)
    plt.close(fig)
    return path
