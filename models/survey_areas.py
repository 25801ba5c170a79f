"""Survey areas: polygons from GIS files, projected into the local frame.

A survey area is a polygon to be covered by a lawnmower pattern
(:mod:`models.lawnmower`). Its polygons come from any vector file GDAL reads
(GeoJSON, an ESRI shapefile with its ``.prj``, GeoPackage, KML ...), read with
pyogrio; each Polygon or MultiPolygon feature (holes allowed) is one area,
reprojected from the file's coordinate reference system (pyproj) into the
scenario's local frame (:class:`models.geo.LocalFrame`: transverse Mercator
centred on the origin, x east and y north in metres). A GeoJSON file without
a ``crs`` member is WGS84 longitude/latitude (RFC 7946); a file without any
CRS (a shapefile whose ``.prj`` is missing) needs one given (``crs``, e.g.
``"EPSG:32754"``).

What to survey, per area (:class:`SurveyArea`):

``weight``
    what surveying the whole area is worth to the route (like a task weight);
``spacing_m``
    the distance between neighbouring survey lines, m (e.g. the sonar's
    swath): every surveyed point lies within half of it of a line;
``depth_m`` or ``altitude_m``
    the depth of the lines (m, positive down), or their height above the sea
    floor (m, where a bathymetry is given);
``orientation_deg``
    the lines' direction, compass degrees (0 = north, 90 = east; a line has
    no sense, so 10 and 190 are the same), or ``"auto"``: along the polygon's
    longest axis (the long side of its minimum rotated rectangle).

These come from the scenario's table for the file (``defaults``) and may be
overridden per feature by the feature's properties of the same names
(``name`` names the area). Bad input raises
:class:`models.errors.ScenarioError` naming the key (and the feature).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyproj
import shapely

from models.errors import ScenarioError, shown
from models.scenario.schema import SURVEY_AREA_VALUES

__all__ = ["SurveyArea", "read_survey_areas", "survey_area", "area_values", "compass_to_math", "AREA_KEYS",
           "MAX_FILE_BYTES", "MAX_FEATURES"]

#: a survey-area file larger than this is refused (a coastline-detailed polygon is a few MB)
MAX_FILE_BYTES = 50_000_000
#: at most this many areas in one file
MAX_FEATURES = 200
#: the keys an area takes (scenario table or feature property), with their defaults (the scenario schema's)
AREA_KEYS = {k: spec.default for k, spec in SURVEY_AREA_VALUES.items()}
_LIMITS = {k: (SURVEY_AREA_VALUES[k].lo, SURVEY_AREA_VALUES[k].hi) for k in ("weight", "spacing_m", "depth_m",
                                                                            "altitude_m")}


def compass_to_math(deg: float) -> float:
    """A line's compass direction (degrees, 0 = north, clockwise) as the math
    angle of the line inside (radians from +x, counter-clockwise) in [0, pi)."""
    return math.radians(90.0 - float(deg)) % math.pi


@dataclass(frozen=True)
class SurveyArea:
    """One area to survey, in the local frame.

    name : what records call it.
    geometry : a shapely Polygon or MultiPolygon, local metres (holes allowed).
    weight : what surveying all of it is worth (>= 0).
    spacing_m : distance between neighbouring lines, m.
    depth_m : depth of the lines, m (positive down), or None with ``altitude_m``.
    altitude_m : height of the lines above the sea floor, m, or None.
    line_angle : direction of the lines, radians from +x (counter-clockwise)
        in [0, pi); None: along the longest axis (automatic).
    key : the scenario key that error messages about this area name.
    """

    name: str
    geometry: object
    weight: float
    spacing_m: float
    depth_m: float | None = None
    altitude_m: float | None = None
    line_angle: float | None = None
    key: str = "survey_areas"

    @property
    def follows_floor(self) -> bool:
        return self.altitude_m is not None


# --------------------------------------------------------------------------- values


def _number(value, name: str, key: str):
    lo, hi = _LIMITS[name]
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        try:
            value = float(str(value).strip())
        except ValueError:
            raise ScenarioError(key, f"{name} must be a number, got {shown(repr(value))}") from None
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ScenarioError(key, f"{name} must be in [{lo:g}, {hi:g}], got {value!r}")
    return v


def _orientation(value, key: str) -> float | None:
    if value is None or (isinstance(value, str) and value.strip().lower() in ("auto", "")):
        return None
    if isinstance(value, bool):
        raise ScenarioError(key, f"orientation_deg must be 'auto' or compass degrees, got {value!r}")
    try:
        deg = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(key, f"orientation_deg must be 'auto' or compass degrees, got "
                                 f"{shown(repr(value))}") from None
    lo, hi = SURVEY_AREA_VALUES["orientation_deg"].lo, SURVEY_AREA_VALUES["orientation_deg"].hi
    if not (math.isfinite(deg) and lo <= deg <= hi):
        raise ScenarioError(key, f"orientation_deg must be in [{lo:g}, {hi:g}] degrees or 'auto', got {value!r}")
    return compass_to_math(deg)


def area_values(values: dict, key: str, *, complete: bool = True) -> dict:
    """The area keys of ``values`` (see :data:`AREA_KEYS`) checked and
    converted: numbers in range, ``orientation_deg`` as ``line_angle``
    (radians, see :func:`compass_to_math`; None: auto). With ``complete``
    the missing keys take their defaults, ``spacing_m`` is required and
    exactly one of ``depth_m`` and ``altitude_m``. Errors name ``key.<name>``."""
    unknown = sorted(set(values) - set(AREA_KEYS))
    if unknown:
        raise ScenarioError(f"{key}.{unknown[0]}", f"unknown key (known: {', '.join(AREA_KEYS)})")
    given = {k: x for k, x in values.items() if x is not None}
    out = {}
    for name in ("weight", "spacing_m", "depth_m", "altitude_m"):
        if name in given:
            out[name] = _number(given[name], name, f"{key}.{name}")
    if "orientation_deg" in given:
        out["line_angle"] = _orientation(given["orientation_deg"], f"{key}.orientation_deg")
    if "name" in given:
        out["name"] = shown(str(given["name"]), 60)
    if not complete:
        return out
    if "spacing_m" not in out:
        raise ScenarioError(f"{key}.spacing_m", "required: the distance between survey lines, m (e.g. the swath)")
    if ("depth_m" in out) == ("altitude_m" in out):
        raise ScenarioError(f"{key}.depth_m", "give exactly one of depth_m (m, positive down) and altitude_m "
                                              "(m above the sea floor)")
    return {"weight": AREA_KEYS["weight"], "depth_m": None, "altitude_m": None, "line_angle": None, **out}


def survey_area(name: str, geometry, values: dict, key: str) -> SurveyArea:
    """A validated :class:`SurveyArea` of ``geometry`` (local metres) from
    ``values`` (the keys of :data:`AREA_KEYS`, see :func:`area_values`);
    ``key`` prefixes every message."""
    v = area_values(values, key)
    return SurveyArea(name=v.pop("name", "") or name, geometry=_checked_geometry(geometry, key), key=key, **v)


def _checked_geometry(geometry, key: str):
    g = shapely.force_2d(geometry)
    if g is None or g.is_empty:
        raise ScenarioError(key, "the polygon is empty")
    if g.geom_type not in ("Polygon", "MultiPolygon"):
        raise ScenarioError(key, f"a survey area must be a Polygon or MultiPolygon, got a {g.geom_type}")
    if not np.isfinite(shapely.get_coordinates(g)).all():
        raise ScenarioError(key, "the polygon has coordinates that do not project into the local frame")
    if not g.is_valid:
        raise ScenarioError(key, f"the polygon is not valid ({shapely.is_valid_reason(g)}); fix it in a GIS "
                                 "(e.g. QGIS: Fix geometries)")
    if not g.area > 0:
        raise ScenarioError(key, "the polygon has no area")
    return g


# --------------------------------------------------------------------------- files


def _crs(meta_crs, crs, key: str, name: str) -> pyproj.CRS:
    text = crs or meta_crs
    if not text:
        raise ScenarioError(f"{key}", f"{name} has no coordinate reference system (a shapefile without its "
                                      ".prj?): give it with the area's crs key, e.g. crs = \"EPSG:32754\"")
    try:
        return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        where = f"{key.rsplit('.', 1)[0]}.crs" if crs else key
        raise ScenarioError(where, f"unknown coordinate reference system {shown(repr(text))}: {exc}") from None


def _read(p: Path, key: str, layer):
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError

    try:
        return pyogrio.raw.read(p, layer=layer, encoding=None)
    except (DataSourceError, DataLayerError) as exc:
        raise ScenarioError(key, f"cannot read {p.name} as a GIS vector file: {shown(str(exc), 160)}") from None
    except (ValueError, OSError) as exc:  # e.g. a layer that is not there
        raise ScenarioError(key, f"cannot read {p.name}: {shown(str(exc), 160)}") from None


def read_survey_areas(path, frame, *, key: str = "survey_areas", defaults: dict | None = None, crs: str | None = None,
                      layer=None) -> list[SurveyArea]:
    """The survey areas of a GIS vector file, in ``frame`` (a
    :class:`models.geo.LocalFrame`).

    Every Polygon/MultiPolygon feature is an area (other geometry types are
    refused); its properties named as in :data:`AREA_KEYS` override
    ``defaults``; others are ignored. ``crs`` overrides (or supplies) the
    file's coordinate reference system; ``layer`` picks a layer (name or
    0-based index) of a multi-layer file. A ``name`` in ``defaults`` names
    the areas (``name``, or ``name-k`` for the k-th of several; default: the
    file's stem and the feature's number); a feature's ``name`` property
    overrides it. Errors name ``key + '.path'`` (the
    file), ``key + '.<name>'`` (a default) or the feature and its property.
    """
    file_key = f"{key}.path"
    table = {k: v for k, v in (defaults or {}).items() if v is not None}
    area_values(table, key, complete=False)  # a bad table value names the table's key, before any reading
    base = str(table.pop("name", "") or "")
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(file_key, f"file not found: {p}")
    if p.stat().st_size > MAX_FILE_BYTES:
        raise ScenarioError(file_key, f"{p.name} is larger than {MAX_FILE_BYTES // 1_000_000} MB")
    meta, _, wkb, field_data = _read(p, file_key, layer)
    file_crs = _crs(meta.get("crs"), crs, file_key, p.name)
    if not len(wkb):
        raise ScenarioError(file_key, f"{p.name} has no features")
    if len(wkb) > MAX_FEATURES:
        raise ScenarioError(file_key, f"{p.name} has {len(wkb)} features; at most {MAX_FEATURES} areas are allowed")
    to_local = pyproj.Transformer.from_crs(file_crs, frame.proj_string, always_xy=True)
    names = [str(f).lower() for f in meta["fields"]]
    areas = []
    for i, blob in enumerate(wkb):
        props = {n: _plain(col[i]) for n, col in zip(names, field_data)}
        label = f"feature {i + 1}" + (f" {shown(str(props['name']), 40)!r}" if props.get("name") else "")
        fkey = f"{file_key} ({label})"
        try:
            geom = shapely.from_wkb(blob) if blob is not None else None
        except shapely.errors.GEOSException as exc:
            raise ScenarioError(fkey, f"unreadable geometry: {exc}") from None
        if geom is None or geom.is_empty:
            raise ScenarioError(fkey, "has no geometry")
        local = shapely.transform(shapely.force_2d(geom), lambda c: np.column_stack(to_local.transform(c[:, 0],
                                                                                                       c[:, 1])))
        values = {**table, **{k: v for k, v in props.items() if k in AREA_KEYS and v is not None}}
        default = (base if len(wkb) == 1 else f"{base}-{i + 1}") if base else f"{p.stem}-{i + 1}"
        areas.append(survey_area(default, local, values, fkey))
    return areas


def _plain(v):
    """A property value as a plain Python value (None for missing / NaN)."""
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    return v
