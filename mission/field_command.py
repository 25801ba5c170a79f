"""``synchron field SCENARIO --at X,Y,Z[,T] [--lat LAT --lon LON] [--json]``.

What the scenario's world is at one point, as the planners see it: the
current they believe (the ``[forecast]`` if there is one, else the truth; the
truth is shown beside it), whether the point is water, and the sea floor's
depth there. The first thing to check when a real ocean-model file looks
wrong (a direction, a unit, a mask).

``--at X,Y,Z[,T]``: x east and y north of the origin (m), depth (m, positive
down) and time (s since the mission start; default 0). With ``--lat`` and
``--lon`` (degrees) the point is geographic and ``--at`` gives only ``Z[,T]``
(default 0, 0). Velocities are printed east, north and vertical (positive
down, the frame's z) in m/s. For a current read from files, the lines under
it say what was read and how (files, grid file, variables and their
rotation, coordinates that had to be replaced, levels, times and the mission's
time 0, the regridding and how well it keeps the file's values, ensemble
members): the field's ``reading``, also in the JSON. Bad input raises
:class:`models.scenario.ScenarioError` naming the option (the CLI's exit 2).
"""
from __future__ import annotations

import json
import math

__all__ = ["add_arguments", "field_command", "point_report"]


def add_arguments(parser) -> None:
    """The ``field`` subcommand's arguments (and its handler)."""
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--at", metavar="X,Y,Z[,T]",
                        help="the point: x, y (m, local frame), depth z (m, positive down) and time t (s since the "
                             "mission start, default 0); with --lat/--lon only Z[,T]")
    parser.add_argument("--lat", type=float, help="latitude of the point, degrees north (with --lon)")
    parser.add_argument("--lon", type=float, help="longitude of the point, degrees east (with --lat)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=field_command)


def field_command(args) -> int:
    """Run ``synchron field``; returns the exit code (0)."""
    from models.errors import shown_number
    from models.limits import MemoryLimitError
    from models.scenario import load_scenario

    scen = load_scenario(args.scenario)
    x, y, z, t = _point(args, scen.frame())
    scen.current(), scen.forecast(), scen.terrain(), scen.bathymetry()  # the world first: its errors are its keys'
    try:
        report = point_report(scen, x, y, z, t)
    except MemoryLimitError as exc:  # an evolving field asked too far in time: the option set the time
        raise _bad(f"--at: at t = {shown_number(t)} s, {exc.detail}") from None
    print(json.dumps(report, indent=2) if args.json else _text(report))
    return 0


def _bad(message: str):
    """An input error naming the option (the CLI's exit 2)."""
    from models.errors import ScenarioError

    option, _, detail = message.partition(": ")
    return ScenarioError(option, detail) if detail else ScenarioError("", message)


def _numbers(text, name, counts):
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise _bad(f"{name}: expected {' or '.join(str(c) for c in counts)} comma-separated numbers, "
                   f"got '{text}'") from None
    if len(values) not in counts:
        raise _bad(f"{name}: expected {' or '.join(str(c) for c in counts)} comma-separated numbers, got '{text}'")
    if not all(math.isfinite(v) for v in values):
        raise _bad(f"{name}: every number must be finite, got '{text}'")
    return values


def _point(args, frame):
    """(x, y, z, t) of the command line's point (m, m, m, s)."""
    from models.errors import shown_number
    from models.scenario.schema import SCHEMA

    geographic = args.lat is not None or args.lon is not None
    if geographic:
        if args.lat is None or args.lon is None:
            raise _bad("--lat and --lon go together")
        if not (math.isfinite(args.lat) and -90.0 < args.lat < 90.0):
            raise _bad(f"--lat: must be a latitude in (-90, 90) degrees, got {args.lat!r}")
        if not math.isfinite(args.lon):
            raise _bad(f"--lon: must be a finite longitude in degrees, got {args.lon!r}")
        rest = _numbers(args.at, "--at", (1, 2)) if args.at else [0.0]
        x, y = frame.to_local(args.lat, args.lon)
        z, t = rest[0], (rest[1] if len(rest) > 1 else 0.0)
    else:
        if not args.at:
            raise _bad("--at X,Y,Z[,T] (or --lat and --lon) is required")
        v = _numbers(args.at, "--at", (3, 4))
        x, y, z, t = v[0], v[1], v[2], (v[3] if len(v) > 3 else 0.0)
    if z < 0:
        raise _bad(f"--at: the depth must be >= 0 m (positive down), got {shown_number(z)}")
    t_max = SCHEMA["leg"]["start_time"].hi
    if not 0.0 <= t <= t_max:
        raise _bad(f"--at: the time must be in [0, {shown_number(t_max)}] s since the mission start (the range of "
                   f"leg.start_time), got {shown_number(t)}")
    return float(x), float(y), float(z), float(t)


def _velocity(field, x, y, z, t) -> dict:
    import numpy as np

    c = field.velocity(np.array([[x, y, z]]), t)[0]
    known = bool(np.all(np.isfinite(c)))
    value = (lambda v: float(v) if np.isfinite(v) else None)  # noqa: E731
    about = field.describe()
    return {"east_m_s": value(c[0]), "north_m_s": value(c[1]), "down_m_s": value(c[2]),
            "speed_m_s": value(math.hypot(c[0], c[1])) if known else None, "known": known,
            "field": about.get("source") or about.get("kind"), "reading": list(about.get("reading", []))}


def point_report(scen, x, y, z, t) -> dict:
    import numpy as np

    """The world at one point (m, m, m depth, s) of scenario ``scen``."""
    lat, lon = scen.frame().to_geo(x, y)
    (x0, x1), (y0, y1) = scen.x_range, scen.y_range
    forecast = scen.forecast()
    believed = _velocity(forecast or scen.current(), x, y, z, t)
    believed["which"] = "forecast" if forecast is not None else "current"
    truth = _velocity(scen.current(), x, y, z, t) if forecast is not None else None
    terrain = scen.terrain()
    on_land = bool(terrain.has_land and terrain.is_land(np.array([[x, y]]))[0])
    bathy = scen.bathymetry()
    floor = None
    if bathy is not None:
        d = float(bathy.seafloor_depth([x, y]))
        floor = d if math.isfinite(d) else None
    reasons = []
    if on_land:
        reasons.append(f"on land in the coast map (coast.source = {scen.config['coast']['source']})")
    if floor is not None and z > floor:
        reasons.append(f"below the sea floor ({floor:.2f} m)")
    if not believed["known"]:
        reasons.append(f"no current value in the {believed['which']} (land or unknown in its file)")
    return {
        "x_m": x, "y_m": y, "depth_m": z, "t_s": t, "lat": float(lat), "lon": float(lon),
        "inside_area": bool(x0 <= x <= x1 and y0 <= y <= y1),
        "current": believed, "truth": truth,
        "water": not reasons, "not_water_because": reasons,
        "on_land": on_land,
        "seafloor_depth_m": floor,
        "bathymetry": None if bathy is None else bathy.source,
    }


def _fmt_velocity(c) -> str:
    if not c["known"]:
        return "unknown (NaN: land or no data)"
    return (f"east {c['east_m_s']:+.4f}  north {c['north_m_s']:+.4f}  vertical {c['down_m_s']:+.4f} (down +) m/s;"
            f"  speed {c['speed_m_s']:.4f} m/s")


def _text(r) -> str:
    lines = [f"point      x {r['x_m']:.1f} m, y {r['y_m']:.1f} m, depth {r['depth_m']:g} m, t {r['t_s']:g} s "
             f"(lat {r['lat']:.6f}, lon {r['lon']:.6f})" + ("" if r["inside_area"] else "  [outside the area: the edge values hold]")]
    c = r["current"]
    lines.append(f"{c['which']:<10} {_fmt_velocity(c)}  [{c['field']}]")
    lines += [f"{'':<10} {line}" for line in c["reading"]]
    t = r["truth"]
    if t is not None:
        lines.append(f"{'truth':<10} {_fmt_velocity(t)}  [{t['field']}]")
        if t["reading"] != c["reading"]:
            lines += [f"{'':<10} {line}" for line in t["reading"]]
    lines.append("water      " + ("yes" if r["water"] else "no: " + "; ".join(r["not_water_because"])))
    if r["seafloor_depth_m"] is not None:
        lines.append(f"sea floor  {r['seafloor_depth_m']:.2f} m  [{r['bathymetry']}]")
    elif r["bathymetry"] is not None:
        lines.append(f"sea floor  unknown here  [{r['bathymetry']}]")
    else:
        lines.append("sea floor  unknown (the scenario has no [bathymetry])")
    return "\n".join(lines)
