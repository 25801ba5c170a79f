"""Vehicle-ready exports of a mission record, one module per format behind one interface.

An exporter is registered by name with its file extension, a one-line
summary and ``write(mission, route, out_path, options) -> [paths written]``
(:class:`Exporter`, :func:`register`); the built-in ones are

- ``moos`` (:mod:`mission.exporters.moos`): MOOS-IvP ``.bhv`` + ``.moos_origin``;
- ``moos-mission`` (:mod:`mission.exporters.moos_mission`): a complete
  simulated MOOS-IvP mission, ``.moos`` (no nsplug) + ``.bhv``;
- ``qgc`` (:mod:`mission.exporters.qgc`): QGroundControl ``.plan`` for ArduSub;
- ``geojson`` (:mod:`mission.exporters.geojson`): RFC 7946 ``.geojson``;
- ``kml`` (:mod:`mission.exporters.kml`): OGC KML 2.2 ``.kml``.

What every format carries (:func:`mission.exporters.route.build_route`): by
default the path LOP-P planned and the vehicle flew, leg by leg, thinned to
the fewest points within ``tolerance_m`` (default 2 m: flown by the MOOS-IvP
helm, the median distance to the plan stays below 1 m) of it, no two closer
than ``min_spacing_m`` (default: the MOOS capture radius, 5 m) and still
passing the path verdict (:mod:`mission.exporters.thinning`); with
``waypoints_only`` the visited
waypoints alone (straight lines between them, the old behaviour). GeoJSON and
KML also carry every waypoint with its tasks.

:func:`export_record` is the library entry point,
:func:`mission.export_command.export_command` is ``synchron export``; both name files the same way: ``mission<extension>`` (and
``mission.moos_origin``) in the record's folder, as ``synchron run --export``
writes them. Every file is written atomically (:mod:`mission.io`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from mission.exporters import geojson, kml, moos, moos_mission, qgc
from mission.exporters.common import (
    ExportError,
    ExportOptions,
    Mission,
    Route,
    mission_from_record,
)
from mission.exporters.route import build_route
from mission.exporters.thinning import scenario_problems, simplify

__all__ = ["Exporter", "register", "exporter", "FORMATS", "EXTENSIONS", "export_record", "export_files",
           "default_path", "output_paths", "record_scenario", "ExportError", "ExportOptions", "Mission",
           "Route", "mission_from_record", "build_route", "simplify", "FROM_RECORD"]


@dataclass(frozen=True)
class Exporter:
    """A format: ``write(mission, route, out_path, options)`` writes the file(s)
    and returns their paths (the main file first); ``extra_suffixes``: the
    suffixes of the files it writes beside the main one (``out_path`` with that
    suffix), so that they are checked before any work."""

    name: str
    extension: str
    summary: str
    write: Callable
    extra_suffixes: tuple = ()


_REGISTRY: dict[str, Exporter] = {}


def register(e: Exporter) -> Exporter:
    _REGISTRY[e.name] = e
    return e


for _m in (moos, moos_mission, qgc, geojson, kml):
    register(Exporter(_m.NAME, _m.EXTENSION, _m.SUMMARY, _m.write, tuple(getattr(_m, "EXTRA_SUFFIXES", ()))))

FORMATS = tuple(_REGISTRY)
EXTENSIONS = {k: e.extension for k, e in _REGISTRY.items()}

#: ``scenario=FROM_RECORD``: rebuild the mission's world from the record's scenario and seed
FROM_RECORD = "from-record"


def exporter(name: str) -> Exporter:
    """The exporter of ``name``; ValueError naming the known ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown export format '{name}'; known: {', '.join(_REGISTRY)}") from None


def default_path(record_path, fmt: str) -> Path:
    """Where ``synchron export`` writes by default: ``mission<extension>`` next
    to the record, the name ``synchron run --export`` uses."""
    return Path(record_path).parent / f"mission{exporter(fmt).extension}"


def _main_path(e: Exporter, out_path) -> Path:
    """Where format ``e`` writes its main file for ``out_path``: an ``out_path``
    whose suffix is the format's name (``mission.moos``) gets the format's extension."""
    out = Path(out_path)
    if out.suffix.lower() == f".{e.name}" and e.extension != out.suffix.lower():
        out = out.with_suffix(e.extension)
    return out


def output_paths(fmt: str, out_path) -> list[Path]:
    """Every file :func:`export_files` writes for ``fmt`` at ``out_path``, the main one first."""
    e = exporter(fmt)
    out = _main_path(e, out_path)
    return [out] + [out.with_suffix(s) for s in e.extra_suffixes]


def record_scenario(m: Mission):
    """The scenario a record was run with (its ``scenario`` source and
    ``seed``), or ExportError when it cannot be found."""
    from models.scenario import load_scenario

    src = m.scenario
    if src == "<default>":
        scen = load_scenario()
    elif src and src != "<text>" and Path(src).is_file():
        scen = load_scenario(src)
    else:
        raise ExportError(f"the path verdict needs the mission's scenario, and the record's scenario "
                          f"'{src or '(none)'}' is not a file here: pass --scenario FILE (or --waypoints-only)")
    return scen.with_seed(m.seed) if m.seed is not None else scen


def _check_matches(m: Mission, scenario) -> None:
    import numpy as np

    P = scenario.network().positions  # the record's waypoints: these, then the survey patterns' ends
    own = m.waypoints[:len(m.waypoints) - m.survey_nodes]
    if P.shape != own.shape or not np.allclose(P, own, atol=0.01):
        raise ExportError(f"scenario {scenario.source} (seed {scenario.seed}) does not match the record: "
                          "its waypoints differ")


def export_files(record: dict, fmt: str, out_path, *, scenario=FROM_RECORD,
                 options: ExportOptions | None = None) -> tuple[list[Path], Route]:
    """Write ``record`` in format ``fmt`` to ``out_path``; returns (the paths
    written, the route they carry).

    ``scenario``: the world the path verdict judges the thinned path in — a
    :class:`models.scenario.Scenario`, :data:`FROM_RECORD` (default: the
    record's own scenario and seed) or None (thin to the tolerance without the
    verdict). ``options``: :class:`ExportOptions`. An ``out_path`` whose
    suffix is the format's name (``mission.moos``, ``mission.qgc``) gets the
    format's extension. Raises :class:`ExportError` for a record that lacks what
    the format needs, ``ValueError`` for an unknown format.
    """
    e = exporter(fmt)
    options = options or ExportOptions()
    out = _main_path(e, out_path)
    m = mission_from_record(record)
    problems = None
    if not options.waypoints_only and m.has_paths and scenario is not None:
        scen = record_scenario(m) if isinstance(scenario, str) and scenario == FROM_RECORD else scenario
        _check_matches(m, scen)
        problems = scenario_problems(scen)
    route = build_route(m, waypoints_only=options.waypoints_only, tolerance_m=options.tolerance_m,
                        problems=problems, min_spacing_m=options.spacing_m)
    return e.write(m, route, out, options), route


def export_record(record: dict, fmt: str, out_path, *, scenario=FROM_RECORD,
                  options: ExportOptions | None = None, **option_values) -> Path:
    """:func:`export_files`, returning the main file's path; ``option_values``
    are :class:`ExportOptions` fields (``waypoints_only=True``, ``tolerance_m=2``...)."""
    if option_values:
        options = ExportOptions(**{**(options.__dict__ if options else {}), **option_values})
    return export_files(record, fmt, out_path, scenario=scenario, options=options)[0][0]
