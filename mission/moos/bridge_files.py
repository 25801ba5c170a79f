"""The MOOS side of the live bridge: its variables, the helm's behaviour file and a mission file to launch.

The bridge (:mod:`mission.moos.bridge`) drives pHelmIvP through three
behaviours of one small behaviour file (:func:`bhv_text`), each re-configured
on-line through its ``updates`` variable:

- ``synchron_path`` (``BHV_Waypoint``, ``updates = SYNCHRON_PATH_UPDATES``):
  the path to fly, handed over as ``points=x1,y1:x2,y2:...`` (MOOS local
  metres); it runs while ``SYNCHRON_MODE = path``; on reaching its last point
  it posts ``SYNCHRON_MODE = hold`` (its ``endflag``);
- ``synchron_hold`` (``BHV_StationKeep``, ``updates = SYNCHRON_HOLD_UPDATES``,
  always running at a priority weight of :data:`HOLD_PWT` against the path's
  100): keeps station at ``station_pt=x,y``, the end of the path being flown
  (handed with it) or where the mission holds station as its safe fallback.
  Alone once the path behaviour stops (its last point reached, or
  ``SYNCHRON_MODE = hold``), it decides on the very tick the path ends; while
  the path runs, its weight leaves the path behaviour's decision as it is;
- ``synchron_depth`` (``BHV_ConstantDepth``, ``updates =
  SYNCHRON_DEPTH_UPDATES``): the planned depth, ``depth=z``, posted as the
  vehicle goes along the path.

Every behaviour waits for ``DEPLOY = true``, which the bridge posts (with
``MOOS_MANUAL_OVERRIDE = false``) once it has the vehicle's navigation. The
helm reports every update it applies in ``IVPHELM_UPDATE_RESULT``
(``bhv=...,var=...,time=...,result=success,val=<the update>``): that is the
bridge's acknowledgement of a hand-over.

:func:`mission_text` is the complete ``.moos`` file ``synchron moos``
launches: MOOSDB, pLogger, uSimMarineV22 (at the mission's start waypoint,
at rest, heading towards the destination), pMarinePIDV22 and pHelmIvP
configured from the scenario's vehicle as in the ``moos-mission`` export
(:mod:`mission.moos.mission_file`); no uTimerScript (the bridge deploys).
"""
from __future__ import annotations

import math

import numpy as np

from mission.exporters.common import ExportOptions, Mission
from mission.moos.mission_file import (
    LOG_NAME,
    LOGGED,
    antler_block,
    global_lines,
    helm_block,
    logger_block,
    pid_block,
    sim_block,
)

__all__ = ["CLIENT_NAME", "MODE", "PATH_UPDATES", "HOLD_UPDATES", "DEPTH_UPDATES", "UPDATE_RESULT", "DONE",
           "NAV_VARS", "SUBSCRIBED", "BRIDGE_LOGGED", "ITER_GAPS", "bhv_text", "mission_text", "bridge_mission", "LOG_NAME"]

#: the bridge's name in the MOOS community
CLIENT_NAME = "synchron_bridge"
MODE = "SYNCHRON_MODE"
PATH_UPDATES = "SYNCHRON_PATH_UPDATES"
HOLD_UPDATES = "SYNCHRON_HOLD_UPDATES"
DEPTH_UPDATES = "SYNCHRON_DEPTH_UPDATES"
UPDATE_RESULT = "IVPHELM_UPDATE_RESULT"
DONE = "SYNCHRON_DONE"
#: the station-keeping behaviour's priority weight (the path behaviour's is 100)
HOLD_PWT = 1.0
#: what the bridge reads of the vehicle (uSimMarineV22 or a real vehicle's navigation)
NAV_VARS = ("NAV_X", "NAV_Y", "NAV_DEPTH", "NAV_HEADING", "NAV_SPEED")
#: everything the bridge subscribes to
SUBSCRIBED = NAV_VARS + (UPDATE_RESULT, MODE)
#: the helm's and the simulator's iteration gaps (1 = on time; above: the machine cannot keep up with MOOSTimeWarp)
ITER_GAPS = ("PHELMIVP_ITER_GAP", "USIMMARINEV22_ITER_GAP")
#: what pLogger records in a launched community (the export's variables and the bridge's)
BRIDGE_LOGGED = tuple(dict.fromkeys(LOGGED + (MODE, PATH_UPDATES, HOLD_UPDATES, DEPTH_UPDATES, UPDATE_RESULT, DONE,
                                              "DRIFT_X", "DRIFT_Y", "USM_DRIFT_SUMMARY") + ITER_GAPS))


def _xy(p) -> str:
    return f"{float(p[0]):.2f},{float(p[1]):.2f}"


def bhv_text(speed: float, start_xy, start_depth: float, options: ExportOptions) -> str:
    """The helm's behaviour file (see the module docstring): cruise ``speed``
    (m/s), station kept at ``start_xy`` (MOOS local m) at ``start_depth`` (m)
    until the first path comes; capture and slip radii and the track
    line's lead from ``options``."""
    return "\n".join([
        "// synchron live bridge: the helm's behaviours, driven on-line by synchron moos",
        f"//   {PATH_UPDATES}: points=...   {HOLD_UPDATES}: station_pt=x,y   {DEPTH_UPDATES}: depth=z",
        f"//   {MODE} = path | hold (the path behaviour's endflag holds station at its end)",
        "initialize DEPLOY = false", f"initialize {MODE} = hold", "",
        "Behavior = BHV_Waypoint", "{", "  name           = synchron_path", "  pwt            = 100",
        "  condition      = DEPLOY = true", f"  condition      = {MODE} = path", f"  updates        = {PATH_UPDATES}",
        f"  endflag        = {MODE} = hold", "  perpetual      = true", f"  speed          = {speed:.3f}",
        f"  capture_radius = {options.capture_radius_m:g}", f"  slip_radius    = {options.slip_radius_m:g}",
        "  capture_line   = true", f"  lead           = {options.lead_m:g}", "  lead_to_start  = true",
        "  points         = empty", "}", "",
        "Behavior = BHV_StationKeep", "{", "  name          = synchron_hold", f"  pwt           = {HOLD_PWT:g}",
        "  condition     = DEPLOY = true", f"  updates       = {HOLD_UPDATES}",
        "  perpetual     = true", f"  station_pt    = {_xy(start_xy)}",
        f"  inner_radius  = {options.capture_radius_m:g}", f"  outer_radius  = {options.slip_radius_m:g}",
        f"  outer_speed   = {0.5 * speed:.3f}", f"  transit_speed = {speed:.3f}", "}", "",
        "Behavior = BHV_ConstantDepth", "{", "  name      = synchron_depth", "  pwt       = 100",
        "  condition = DEPLOY = true", f"  updates   = {DEPTH_UPDATES}", "  perpetual = true",
        f"  depth     = {float(start_depth):.2f}", "  duration  = no-time-limit", "}", ""])


def mission_text(m: Mission, pose, options: ExportOptions, bhv_name: str = "bridge.bhv") -> str:
    """The ``.moos`` file ``synchron moos`` runs under pAntler (see
    the module docstring): the vehicle of ``m`` starting at ``pose`` = (x, y
    MOOS local m, depth m, compass heading deg), ``options.moos_time_warp``
    and ``options.moos_port``."""
    head = ["// synchron live bridge: MOOSDB, pLogger, uSimMarineV22, pMarinePIDV22 and pHelmIvP for synchron moos",
            f"//   behaviours: {bhv_name}; log: {LOG_NAME}/{LOG_NAME}.alog; the bridge posts DEPLOY and the drift"]
    blocks = [antler_block(("pLogger", "uSimMarineV22", "pMarinePIDV22", "pHelmIvP")), logger_block(BRIDGE_LOGGED),
              sim_block(m, pose), pid_block(m, options), helm_block(m, bhv_name)]
    lines = head + global_lines(m, options)
    for b in blocks:
        lines += b + [""]
    return "\n".join(lines)


def bridge_mission(scenario) -> Mission:
    """What the mission file needs of a scenario (its frame, vehicle and waypoints) as an export's :class:`Mission`."""
    from models.geo import LocalFrame

    a = scenario.config["area"]
    net = scenario.network()
    v = scenario.vehicle().describe()
    vehicle = {k: tuple(float(x) for x in val) if isinstance(val, (list, tuple)) else float(val)
               for k, val in v.items() if not isinstance(val, dict)}  # the numbers (not the energy model's table)
    return Mission(LocalFrame(a["origin_lat"], a["origin_lon"]), float(v["speed"]), np.asarray(net.positions, float),
                   [str(k + 1) for k in range(net.n)], [int(net.start)], [], [], scenario=scenario.source,
                   seed=scenario.seed, vehicle=vehicle)


def start_heading_deg(start, end) -> float:
    """Compass heading (deg, 0 = north, clockwise) from ``start`` towards ``end`` (local m; 0 when they coincide)."""
    d = np.asarray(end, float)[:2] - np.asarray(start, float)[:2]
    return 0.0 if np.hypot(*d) < 1e-6 else math.degrees(math.atan2(d[0], d[1])) % 360.0
