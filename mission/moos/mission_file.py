"""A complete MOOS-IvP mission file (``.moos``) that flies an export in simulation.

Plain MOOS syntax (no nsplug): the global section (``ServerHost``,
``ServerPort``, ``Community``, ``MOOSTimeWarp``, ``LatOrigin``,
``LongOrigin``) and one ``ProcessConfig`` per application: ``ANTLER``
launching MOOSDB, pLogger, uSimMarineV22, pMarinePIDV22, pHelmIvP (with the
``.bhv``), pNodeReporter and uTimerScript (which posts
``MOOS_MANUAL_OVERRIDE = false`` and then ``DEPLOY = true``, a few simulated
seconds after start). ``pAntler mission.moos`` in the file's folder flies it;
pLogger writes ``LOG_SYNCHRON/LOG_SYNCHRON.alog`` there.

The simulated vehicle and its controllers come from the record's vehicle:

- uSimMarineV22 starts at the route's first point, at its depth, heading along
  the first leg; its thrust map gives the cruise speed at 50 % thrust, where
  its turn model (``turn_rate`` x rudder % x speed / 5 m/s x thrust / 50 %,
  deg/s) reaches the vehicle's ``max_yaw_rate_deg_s`` at full rudder, without
  losing speed in a turn (``turn_spd_loss`` 0: synchron's vehicle keeps its
  speed through the water);
  ``buoyancy_rate`` 0 (neutral), no drift.
- pMarinePIDV22: open-loop thrust (``speed_factor``), heading loop that
  saturates the rudder beyond :data:`YAW_KP_SATURATION_DEG` of heading error,
  depth loop ``maxpitch`` = the vehicle's ``max_pitch_deg`` less
  :data:`PITCH_MARGIN_DEG` (the pitch loop's overshoot), tuned so that the
  depth follows the bands of :mod:`mission.exporters.moos_legs` with the lag
  their ``depth_lead_m`` assumes (``z_to_pitch_pid_kp`` = 1 / lead rad per m:
  on a constant slope the depth then lags by exactly the lead), and the pitch
  loop (:data:`PITCH_KP`, :data:`PITCH_KD`, :data:`MAX_ELEVATOR`) stable with
  the simulator's coarse steps.
- pHelmIvP's decision domain spans the speed and the depth range at 0.25 m.
"""
from __future__ import annotations

import math

import numpy as np

from mission.exporters.common import ExportError, ExportOptions, Mission, Route, lon180

__all__ = ["mission_text", "start_pose", "sim_block", "pid_block", "helm_block", "logger_block", "global_lines",
           "antler_block", "LOG_NAME", "LOGGED", "YAW_KP_SATURATION_DEG", "PITCH_MARGIN_DEG", "PITCH_KP",
           "PITCH_KD", "MAX_ELEVATOR"]

#: pLogger's file stem: the log is ``LOG_NAME/LOG_NAME.alog`` beside the mission file
LOG_NAME = "LOG_SYNCHRON"
#: the variables pLogger records (what :mod:`mission.moos.check` reads)
LOGGED = ("NAV_X", "NAV_Y", "NAV_DEPTH", "NAV_HEADING", "NAV_SPEED", "NAV_PITCH", "DESIRED_HEADING",
          "DESIRED_SPEED", "DESIRED_DEPTH", "DESIRED_ELEVATOR", "DESIRED_RUDDER", "DEPLOY", "MOOS_MANUAL_OVERRIDE", "SYNCHRON_LEG", "SYNCHRON_DONE",
          "IVPHELM_ALLSTOP", "IVPHELM_STATE", "BHV_ERROR", "BHV_WARNING")
#: heading error (deg) at which the rudder saturates
YAW_KP_SATURATION_DEG = 10.0
#: maxpitch is the vehicle's limit less this (deg): the pitch loop's overshoot when the simulator's steps are
#: coarse (a busy machine at MOOSTimeWarp 20 gives uSimMarineV22 3-4 steps per simulated second)
PITCH_MARGIN_DEG = 1.5
#: the pitch loop (rad of pitch error -> rad of elevator; uSimMarineV22 adds elevator % x max_depth_rate to the
#: depth rate on every step, so the loop's gain per step is fixed and its delay is 2-4 steps): gains and
#: elevator limit chosen to stay stable from 2 to 10 steps per second with 1-4 steps of delay; no derivative
#: term: two PID iterations a millisecond apart (a starved process catching up) make ScalarPID's derivative
#: huge, and its 10-sample average holds the elevator saturated the wrong way for a second and more
PITCH_KP = 0.3
PITCH_KD = 0.0
MAX_ELEVATOR = 25.0
#: MOOS clients delay their writes by ``moos_tw_delay_factor`` x MOOSTimeWarp ms (0.4 by default: 8 ms at
#: warp 20, 0.16 s simulated per hop, a loop delay the depth and heading loops cannot take); pAntler gives every
#: application this command-line option (pHelmIvP refuses unknown configuration parameters)
_NO_WARP_DELAY = "--moos_tw_delay_factor=0"
#: pMarinePIDV22 stops the vehicle when the helm's or the simulator's last word is older than this (simulated s;
#: its default of 2 s stops it whenever a busy machine starves the helm for 0.1 s of wall clock at warp 20)
TARDY_S = 10.0
#: simulated seconds after start at which uTimerScript deploys
DEPLOY_AFTER_S = 10.0


def start_pose(m: Mission, route: Route, options: ExportOptions | None = None) -> tuple[float, float, float, float]:
    """(x, y) MOOS local m, depth m and compass heading (deg, 0 = north,
    clockwise) of the route's start, heading along its first piece."""
    from mission.exporters.moos_legs import moos_legs

    legs = moos_legs(m, route, options or ExportOptions())
    first = route.legs[0].profile if route.legs[0].profile is not None else route.legs[0].points
    start_xy = legs[0].points[0]
    path = np.vstack([start_xy[None]] + [leg.points for leg in legs[1:]])
    d = np.diff(path, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    ok = np.flatnonzero(n > 1e-6)
    heading = math.degrees(math.atan2(d[ok[0], 0], d[ok[0], 1])) % 360.0 if len(ok) else 0.0
    return float(start_xy[0]), float(start_xy[1]), float(first[0][2]), heading


def _vehicle(m: Mission) -> tuple[float, float, float, tuple[float, float]]:
    v = m.vehicle
    speed = m.speed
    if speed is None or not speed > 0:
        raise ExportError("the MOOS mission needs the vehicle's speed (vehicle.speed in the record)")
    yaw = float(v.get("max_yaw_rate_deg_s", 10.0))
    pitch = float(v.get("max_pitch_deg", 20.0))
    if not (yaw > 0 and 0 < pitch < 90):
        raise ExportError(f"the MOOS mission needs a positive yaw-rate limit and a pitch limit in (0, 90) deg, got "
                          f"vehicle.max_yaw_rate_deg_s={yaw:g}, vehicle.max_pitch_deg={pitch:g}")
    depth = v.get("depth_range", (0.0, 100.0))
    top = max([float(speed)] + [float(x) for x in v.get("speed_range", ())] + [s for s in m.leg_speeds if s is not None])
    if top > 2.0 * speed * (1 + 1e-9):
        raise ExportError(f"the MOOS vehicle flies at most 2 x vehicle.speed = {2.0 * speed:g} m/s (its thrust map "
                          f"cruises at 50 %), but the speeds to fly reach {top:g} m/s (vehicle.speed_range or a leg's)")
    return float(speed), yaw, pitch, (float(depth[0]), float(depth[1]))


def sim_block(m: Mission, pose) -> list[str]:
    """uSimMarineV22's block: the vehicle of ``m`` starting at ``pose`` = (x,
    y MOOS local m, depth m, compass heading deg), at rest, without drift."""
    speed, yaw, pitch, _ = _vehicle(m)
    x, y, depth, heading = pose
    thrust_factor = 50.0 / speed  # thrust % per m/s: cruise at 50 %
    turn_rate = min(yaw / min(speed / 5.0, 1.0), 100.0)
    return ["ProcessConfig = uSimMarineV22", "{", "  AppTick   = 10", "  CommsTick = 10", "",
            f"  start_pos            = x={x:.2f}, y={y:.2f}, heading={heading:.1f}, speed=0, depth={depth:.2f}",
            "  prefix               = NAV",
            f"  thrust_factor        = {thrust_factor:.4f}",
            f"  max_speed            = {2.0 * speed:.3f}",
            f"  turn_rate            = {turn_rate:.3f}",
            "  turn_spd_loss        = 0",
            "  buoyancy_rate        = 0",
            f"  max_depth_rate       = {speed * math.sin(math.radians(pitch)):.4f}",
            f"  max_depth_rate_speed = {speed:.3f}",
            "  max_acceleration     = 0.5",
            "  max_deceleration     = 0.5",
            "}"]


def pid_block(m: Mission, options: ExportOptions) -> list[str]:
    """pMarinePIDV22's block for the vehicle of ``m`` (see the module docstring)."""
    speed, _, pitch, _ = _vehicle(m)
    return ["ProcessConfig = pMarinePIDV22", "{", "  AppTick   = 10", "  CommsTick = 10", "",
            "  depth_control = true", "  active_start  = true",
            f"  tardy_helm_threshold = {TARDY_S:g}", f"  tardy_nav_threshold  = {TARDY_S:g}", "",
            f"  speed_factor = {50.0 / speed:.4f}", "  speed_pid_kp = 0.5", "  speed_pid_kd = 0",
            "  speed_pid_ki = 0", "  speed_pid_integral_limit = 0", "  maxthrust = 100", "",
            f"  yaw_pid_kp = {100.0 / YAW_KP_SATURATION_DEG:.3f}", "  yaw_pid_kd = 0", "  yaw_pid_ki = 0",
            "  yaw_pid_integral_limit = 0", "  maxrudder = 100", "",
            f"  z_to_pitch_pid_kp = {1.0 / options.depth_lead_m:.4f}", "  z_to_pitch_pid_kd = 0",
            "  z_to_pitch_pid_ki = 0", "  z_to_pitch_pid_integral_limit = 0",
            f"  maxpitch = {pitch - PITCH_MARGIN_DEG:g}", "",
            f"  pitch_pid_kp = {PITCH_KP:g}", f"  pitch_pid_kd = {PITCH_KD:g}", "  pitch_pid_ki = 0",
            "  pitch_pid_integral_limit = 0", f"  maxelevator = {MAX_ELEVATOR:g}", "}"]


def helm_block(m: Mission, bhv_name: str) -> list[str]:
    """pHelmIvP's block: behaviour file ``bhv_name``, decision domain from the vehicle of ``m``."""
    speed, _, _, (z0, z1) = _vehicle(m)
    vmax = 2.0 * speed
    zmax = max(z1, 1.0)
    return ["ProcessConfig = pHelmIvP", "{", "  AppTick   = 4", "  CommsTick = 4", "",
            f"  behaviors = {bhv_name}", "  verbose   = quiet", "  ok_skew   = any",
            "  domain    = course:0:359:360",
            f"  domain    = speed:0:{vmax:.3f}:{int(round(vmax / 0.05)) + 1}",
            f"  domain    = depth:0:{zmax:g}:{int(round(zmax / 0.25)) + 1}", "}"]


def logger_block(logged=LOGGED) -> list[str]:
    """pLogger's block: the variables ``logged`` into ``LOG_NAME/LOG_NAME.alog``."""
    return (["ProcessConfig = pLogger", "{", "  AppTick   = 10", "  CommsTick = 10", "",
             "  File          = " + LOG_NAME, "  PATH          = ./", "  FileTimeStamp = false",
             "  AsyncLog      = true", "  WildCardLogging = false", ""]
            + [f"  Log = {v} @ 0 NOSYNC" for v in logged] + ["}"])


def global_lines(m: Mission, options: ExportOptions) -> list[str]:
    """The global section: server, community, ``MOOSTimeWarp`` and the origin
    (``options.moos_time_warp`` in (0, 400], ``options.moos_port``)."""
    warp = float(options.moos_time_warp)
    port = int(options.moos_port)
    if not 0 < warp <= 400 or not 1 <= port <= 65535:
        raise ExportError(f"MOOSTimeWarp must be in (0, 400] and the port in 1..65535, got {warp:g}, {port}")
    return ["ServerHost   = localhost", f"ServerPort   = {port}", "Community    = synchron",
            f"MOOSTimeWarp = {warp:g}", f"LatOrigin    = {m.frame.origin_lat!r}",
            f"LongOrigin   = {lon180(m.frame.origin_lon)!r}", ""]


def antler_block(apps) -> list[str]:
    """pAntler's block launching MOOSDB and ``apps`` (each without the warp's write delay)."""
    return ["ProcessConfig = ANTLER", "{", "  MSBetweenLaunches = 100", f"  NoWarpDelay = {_NO_WARP_DELAY}", ""] + [
        f"  Run = {app:<14} @ NewConsole = false" + ("" if app == "MOOSDB" else ", ExtraProcessParams = NoWarpDelay")
        for app in ("MOOSDB",) + tuple(apps)] + ["}"]


def mission_text(m: Mission, route: Route, options: ExportOptions, bhv_name: str = "mission.bhv") -> str:
    """The ``.moos`` file (see the module docstring); ``bhv_name``: the
    behaviour file, relative to the mission file's folder."""
    from mission.exporters.moos_frame import utm_zone

    speed, yaw, pitch, depth = _vehicle(m)
    glob = global_lines(m, options)
    zone = utm_zone(m.frame.origin_lat, m.frame.origin_lon)
    head = ["//--------------------------------------------------------------------",
            "// synchron mission export: a simulated MOOS-IvP mission (no nsplug needed)",
            f"//   vehicle: {speed:g} m/s, yaw rate <= {yaw:g} deg/s, pitch <= {pitch:g} deg,"
            f" depth {depth[0]:g}..{depth[1]:g} m",
            f"//   behaviours: {bhv_name}; log: {LOG_NAME}/{LOG_NAME}.alog",
            "//   fly it: pAntler <this file>   (uTimerScript deploys after"
            f" {DEPLOY_AFTER_S:g} s; MOOSTimeWarp below)",
            f"//   local frame: UTM zone {zone} offsets from the origin (MOOS-IvP's USE_UTM geodesy)",
            "//--------------------------------------------------------------------"] + glob
    antler = antler_block(("pLogger", "uSimMarineV22", "pMarinePIDV22", "pHelmIvP", "pNodeReporter", "uTimerScript"))
    timer = ["ProcessConfig = uTimerScript", "{", "  AppTick   = 4", "  CommsTick = 4", "",
             f"  event = var=MOOS_MANUAL_OVERRIDE, val=false, time={DEPLOY_AFTER_S - 1.0:g}",
             f"  event = var=DEPLOY, val=true, time={DEPLOY_AFTER_S:g}", "}"]
    reporter = ["ProcessConfig = pNodeReporter", "{", "  AppTick   = 2", "  CommsTick = 2", "",
                "  platform_type   = UUV", "  platform_length = 4", "}"]
    blocks = [antler, logger_block(), sim_block(m, start_pose(m, route, options)), pid_block(m, options),
              helm_block(m, bhv_name), reporter, timer]
    lines = head
    for b in blocks:
        lines += b + [""]
    return "\n".join(lines)
