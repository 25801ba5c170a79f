"""The live bridge, ``synchron moos``: synchron's mission loop flying the real MOOS-IvP helm and simulator.

The test marked ``moos`` flies the mission of ``tests/data/moos/bridge.toml``
(waypoint 1 to 7 in 800 s, a world update every 120 s) on-line with the
real MOOSDB, pHelmIvP, pMarinePIDV22 and uSimMarineV22 under pAntler at
MOOSTimeWarp 20 (about 50 s of wall clock), the true current posted as the
simulator's drift, and asserts from the record and pLogger's log: the
vehicle arrived without a collision in the truth, the helm took route and
path re-plans (the bridge's updates and the helm's acknowledgements counted
in the log), and the drift posted was the truth's current where the vehicle
was. A second flight (``bridge_energy.toml``, a battery and the speed a
decision) checks that the helm flies the speed each path is handed with.
They are skipped, saying why, only where the binaries cannot be built.
The other tests check the bridge's parts and its bad input without MOOS.
"""
from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest

from mission.moos.link import AlongPath, Handover, parse_update_result
from synchron.cli import main

DATA = Path(__file__).parent / "data" / "moos"


# --------------------------------------------------------------------------- the parts (no MOOS needed)
def test_the_helms_reply_and_the_frames():
    """An IVPHELM_UPDATE_RESULT keeps the whole update (commas and all); MOOS's
    local frame and synchron's convert both ways and turn vectors by the grid convergence."""
    from mission.exporters.moos_frame import MoosLocal, moos_local
    from mission.moos.link import moos_points
    from models.geo import LocalFrame

    r = parse_update_result("bhv=synchron_path,var=SYNCHRON_PATH_UPDATES,time=375.65,result=success,"
                            "val=points=pts={1.00,2.00:3.00,4.00},label=synchron_7")
    assert (r["bhv"], r["var"], r["result"]) == ("synchron_path", "SYNCHRON_PATH_UPDATES", "success")
    assert r["val"] == "points=pts={1.00,2.00:3.00,4.00},label=synchron_7"
    frame = LocalFrame(-35.15, 137.70)
    f = MoosLocal(frame)
    P = np.array([[0.0, 0.0], [5000.0, 5000.0], [9000.0, 1000.0]])
    mx, my = f.to_moos(P[:, 0], P[:, 1])
    lat, lon = frame.to_geo(P[:, 0], P[:, 1])
    assert np.allclose(np.column_stack(moos_local(frame, lat, lon)), np.column_stack([mx, my]), atol=1e-6)
    assert np.allclose(np.column_stack(f.to_local(mx, my)), P, atol=1e-6)
    assert moos_points(f, [[5000.0, 5000.0, 3.0]]) == f"{float(mx[1]):.2f},{float(my[1]):.2f}"
    J = f.jacobian(5000.0, 5000.0)
    assert np.allclose(J @ J.T, np.eye(2) * np.linalg.det(J), atol=1e-9)  # a rotation and a scale
    assert 1.0 < np.degrees(np.arctan2(-J[1, 0], J[0, 0])) < 2.0  # the UTM grid's convergence here


def test_the_place_along_a_path_never_jumps_to_its_other_branch():
    """A path out and back 10 m beside itself: fixes along the way out, 3 m
    off it, stay on the way out (the place abreast, 3 m off) until the turn."""
    out = np.column_stack([np.linspace(0, 200, 21), np.zeros(21), np.linspace(10, 30, 21)])
    back = np.column_stack([np.linspace(200, 0, 21), np.full(21, 10.0), np.full(21, 30.0)])
    a = AlongPath(np.vstack([out, [[210.0, 5.0, 30.0]], back]))
    for x in np.arange(5.0, 185.0, 5.0):  # a fix every 2 s at 2.5 m/s
        a.update([x, 7.0, 0.0])  # nearer the way back (3 m) than the way out (7 m)
        assert a.along_m == pytest.approx(x) and a.offset_m == pytest.approx(7.0)
    assert a.at(a.along_m)[2] == pytest.approx(10.0 + 180.0 / 10.0)  # the planned depth there
    a.update([100.0, 12.0, 0.0])  # beside the way back, but far beyond reach along the path: no jump
    assert a.along_m == pytest.approx(180.0)
    a.update([150.0, 1.0, 0.0])  # and never back along the way out
    assert a.along_m == pytest.approx(180.0)


def test_replan_roles_and_the_helms_counts_in_a_log(tmp_path):
    """Each path hand-over gets the decision it carried from the record (by
    its mission time); the log counts what the bridge posted and the helm applied."""
    from mission.moos.alog import read_alog
    from mission.moos.bridge import replan_roles
    from mission.moos.helm_log import log_counts

    record = {"legs": [
        {"plan": 0, "plans": [{"t_s": 0.0, "kept_new": True}, {"t_s": 300.0, "kept_new": False}]},
        {"plan": 1, "plans": [{"t_s": 410.0, "kept_new": True}, {"t_s": 600.0, "kept_new": True}]},
        {"plan": 1, "abort": True, "plans": [{"t_s": 700.0, "kept_new": True}]}]}
    hs = [Handover(1, "path", 0.0, 1.0, 2, "points=a"), Handover(2, "hold", 200.0, 201.0, 1, "station_pt=1,2"),
          Handover(3, "path", 410.0, 440.0, 3, "points=b"), Handover(4, "path", 600.0, 630.0, 3, "points=c"),
          Handover(5, "path", 700.0, 720.0, 1, "points=d")]
    roles = replan_roles(record, hs)
    assert roles == {1: "leg", 3: "route", 4: "path", 5: "home"}
    log = tmp_path / "x.alog"
    log.write_text("%% LOGSTART 100.0\n"
                   "1.0 SYNCHRON_PATH_UPDATES synchron_bridge points=a\n"
                   "1.5 IVPHELM_UPDATE_RESULT pHelmIvP bhv=synchron_path,var=SYNCHRON_PATH_UPDATES,time=1,"
                   "result=success,val=points=a\n"
                   "440.0 SYNCHRON_PATH_UPDATES synchron_bridge points=b\n"
                   "440.5 IVPHELM_UPDATE_RESULT pHelmIvP bhv=synchron_path,var=SYNCHRON_PATH_UPDATES,time=440,"
                   "result=success,val=points=b\n"
                   "630.0 SYNCHRON_PATH_UPDATES synchron_bridge points=c\n"
                   "630.5 IVPHELM_UPDATE_RESULT pHelmIvP bhv=synchron_path,var=SYNCHRON_PATH_UPDATES,time=630,"
                   "result=param_error,val=points=c\n"
                   "720.0 SYNCHRON_PATH_UPDATES someone_else points=d\n")
    c = log_counts(read_alog(log), hs, roles)
    assert (c["paths_posted"], c["paths_acknowledged"]) == (3, 2)
    assert (c["route_posted"], c["route_taken"], c["path_posted"], c["path_taken"]) == (1, 1, 1, 0)
    assert (c["leg_taken"], c["home_posted"]) == (1, 0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_no_moosdb_at_the_address_is_bad_input(tmp_path, capsys):
    code = main(["moos", str(DATA / "bridge.toml"), "--attach", "--port", str(_free_port()), "--out", str(tmp_path / "o")])
    assert code == 2 and "cannot reach a MOOSDB" in _one_line_error(capsys)


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_bad_input_is_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    """No binaries, a port in use, an unusable --out: exit 2, one line naming what to change."""
    scen = str(DATA / "bridge.toml")
    monkeypatch.setenv("SYNCHRON_MOOS_BIN", str(tmp_path))
    assert main(["moos", scen, "--out", str(tmp_path / "o")]) == 2
    line = _one_line_error(capsys)
    assert "SYNCHRON_MOOS_BIN=" in line and "build-moos-ivp.sh" in line, line
    monkeypatch.delenv("SYNCHRON_MOOS_BIN")
    monkeypatch.setenv("SYNCHRON_MOOS_CACHE", str(tmp_path / "no-cache"))
    monkeypatch.setattr("mission.moos.binaries.shutil.which", lambda _: None)  # no MOOS-IvP on the PATH either
    assert main(["moos", scen, "--out", str(tmp_path / "o")]) == 2
    line = _one_line_error(capsys)
    assert "SYNCHRON_MOOS_BIN" in line and "build-moos-ivp.sh" in line, line
    monkeypatch.undo()
    (tmp_path / "file").write_text("x")
    assert main(["moos", scen, "--attach", "--out", str(tmp_path / "file" / "o")]) == 2
    assert _one_line_error(capsys).startswith("synchron: error: --out:")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        monkeypatch.setattr("mission.moos.command._binaries", lambda: tmp_path)  # whatever the machine has
        assert main(["moos", scen, "--port", str(port), "--out", str(tmp_path / "o")]) == 2
        assert f"--port: port {port} is in use" in _one_line_error(capsys)
    assert not (tmp_path / "o" / "record.json").exists()


def test_write_config_writes_the_bridges_mission(tmp_path):
    """The files a community of one's own runs: the helm's three behaviours,
    each driven through its updates variable; the simulator at the start waypoint."""
    assert main(["moos", str(DATA / "bridge.toml"), "--write-config", str(tmp_path), "--port", "9123"]) == 0
    bhv = (tmp_path / "bridge.bhv").read_text()
    for line in ("updates        = SYNCHRON_PATH_UPDATES", "endflag        = SYNCHRON_MODE = hold",
                 "condition      = SYNCHRON_MODE = path", "updates       = SYNCHRON_HOLD_UPDATES",
                 "updates   = SYNCHRON_DEPTH_UPDATES", "duration  = no-time-limit"):
        assert line in bhv
    moos = (tmp_path / "bridge.moos").read_text()
    assert "ServerPort   = 9123" in moos and "behaviors = bridge.bhv" in moos and "uTimerScript" not in moos
    assert "Log = SYNCHRON_PATH_UPDATES @ 0 NOSYNC" in moos and "Log = IVPHELM_UPDATE_RESULT @ 0 NOSYNC" in moos


# --------------------------------------------------------------------------- the closed loop
@pytest.mark.moos
def test_the_closed_loop_reaches_the_destination_along_replanned_paths(tmp_path, moos_bin):
    from mission.exporters.moos_frame import MoosLocal
    from mission.moos.alog import read_alog
    from mission.world import World
    from models.scenario import load_scenario

    out = tmp_path / "out"
    code = main(["moos", str(DATA / "bridge.toml"), "--warp", "20", "--out", str(out), "--quiet",
                 "--no-plots"])
    rec = json.loads((out / "record.json").read_text())
    mo = rec["moos"]
    helm = mo["helm"]
    assert code == 0 and rec["arrived"] and rec["collisions"] == 0, (rec.get("failure"), helm)
    assert mo["launched"] and mo["time_warp"] == 20.0
    assert mo["iter_gap"]["PHELMIVP_ITER_GAP"]["median"] > 0  # the helm reported how it kept up (measured, not bounded)
    alog_path = out / "moos" / "LOG_SYNCHRON" / "LOG_SYNCHRON.alog"
    assert helm["counted_in"] == str(alog_path)
    assert helm["route_taken"] >= 1 and helm["path_taken"] >= 1, helm  # acknowledged by the helm, in the log
    assert helm["paths_acknowledged"] == helm["paths_posted"] == sum(h["kind"] == "path" for h in mo["handovers"])
    nav = mo["nav"]
    end = np.asarray(rec["network"]["waypoints"][rec["flown_sequence"][-1] - 1], float)
    last = [h for h in mo["handovers"] if h["kind"] == "path"][-1]
    assert rec["flown_sequence"][-1] == 7 and last["completed_s"] is not None  # the helm reached the last path's end
    gap = np.hypot(np.asarray(nav["x"]) - end[0], np.asarray(nav["y"]) - end[1])
    assert gap.min() < 10.0  # it came to the destination (the capture radius: 5 m, passing abeam counts)
    # the drift: posted about every simulated second, taken by uSimMarineV22, the truth's current where the vehicle was
    alog = read_alog(alog_path)
    tx, dx = alog.series("DRIFT_X")
    _, dy = alog.series("DRIFT_Y")
    # every post logged, but for one in flight when the community shuts down (seen once in a fresh-clone CI run)
    assert mo["drift"]["logged"] == len(dx) > 0 and mo["drift"]["posts"] - 1 <= len(dx) <= mo["drift"]["posts"]
    # refreshed all along the mission, about every simulated second (a busy machine may hold the bridge's thread
    # back for a fraction of a wall-clock second: several simulated seconds at warp 20)
    assert np.median(np.diff(tx)) < 2.0 and np.diff(tx).max() < 60.0 and tx[-1] - tx[0] > 0.95 * nav["t_s"][-1]
    assert any("mag=0," not in v for _, v in alog.strings("USM_DRIFT_SUMMARY"))
    scen = load_scenario(DATA / "bridge.toml")
    truth = World(scen, scen.seed)
    t = np.asarray(nav["t_s"], float)
    P = np.column_stack([nav["x"], nav["y"], nav["depth"]])
    k = np.linspace(1, len(t) - 1, 40).astype(int)
    expected = np.array([truth.truth_current.velocity(P[i][None], t[i])[0, :2] for i in k])
    J = MoosLocal(scen.frame()).jacobian(*P[0, :2])  # MOOS's frame is turned by the UTM grid's convergence
    at = t[k] + mo["mission_start_moos_s"] - alog.start  # the fixes' times in the log
    after = np.searchsorted(tx, at - 1e-6)  # the post right after each fix
    has_post = after < len(dx)  # the last fix's post may be the one in flight at the shutdown (as above)
    assert has_post[:-1].all()
    posted = np.column_stack([dx, dy])[after[has_post]]
    assert np.abs(posted - (expected @ J.T)[has_post]).max() < 0.005


@pytest.mark.moos
def test_the_helm_flies_the_speed_each_path_is_handed_with(tmp_path, moos_bin):
    """On a battery with the speed a decision (tests/data/moos/bridge_energy.toml: [2.0, 2.5] m/s, LOP-P
    minimising energy) every path goes to the helm with its speed; the real helm and simulator fly it,
    not the behaviour's cruise speed (2.5 m/s), and the leg's energy is counted at the speeds flown."""
    from models.scenario import load_scenario

    out = tmp_path / "out"
    code = main(["moos", str(DATA / "bridge_energy.toml"), "--warp", "20", "--out", str(out), "--quiet",
                 "--no-plots"])
    rec = json.loads((out / "record.json").read_text())
    assert code == 0 and rec["arrived"] and rec["collisions"] == 0, rec.get("failure")
    paths = [h for h in rec["moos"]["handovers"] if h["kind"] == "path"]
    assert paths and all(2.0 - 1e-9 <= h["speed_m_s"] <= 2.2 for h in paths), paths  # slower than cruise: energy
    nav = rec["moos"]["nav"]
    t, v = np.asarray(nav["t_s"]), np.asarray(nav["speed_mps"])
    ends = [h["posted_s"] for h in paths[1:]] + [t[-1]]
    flown = 0
    for h, end in zip(paths, ends):
        end = min(end, h["completed_s"] if h["completed_s"] is not None else end)  # then it keeps station
        on = (t > h["posted_s"] + 20.0) & (t < end)  # after the simulator's acceleration (0.5 m/s^2)
        if on.sum() >= 10:
            flown += 1
            assert np.median(v[on]) == pytest.approx(h["speed_m_s"], abs=0.05), (h, np.median(v[on]))
    assert flown >= 1
    energy = load_scenario(DATA / "bridge_energy.toml").vehicle().energy
    leg = rec["legs"][0]
    at_cruise_wh = energy.power_w(2.5) * leg["t_path_s"] / 3600.0
    assert 0.4 * at_cruise_wh < leg["e_path_wh"] < 0.8 * at_cruise_wh  # counted at ~2.0 m/s (0.59), not at 2.5


def test_speeds_beyond_the_moos_vehicles_thrust_map_are_bad_input(tmp_path, capsys):
    """The MOOS vehicle cruises at 50 % thrust, so it flies at most 2 x vehicle.speed: a speed range
    beyond it is refused with one line naming it, before any file is written."""
    scen = tmp_path / "fast.toml"
    scen.write_text((DATA / "bridge_energy.toml").read_text().replace("speed_range = [2.0, 2.5]",
                                                                      "speed_range = [2.0, 5.5]"))
    assert main(["moos", str(scen), "--write-config", str(tmp_path / "cfg")]) == 2
    line = _one_line_error(capsys)
    assert "at most 2 x vehicle.speed = 5 m/s" in line and "5.5 m/s" in line, line
    assert not (tmp_path / "cfg" / "bridge.moos").exists()
