"""MOOS-IvP in the loop: the export flown by the real helm and simulator, and the MOOS client.

The tests marked ``moos`` run the real MOOS-IvP binaries (MOOSDB, pAntler,
pLogger, pHelmIvP, pMarinePIDV22, uSimMarineV22, uTimerScript), built once
per machine by the shared script (``../shared/tools/build-moos-ivp.sh``, or
the folder ``$SYNCHRON_MOOS_BIN``); they are skipped only where cmake, g++ or
make are missing to build them. Every MOOS process runs in a process group of
its own on a free port of a fixed list and is ended when its test ends.

The flight: the small mission of ``tests/data/moos`` (7 legs, 3.8 km, dives
to 99 m, corners of 119 and 130 degrees) exported as ``moos-mission`` and
flown headless at MOOSTimeWarp 20 (about 80 s); its pLogger log must show
every leg begun and SYNCHRON_DONE, no all-stop after deploy, cross-track to
the planned path at most 10 m (median 1 m), depth within 2 m of the planned
profile (median; 95th percentile 5 m) and pitch within the vehicle's limit.
"""
from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from mission.moos.alog import read_alog
from mission.moos.client import (
    Message,
    MoosClient,
    MoosError,
    pack_message,
    pack_packet,
    unpack_message,
    unpack_packet,
)

DATA = Path(__file__).parent / "data" / "moos"


def small_record() -> dict:
    return json.loads((DATA / "small_record.json").read_text())


# --------------------------------------------------------------------------- the wire format (no MOOS needed)
def test_messages_are_laid_out_as_cmoosmsg_serialises_them():
    m = Message("N", "NAV_X", 12.5, 1000.25, "uSimMarineV22", "aux", "synchron", ident=7)
    b = pack_message(m)
    assert struct.unpack_from("<i", b, 0)[0] == len(b)             # byte count, itself included
    assert struct.unpack_from("<i", b, 4)[0] == 7 and b[8:10] == b"ND"
    at = 10
    for s in (b"uSimMarineV22", b"aux", b"synchron", b"NAV_X"):   # source, aux, community, key
        assert struct.unpack_from("<i", b, at)[0] == len(s) and b[at + 4:at + 4 + len(s)] == s
        at += 4 + len(s)
    assert struct.unpack_from("<ddd", b, at) == (1000.25, 12.5, 0.0) and b[at + 24:] == b"\0\0\0\0"
    for value in (12.5, "DEPLOY=true, x=3", b"\x00\x01bin"):
        back, end = unpack_message(pack_message(Message("N", "V", value, 5.0, "me")))
        assert back.value == value and type(back.value) is type(value) and end > 0
    pkt = pack_packet([m, Message("R", "NAV_Y", 0.0, 1.0, "me")])
    total, count, compressed = struct.unpack_from("<iiB", pkt, 0)
    assert (total, count, compressed) == (len(pkt), 2, 0)
    assert [x.name for x in unpack_packet(pkt)] == ["NAV_X", "NAV_Y"]
    with pytest.raises(MoosError):
        unpack_packet(pkt[:-3])  # a truncated message


# --------------------------------------------------------------------------- the log reader and the check
def _alog(tmp_path, lines) -> Path:
    p = tmp_path / "x.alog"
    p.write_text("%%%%%%%%\n%% LOGSTART           35962519983.11792\n%%%%%%%%\n" + "\n".join(lines) + "\n12.0  NAV")
    return p


def test_alog_reader_reads_numbers_and_strings(tmp_path):
    a = read_alog(_alog(tmp_path, ["1.5   NAV_X   uSimMarineV22   10.25", "0.5   NAV_X   uSimMarineV22   10.0",
                                   "2.0   BHV_ERROR   pHelmIvP:12:wpt   MissingDecVars:speed,course",
                                   "2.5   NAV_X   x   not-a-number", "3.0   EMPTY   x"]))
    assert a.start == pytest.approx(35962519983.11792)
    t, v = a.series("NAV_X")
    assert t.tolist() == [0.5, 1.5] and v.tolist() == [10.0, 10.25]  # sorted, text left out
    assert a.strings("BHV_ERROR") == [(2.0, "MissingDecVars:speed,course")]
    assert a.first_time("EMPTY") == 3.0 and a.first_time("NAV_X", "nothing") is None
    assert "NAV" not in a.names()  # the truncated last line


def test_check_measures_a_flight_against_the_plan(tmp_path):
    """A made-up flight along the plan, 0.5 m to the side, 1.5 m deeper,
    pitching 5 deg, with one all-stop after deploy: the check measures just that."""
    from mission.moos.check import check_flight, planned_legs

    rec = small_record()
    plan = planned_legs(rec)
    lines = ["0.0   DEPLOY   uTimerScript   true", "0.5   IVPHELM_ALLSTOP   pHelmIvP   clear"]
    t = 1.0
    for k, p in enumerate(plan, start=1):
        lines.append(f"{t:.3f}   SYNCHRON_LEG   pHelmIvP   {k}")
        d = np.diff(p[:, :2], axis=0)
        n = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.hypot(*d.T), 1e-9)[:, None]
        for q, nn in zip(p[1:], n):
            t += 1.0
            x, y = q[:2] + 0.5 * nn
            lines += [f"{t:.3f}   NAV_X   sim   {x}", f"{t:.3f}   NAV_Y   sim   {y}",
                      f"{t:.3f}   NAV_DEPTH   sim   {q[2] + 1.5}", f"{t:.3f}   NAV_PITCH   sim   {np.radians(5)}"]
    lines += [f"{t / 2:.3f}   IVPHELM_ALLSTOP   pHelmIvP   MissingDecVars:depth", f"{t:.3f}   SYNCHRON_DONE   pHelmIvP   true"]
    chk = check_flight(rec, read_alog(_alog(tmp_path, lines)))
    assert chk.legs == chk.legs_begun == len(rec["legs"]) + 1 and chk.done
    assert chk.cross_track_median_m == pytest.approx(0.5, abs=0.01) and chk.cross_track_max_m < 0.6
    assert chk.depth_median_m == pytest.approx(1.5, abs=0.01)
    assert chk.pitch_max_deg == pytest.approx(5.0) and chk.pitch_limit_deg == 20.0
    assert [m for _, m in chk.allstops] == ["MissingDecVars:depth"]
    assert chk.failures() == [f"1 all-stops after deploy, first {chk.allstops[0]}"]


# --------------------------------------------------------------------------- the real MOOS-IvP
def _db_file(folder: Path, port: int, apps: str = "") -> Path:
    p = folder / "test.moos"
    p.write_text(f"ServerHost = localhost\nServerPort = {port}\nCommunity = synchron_test\nMOOSTimeWarp = 20\n"
                 f"LatOrigin = -35.15\nLongOrigin = 137.7\n{apps}")
    return p


@pytest.mark.moos
def test_client_round_trip_through_moosdb(tmp_path, moos_bin):
    """Two clients of ours through the real MOOSDB: doubles and strings with
    their source, the current value on registration, MOOS time at the DB's
    warp, and the DB's refusal of a second client of the same name."""
    from mission.moos.flight import free_port, running

    port = free_port()
    db = _db_file(tmp_path, port)
    with running(["MOOSDB", db.name], tmp_path, moos_bin, tmp_path / "db.log"):
        with MoosClient("synchron_a", port=port, timeout_s=20) as a, MoosClient("synchron_b", port=port) as b:
            assert a.time_warp == 20.0 and a.community == "synchron_test"  # read off the welcome
            b.post("SYNCHRON_X", 1.5)
            b.post("SYNCHRON_NOTE", "leg 3 of 7, x=1")
            b.sleep(20.0)  # 1 s of wall clock
            a.register("SYNCHRON_X")  # registered after the posts: the DB sends the current value
            a.register("SYNCHRON_NOTE")
            a.register("DB_TIME")
            assert a.wait_for("SYNCHRON_NOTE", timeout_s=200.0).value == "leg 3 of 7, x=1"
            m = a.wait_for("SYNCHRON_X", timeout_s=200.0)
            assert m.value == 1.5 and m.source == "synchron_b" and m.is_double
            b.post("SYNCHRON_X", -2.25)
            assert a.wait_for("SYNCHRON_X", lambda v: v == -2.25, timeout_s=200.0) is not None
            mail = [x for x in a.fetch() if x.name == "SYNCHRON_X"]
            assert [x.value for x in mail] == [1.5, -2.25]
            t = a.wait_for("DB_TIME", timeout_s=200.0)
            assert abs(t.value - a.moos_time()) < 20.0 * 2  # the DB's clock, at its warp (2 s of wall clock)
            with pytest.raises(MoosError, match="already exists"):
                MoosClient("synchron_a", port=port).connect()


@pytest.mark.moos
def test_client_reads_nav_from_usimmarine_and_drives_it(tmp_path, moos_bin):
    """uSimMarineV22 under pAntler: our client reads its NAV_* (the start
    pose), posts thrust and rudder, and sees the vehicle speed up eastwards."""
    from mission.moos.flight import free_port, running

    port = free_port()
    apps = ("ProcessConfig = ANTLER\n{\n  MSBetweenLaunches = 100\n  Run = MOOSDB @ NewConsole = false\n"
            "  Run = uSimMarineV22 @ NewConsole = false\n}\n"
            "ProcessConfig = uSimMarineV22\n{\n  AppTick = 10\n  CommsTick = 10\n"
            "  start_pos = x=100, y=200, heading=90, speed=0, depth=7\n  prefix = NAV\n  thrust_factor = 20\n"
            "  buoyancy_rate = 0\n  max_acceleration = 0.5\n}\n")
    mission = _db_file(tmp_path, port, apps)
    with running(["pAntler", mission.name], tmp_path, moos_bin, tmp_path / "antler.log"):
        with MoosClient("synchron_bridge_test", port=port, time_warp=20.0, timeout_s=20) as c:
            nav = ("NAV_X", "NAV_Y", "NAV_DEPTH", "NAV_HEADING", "NAV_SPEED")
            for v in nav:
                c.register(v)
            for v in nav:
                assert c.wait_for(v, timeout_s=400.0) is not None, f"no {v} from uSimMarineV22"
            assert [c.value(v) for v in nav] == pytest.approx([100.0, 200.0, 7.0, 90.0, 0.0], abs=1e-6)
            x0 = c.value("NAV_X")
            c.post("DESIRED_RUDDER", 0.0)
            c.post("DESIRED_ELEVATOR", 0.0)
            c.post("DESIRED_THRUST", 50.0)  # 50 % / thrust_factor 20: 2.5 m/s
            m = c.wait_for("NAV_SPEED", lambda v: v > 2.45, timeout_s=200.0)
            assert m is not None and c.value("NAV_SPEED") == pytest.approx(2.5, abs=0.05)
            c.sleep(20.0)
            assert c.value("NAV_X") - x0 > 30.0 and abs(c.value("NAV_Y") - 200.0) < 0.5
            assert c.value("NAV_HEADING") == pytest.approx(90.0, abs=0.5)


@pytest.mark.moos
def test_exported_mission_flies_in_moos_ivp(tmp_path, moos_bin):
    """The small mission's moos-mission export flown at MOOSTimeWarp 20 by the
    real pHelmIvP and uSimMarineV22 keeps issue 29's goals."""
    from mission.exporters import ExportOptions, export_files
    from mission.moos.check import check_flight
    from mission.moos.flight import fly, free_port
    from models.scenario import load_scenario

    rec = small_record()
    scen = load_scenario(DATA / "small.toml").with_seed(rec["seed"])
    options = ExportOptions(moos_time_warp=20.0, moos_port=free_port())
    paths, route = export_files(rec, "moos-mission", tmp_path / "mission.moos", scenario=scen, options=options)
    assert route.verdict == ["valid"] * len(rec["legs"])
    flight = fly(paths[0], moos_bin, cap_s=600.0)
    chk = check_flight(rec, read_alog(flight.alog))
    assert flight.reached, chk.summary()
    assert chk.failures() == [], chk.summary()
    assert chk.flown_length_m < 1.05 * chk.planned_length_m  # no loops around points
