"""Gridded ocean data from NetCDF (through xarray) onto the local metric grid.

:func:`load_current` reads a current forecast or reanalysis (CF standard
names, Copernicus Marine ``uo``/``vo``, HYCOM ``water_u``/``water_v``, plain or
ROMS-like ``u``/``v``) and returns a :class:`models.ocean.GriddedCurrent` on a
regular (time, depth, y, x) grid in the scenario's local frame:

- velocities in m/s (u east, v north, w *down*: CF's upward velocity is
  negated); packing (``scale_factor``/``add_offset``), ``_FillValue``,
  ``missing_value`` and ``valid_min``/``valid_max``/``valid_range`` are
  honoured, and a masked value becomes NaN (land or unknown), never zero;
- time in seconds since ``t0`` (default: the file's first time); no time axis
  gives a steady field;
- depth in metres, positive down (``positive = "up"`` axes and negative
  heights are flipped);
- longitudes in any convention (-180..180, HYCOM's 0..360, across the seam).

The file is cut to the operating box (the projected area plus ``margin_m``)
once, and then each horizontal layer is re-gridded from longitude/latitude
onto a regular local grid (the transverse Mercator grid is not aligned with
lon/lat): bilinear in lon/lat for rectilinear files, linear on a Delaunay
triangulation of the nodes for curvilinear (2-D lat/lon) files.

The helpers :func:`local_grid`, :func:`regrid_regular`, :func:`box_perimeter`
and :func:`load_field_2d` are shared with :mod:`models.bathymetry`.

Bad input raises :class:`models.scenario.ScenarioError` naming the scenario
key given as ``key``.
"""
from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from models.ocean import GriddedCurrent
from models.scenario import ScenarioError

__all__ = [
    "load_current",
    "load_field_2d",
    "local_grid",
    "regrid_regular",
    "box_perimeter",
    "STANDARD_NAMES",
    "ALIASES",
]

#: CF standard names per component, in order of preference.
STANDARD_NAMES = {
    "u": ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity",
          "eastward_sea_water_velocity_assuming_no_tide", "baroclinic_eastward_sea_water_velocity"),
    "v": ("northward_sea_water_velocity", "surface_northward_sea_water_velocity",
          "northward_sea_water_velocity_assuming_no_tide", "baroclinic_northward_sea_water_velocity"),
    "w": ("upward_sea_water_velocity",),
}

#: Fallback variable names (u, v, w) of common products, tried in order
#: (case-insensitive): Copernicus Marine, HYCOM, IMOS/AODN, ROMS-like/plain.
ALIASES = (
    ("uo", "vo", "wo"),
    ("water_u", "water_v", "water_w"),
    ("ucur", "vcur", "wcur"),
    ("u", "v", "w"),
)

_TIME_NAMES = ("time", "t", "ocean_time", "mt", "time_counter", "valid_time")
_DEPTH_NAMES = ("depth", "lev", "level", "z", "deptht", "depthu", "depthv", "depthw", "st_ocean", "sw_ocean",
                "height", "altitude", "zlev")
_LAT_NAMES = ("lat", "latitude", "nav_lat", "lat_rho", "lat_u", "lat_v", "y", "yc", "ylat")
_LON_NAMES = ("lon", "longitude", "nav_lon", "lon_rho", "lon_u", "lon_v", "x", "xc", "xlon", "long")
_LAT_UNITS = ("degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn")
_LON_UNITS = ("degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese")
_TIME_FACTORS = {
    "s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0,
    "min": 60.0, "mins": 60.0, "minute": 60.0, "minutes": 60.0,
    "h": 3600.0, "hr": 3600.0, "hrs": 3600.0, "hour": 3600.0, "hours": 3600.0,
    "d": 86400.0, "day": 86400.0, "days": 86400.0,
    "week": 604800.0, "weeks": 604800.0,
}
_SPEED_FACTORS = {"m/s": 1.0, "m s-1": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "meter/second": 1.0,
                  "meters/second": 1.0, "metre/second": 1.0, "m sec-1": 1.0, "meter second-1": 1.0,
                  "cm/s": 0.01, "cm s-1": 0.01, "cm.s-1": 0.01, "mm/s": 0.001, "mm s-1": 0.001,
                  "knots": 0.514444, "knot": 0.514444, "kt": 0.514444, "kn": 0.514444}
_DEPTH_FACTORS = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0, "cm": 0.01, "km": 1000.0,
                  "dbar": 1.0, "decibar": 1.0}

#: Largest number of values per velocity component the re-gridded field may
#: hold; finer horizontal grids are coarsened to stay below it.
MAX_VALUES = 20_000_000


# --------------------------------------------------------------------------- public helpers


def local_grid(x_range, y_range, resolution_m: float):
    """Regular node coordinates covering ``x_range`` x ``y_range`` (m) with a
    spacing of at most ``resolution_m`` (m); returns ``(x, y)`` 1-D arrays,
    both ends included, at least 2 nodes per axis."""
    def axis(lo, hi):
        lo, hi = float(lo), float(hi)
        n = max(2, int(math.ceil((hi - lo) / resolution_m - 1e-9)) + 1)
        return np.linspace(lo, hi, n)

    return axis(*x_range), axis(*y_range)


def regrid_regular(values, a, b, qa, qb):
    """Bilinear interpolation of ``values`` (..., na, nb) given on the regular
    (not necessarily uniform) increasing axes ``a`` (na,) and ``b`` (nb,), at
    the query coordinates ``qa``, ``qb`` (same shape Q). Returns (..., *Q).
    A query outside the grid, or next to a NaN node, gives NaN."""
    from scipy.interpolate import RegularGridInterpolator

    values = np.asarray(values, float)
    lead = values.shape[:-2]
    moved = np.moveaxis(values.reshape((-1,) + values.shape[-2:]), 0, -1)  # (na, nb, L)
    qa = np.asarray(qa, float)
    qb = np.asarray(qb, float)
    pts = np.column_stack([qa.ravel(), qb.ravel()])
    axes, data = [np.asarray(a, float), np.asarray(b, float)], moved
    for k in (0, 1):  # RegularGridInterpolator needs 2 nodes per axis
        if axes[k].size == 1:
            axes[k] = np.array([axes[k][0], axes[k][0] + 1e-9])
            data = np.concatenate([data, data], axis=k)
    f = RegularGridInterpolator(tuple(axes), data, method="linear", bounds_error=False, fill_value=np.nan)
    out = f(pts)  # (Q, L)
    return np.moveaxis(out, -1, 0).reshape(lead + qa.shape)


def load_field_2d(path, *, frame, x_range, y_range, names, key, var=None, margin_m=2000.0,
                  resolution_m=None):
    """Read one horizontal field (e.g. bathymetry) from a NetCDF file onto a
    regular local grid.

    ``var``: the variable name, or None to take the first of ``names`` found
    (case-insensitive). Extra dimensions must have size 1. Returns
    ``(x, y, values, info)``: node coordinates (m), the (ny, nx) values in the
    file's units (NaN for fill values and outside the file's coverage) and a
    dict with ``name``, ``attrs`` and ``standard_name`` of the variable.
    """
    path = _check_path(path, key)
    x_range, y_range = _box(x_range, y_range)
    with _open(path, key) as ds:
        name = _pick_variable(ds, var, names, key, "field")
        da = ds[name]
        grid = _Horizontal.of(ds, da, key)
        extra = [d for d in da.dims if d not in grid.dims]
        for d in extra:
            if da.sizes[d] != 1:
                raise ScenarioError(key, f"variable '{name}' has an extra dimension '{d}' of size {da.sizes[d]}")
        da = da.isel({d: 0 for d in extra})
        sel = _cutout(grid, frame, x_range, y_range, margin_m, path, key)
        x, y, qlat, qlon = _target(grid, frame, x_range, y_range, resolution_m, 1, path, key)
        data = _masked_values(da.isel(sel).transpose(*grid.dims))
        values = grid.regrid(data, sel, qlat, qlon)
        info = {"name": name, "attrs": dict(da.attrs), "standard_name": str(da.attrs.get("standard_name", ""))}
    return x, y, values, info


# --------------------------------------------------------------------------- currents


def load_current(path, *, frame, x_range, y_range, u_var=None, v_var=None, w_var=None, t0=None,
                 key: str = "current.path", margin_m: float = 2000.0, resolution_m: float | None = None,
                 depth_range=None) -> GriddedCurrent:
    """Read currents from a NetCDF file into a :class:`GriddedCurrent`.

    Parameters
    ----------
    path : the NetCDF file.
    frame : :class:`models.geo.LocalFrame` of the scenario.
    x_range, y_range : the operating area (m, local frame); the result covers it.
    u_var, v_var, w_var : variable names, or None to find them by CF standard
        name, then by the :data:`ALIASES` table (w is optional: zero if absent).
    t0 : the mission start (``datetime``, ``numpy.datetime64`` or an ISO 8601
        string, UTC); times become seconds since t0. Default: the file's first time.
    key : the scenario key named in errors.
    margin_m : the file is cut to the area plus this margin (m) before re-gridding.
    resolution_m : spacing of the local grid (m); default half the file's grid
        spacing, between 1/256 and 1/8 of the area's larger side.
    depth_range : (min, max) depth (m) to keep (plus the levels just outside);
        default all levels.
    """
    path = _check_path(path, key)
    x_range, y_range = _box(x_range, y_range)
    with _open(path, key) as ds:
        names = _find_velocity(ds, u_var, v_var, w_var, key)
        target = None  # one local grid for all components, planned from u's file grid
        comps = {}
        for comp in ("u", "v", "w"):
            if names[comp] is None:
                continue
            layer = _Layers.of(ds, names[comp], depth_range, key)
            if target is None:
                target = _target(layer.grid, frame, x_range, y_range, resolution_m, layer.n_layers, path, key)
                time_ref = (layer.ref, layer.calendar)
            sel = _cutout(layer.grid, frame, x_range, y_range, margin_m, path, key)
            comps[comp] = (layer.regrid(sel, target[2], target[3], comp, key), layer.t, layer.z)
    x, y = target[0], target[1]
    _, t_file, z = comps["u"]
    comps = {c: _align(c, vals, t_c, z_c, t_file, z, key) for c, (vals, t_c, z_c) in comps.items()}
    t = _relative_times(t_file, *time_ref, t0, key)
    u, v = comps["u"], comps["v"]
    if np.all(np.isnan(u)) or np.all(np.isnan(v)):
        raise ScenarioError(key, f"{path.name}: every current value over the operating area is a fill value "
                                 "(land or unknown)")
    return GriddedCurrent(t=t, z=z, y=y, x=x, u=u, v=v, w=comps.get("w"),
                          source=f"{path.name}:{names['u']},{names['v']}" + (f",{names['w']}" if names["w"] else ""))


@dataclass
class _Layers:
    """One velocity variable: its horizontal grid and its (sorted) time and
    depth axes. ``t`` is seconds since the file's reference date (None without
    a time axis); ``z`` is depth in m, positive down ([0] without a depth axis)."""

    da: object
    grid: "_Horizontal"
    tdim: str | None
    t_order: np.ndarray | None
    t: np.ndarray | None
    ref: str | None
    calendar: str | None
    zdim: str | None
    z_order: np.ndarray | None
    z: np.ndarray

    @classmethod
    def of(cls, ds, name, depth_range, key) -> "_Layers":
        da = ds[name]
        grid = _Horizontal.of(ds, da, key)
        tdim, t_sec, ref, cal = _time_axis(ds, da, key)
        zdim, z = _depth_axis(ds, da, grid, key)
        other = [d for d in da.dims if d not in grid.dims and d not in (tdim, zdim)]
        for d in other:
            if da.sizes[d] != 1:
                raise ScenarioError(key, f"variable '{name}' has a dimension '{d}' of size {da.sizes[d]} "
                                         "that is neither time, depth, latitude nor longitude")
        da = da.isel({d: 0 for d in other})
        t_order = _time_order(t_sec, key, name)
        z_order = _depth_selection(z, depth_range)
        return cls(da, grid, tdim, t_order, None if tdim is None else t_sec[t_order], ref, cal,
                   zdim, z_order, np.array([0.0]) if zdim is None else z[z_order])

    @property
    def n_layers(self) -> int:
        return (1 if self.t is None else self.t.size) * self.z.size

    def regrid(self, sel, qlat, qlon, comp, key) -> np.ndarray:
        """Read the window ``sel`` (fills -> NaN, m/s, w positive down) and
        interpolate it at the target nodes: (nt, nz, ny, nx)."""
        sel = dict(sel)
        if self.tdim is not None:
            sel[self.tdim] = self.t_order
        if self.zdim is not None:
            sel[self.zdim] = self.z_order
        order = [d for d in (self.tdim, self.zdim) if d is not None] + list(self.grid.dims)
        data = _masked_values(self.da.isel(sel).transpose(*order))
        if self.tdim is None:
            data = data[None]
        if self.zdim is None:
            data = data[:, None]
        data = data * _speed_factor(self.da, key, self.da.name)
        if comp == "w":
            data = data * _w_sign(self.da)
        return self.grid.regrid(data, sel, qlat, qlon)


# --------------------------------------------------------------------------- opening


def _check_path(path, key) -> Path:
    p = Path(path)
    if not p.exists():
        raise ScenarioError(key, f"file not found: {p}")
    if not p.is_file():
        raise ScenarioError(key, f"not a file: {p}")
    return p


def _open(path: Path, key):
    import xarray as xr

    try:
        return xr.open_dataset(path, mask_and_scale=True, decode_times=False, decode_timedelta=False)
    except Exception as exc:  # noqa: BLE001 - any reader failure is bad input
        raise ScenarioError(key, f"cannot read {path} as NetCDF: {exc}") from None


def _pick_variable(ds, var, names, key, what):
    if var:
        if var not in ds.data_vars and var not in ds.variables:
            raise ScenarioError(key, f"no variable '{var}' in the file; it has: {_listing(ds)}")
        return var
    lower = {str(n).lower(): n for n in ds.data_vars}
    for n in names:
        if n.lower() in lower:
            return lower[n.lower()]
    raise ScenarioError(key, f"no {what} variable found (tried {', '.join(names)}); the file has: {_listing(ds)}")


def _listing(ds) -> str:
    parts = []
    for n, v in ds.data_vars.items():
        sn = v.attrs.get("standard_name")
        parts.append(f"{n}{f' ({sn})' if sn else ''}")
    return ", ".join(parts) or "no data variables"


def _find_velocity(ds, u_var, v_var, w_var, key) -> dict:
    """Names of the u, v (and optional w) variables."""
    given = {"u": u_var or None, "v": v_var or None, "w": w_var or None}
    for comp, name in given.items():
        if name is not None and name not in ds.variables:
            raise ScenarioError(key, f"no variable '{name}' (given for {comp}) in the file; it has: {_listing(ds)}")
    found = dict(given)
    by_sn = {}
    for n, v in ds.data_vars.items():
        by_sn.setdefault(str(v.attrs.get("standard_name", "")), n)
    for comp in ("u", "v", "w"):
        if found[comp] is None:
            for sn in STANDARD_NAMES[comp]:
                if sn in by_sn:
                    found[comp] = by_sn[sn]
                    break
    if found["u"] is None or found["v"] is None:
        lower = {str(n).lower(): n for n in ds.data_vars}
        for au, av, aw in ALIASES:
            if au in lower and av in lower:
                found["u"] = found["u"] or lower[au]
                found["v"] = found["v"] or lower[av]
                if found["w"] is None and aw in lower:
                    found["w"] = lower[aw]
                break
    if found["u"] is None or found["v"] is None:
        raise ScenarioError(key, "no eastward/northward current variables found (by CF standard_name "
                                 "eastward_/northward_sea_water_velocity, or as uo/vo, water_u/water_v, u/v); "
                                 f"the file has: {_listing(ds)}. Name them with u_var and v_var")
    return found


# --------------------------------------------------------------------------- axes


def _attr(da, name) -> str:
    return str(da.attrs.get(name, "")).strip().lower()


def _candidates(ds, da):
    """Coordinate-like arrays whose dims are a subset of ``da``'s dims."""
    names = list(da.coords) + [d for d in da.dims if d in ds.variables]
    names += [str(c).strip() for c in str(da.attrs.get("coordinates", "")).split()]
    names += list(ds.coords)
    seen, out = set(), []
    for n in names:
        if n in seen or n not in ds.variables:
            continue
        seen.add(n)
        c = ds[n]
        if c.ndim >= 1 and set(c.dims) <= set(da.dims):
            out.append(c)
    return out


_DEG_UNITS = ("", "degrees", "degree", "deg")


def _is_lat(c) -> bool:
    units = _attr(c, "units")
    return (_attr(c, "standard_name") == "latitude" or units in _LAT_UNITS
            or (units in _DEG_UNITS and (_attr(c, "axis") == "y" or str(c.name).lower() in _LAT_NAMES)))


def _is_lon(c) -> bool:
    units = _attr(c, "units")
    return (_attr(c, "standard_name") == "longitude" or units in _LON_UNITS
            or (units in _DEG_UNITS and (_attr(c, "axis") == "x" or str(c.name).lower() in _LON_NAMES)))


def _time_axis(ds, da, key):
    """(dim, seconds since ref, ref string, calendar) of ``da``'s time axis, or
    (None, None, None, None) without one."""
    for c in _candidates(ds, da):
        if c.ndim != 1:
            continue
        units = str(c.attrs.get("units", ""))
        is_time = (_attr(c, "standard_name") == "time" or _attr(c, "axis") == "t"
                   or str(c.name).lower() in _TIME_NAMES or " since " in units.lower())
        if not is_time:
            continue
        m = re.match(r"\s*(\w+)\s+since\s+(.+)$", units, re.IGNORECASE)
        if not m:
            raise ScenarioError(key, f"time axis '{c.name}' has units '{units}'; expected 'UNIT since DATE'")
        factor = _TIME_FACTORS.get(m.group(1).lower())
        if factor is None:
            raise ScenarioError(key, f"time axis '{c.name}': unsupported time unit '{m.group(1)}' "
                                     "(use seconds, minutes, hours or days)")
        vals = np.asarray(c.values, float) * factor
        if not np.all(np.isfinite(vals)):
            raise ScenarioError(key, f"time axis '{c.name}' has missing values")
        return c.dims[0], vals, m.group(2).strip(), str(c.attrs.get("calendar", "standard"))
    return None, None, None, None


def _time_order(t_sec, key, name):
    if t_sec is None:
        return None
    order = np.argsort(t_sec, kind="stable")
    ts = t_sec[order]
    if ts.size > 1 and np.any(np.diff(ts) <= 0):
        raise ScenarioError(key, f"variable '{name}': the time axis has repeated times")
    return order


def _depth_axis(ds, da, grid, key):
    """(dim, depth m positive down) of ``da``'s vertical axis, or (None, None)."""
    for c in _candidates(ds, da):
        if c.ndim != 1 or c.dims[0] in grid.dims:
            continue
        sn, name, units = _attr(c, "standard_name"), str(c.name).lower(), _attr(c, "units")
        is_z = (_attr(c, "axis") == "z" or sn in ("depth", "height", "altitude") or name in _DEPTH_NAMES
                or _attr(c, "positive") in ("up", "down"))
        if not is_z:
            continue
        if sn.startswith("ocean_s_coordinate") or sn.startswith("ocean_sigma") or name.startswith("s_"):
            break
        vals = np.asarray(c.values, float) * _DEPTH_FACTORS.get(units, 1.0)
        positive = _attr(c, "positive")
        if positive == "up" or (not positive and sn in ("height", "altitude")):
            vals = -vals
        elif not positive and vals.size and np.all(vals <= 0) and np.any(vals < 0):
            vals = -vals  # heights below the surface written as negative numbers
        if not np.all(np.isfinite(vals)):
            raise ScenarioError(key, f"depth axis '{c.name}' has missing values")
        return c.dims[0], vals
    # a vertical dimension we do not understand (e.g. ROMS s-levels)
    for d in da.dims:
        if d not in grid.dims and str(d).lower().startswith(("s_rho", "s_w", "sigma")) and da.sizes[d] > 1:
            raise ScenarioError(key, f"terrain-following vertical coordinate '{d}' is not supported; "
                                     "interpolate the file to depth levels first")
    return None, None


def _depth_selection(z, depth_range):
    if z is None:
        return None
    order = np.argsort(z, kind="stable")
    zs = z[order]
    if zs.size > 1 and np.any(np.diff(zs) <= 0):
        keep = np.concatenate([[True], np.diff(zs) > 0])
        order, zs = order[keep], zs[keep]
    if depth_range is not None and zs.size > 1:
        lo, hi = float(min(depth_range)), float(max(depth_range))
        i0 = max(0, int(np.searchsorted(zs, lo, side="right")) - 1)
        i1 = min(zs.size - 1, int(np.searchsorted(zs, hi, side="left")))
        order = order[i0:i1 + 1]
    return order


def _relative_times(t_file, ref, cal, t0, key):
    if t_file is None:
        return np.array([0.0])
    if t0 is None:
        return t_file - t_file[0]
    import cftime

    start = _as_datetime(t0, key)
    try:
        t0_sec = float(cftime.date2num(start, f"seconds since {ref}", calendar=cal))
    except Exception as exc:  # noqa: BLE001
        raise ScenarioError(key, f"cannot place the start time {t0!r} on the file's time axis: {exc}") from None
    t = t_file - t0_sec
    if t[-1] < 0:
        warnings.warn(f"{key}: the start time {t0!r} is after the file's last time; the last snapshot holds",
                      stacklevel=3)
    return t


def _as_datetime(t0, key) -> datetime:
    if isinstance(t0, datetime):
        dt = t0
    else:
        try:
            text = str(t0).strip()
            if text.endswith("Z"):
                text = text[:-1]
            dt = np.datetime64(text, "us").astype(datetime)
        except Exception:  # noqa: BLE001
            raise ScenarioError(key, f"start time {t0!r} is not an ISO 8601 date and time") from None
    if dt.tzinfo is not None:
        dt = dt.astimezone(timezone.utc).replace(tzinfo=None)
    return dt


def _speed_factor(da, key, name) -> float:
    units = _attr(da, "units")
    if not units:
        return 1.0
    if units in _SPEED_FACTORS:
        return _SPEED_FACTORS[units]
    compact = units.replace(" ", "")
    for u, f in _SPEED_FACTORS.items():
        if compact == u.replace(" ", ""):
            return f
    raise ScenarioError(key, f"variable '{name}' has units '{units}'; expected a speed such as m s-1")


def _w_sign(da) -> float:
    """-1 when the vertical velocity is upward (CF's convention), +1 when it is
    already positive down."""
    sn, positive = _attr(da, "standard_name"), _attr(da, "positive")
    if positive == "down" or sn.startswith("downward"):
        return 1.0
    return -1.0


def _masked_values(da) -> np.ndarray:
    """Values as float64 with every fill, missing and out-of-valid-range value NaN."""
    data = np.asarray(da.values, dtype=float)
    lo, hi = _valid_limits(da)
    with np.errstate(invalid="ignore"):
        if lo is not None:
            data[data < lo] = np.nan
        if hi is not None:
            data[data > hi] = np.nan
    return data


def _valid_limits(da):
    """valid_min/valid_max/valid_range in unpacked units (CF gives them in the
    packed units), or None."""
    a = da.attrs
    lo = a.get("valid_min")
    hi = a.get("valid_max")
    if "valid_range" in a:
        vr = np.atleast_1d(a["valid_range"])
        if vr.size == 2:
            lo, hi = vr[0], vr[1]
    enc = da.encoding
    scale = float(enc.get("scale_factor", a.get("scale_factor", 1.0)))
    offset = float(enc.get("add_offset", a.get("add_offset", 0.0)))
    packed = "scale_factor" in enc or "add_offset" in enc

    def unpack(v):
        if v is None:
            return None
        v = float(np.asarray(v).ravel()[0])
        return v * scale + offset if packed else v

    lo, hi = unpack(lo), unpack(hi)
    if lo is not None and hi is not None and lo > hi:
        lo, hi = hi, lo
    return lo, hi


def _align(comp, values, t_here, z_here, t_ref, z_ref, key):
    """Bring one component onto the time and depth axes of the first one
    (depths by linear interpolation, e.g. w on its own levels)."""
    if (t_here is None) != (t_ref is None) or (t_here is not None and (
            t_here.shape != t_ref.shape or not np.allclose(t_here, t_ref))):
        raise ScenarioError(key, f"the {comp} variable has a different time axis from u")
    if z_here.shape == z_ref.shape and np.allclose(z_here, z_ref):
        return values
    if z_here.size == 1:
        return np.repeat(values, z_ref.size, axis=1)
    idx = np.clip(np.searchsorted(z_here, z_ref, side="right") - 1, 0, z_here.size - 2)
    f = np.clip((z_ref - z_here[idx]) / (z_here[idx + 1] - z_here[idx]), 0.0, 1.0)
    f = f[None, :, None, None]
    return values[:, idx] * (1 - f) + values[:, idx + 1] * f


# --------------------------------------------------------------------------- horizontal grid


def _wrap(lon, centre):
    """Longitudes mapped into (centre - 180, centre + 180]."""
    return centre + np.mod(np.asarray(lon, float) - centre + 180.0, 360.0) - 180.0


@dataclass
class _Horizontal:
    """The longitude/latitude layout of one variable: rectilinear (1-D lat and
    lon on two dims) or curvilinear (2-D lat and lon on the same two dims)."""

    dims: tuple  # (ydim, xdim) in the variable's order of lat, lon
    lat: np.ndarray  # (ny,) or (ny, nx)
    lon: np.ndarray
    curvilinear: bool
    lat_name: str
    lon_name: str

    @classmethod
    def of(cls, ds, da, key) -> "_Horizontal":
        cands = _candidates(ds, da)
        lats = [c for c in cands if _is_lat(c)]
        lons = [c for c in cands if _is_lon(c)]
        for lat in lats:
            for lon in lons:
                if lat.ndim == 1 and lon.ndim == 1 and lat.dims != lon.dims:
                    return cls((lat.dims[0], lon.dims[0]), np.asarray(lat.values, float),
                               np.asarray(lon.values, float), False, str(lat.name), str(lon.name))
        for lat in lats:
            for lon in lons:
                if lat.ndim == 2 and lon.ndim == 2 and lat.dims == lon.dims:
                    return cls(tuple(lat.dims), np.asarray(lat.values, float), np.asarray(lon.values, float),
                               True, str(lat.name), str(lon.name))
        found = ", ".join(f"{c.name}{tuple(c.dims)}" for c in cands) or "none"
        raise ScenarioError(key, f"variable '{da.name}' has no latitude/longitude coordinates "
                                 f"(dims {tuple(da.dims)}; coordinates found: {found})")

    def bounds(self, centre):
        lon = _wrap(self.lon, centre)
        return (float(np.nanmin(self.lat)), float(np.nanmax(self.lat)),
                float(np.nanmin(lon)), float(np.nanmax(lon)))

    def spacing_m(self, centre) -> float:
        """The finest node spacing (m), roughly."""
        coslat = max(math.cos(math.radians(float(np.nanmean(self.lat)))), 0.05)
        if not self.curvilinear:
            dl = np.abs(np.diff(np.sort(self.lat)))
            dn = np.abs(np.diff(np.sort(_wrap(self.lon, centre))))
            dl, dn = dl[dl > 0], dn[dn > 0]
            cands = [dl.min() * 111_320.0] if dl.size else []
            cands += [dn.min() * 111_320.0 * coslat] if dn.size else []
        else:
            lon = _wrap(self.lon, centre)
            cands = []
            for ax in (0, 1):
                if self.lat.shape[ax] > 1:
                    dy = np.diff(self.lat, axis=ax) * 111_320.0
                    dx = np.diff(lon, axis=ax) * 111_320.0 * coslat
                    d = np.hypot(dx, dy)
                    d = d[np.isfinite(d) & (d > 0)]
                    if d.size:
                        cands.append(float(np.median(d)))
        return float(min(cands)) if cands else math.inf

    def window(self, lat_lo, lat_hi, lon_lo, lon_hi, centre) -> dict:
        """isel indexers of the nodes covering the box, plus one node beyond
        each side (rectilinear: sorted ascending, duplicates dropped)."""
        if not self.curvilinear:
            return {self.dims[0]: _axis_window(self.lat, lat_lo, lat_hi),
                    self.dims[1]: _axis_window(_wrap(self.lon, centre), lon_lo, lon_hi)}
        lon = _wrap(self.lon, centre)
        inside = (self.lat >= lat_lo) & (self.lat <= lat_hi) & (lon >= lon_lo) & (lon <= lon_hi)
        rows, cols = np.nonzero(inside)
        if rows.size == 0:
            return {self.dims[0]: np.array([], int), self.dims[1]: np.array([], int)}
        ny, nx = self.lat.shape
        r0, r1 = max(rows.min() - 1, 0), min(rows.max() + 1, ny - 1)
        c0, c1 = max(cols.min() - 1, 0), min(cols.max() + 1, nx - 1)
        return {self.dims[0]: np.arange(r0, r1 + 1), self.dims[1]: np.arange(c0, c1 + 1)}

    def regrid(self, data, sel, qlat, qlon):
        """Interpolate ``data`` (..., window rows, window cols) at the query
        points (Q shape) → (..., *Q); NaN outside the data."""
        centre = float(np.nanmean(qlon))
        iy, ix = sel[self.dims[0]], sel[self.dims[1]]
        if not self.curvilinear:
            return regrid_regular(data, self.lat[iy], _wrap(self.lon[ix], centre), qlat, _wrap(qlon, centre))
        from scipy.interpolate import LinearNDInterpolator

        lat = self.lat[np.ix_(iy, ix)].ravel()
        lon = _wrap(self.lon[np.ix_(iy, ix)], centre).ravel()
        ok = np.isfinite(lat) & np.isfinite(lon)
        lead = data.shape[:-2]
        flat = data.reshape(lead + (-1,))[..., ok].reshape(-1, int(ok.sum())).T  # (P, L)
        f = LinearNDInterpolator(np.column_stack([lon[ok], lat[ok]]), flat, fill_value=np.nan)
        out = f(np.column_stack([np.ravel(_wrap(qlon, centre)), np.ravel(qlat)]))  # (Q, L)
        return np.moveaxis(out, -1, 0).reshape(lead + np.shape(qlat))


def _axis_window(values, lo, hi) -> np.ndarray:
    """Indices (ascending by value, unique values) of the nodes of a 1-D axis
    spanning [lo, hi], with one extra node each side where there is one."""
    order = np.argsort(values, kind="stable")
    vs = values[order]
    keep = np.concatenate([[True], np.diff(vs) > 0]) if vs.size else np.array([], bool)
    order, vs = order[keep], vs[keep]
    if vs.size == 0 or hi < vs[0] or lo > vs[-1]:
        return np.array([], int)
    i0 = max(0, int(np.searchsorted(vs, lo, side="right")) - 1)
    i1 = min(vs.size - 1, int(np.searchsorted(vs, hi, side="left")))
    return order[i0:i1 + 1]


def box_perimeter(x_range, y_range, n=16):
    """(x, y) of ``n`` points per side along the edges of a box (m)."""
    xs = np.linspace(*x_range, n)
    ys = np.linspace(*y_range, n)
    px = np.concatenate([xs, xs, np.full(n, x_range[0]), np.full(n, x_range[1])])
    py = np.concatenate([np.full(n, y_range[0]), np.full(n, y_range[1]), ys, ys])
    return px, py


def _area_text(frame, x_range, y_range):
    centre = frame.origin_lon
    alat, alon = frame.to_geo(*box_perimeter(x_range, y_range))
    alon = _wrap(alon, centre)
    return f"lat {alat.min():.4f}..{alat.max():.4f}, lon {alon.min():.4f}..{alon.max():.4f}"


def _cover_text(grid, centre):
    b = grid.bounds(centre)
    return f"lat {b[0]:.4f}..{b[1]:.4f}, lon {b[2]:.4f}..{b[3]:.4f}"


def _cutout(grid: _Horizontal, frame, x_range, y_range, margin_m, path, key) -> dict:
    """isel indexers of the file's nodes over the operating box plus
    ``margin_m``; raises when the box is outside the file's coverage."""
    centre = frame.origin_lon
    px, py = box_perimeter((x_range[0] - margin_m, x_range[1] + margin_m),
                        (y_range[0] - margin_m, y_range[1] + margin_m))
    plat, plon = frame.to_geo(px, py)
    plon = _wrap(plon, centre)
    sel = grid.window(float(plat.min()), float(plat.max()), float(plon.min()), float(plon.max()), centre)
    if any(len(v) == 0 for v in sel.values()):
        raise ScenarioError(key, f"{path.name}: the operating area ({_area_text(frame, x_range, y_range)}) is "
                                 f"outside the file's coverage ({_cover_text(grid, centre)})")
    if any(len(v) < 2 for v in sel.values()) and not grid.curvilinear:
        raise ScenarioError(key, f"{path.name}: the file has fewer than 2 nodes per horizontal axis over the "
                                 "operating area")
    return sel


def _target(grid: _Horizontal, frame, x_range, y_range, resolution_m, n_layers, path, key):
    """The regular local grid ``(x, y)`` (m) and the lon/lat of its nodes
    (ny, nx). Warns when the file covers only part of the area (the rest is
    NaN); raises when it covers none of it."""
    centre = frame.origin_lon
    span = max(x_range[1] - x_range[0], y_range[1] - y_range[0], 1.0)
    if resolution_m is None:
        res = grid.spacing_m(centre) / 2.0
        res = min(max(res, span / 256.0), span / 8.0)
    else:
        res = float(resolution_m)
        if not res > 0:
            raise ScenarioError(key, f"the grid resolution must be positive, got {resolution_m}")
    x, y = local_grid(x_range, y_range, res)
    while x.size * y.size * n_layers > MAX_VALUES and (x.size > 2 or y.size > 2):
        res *= 1.5
        x, y = local_grid(x_range, y_range, res)
    X, Y = np.meshgrid(x, y)
    qlat, qlon = frame.to_geo(X, Y)
    qlon = _wrap(qlon, centre)
    b = grid.bounds(centre)
    inside = (qlat >= b[0]) & (qlat <= b[1]) & (qlon >= b[2]) & (qlon <= b[3])
    if not inside.any():
        raise ScenarioError(key, f"{path.name}: the operating area ({_area_text(frame, x_range, y_range)}) is "
                                 f"outside the file's coverage ({_cover_text(grid, centre)})")
    if not inside.all():
        warnings.warn(f"{key}: {path.name} covers only part of the operating area "
                      f"({_area_text(frame, x_range, y_range)}; file: {_cover_text(grid, centre)}); "
                      "the rest is unknown (NaN)", stacklevel=3)
    return x, y, qlat, qlon


def _box(x_range, y_range):
    return (float(min(x_range)), float(max(x_range))), (float(min(y_range)), float(max(y_range)))
