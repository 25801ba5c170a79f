"""Gridded ocean data from NetCDF (through xarray) onto the local metric grid.

:func:`load_current` reads a current forecast, reanalysis or model output and
returns a :class:`models.ocean.GriddedCurrent` on a regular (time, depth, y, x)
grid of the scenario's local frame, always in east/north components;
:func:`load_ensemble` reads a forecast ensemble as a
:class:`models.ensemble.CurrentEnsemble` of such fields on one grid.

- **Variables**: CF standard names (``eastward_/northward_sea_water_velocity``
  and kin; grid-relative ``sea_water_x_velocity``, ``x_sea_water_velocity``,
  ``sea_water_surface_x_velocity``...), then common names: Copernicus Marine
  ``uo``/``vo``, HYCOM ``water_u``/``water_v``, IMOS ``ucur``/``vcur`` (all
  east/north); ROMS/CROCO ``u``/``v``, ``u_sur``/``v_sur``, ``ubar``/``vbar``,
  NEMO ``vozocrtx``/``vomecrty``, MOM ``u``/``v`` on ``xu_ocean``/``yu_ocean``
  (grid-relative). ``u_var``/``v_var``/``w_var`` name them explicitly.
- **Grid-relative components** (along the grid's x/xi and y/eta axes) are
  rotated to east/north by the file's ``angle`` (ROMS; radians or degrees by
  its units) or, without one, by the grid's orientation computed from its
  lon/lat nodes. On a rectilinear lon/lat grid the axes are east and north
  already. ``components = "east-north"`` or ``"grid"`` overrides the guess.
- **Staggering**: u and v on the same nodes (A/B grids) are used there; on a
  ROMS/CROCO C grid (``xi_u``/``eta_v`` beside ``lat_rho``/``lon_rho``) they
  are averaged to the rho points (a face the mask closes is a wall: no flow
  through it) and rotated there; other staggered pairs (e.g. NEMO U and V
  files) are interpolated from their own nodes.
- **Coordinates that are placeholders or elsewhere**: where a velocity's own
  coordinates (``lat_u``/``lon_u``...) are missing, constant (a subsetting
  tool's zeros) or all fill values, the rho coordinates stand in: a velocity
  on the rho grid's shape is read at ``lat_rho``/``lon_rho`` (with the rho
  grid's ``angle`` and mask), one on a staggered shape at the mid-points of
  the rho nodes. A separate **grid file** (``grid``; :mod:`models.ncfiles`)
  supplies coordinates, ``angle``, ``mask_*`` and ``h`` for the data files.
- **Vertical**: z levels (depth, positive down; ``positive = "up"`` axes and
  negative heights flipped) or ROMS/CROCO terrain-following s levels
  (:mod:`models.sigma`), which are interpolated to fixed depths below the free
  surface, NaN below the sea floor.
- **Units** through UDUNITS (``cf_units``): any speed (``m s-1``, ``m/sec``,
  ``meter second-1``, ``cm/s``, ``knots``...), length and time unit; no
  units means m/s. Packing, ``_FillValue``, ``missing_value``, ``valid_*`` are
  honoured; a masked value becomes NaN (land or unknown), never zero; so do
  +-inf and values over :data:`MAX_PLAUSIBLE_SPEED` m/s (undeclared fill
  values), with a warning.
- **Time** (:mod:`models.nctime`) in seconds since the mission start: the
  file's first time, unless ``t0`` (the scenario's ``start_time``) gives the
  date that is mission time 0 or an offset from the first time ("6 h"). A
  time axis without a reference date ("second", "seconds since
  initialization") is relative model time. No time axis gives a steady field.
- **Several files** for one field: ``path`` may be a list and hold glob
  patterns; u and v may live in different files, and a variable split over
  files (one file per day) is joined along time: ordered by time, a time two
  files hold kept once, a gap longer than 1.5 time steps warned about.
- **Ensembles**: a velocity with an ensemble dimension (a coordinate of CF
  standard name ``realization``, or a dimension named ``member``,
  ``ensemble``, ``realization``, ``number``...) holds K members;
  :func:`load_ensemble` reads them (or one member per file), and
  :func:`load_current` returns their mean.
- Longitudes in any convention (-180..180, 0..360, MOM's -280..80, across the
  seam).

The file is cut to the operating box (the projected area plus ``margin_m``)
once and interpolated onto a regular local grid whose default spacing keeps
the file's values at its own nodes within 1 % of its largest speed
(:mod:`models.ncregrid`). The returned field's ``reading`` says what was read
and how (``synchron field`` prints it). :func:`load_field_2d` reads one
horizontal field (bathymetry) the same way and :func:`load_water_map` the
file's land/sea mask. Bad input raises :class:`models.errors.ScenarioError`
naming the scenario key ``key``, in one line.
"""
from __future__ import annotations

import math
import re
import warnings
from contextlib import ExitStack
from dataclasses import dataclass

import numpy as np

from models.ensemble import CurrentEnsemble
from models.errors import ScenarioError
from models.ncfiles import (
    Catalogue,
    NetcdfFiles,
    attr,
    convert_factor,
    expand_paths,
    plain_errors,
    sibling_key,
)
from models.ncgrid import (
    Horizontal,
    basis_from_angle,
    box_perimeter,
    candidates,
    grid_basis,
    interpolation_weights,
    is_lat,
    is_lon,
    local_grid,
    regrid_regular,
)
from models.ncregrid import (
    MAX_VALUES,
    NODE_TOLERANCE,
    Part,
    Target,
    check_coverage,
    choose_resolution,
    cutout,
    scalar_on,
    start_resolution,
)
from models.nctime import describe as describe_times
from models.nctime import join, mission_seconds, parse_start_time, time_axis, warn_gaps
from models.ocean import GriddedCurrent
from models.sigma import SCoordinate, choose_levels, find_s_coordinate, lerp, to_levels

__all__ = [
    "load_current",
    "load_ensemble",
    "load_table_ensemble",
    "load_field_2d",
    "load_water_map",
    "load_table",
    "table_files",
    "check_time_bases",
    "NetcdfFiles",
    "expand_paths",
    "local_grid",
    "regrid_regular",
    "box_perimeter",
    "STANDARD_NAMES",
    "ALIASES",
    "GRID_ALIASES",
    "COMPONENTS",
    "ENSEMBLE_DIMS",
    "MAX_PLAUSIBLE_SPEED",
    "MAX_VALUES",
    "NODE_TOLERANCE",
]

#: CF standard names of east/north/up components, in order of preference.
STANDARD_NAMES = {
    "u": ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity",
          "eastward_sea_water_velocity_assuming_no_tide", "baroclinic_eastward_sea_water_velocity"),
    "v": ("northward_sea_water_velocity", "surface_northward_sea_water_velocity",
          "northward_sea_water_velocity_assuming_no_tide", "baroclinic_northward_sea_water_velocity"),
    "w": ("upward_sea_water_velocity",),
}

#: Names (u, v, w) of east/north components in common products, tried in
#: order (case-insensitive): Copernicus Marine, HYCOM, IMOS/AODN, ROMS rotated.
ALIASES = (
    ("uo", "vo", "wo"),
    ("water_u", "water_v", "water_w"),
    ("ucur", "vcur", "wcur"),
    ("u_eastward", "v_northward", None),
)

#: Names (u, v, w) of grid-relative components (w is vertical, not rotated):
#: ROMS/CROCO/MOM, ROMS surface and depth-mean, NEMO.
GRID_ALIASES = (
    ("u", "v", "w"),
    ("u_sur", "v_sur", None),
    ("ubar", "vbar", None),
    ("vozocrtx", "vomecrty", "vovecrtz"),
    ("sozocrtx", "somecrty", None),
)

#: Values of the scenario key ``components``.
COMPONENTS = ("auto", "east-north", "grid")

#: Dimension names (case-insensitive) that are an ensemble's members; a
#: coordinate of CF standard name ``realization`` marks one too.
ENSEMBLE_DIMS = ("member", "members", "ensemble", "ensemble_member", "ens", "realization", "realisation", "number")

#: Speeds above this (m/s) are no ocean current: an undeclared fill value.
MAX_PLAUSIBLE_SPEED = 50.0

_GRID_SN = re.compile(r"(?:^|_)([xy])_(?:sea_water_)?velocity")
_DEPTH_NAMES = ("depth", "lev", "level", "z", "deptht", "depthu", "depthv", "depthw", "st_ocean", "sw_ocean",
                "height", "altitude", "zlev")
_MASK_NAMES = ("mask_rho", "mask_u", "mask_v", "mask", "mask_t", "tmask", "wet", "sea_binary_mask", "seamask",
               "land_binary_mask", "landmask", "land_mask", "lsm")
_LAND_IS_ONE = ("land_binary_mask", "landmask", "land_mask", "lsm")
_RHO_COORDS = (("lat_rho", "lon_rho"), ("nav_lat_rho", "nav_lon_rho"))


# --------------------------------------------------------------------------- public: currents


@dataclass(frozen=True)
class _Options:
    """What the caller asked for (see :func:`load_current`)."""

    frame: object
    x_range: tuple
    y_range: tuple
    u_var: str | None
    v_var: str | None
    w_var: str | None
    start: object  # models.nctime.StartTime or None
    key: str
    margin_m: float
    resolution_m: float | None
    depth_range: tuple | None
    components: str

    @classmethod
    def of(cls, frame, x_range, y_range, u_var, v_var, w_var, t0, key, margin_m, resolution_m, depth_range,
           components) -> "_Options":
        if components not in COMPONENTS:
            raise ValueError(f"components must be one of {COMPONENTS}, got {components!r}")
        x_range, y_range = _box(x_range, y_range)
        start = parse_start_time(t0, sibling_key(key, "start_time"))
        return cls(frame, x_range, y_range, u_var or None, v_var or None, w_var or None, start, key, margin_m,
                   resolution_m, None if depth_range is None else tuple(depth_range), components)


def load_current(path, *, frame, x_range, y_range, u_var=None, v_var=None, w_var=None, t0=None,
                 key: str = "current.path", margin_m: float = 2000.0, resolution_m: float | None = None,
                 depth_range=None, components: str = "auto", grid=None) -> GriddedCurrent:
    """Read currents from NetCDF into a :class:`GriddedCurrent` (east, north, down; m/s).

    Parameters
    ----------
    path : the NetCDF file, or a list of files and glob patterns (or a
        :class:`NetcdfFiles`, which may name the grid file too).
    frame : :class:`models.geo.LocalFrame` of the scenario.
    x_range, y_range : the operating area (m, local frame); the result covers it.
    u_var, v_var, w_var : variable names, or None to find them (see the
        module doc; w is optional: zero if absent).
    t0 : mission time 0: a date (``datetime``, ``numpy.datetime64`` or an
        ISO 8601 string, UTC; for a relative time axis the date of its time
        0), or an offset from the file's first time (``timedelta`` or a
        string such as "6 h"). Default: the file's first time.
    key : the scenario key named in errors (a grid file's errors name the
        sibling key ``grid``).
    margin_m : the file is cut to the area plus this margin (m) before re-gridding.
    resolution_m : spacing of the local grid (m); default: the coarsest that
        keeps the file's values at its nodes within 1 % of its largest speed
        (:mod:`models.ncregrid`).
    depth_range : (min, max) depth (m) the vehicle may use: z levels outside
        it are dropped (but the nearest each side); s levels are interpolated
        to depths covering it. Default: all levels.
    components : "auto" (judge from the names), "east-north" or "grid"
        (grid-relative: rotate).
    grid : a separate grid file (path) whose coordinates, angle, masks and h
        are used with the data files' velocities.

    A file whose velocity has an ensemble dimension gives the members' mean
    (:func:`load_ensemble` gives the members).
    """
    opt = _Options.of(frame, x_range, y_range, u_var, v_var, w_var, t0, key, margin_m, resolution_m, depth_range,
                      components)
    spec = _spec(path, grid)
    with ExitStack() as stack:
        cat = Catalogue.open(spec, key, stack)
        with plain_errors(cat, key):
            names = _find_velocity(cat, opt.u_var, opt.v_var, opt.w_var, key)
            ens = _ensemble_dimension(cat, names["u"])
            if ens is not None and ens[1].size > 1:
                return _members_along(cat, names, ens, opt).mean()
            return _Reader(cat, names, opt).field()


def load_ensemble(path=None, *, members=None, frame, x_range, y_range, u_var=None, v_var=None, w_var=None,
                  t0=None, key: str = "current.path", margin_m: float = 2000.0, resolution_m: float | None = None,
                  depth_range=None, components: str = "auto", grid=None) -> CurrentEnsemble:
    """Read a forecast ensemble into a :class:`CurrentEnsemble` of K
    :class:`GriddedCurrent` s on one grid (east, north, down; m/s).

    Either ``path`` (files as for :func:`load_current`) whose velocity has an
    ensemble dimension (members in the dimension's order, labelled by its
    coordinate values), or ``members`` (a path, or a list of paths and glob
    patterns): one member per file, in the order given (each pattern's files
    sorted by name), labelled by file name; each file is read as
    :func:`load_current` would (``grid`` applies to each). Every member is
    regridded at the resolution chosen for the first and, on s levels,
    interpolated to the first member's depths; members must share their
    times. Other parameters as for :func:`load_current`.
    """
    if (path is None) == (members is None):
        raise ValueError("give path (a file with an ensemble dimension) or members (one file per member)")
    opt = _Options.of(frame, x_range, y_range, u_var, v_var, w_var, t0, key, margin_m, resolution_m, depth_range,
                      components)
    with ExitStack() as stack:
        if members is not None:
            files = expand_paths(members, key)
            cats = [Catalogue.open(_spec(p, grid), key, stack) for p in files]
            return _members_in_files(cats, opt)
        cat = Catalogue.open(_spec(path, grid), key, stack)
        with plain_errors(cat, key):
            names = _find_velocity(cat, opt.u_var, opt.v_var, opt.w_var, key)
            ens = _ensemble_dimension(cat, names["u"])
            if ens is None:
                raise ScenarioError(key, f"{cat.label}: '{names['u']}' has no ensemble dimension (a coordinate "
                                         f"of standard name realization, or a dimension named "
                                         f"{'/'.join(ENSEMBLE_DIMS[:3])}...); give one file per member as "
                                         "members instead")
            return _members_along(cat, names, ens, opt)


def _spec(path, grid):
    if isinstance(path, NetcdfFiles):
        return path if grid is None else NetcdfFiles(path.paths, grid)
    return NetcdfFiles(path, grid)


def _ensemble_dimension(cat, name):
    """(dim, labels) of the ensemble dimension of variable ``name``, or None."""
    _, ds = cat.pieces(name)[0]
    da = ds[name]
    for d in da.dims:
        coord = ds[d] if d in ds.variables else None
        realization = [v for v in ds.variables.values() if v.dims == (d,)
                       and str(v.attrs.get("standard_name", "")).strip().lower() == "realization"]
        if str(d).lower() in ENSEMBLE_DIMS or realization:
            src = realization[0] if realization else coord
            labels = np.asarray(src.values) if src is not None else np.arange(da.sizes[d])
            return str(d), labels
    return None


def _members_along(cat, names, ens, opt) -> CurrentEnsemble:
    """The K members along the ensemble dimension ``ens`` = (dim, labels) of one catalogue."""
    dim, labels = ens
    readers = [_Reader(cat.for_member(dim, k), names, opt) for k in range(labels.size)]
    note = f"ensemble: {labels.size} members along the dimension '{dim}' ({_labels_text(labels)})"
    return _ensemble(readers, [str(v) for v in labels], note, opt)


def _members_in_files(cats, opt) -> CurrentEnsemble:
    """One member per catalogue (file)."""
    readers = []
    for cat in cats:
        with plain_errors(cat, opt.key):
            names = _find_velocity(cat, opt.u_var, opt.v_var, opt.w_var, opt.key)
            readers.append(_Reader(cat, names, opt))
    labels = [cat.files[0].name for cat in cats]
    note = f"ensemble: {len(cats)} members, one per file ({_labels_text(np.array(labels))})"
    return _ensemble(readers, labels, note, opt)


def _labels_text(labels) -> str:
    text = [str(v) for v in labels]
    return ", ".join(text) if len(text) <= 6 else f"{', '.join(text[:3])}, ..., {text[-1]}"


def _ensemble(readers, labels, note, opt) -> CurrentEnsemble:
    """Every reader's field on the first one's grid (resolution and depths)."""
    first = readers[0]
    with plain_errors(first.cat, opt.key):
        fields = [first.field()]
    worst = 0.0
    for k, r in enumerate(readers[1:], start=1):
        with plain_errors(r.cat, opt.key):
            f = r.field(res=first.regridded.res, levels=fields[0].z)
        if f.t.shape != fields[0].t.shape or not np.allclose(f.t, fields[0].t):
            raise ScenarioError(opt.key, f"member {labels[k]} has different times from member {labels[0]}")
        worst = max(worst, r.regridded.error / r.regridded.top if r.regridded.top > 0 else 0.0)
        fields.append(f)
    reading = list(fields[0].reading)
    if len(readers) > 1:
        reading.append(f"{note}; the other members regridded alike, within {100 * worst:.2f} % at their nodes")
    else:
        reading.append(note)
    return CurrentEnsemble(tuple(fields), tuple(labels), source=fields[0].source, reading=tuple(reading))


# --------------------------------------------------------------------------- scenario tables


def table_files(table: dict, base_dir) -> NetcdfFiles:
    """The files a scenario's ``kind = "netcdf"`` table names (``path`` or
    ``members``, and ``grid``), relative to the scenario's folder ``base_dir``."""
    from pathlib import Path

    def resolve(text):
        p = Path(text)
        return str(p if p.is_absolute() else Path(base_dir) / p)

    value = table.get("members") or table["path"]
    paths = [resolve(v) for v in ([value] if isinstance(value, str) else value)]
    return NetcdfFiles(paths, resolve(table["grid"]) if table.get("grid") else None)


def _table_options(table: dict, files: NetcdfFiles, frame, x_range, y_range, depth_range) -> dict:
    """The reader's keywords of a scenario's netcdf table."""
    return dict(frame=frame, x_range=x_range, y_range=y_range, u_var=table["u_var"], v_var=table["v_var"],
                w_var=table["w_var"], t0=table["start_time"] or None, margin_m=table["margin_m"],
                resolution_m=table["resolution_m"] or None, depth_range=depth_range, components=table["components"],
                grid=files.grid)


def load_table(table: dict, name: str, *, base_dir, frame, x_range, y_range, depth_range) -> GriddedCurrent:
    """The current of a scenario's ``[current]``/``[forecast]`` table ``name``
    of kind netcdf: its file's field, or an ensemble's mean (the field a
    mission flies on; the members are :func:`load_table_ensemble`'s)."""
    files = table_files(table, base_dir)
    kw = _table_options(table, files, frame, x_range, y_range, depth_range)
    if table.get("members"):
        return load_ensemble(members=files.paths, key=f"{name}.members", **kw).mean()
    return load_current(files.paths, key=f"{name}.path", **kw)


def load_table_ensemble(table: dict, name: str, *, base_dir, frame, x_range, y_range,
                        depth_range) -> CurrentEnsemble | None:
    """The members of a scenario's netcdf table ``name`` when it is a forecast
    ensemble (``members`` files, or a file whose velocity has an ensemble
    dimension of two members or more), else None (a deterministic file)."""
    files = table_files(table, base_dir)
    kw = _table_options(table, files, frame, x_range, y_range, depth_range)
    if table.get("members"):
        return load_ensemble(members=files.paths, key=f"{name}.members", **kw)
    key = f"{name}.path"
    with ExitStack() as stack:
        cat = Catalogue.open(_spec(files.paths, files.grid), key, stack)
        with plain_errors(cat, key):
            names = _find_velocity(cat, table["u_var"] or None, table["v_var"] or None, table["w_var"] or None, key)
            ens = _ensemble_dimension(cat, names["u"])
    if ens is None or ens[1].size < 2:
        return None
    return load_ensemble(files.paths, key=key, **kw)


def check_time_bases(tables: dict, base_dir) -> None:
    """Refuse a scenario whose netcdf tables (``{name: table or None}``) mix a
    dated time axis with a relative one that has no date (its ``start_time``
    an ISO date puts it on the calendar). Reads only the files' time axes."""
    bases = {}
    for name, table in tables.items():
        if table is None or table.get("kind") != "netcdf":
            continue
        start = parse_start_time(table["start_time"] or None, f"{name}.start_time")
        if start is not None and start.date is not None:
            bases[name] = ("dated", "")
            continue
        key = f"{name}.members" if table.get("members") else f"{name}.path"
        bases[name] = _time_basis(table_files(table, base_dir), table, key)
    dated = [n for n, (b, _) in bases.items() if b == "dated"]
    relative = [n for n, (b, _) in bases.items() if b == "relative"]
    if dated and relative:
        n = relative[0]
        raise ScenarioError(f"{n}.start_time", f"{bases[n][1]}'s times are relative (no reference date) but "
                                               f"{dated[0]}'s file is dated; give {n}.start_time as the date of "
                                               "its time 0 (ISO 8601) so that the two line up")


def _time_basis(files, table, key):
    """("dated" | "relative" | None, the first file's name) of the velocity's time axis."""
    with ExitStack() as stack:
        cat = Catalogue.open(NetcdfFiles(files.paths[:1] if table.get("members") else files.paths, files.grid),
                             key, stack)
        with plain_errors(cat, key):
            names = _find_velocity(cat, table["u_var"] or None, table["v_var"] or None, None, key)
            path, ds = cat.pieces(names["u"])[0]
            axis = time_axis(ds, ds[names["u"]], key)
    if axis is None:
        return None, path.name
    return ("relative" if axis.ref is None else "dated"), path.name


# --------------------------------------------------------------------------- the reading


@dataclass
class _Context:
    """What every step of one load shares."""

    cat: Catalogue
    frame: object
    x_range: tuple
    y_range: tuple
    margin_m: float
    depth_range: tuple | None
    key: str
    start: object
    levels: np.ndarray | None = None  # depths (m) to put s levels on (an ensemble's shared ones), or None

    def cutout(self, grid):
        return cutout(grid, self.frame, self.x_range, self.y_range, self.margin_m, self.cat.label, self.key)


class _Reader:
    """One field of one catalogue: read on the file's nodes, then regridded."""

    def __init__(self, cat, names, opt: _Options):
        self.cat, self.names, self.opt = cat, names, opt
        self.regridded = None

    def field(self, res=None, levels=None) -> GriddedCurrent:
        """The field; ``res`` (m) fixes the resolution, ``levels`` the s levels' depths."""
        cat, names, opt = self.cat, self.names, self.opt
        key = opt.key
        relative = _is_grid_relative(cat, names, opt.components, key)
        U = _Var.of(cat, names["u"], key, opt.start, opt.depth_range)
        V = _Var.of(cat, names["v"], key, opt.start, opt.depth_range)
        W = _Var.of(cat, names["w"], key, opt.start, opt.depth_range) if names["w"] else None
        for other, comp in ((V, "v"), (W, "w")):
            if other is not None:
                _same_times(U, other, comp, key)
        collocated = U.grid.dims == V.grid.dims and U.grid.shape == V.grid.shape
        rho = None if collocated else _rho_grid(cat, U, V, key)
        main = rho if rho is not None else U.grid
        given = res is not None or opt.resolution_m is not None
        res0 = start_resolution(main, opt.frame, opt.x_range, opt.y_range, res or opt.resolution_m, key)
        check_coverage(main, opt.frame, opt.x_range, opt.y_range, res0, cat.label, key)
        ctx = _Context(cat, opt.frame, opt.x_range, opt.y_range, opt.margin_m, opt.depth_range, key, opt.start,
                       levels)
        if collocated or rho is not None:
            parts, z = _east_north_on_nodes(ctx, U, V, rho, relative)
        else:
            parts, z = _east_north_staggered(ctx, U, V, relative)
        out = choose_resolution(parts, opt.frame, opt.x_range, opt.y_range, res0, given, key, cat.label)
        self.regridded = out
        w = scalar_on(out.target, _vertical_part(ctx, W, z)) if W is not None else None
        t = mission_seconds(U.series, opt.start, key)
        warn_gaps(U.series, key)
        if np.all(np.isnan(out.east)) or np.all(np.isnan(out.north)):
            raise ScenarioError(key, f"{cat.label}: every current value over the operating area is a fill value "
                                     "(land or unknown)")
        source = f"{cat.label}:{names['u']},{names['v']}" + (f",{names['w']}" if names["w"] else "")
        reading = _reading(cat, names, U, V, rho, relative, z, opt, len(U.pieces)) + [out.note(given)]
        return GriddedCurrent(t=t, z=z, y=out.y, x=out.x, u=out.east, v=out.north, w=w, source=source,
                              reading=tuple(reading))


def _reading(cat, names, U, V, rho, relative, z, opt, n_files) -> list[str]:
    """The lines saying what was read and how (before the regrid line)."""
    files = [p.name for p in cat.files]
    lines = [f"file{'s' if len(files) > 1 else ''}: {_labels_text(np.array(files))}: "
             f"{', '.join(n for n in (names['u'], names['v'], names['w']) if n)}"]
    lines += [cat.notes[k] for k in ("grid",) if k in cat.notes]
    lines.append(_layout_text(U, V, rho, relative))
    fallen = [v for v in (U, V) if v.fallback]
    if fallen:
        names, many = ", ".join(v.name for v in fallen), len(fallen) > 1
        whats = [v.fallback[0] for v in fallen if v.fallback[0]]
        why = ", ".join(whats) if whats else f"{names} {'have none of their' if many else 'has none of its'} own"
        lines.append(f"coordinates: {why}: {names} {'are' if many else 'is'} {fallen[0].fallback[1]}")
    if U.s is not None:
        lines.append(f"levels: {U.s.s.size} terrain-following s levels (Vtransform {U.s.vtransform}) interpolated "
                     f"to {_depths_text(z)} below the free surface")
    elif U.z is not None:
        lines.append(f"levels: {z.size} of the file's {U.z.size} z levels: {_depths_text(z)}")
    lines += describe_times(U.series, opt.start, n_files)
    return lines


def _depths_text(z) -> str:
    return f"1 depth ({z[0]:g} m)" if z.size == 1 else f"{z.size} depths ({z[0]:g}..{z[-1]:g} m)"


def _layout_text(U, V, rho, relative) -> str:
    if rho is not None:
        where = f"on a C grid: averaged to the rho points ({rho.lat_name}/{rho.lon_name})"
    elif U.grid.dims == V.grid.dims:
        where = f"on the same nodes ({U.grid.lat_name}/{U.grid.lon_name})"
    else:
        where = "on different nodes: each interpolated from its own"
    if not relative:
        turn = "east/north components"
    elif not (rho or U.grid).curvilinear:
        turn = "grid-relative on a lon/lat grid (already east/north)"
    else:
        angle = _angle_variable(U.ds, (rho or U.grid).dims)
        turn = (f"grid-relative, turned to east/north by '{angle.name}'" if angle is not None
                else "grid-relative, turned to east/north by the grid's orientation from its lon/lat")
    return f"velocity: {turn}, {where}"


def _east_north_on_nodes(ctx, U, V, rho, relative):
    """([Part] of east and north (nt, nz, rows, cols), depths) from u and v on
    one set of nodes: their own (collocated) or, on a C grid, the rho points ``rho``."""
    if rho is None:
        grid = U.grid
        sel = ctx.cutout(grid)
        u, v = U.speed(sel, ctx), V.speed(sel, ctx)
        water = _water_on(ctx.cat, U, grid, sel)
        if water is not None:
            u = np.where(water, u, np.nan)
            v = np.where(water, v, np.nan)
    else:
        grid = rho
        sel = _interior(ctx.cutout(rho), rho, ctx)
        rows, cols = sel[rho.dims[0]], sel[rho.dims[1]]
        sel_u = {U.grid.dims[0]: rows, U.grid.dims[1]: np.arange(cols[0] - 1, cols[-1] + 1)}
        sel_v = {V.grid.dims[0]: np.arange(rows[0] - 1, rows[-1] + 1), V.grid.dims[1]: cols}
        u, v = _destagger(U.speed(sel_u, ctx), V.speed(sel_v, ctx), _water_on(ctx.cat, U, rho, sel))
    if relative and grid.curvilinear:
        ex, ey = _basis(ctx.cat, U, grid, sel, ctx.key)
        u, v = u * ex[0] + v * ey[0], u * ex[1] + v * ey[1]
    if U.s is not None:
        depth, floor = _s_depths(ctx, U, grid, sel)
        levels = ctx.levels
        if levels is None:
            levels = choose_levels(depth.reshape(depth.shape[:2] + (-1,)), _band(ctx, depth),
                                   floor.reshape(floor.shape[0], -1))
        u = _on_levels(u, depth, floor, levels)
        v = _on_levels(v, depth, floor, levels)
        z = np.asarray(levels, float)
    else:
        z = U.z_kept
        v = _align("v", v, V.z_kept, z)
    return [Part(grid, sel, u, v)], z


def _east_north_staggered(ctx, U, V, relative):
    """[Part] of u and v on different nodes without rho points (e.g. NEMO's U
    and V grids): each component, turned into an east/north vector by its own
    grid's axis, is a part of its own (the parts add up), and the depths."""
    z = U.z_kept
    parts = []
    for var, axis in ((U, 0), (V, 1)):
        if var.s is not None:
            raise ScenarioError(ctx.key, f"variable '{var.name}': terrain-following levels on a staggered grid "
                                         "without rho points (lat_rho/lon_rho) are not supported")
        sel = ctx.cutout(var.grid)
        data = var.speed(sel, ctx)
        water = _water_on(ctx.cat, var, var.grid, sel)
        if water is not None:
            data = np.where(water, data, np.nan)
        data = _align(var.name, data, var.z_kept, z)
        if relative and var.grid.curvilinear:
            e = _basis(ctx.cat, var, var.grid, sel, ctx.key)[axis]
            parts.append(Part(var.grid, sel, data * e[0], data * e[1]))
        else:
            zero = np.zeros_like(data)
            parts.append(Part(var.grid, sel, data, zero) if axis == 0 else Part(var.grid, sel, zero, data))
    return parts, z


def _vertical_part(ctx, W, z) -> Part:
    """w (positive down, m/s) on its nodes and the depth levels ``z``."""
    sel = ctx.cutout(W.grid)
    data = W.speed(sel, ctx) * _w_sign(W.pieces[0])
    if W.s is not None:
        depth, floor = _s_depths(ctx, W, W.grid, sel)
        data = _on_levels(data, depth, floor, z)
    else:
        data = _align("w", data, W.z_kept, z)
    return Part(W.grid, sel, data)


def _destagger(u, v, water):
    """u (..., R, C + 1) and v (..., R + 1, C) on the faces of a C grid's
    cells -> their averages (..., R, C) at the cell centres (rho points).
    At a water centre, a face without a value is a wall (no flow through it:
    0); centres that are land (``water`` False, or no face with a value) are NaN."""
    u_lo, u_hi = u[..., :, :-1], u[..., :, 1:]
    v_lo, v_hi = v[..., :-1, :], v[..., 1:, :]
    known = np.isfinite(u_lo) | np.isfinite(u_hi) | np.isfinite(v_lo) | np.isfinite(v_hi)
    if water is not None:
        known = known & water
    u_c = 0.5 * (np.nan_to_num(u_lo) + np.nan_to_num(u_hi))
    v_c = 0.5 * (np.nan_to_num(v_lo) + np.nan_to_num(v_hi))
    return np.where(known, u_c, np.nan), np.where(known, v_c, np.nan)


def _interior(sel, rho, ctx):
    """The rho window without the grid's outermost rows and columns (they lack
    a face on one side)."""
    ny, nx = rho.shape
    rows, cols = sel[rho.dims[0]], sel[rho.dims[1]]
    rows = rows[(rows >= 1) & (rows <= ny - 2)]
    cols = cols[(cols >= 1) & (cols <= nx - 2)]
    if rows.size == 0 or cols.size == 0:
        raise ScenarioError(ctx.key, f"{ctx.cat.label}: the operating area lies on the edge of the file's grid")
    return {rho.dims[0]: rows, rho.dims[1]: cols}


def _rho_grid(cat, U, V, key):
    """The rho (cell centre) grid of a ROMS/CROCO C grid: u on (Ny, Nx - 1)
    nodes and v on (Ny - 1, Nx) around lat_rho/lon_rho (Ny, Nx); else None."""
    ds = U.ds
    for lat_name, lon_name in _RHO_COORDS:
        if lat_name in ds.variables and lon_name in ds.variables:
            lat, lon = ds[lat_name], ds[lon_name]
            if lat.ndim != 2 or lat.dims != lon.dims:
                continue
            ny, nx = lat.shape
            if U.grid.shape == (ny, nx - 1) and V.grid.shape == (ny - 1, nx):
                grid = Horizontal(tuple(lat.dims), np.asarray(lat.values, float), np.asarray(lon.values, float),
                                  True, lat_name, lon_name)
                grid.check(key)
                return grid
    return None


def _basis(cat, var, grid, sel, key):
    """(e_x, e_y) at the window's nodes, each (2, rows, cols): from the file's
    ``angle`` on these nodes, else from the grid's lon/lat."""
    angle = _angle_variable(var.ds, grid.dims)
    if angle is not None:
        a = np.asarray(angle.isel({d: sel[d] for d in grid.dims}).transpose(*grid.dims).values, float)
        return basis_from_angle(a * _angle_factor(angle, key))
    iy, ix = sel[grid.dims[0]], sel[grid.dims[1]]
    ny, nx = grid.shape
    # one node more on each side, so the differences are central at the window's edge
    ry = np.arange(max(iy[0] - 1, 0), min(iy[-1] + 2, ny))
    rx = np.arange(max(ix[0] - 1, 0), min(ix[-1] + 2, nx))
    ex, ey = grid_basis(grid.lat[np.ix_(ry, rx)], grid.lon[np.ix_(ry, rx)])
    oy, ox = iy - ry[0], ix - rx[0]
    return ex[:, oy][:, :, ox], ey[:, oy][:, :, ox]


def _angle_variable(ds, dims):
    for name in ("angle", "ANGLE"):
        if name in ds.variables and tuple(ds[name].dims) == tuple(dims):
            return ds[name]
    for v in ds.data_vars.values():
        if str(v.attrs.get("standard_name", "")).startswith("grid_angle_of_rotation") and tuple(v.dims) == tuple(dims):
            return v
    return None


def _angle_factor(angle, key) -> float:
    """Radians per unit of the ``angle`` variable: its units, else radians
    unless the values exceed 2 pi (then degrees)."""
    units = str(angle.attrs.get("units", "")).strip()
    if units:
        f = convert_factor(units, "radian")
        if f is None:
            raise ScenarioError(key, f"grid angle '{angle.name}' has units '{units}'; expected radians or degrees")
        return f
    big = float(np.nanmax(np.abs(np.asarray(angle.values, float)))) if angle.size else 0.0
    return math.pi / 180.0 if big > 2 * math.pi + 1e-6 else 1.0


# --------------------------------------------------------------------------- variables


def _find_velocity(cat, u_var, v_var, w_var, key) -> dict:
    """Names of the u, v (and optional w) variables."""
    given = {"u": u_var or None, "v": v_var or None, "w": w_var or None}
    for comp, name in given.items():
        if name is not None and not cat.has(name):
            raise ScenarioError(key, f"no variable '{name}' (given for {comp}) in the file; it has: {cat.listing()}")
    found = dict(given)
    variables = cat.data_vars()
    by_sn = {}
    for n, v in variables.items():
        by_sn.setdefault(str(v.attrs.get("standard_name", "")).strip().lower(), n)
    for comp in ("u", "v", "w"):
        if found[comp] is None:
            for sn in STANDARD_NAMES[comp]:
                if sn in by_sn:
                    found[comp] = by_sn[sn]
                    break
    if found["u"] is None or found["v"] is None:
        pair = _grid_pair(variables)
        if pair is not None:
            found["u"] = found["u"] or pair[0]
            found["v"] = found["v"] or pair[1]
    if found["u"] is None or found["v"] is None:
        lower = {n.lower(): n for n in variables}
        for au, av, aw in ALIASES + GRID_ALIASES:
            if au in lower and av in lower:
                found["u"] = found["u"] or lower[au]
                found["v"] = found["v"] or lower[av]
                if found["w"] is None and aw and aw in lower:
                    found["w"] = lower[aw]
                break
    if found["u"] is None or found["v"] is None:
        raise ScenarioError(key, "no current variables found (by CF standard name eastward_/northward_ or "
                                 "x_/y_sea_water_velocity, or as uo/vo, water_u/water_v, u/v, u_sur/v_sur, "
                                 f"vozocrtx/vomecrty); the file has: {cat.listing()}. Name them with u_var and v_var")
    return found


def _grid_pair(variables):
    """(u, v) names of the best pair of grid-relative standard names
    (x_/y_ with the same rest), full-depth ones before surface and
    depth-mean ones; or None."""
    families = {}
    for n, v in variables.items():
        sn = str(v.attrs.get("standard_name", "")).strip().lower()
        m = _GRID_SN.search(sn)
        if not m:
            continue
        family = re.sub(r"_at_[uv]_location$", "", sn[:m.start(1)] + "*" + sn[m.end(1):])
        families.setdefault(family, {}).setdefault(m.group(1), n)
    ranked = sorted((("surface" in f) + 2 * ("barotropic" in f), f) for f, c in families.items() if len(c) == 2)
    if not ranked:
        return None
    pair = families[ranked[0][1]]
    return pair["x"], pair["y"]


def _is_grid_relative(cat, names, components, key) -> bool:
    """Whether u and v are along the grid's axes (to be rotated)."""
    if components != "auto":
        return components == "grid"
    variables = cat.data_vars()
    grid_names = {a.lower() for pair in GRID_ALIASES for a in pair[:2]}
    kinds = []
    for comp in ("u", "v"):
        name = names[comp]
        da = variables.get(name)
        sn = str(da.attrs.get("standard_name", "")).strip().lower() if da is not None else ""
        if sn.startswith(("eastward", "northward", "surface_eastward", "surface_northward",
                          "baroclinic_eastward", "baroclinic_northward", "barotropic_eastward",
                          "barotropic_northward")):
            kinds.append(False)
        elif _GRID_SN.search(sn):
            kinds.append(True)
        else:
            kinds.append(name.lower() in grid_names)
    if kinds[0] != kinds[1]:
        raise ScenarioError(key, f"'{names['u']}' and '{names['v']}' are not both east/north nor both "
                                 "grid-relative; set components = \"east-north\" or \"grid\"")
    return kinds[0]


@dataclass
class _Var:
    """One variable over its files: the horizontal grid, the time series
    joined over the files, and the vertical axis (z levels or s levels)."""

    name: str
    pieces: list  # DataArrays, one per file, size-1 extra dims dropped
    ds: object  # the first file's dataset (for h, zeta, angle, mask)
    grid: Horizontal
    tdim: str | None
    series: object  # models.nctime.Series, or None without a time axis
    zdim: str | None
    z: np.ndarray | None  # all z levels (m, positive down), file order
    s: SCoordinate | None
    band: tuple | None  # the depths (m) to keep z levels for (and the nearest level beyond each end)
    fallback: tuple | None = None  # (what was wrong with its own coordinates or None: none, where it is read)

    @classmethod
    def of(cls, cat, name, key, start, band=None, static=False) -> "_Var":
        """The variable ``name`` over its files (``static``: a field that does
        not change, such as ``h``, read from the first file holding it)."""
        pieces = cat.pieces(name)[:1] if static else cat.pieces(name)
        path0, ds0 = pieces[0]
        da0, grid, fallback = _grid_of(ds0, cat.array(ds0, name), key)
        s = find_s_coordinate(ds0, da0, key)
        if s is not None:
            zdim, z = s.dim, None
        else:
            zdim, z = _depth_axis(ds0, da0, grid, key)
        arrays, axes = [], []
        for path, ds in pieces:
            da = da0 if path is path0 else _same_grid(ds, cat.array(ds, name), grid, path, key)
            axis = time_axis(ds, da, key)
            if da.ndim and any(da.sizes[d] == 0 for d in da.dims):
                raise ScenarioError(key, f"{path.name}: variable '{name}' is empty (a dimension of size 0)")
            tdim = None if axis is None else axis.dim
            other = [d for d in da.dims if d not in grid.dims and d not in (tdim, zdim)]
            for d in other:
                if da.sizes[d] != 1:
                    raise ScenarioError(key, f"{path.name}: variable '{name}' has a dimension '{d}' of size "
                                             f"{da.sizes[d]} that is neither time, depth, latitude nor longitude")
            arrays.append(da.isel({d: 0 for d in other}))
            axes.append(axis)
        if len({None if a is None else a.dim for a in axes}) > 1:
            raise ScenarioError(key, f"variable '{name}' has a time axis in some files and not in others")
        if axes[0] is None and len(arrays) > 1:
            raise ScenarioError(key, f"variable '{name}' is in {len(arrays)} files but has no time axis to join "
                                     "them along")
        series = None if axes[0] is None else join([(p, a) for (p, _), a in zip(pieces, axes)], start, name, key)
        if z is not None and band is not None:
            _warn_far_levels(z, band, name, key)
        return cls(name, arrays, ds0, grid, None if axes[0] is None else axes[0].dim, series, zdim, z, s, band,
                   fallback)

    @property
    def nt(self) -> int:
        return 1 if self.series is None else self.series.t.size

    @property
    def z_order(self):
        return None if self.z is None else _depth_selection(self.z, self.band)

    @property
    def z_kept(self) -> np.ndarray:
        """The z levels read (m, increasing); [0] without a depth axis."""
        return np.array([0.0]) if self.z is None else self.z[self.z_order]

    def read(self, sel) -> np.ndarray:
        """The window ``sel`` as (nt, nk, rows, cols) float64 in the file's
        units, fills NaN, times sorted, z levels sorted (all s levels, surface
        first)."""
        parts = []
        for da in self.pieces:
            isel = {d: idx for d, idx in sel.items() if d in da.dims}
            if self.zdim is not None:
                isel[self.zdim] = self.z_order if self.z is not None else np.argsort(-self.s.s, kind="stable")
            order = [d for d in (self.tdim, self.zdim) if d is not None] + list(self.grid.dims)
            data = _masked_values(da.isel(isel).transpose(*order))
            if self.tdim is None:
                data = data[None]
            if self.zdim is None:
                data = data[:, None]
            parts.append(data)
        data = np.concatenate(parts, axis=0)
        return data if self.series is None else data[self.series.pick]

    def speed(self, sel, ctx) -> np.ndarray:
        """The window in m/s, with +-inf and implausible values NaN (warned)."""
        data = self.read(sel) * _speed_factor(self.pieces[0], ctx.key, self.name)
        _drop_implausible(data, self.name, ctx.key)
        return data


def _grid_of(ds, da, key):
    """(``da``, its horizontal layout, fallback): fallback is None when ``da``
    has good coordinates of its own, else (what is wrong with them, how it is
    read instead). A variable whose own coordinates are missing, constant
    (placeholders) or all fill values is read on the rho grid
    (``lat_rho``/``lon_rho``): at the rho nodes when it has the rho grid's
    shape (its dimensions renamed to the rho grid's, so that the rho grid's
    angle and mask apply), at the mid-points of the rho nodes when it has a
    staggered (u or v) shape."""
    own = any(is_lat(c) or is_lon(c) for c in candidates(ds, da))
    grid = Horizontal.of(ds, da, key, check=False) if own or da.ndim < 2 else None
    problem = None if grid is None else grid.degenerate()
    if grid is not None and (problem is None or problem[1] is None):
        grid.check(key)  # raises what no placeholder explains (latitudes beyond 90)
        return da, grid, None
    found = _on_rho_grid(ds, da, key) if da.ndim >= 2 else None
    if found is None:
        if grid is not None:
            grid.check(key)  # raises the placeholder's problem
        Horizontal.of(ds, da, key)  # raises: no coordinates
    renamed, rho, how = found
    return renamed, rho, (problem[1] if problem else None, how)


def _on_rho_grid(ds, da, key):
    """(``da`` on the rho dims, the rho layout, how) when ``da``'s horizontal
    shape fits a rho grid of the file, else None."""
    ydim, xdim = da.dims[-2], da.dims[-1]
    ny, nx = da.sizes[ydim], da.sizes[xdim]
    for lat_name, lon_name in _RHO_COORDS:
        if lat_name not in ds.variables or lon_name not in ds.variables or ds[lat_name].ndim != 2:
            continue
        rho = Horizontal(tuple(ds[lat_name].dims), np.asarray(ds[lat_name].values, float),
                         np.asarray(ds[lon_name].values, float), True, lat_name, lon_name)
        lat, lon = rho.lat, rho.lon
        if lat.shape == (ny, nx):
            rho.check(key)
            if (ydim, xdim) != rho.dims:
                da = da.rename({ydim: rho.dims[0], xdim: rho.dims[1]})
            return da, rho, f"on the rho grid's shape ({ny} x {nx}), read at {lat_name}/{lon_name}"
        if lat.shape in ((ny, nx + 1), (ny + 1, nx)):
            rho.check(key)
            if lat.shape == (ny, nx + 1):
                lat, lon = 0.5 * (lat[:, 1:] + lat[:, :-1]), _mid_lon(lon[:, :-1], lon[:, 1:])
            else:
                lat, lon = 0.5 * (lat[1:] + lat[:-1]), _mid_lon(lon[:-1], lon[1:])
            grid = Horizontal((ydim, xdim), lat, lon, True, f"{lat_name} (mid-points)", f"{lon_name} (mid-points)")
            return da, grid, f"between the rho nodes, read at the mid-points of {lat_name}/{lon_name}"
    return None


def _mid_lon(a, b):
    """Mid-points of two longitude arrays (degrees), right across the seam too."""
    return a + 0.5 * (np.mod(b - a + 180.0, 360.0) - 180.0)


def _same_grid(ds, da, ref, path, key):
    """``da`` of a further file (on the first file's dims), checked to be on the first file's grid ``ref``."""
    da, grid, _ = _grid_of(ds, da, key)
    if grid.shape != ref.shape or not (np.allclose(grid.lat, ref.lat, equal_nan=True)
                                       and np.allclose(grid.lon, ref.lon, equal_nan=True)):
        raise ScenarioError(key, f"{path.name}: variable '{da.name}' is on a different grid from the first file's")
    return da


def _same_times(a, b, comp, key):
    ta = None if a.series is None else a.series.t
    tb = None if b.series is None else b.series.t
    if (ta is None) != (tb is None) or (ta is not None and (ta.shape != tb.shape or not np.allclose(ta, tb))):
        raise ScenarioError(key, f"the {comp} variable '{b.name}' has a different time axis from u ('{a.name}')")


def _drop_implausible(data, name, key) -> None:
    """Set +-inf and speeds over MAX_PLAUSIBLE_SPEED to NaN, in place, with a warning."""
    with np.errstate(invalid="ignore"):
        bad = np.isinf(data) | (np.abs(data) > MAX_PLAUSIBLE_SPEED)
    n = int(bad.sum())
    if n:
        data[bad] = np.nan
        warnings.warn(f"{key}: {n} value(s) of '{name}' are infinite or above {MAX_PLAUSIBLE_SPEED:g} m/s "
                      "(undeclared fill values?); they are treated as missing (no current known there)",
                      stacklevel=4)


def _water_on(cat, var, grid, sel):
    """Water (True) / land (False) of the window's nodes from a 2-D mask
    variable on the same nodes, or None when the file has none."""
    mask = _mask_variable(var.ds, grid.dims)
    if mask is None:
        return None
    values = np.asarray(mask.isel({d: sel[d] for d in grid.dims}).transpose(*grid.dims).values, float)
    return _water_from_mask(mask, values)


def _mask_variable(ds, dims=None):
    """A 2-D land/sea mask variable (ROMS ``mask_rho``, NEMO ``tmask``, CF
    ``sea_binary_mask``/``land_binary_mask``...) on ``dims``, or on any two
    dims when ``dims`` is None; by name priority (``mask_rho`` first); or None."""
    def fits(v):
        return v.ndim == 2 and (dims is None or tuple(v.dims) == tuple(dims))

    lower = {str(n).lower(): n for n in ds.variables}
    for name in _MASK_NAMES:
        n = lower.get(name)
        if n is not None and fits(ds[n]):
            return ds[n]
    for v in ds.data_vars.values():
        if str(v.attrs.get("standard_name", "")).lower() in ("sea_binary_mask", "land_binary_mask") and fits(v):
            return v
    return None


def _water_from_mask(mask, values) -> np.ndarray:
    land_is_one = (str(mask.name).lower() in _LAND_IS_ONE
                   or str(mask.attrs.get("standard_name", "")).lower() == "land_binary_mask")
    with np.errstate(invalid="ignore"):
        return (values < 0.5) if land_is_one else (values >= 0.5)


# --------------------------------------------------------------------------- vertical


def _depth_axis(ds, da, grid, key):
    """(dim, depth m positive down) of ``da``'s z-level axis, or (None, None)."""
    for c in candidates(ds, da):
        if c.ndim != 1 or c.dims[0] in grid.dims:
            continue
        sn, name, units = attr(c, "standard_name"), str(c.name).lower(), str(c.attrs.get("units", "")).strip()
        is_z = (attr(c, "axis") == "z" or attr(c, "cartesian_axis") == "z" or sn in ("depth", "height", "altitude")
                or name in _DEPTH_NAMES or attr(c, "positive") in ("up", "down"))
        if not is_z or c.dims[0] not in da.dims:
            continue
        if c.size == 0:
            raise ScenarioError(key, f"depth axis '{c.name}' is empty")
        vals = np.asarray(c.values, float) * _length_factor(units, c.name, key)
        positive = attr(c, "positive")
        if positive == "up" or (not positive and sn in ("height", "altitude")):
            vals = -vals
        elif not positive and vals.size and np.all(vals <= 0) and np.any(vals < 0):
            vals = -vals  # heights below the surface written as negative numbers
        if not np.all(np.isfinite(vals)):
            raise ScenarioError(key, f"depth axis '{c.name}' has missing values")
        return c.dims[0], vals
    return None, None


def _depth_selection(z, band):
    """Indices of the z levels to read, by increasing depth (repeats
    dropped): those inside ``band`` (m) and the nearest one beyond each end;
    all without a band."""
    order = np.argsort(z, kind="stable")
    zs = z[order]
    if zs.size > 1 and np.any(np.diff(zs) <= 0):
        keep = np.concatenate([[True], np.diff(zs) > 0])
        order, zs = order[keep], zs[keep]
    if band is not None and zs.size > 1:
        lo, hi = float(min(band)), float(max(band))
        i0 = max(0, int(np.searchsorted(zs, lo, side="right")) - 1)
        i1 = min(zs.size - 1, int(np.searchsorted(zs, hi, side="left")))
        order = order[i0:i1 + 1]
    return order


def _warn_far_levels(z, band, name, key):
    """Warn when every level of a multi-level file lies outside the depth band."""
    lo, hi = float(min(band)), float(max(band))
    zmin, zmax = float(np.min(z)), float(np.max(z))
    if z.size > 1 and (zmin > hi + 1.0 or zmax < lo - 1.0):
        side = "below" if zmin > hi else "above"
        warnings.warn(f"{key}: every depth level of '{name}' ({zmin:g}..{zmax:g} m) lies {side} the area's depth "
                      f"band ({lo:g}..{hi:g} m); the nearest level holds there (check the depth axis' units and "
                      "sign)", stacklevel=5)


def _band(ctx, depth):
    """The depth band levels must cover: the scenario's, else the water column's."""
    if ctx.depth_range is not None:
        return tuple(ctx.depth_range)
    return 0.0, float(np.nanmax(depth)) if np.isfinite(depth).any() else 0.0


def _s_depths(ctx, var, grid, sel):
    """Depths (nt, ns, rows, cols) of ``var``'s s levels (surface first) at
    the window's nodes, and the sea floor depth (nt, rows, cols), m."""
    s = var.s
    h_var = _Var.of(ctx.cat, s.h_name, ctx.key, None, static=True)
    if h_var.grid.dims != grid.dims:
        raise ScenarioError(ctx.key, f"the bathymetry '{s.h_name}' is not on the nodes of '{var.name}'")
    h = h_var.read(sel)[0, 0] * _length_factor(str(h_var.pieces[0].attrs.get("units", "m")), s.h_name, ctx.key)
    zeta = None
    if s.zeta_name is not None and ctx.cat.has(s.zeta_name):
        z_var = _Var.of(ctx.cat, s.zeta_name, ctx.key, ctx.start)
        if z_var.grid.dims == grid.dims:
            _same_times(var, z_var, "free surface", ctx.key)
            zeta = z_var.read(sel)[:, 0]
            zeta = np.where(np.isfinite(zeta), zeta, 0.0)
    shape = h.shape
    order = np.argsort(-s.s, kind="stable")
    sc = SCoordinate(s.dim, s.s[order], s.C[order], s.hc, s.vtransform, s.h_name, s.zeta_name)
    with np.errstate(invalid="ignore"):
        h = np.where(h > 0, h, np.nan)  # a column without water depth is unknown
    depth = sc.depths(h.ravel(), None if zeta is None else zeta.reshape(zeta.shape[0], -1))
    depth = depth.reshape(depth.shape[:2] + shape)
    floor = h[None] + (0.0 if zeta is None else zeta)
    return depth, floor


def _on_levels(values, depth, floor, levels):
    """(nt, ns, rows, cols) on s levels -> (nt, L, rows, cols) on fixed depths."""
    nt, ns = values.shape[:2]
    shape = values.shape[2:]
    depth = np.broadcast_to(depth, (nt, ns) + shape)
    floor = np.broadcast_to(floor, (nt,) + shape)
    out = to_levels(values.reshape(nt, ns, -1), depth.reshape(nt, ns, -1), levels, floor.reshape(nt, -1))
    return out.reshape((nt, len(levels)) + shape)


def _align(comp, values, z_here, z_ref):
    """Values on the depths ``z_here`` brought onto ``z_ref`` (linear; a
    single level holds at every depth)."""
    if z_here.shape == z_ref.shape and np.allclose(z_here, z_ref):
        return values
    if z_here.size == 1:
        return np.repeat(values, z_ref.size, axis=1)
    idx = np.clip(np.searchsorted(z_here, z_ref, side="right") - 1, 0, z_here.size - 2)
    f = np.clip((z_ref - z_here[idx]) / (z_here[idx + 1] - z_here[idx]), 0.0, 1.0)
    return lerp(values[:, idx], values[:, idx + 1], f[None, :, None, None])


def _w_sign(da) -> float:
    """-1 when the vertical velocity is upward (CF's convention, ROMS's w),
    +1 when it is already positive down."""
    sn, positive = attr(da, "standard_name"), attr(da, "positive")
    if positive == "down" or sn.startswith("downward"):
        return 1.0
    return -1.0


# --------------------------------------------------------------------------- units and values


def _speed_factor(da, key, name) -> float:
    units = str(da.attrs.get("units", "")).strip()
    if not units:
        return 1.0
    f = convert_factor(units, "m s-1")
    if f is None:
        raise ScenarioError(key, f"variable '{name}' has units '{units}'; expected a speed such as m s-1, m/sec, "
                                 "cm/s or knots")
    return f


def _length_factor(units, name, key) -> float:
    """Metres per unit of a depth (a length; decibars taken as metres)."""
    units = str(units).strip()
    if not units or units.lower() in ("level", "levels", "1"):
        return 1.0
    f = convert_factor(units, "m")
    if f is not None:
        return f
    if convert_factor(units, "dbar") is not None:
        return convert_factor(units, "dbar")  # 1 dbar of sea water is about 1 m
    raise ScenarioError(key, f"depth '{name}' has units '{units}'; expected a length such as m")


def _masked_values(da) -> np.ndarray:
    """Values as float64 with every fill, missing and out-of-valid-range value NaN."""
    data = np.array(da.values, dtype=float)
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


# --------------------------------------------------------------------------- 2-D fields and masks


def load_field_2d(path, *, frame, x_range, y_range, names, key, var=None, margin_m=2000.0,
                  resolution_m=None):
    """Read one horizontal field (e.g. bathymetry) from NetCDF onto a regular
    local grid.

    ``path``: a file, or a list of files and patterns (the first file holding
    the variable is read). ``var``: the variable name, or None to take the
    first of ``names`` found (case-insensitive). Extra dimensions must have
    size 1. Returns ``(x, y, values, info)``: node coordinates (m), the (ny,
    nx) values in the file's units (NaN for fill values and outside the
    file's coverage) and a dict with ``name``, ``attrs``, ``standard_name``
    and ``file`` of the variable.
    """
    x_range, y_range = _box(x_range, y_range)
    with ExitStack() as stack:
        cat = Catalogue.open(path, key, stack)
        with plain_errors(cat, key):
            name = _pick_variable(cat, var, names, key, "field")
            file, ds = cat.pieces(name)[0]
            file = cat.origin(file, name)
            da, grid = _field_2d(ds, name, key)
            sel = cutout(grid, frame, x_range, y_range, margin_m, file.name, key)
            res = start_resolution(grid, frame, x_range, y_range, resolution_m, key)
            check_coverage(grid, frame, x_range, y_range, res, file.name, key)
            target = Target(frame, x_range, y_range, res, 1, key, file.name, explicit=resolution_m is not None)
            data = _masked_values(da.isel(sel).transpose(*grid.dims))
            values = target.weights(Part(grid, sel, data)).apply(data)
            info = {"name": name, "attrs": dict(da.attrs), "standard_name": str(da.attrs.get("standard_name", "")),
                    "file": file}
    return target.x, target.y, values, info


def load_water_map(path, *, frame, qx, qy, key, margin_m=2000.0):
    """The file's land/sea mask at the local points (``qx``, ``qy`` m, any
    shape): the fraction of water (0 land .. 1 water, interpolated between
    the mask's nodes), NaN outside the file. None when the file has no mask
    variable (``mask_rho``, ``mask``, ``tmask``, CF ``sea_binary_mask`` /
    ``land_binary_mask``...)."""
    qx = np.asarray(qx, float)
    qy = np.asarray(qy, float)
    with ExitStack() as stack:
        cat = Catalogue.open(path, key, stack)
        with plain_errors(cat, key):
            for file, ds in zip(cat.files, cat.datasets):
                mask = _mask_variable(ds)
                if mask is not None:
                    da, grid = _field_2d(ds, mask.name, key)
                    x_range = (float(qx.min()), float(qx.max()))
                    y_range = (float(qy.min()), float(qy.max()))
                    sel = cutout(grid, frame, x_range, y_range, margin_m, file.name, key)
                    values = np.asarray(da.isel(sel).transpose(*grid.dims).values, float)
                    water = np.where(np.isfinite(values), _water_from_mask(da, values), np.nan).astype(float)
                    qlat, qlon = frame.to_geo(qx, qy)
                    return interpolation_weights(grid, sel, frame, qlat, qlon, key, file.name).apply(water)
    return None


def _field_2d(ds, name, key):
    da = ds[name]
    grid = Horizontal.of(ds, da, key)
    extra = [d for d in da.dims if d not in grid.dims]
    for d in extra:
        if da.sizes[d] != 1:
            raise ScenarioError(key, f"variable '{name}' has an extra dimension '{d}' of size {da.sizes[d]}")
    return da.isel({d: 0 for d in extra}), grid


def _pick_variable(cat, var, names, key, what):
    if var:
        if not cat.has(var):
            raise ScenarioError(key, f"no variable '{var}' in the file; it has: {cat.listing()}")
        return var
    lower = {n.lower(): n for n in cat.data_vars()}
    for n in names:
        if n.lower() in lower:
            return lower[n.lower()]
    raise ScenarioError(key, f"no {what} variable found (tried {', '.join(names)}); the file has: {cat.listing()}")


def _box(x_range, y_range):
    return (float(min(x_range)), float(max(x_range))), (float(min(y_range)), float(max(y_range)))
