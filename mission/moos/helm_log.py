"""What the helm took: the bridge's hand-overs counted in pLogger's log (or in the helm's replies).

A path re-plan is *taken by the helm* when the path it carried was posted to
``SYNCHRON_PATH_UPDATES`` by the bridge and pHelmIvP applied that very update
(``IVPHELM_UPDATE_RESULT`` with ``result=success`` and the same ``val``).
:func:`log_counts` counts both in a launched community's alog;
:func:`mission.moos.bridge.replan_roles` says which mission decision each
hand-over carried (``route``: the first path of a leg of a route TOM-P
re-planned; ``path``: a LOP-P re-plan kept mid-leg; ``leg``, ``home``).
:func:`moos_summary` is the record's ``moos`` part.
"""
from __future__ import annotations

from mission.moos import bridge_files as V
from mission.moos.link import FIX_PERIOD_S, parse_update_result

__all__ = ["log_counts", "mail_counts", "moos_summary", "summary_line", "ROLES"]

ROLES = ("leg", "route", "path", "home")


def _tally(paths, roles: dict, posted, acked) -> dict:
    out = {"paths_posted": 0, "paths_acknowledged": 0}
    for r in ROLES:
        out[f"{r}_posted"] = out[f"{r}_taken"] = 0
    for h in paths:
        role = roles.get(h.ident)
        p, a = posted(h), acked(h)
        out["paths_posted"] += p
        out["paths_acknowledged"] += p and a
        if role is not None:
            out[f"{role}_posted"] += p
            out[f"{role}_taken"] += p and a
    return out


def log_counts(alog, handovers, roles: dict) -> dict:
    """Per role, the path hand-overs the bridge posted and the helm
    acknowledged, as pLogger's log ``alog`` (:class:`mission.moos.alog.Alog`) shows them."""
    posted = {v for _, src, v in alog.entries.get(V.PATH_UPDATES, []) if src.split(":")[0] == V.CLIENT_NAME}
    acked = set()
    for _, _, v in alog.entries.get(V.UPDATE_RESULT, []):
        r = parse_update_result(v)
        if r.get("var") == V.PATH_UPDATES and r.get("result") == "success":
            acked.add(r["val"])
    paths = [h for h in handovers if h.kind == "path"]
    return _tally(paths, roles, lambda h: h.update in posted, lambda h: h.update in acked)


def mail_counts(handovers, roles: dict) -> dict:
    """The same counts from the helm's replies the bridge received."""
    paths = [h for h in handovers if h.kind == "path"]
    return _tally(paths, roles, lambda h: True, lambda h: h.acked_s is not None and h.result == "success")


def _spread(values) -> dict:
    """Median, 95th percentile and max of ``values`` (None when empty)."""
    import numpy as np

    v = np.asarray(values, float)
    if not len(v):
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def moos_summary(record: dict, link, alog_path, host: str, port: int, warp) -> dict:
    """The record's ``moos`` part: the community, the drift, the helm's counts
    (in the log when there is one), the helm's and the simulator's iteration
    gaps (``iter_gap``, in the log: 1 = on time under ``MOOSTimeWarp``), the
    loop's lag, every hand-over and the navigation track."""
    from mission.moos.alog import read_alog
    from mission.moos.bridge import latency_s, replan_roles

    roles = replan_roles(record, link.handovers)
    if alog_path is not None and alog_path.is_file():
        alog = read_alog(alog_path)
        counts, where = log_counts(alog, link.handovers, roles), str(alog_path)
        drift_logged = sum(1 for _, src, _ in alog.entries.get("DRIFT_X", []) if src.split(":")[0] == V.CLIENT_NAME)
        gaps = {name: _spread(alog.series(name)[1]) for name in V.ITER_GAPS}
    else:
        counts, where, drift_logged = mail_counts(link.handovers, roles), "the helm's replies", None
        gaps = {}
    return {
        "host": host, "port": port, "time_warp": warp, "launched": alog_path is not None,
        "mission_start_moos_s": link.origin,
        "fix_period_s": FIX_PERIOD_S,
        "drift": {"posted": link.current is not None, "period_s": FIX_PERIOD_S, "posts": link.drift_posts,
                  "logged": drift_logged, "max_mps": link.drift_max_mps},
        "helm": {"counted_in": where, **counts,
                 "holds": sum(h.kind == "hold" for h in link.handovers)},
        "iter_gap": gaps,
        "latency_s": latency_s(link.handovers),
        "cross_track_m": _spread(link.offsets()),
        "handovers": [{**h.describe(), "role": roles.get(h.ident)} for h in link.handovers],
        "nav": link.track(),
    }


def summary_line(record: dict) -> str:
    """One line: the mission's outcome on-line and what the helm took."""
    mo = record["moos"]
    h = mo["helm"]
    lag = mo["latency_s"]
    drift = mo["drift"]
    outcome = "arrived" if record.get("arrived") else "did not arrive"
    lag_txt = "" if lag["median"] is None else (f"; the vehicle ran {lag['median']:.1f} s (median), "
                                                f"{lag['max']:.1f} s (max) ahead of the planners")
    gap = (mo.get("iter_gap") or {}).get(V.ITER_GAPS[0]) or {}
    if gap.get("median") is not None:
        lag_txt += (f"; pHelmIvP iterated {gap['median']:.2f}x its period (median; 95th percentile "
                    f"{gap['p95']:.2f}x, 1 = on time)")
    return (f"MOOS-IvP at MOOSTimeWarp {mo['time_warp']:g}: {outcome}, {record.get('collisions', 0)} collisions in "
            f"the truth; the helm took {h['paths_acknowledged']}/{h['paths_posted']} paths "
            f"({h['route_taken']} route re-plans, {h['path_taken']} path re-plans; counted in {h['counted_in']}) "
            f"and {h['holds']} holds; drift posted {drift['posts']} times (max {drift['max_mps']:.2f} m/s)" + lag_txt)
