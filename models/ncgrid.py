"""Horizontal grids of gridded ocean files, and interpolation from them.

A variable's horizontal layout (:class:`Horizontal`) is either rectilinear
(1-D latitude and longitude on two dimensions) or curvilinear (2-D latitude
and longitude on the same two dimensions, e.g. ROMS ``lat_rho``/``lon_rho`` or
NEMO ``nav_lat``/``nav_lon``). For both this module gives

- the window of file nodes that covers an operating box (:meth:`Horizontal.window`;
  on curvilinear grids every cell that touches the box, plus one ring of cells
  around it, so that a box smaller than one cell of a coarse grid still gets
  the nodes around it);
- interpolation weights from the window's nodes to query points
  (:func:`interpolation_weights`): bilinear in longitude/latitude on
  rectilinear grids, linear on a Delaunay triangulation of the nodes in the
  local metric frame on curvilinear ones. Weights are a sparse matrix without
  its zero entries, so a node with zero weight never turns a value into NaN,
  while a NaN node with a positive weight does (unknown stays unknown);
- the orientation of the grid's axes (:func:`grid_basis`), to turn
  grid-relative velocity components into east/north ones.

Angles are radians, distances metres, longitudes degrees in any convention
(compared after :func:`wrap`). Bad input raises
:class:`models.scenario.ScenarioError` naming the scenario key ``key``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.errors import ScenarioError

__all__ = ["Horizontal", "Weights", "interpolation_weights", "grid_basis", "wrap", "local_grid", "local_grid_shape", "regrid_regular",
           "box_perimeter"]

_LAT_NAMES = ("lat", "latitude", "nav_lat", "lat_rho", "lat_u", "lat_v", "y", "yc", "ylat", "geolat_c", "geolat_t",
              "yu_ocean", "yt_ocean", "nav_lat_rho", "nav_lat_u", "nav_lat_v")
_LON_NAMES = ("lon", "longitude", "nav_lon", "lon_rho", "lon_u", "lon_v", "x", "xc", "xlon", "long", "geolon_c",
              "geolon_t", "xu_ocean", "xt_ocean", "nav_lon_rho", "nav_lon_u", "nav_lon_v")
_LAT_UNITS = ("degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn")
_LON_UNITS = ("degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese")
_DEG_UNITS = ("", "degrees", "degree", "deg")
_EARTH_RADIUS_M = 6_371_000.0
_ROWS_PER_BLOCK = 512
_TINY_WEIGHT = 1e-9  # interpolation weights below this are round-off (a point on a cell's edge or node)  # curvilinear windows are searched in blocks of rows (bounded memory)


def wrap(lon, centre):
    """Longitudes (degrees) mapped into (centre - 180, centre + 180]."""
    return centre + np.mod(np.asarray(lon, float) - centre + 180.0, 360.0) - 180.0


def _attr(da, name) -> str:
    return str(da.attrs.get(name, "")).strip().lower()


def is_lat(c) -> bool:
    """Whether the coordinate array ``c`` (xarray) is a latitude."""
    units = _attr(c, "units")
    return (_attr(c, "standard_name") == "latitude" or units in _LAT_UNITS
            or (units in _DEG_UNITS and (_attr(c, "axis") == "y" or str(c.name).lower() in _LAT_NAMES)))


def is_lon(c) -> bool:
    """Whether the coordinate array ``c`` (xarray) is a longitude."""
    units = _attr(c, "units")
    return (_attr(c, "standard_name") == "longitude" or units in _LON_UNITS
            or (units in _DEG_UNITS and (_attr(c, "axis") == "x" or str(c.name).lower() in _LON_NAMES)))


def candidates(ds, da):
    """Coordinate-like arrays of ``ds`` whose dims are a subset of ``da``'s:
    its coordinates, its dimensions' variables, those its ``coordinates``
    attribute names, then every other variable of the file that looks like a
    latitude or longitude (e.g. MOM's ``geolat_c`` stored as a data variable)."""
    names = list(da.coords) + [d for d in da.dims if d in ds.variables]
    names += [str(c).strip() for c in str(da.attrs.get("coordinates", "")).split()]
    names += list(ds.coords)
    names += [n for n in ds.data_vars if is_lat(ds[n]) or is_lon(ds[n])]
    seen, out = set(), []
    for n in names:
        if n in seen or n not in ds.variables:
            continue
        seen.add(n)
        c = ds[n]
        if c.ndim >= 1 and set(c.dims) <= set(da.dims):
            out.append(c)
    return out


@dataclass
class Horizontal:
    """The longitude/latitude layout of one variable.

    dims : (ydim, xdim), the variable's horizontal dimensions (for curvilinear
        grids in the order of the 2-D coordinate arrays).
    lat, lon : (ny,), (nx,) for rectilinear grids; (ny, nx) for curvilinear.
    """

    dims: tuple
    lat: np.ndarray
    lon: np.ndarray
    curvilinear: bool
    lat_name: str
    lon_name: str

    @classmethod
    def of(cls, ds, da, key, check: bool = True) -> "Horizontal":
        """The layout of ``da`` in ``ds``: 2-D latitude/longitude arrays when
        the file has them (the true node positions), else 1-D ones; checked
        (:meth:`check`) unless ``check`` is False."""
        cands = candidates(ds, da)
        lats = [c for c in cands if is_lat(c)]
        lons = [c for c in cands if is_lon(c)]
        grid = None
        for lat in lats:
            for lon in lons:
                if grid is None and lat.ndim == 2 and lon.ndim == 2 and lat.dims == lon.dims:
                    grid = cls(tuple(lat.dims), _coords(lat), _coords(lon), True, str(lat.name), str(lon.name))
        for lat in lats:
            for lon in lons:
                if grid is None and lat.ndim == 1 and lon.ndim == 1 and lat.dims != lon.dims:
                    grid = cls((lat.dims[0], lon.dims[0]), _coords(lat), _coords(lon), False, str(lat.name),
                               str(lon.name))
        if grid is None:
            found = ", ".join(f"{c.name}{tuple(c.dims)}" for c in cands) or "none"
            raise ScenarioError(key, f"variable '{da.name}' has no latitude/longitude coordinates "
                                     f"(dims {tuple(da.dims)}; coordinates found: {found})")
        if check:
            grid.check(key)
        return grid

    def check(self, key) -> None:
        """Refuse coordinates no real grid has (:meth:`degenerate`)."""
        problem = self.degenerate()
        if problem is not None:
            raise ScenarioError(key, problem[0])

    def degenerate(self):
        """None for usable coordinates, else ``(message, placeholder)``:
        empty arrays or latitudes beyond +-90 (``placeholder`` None), or
        coordinates a tool wrote as placeholders (``placeholder`` a short
        text): every node at one latitude or longitude (e.g. an all-zero
        ``lat_u``), or no valid value at all."""
        for name, values, what in ((self.lat_name, self.lat, "latitude"), (self.lon_name, self.lon, "longitude")):
            if values.size == 0:
                return f"{what} '{name}' is empty", None
            finite = values[np.isfinite(values)]
            if finite.size == 0:
                return f"{what} '{name}' has no valid values", f"'{name}' has no valid values"
            if what == "latitude" and np.abs(finite).max() > 90.0:
                return (f"latitude '{name}' has values beyond +-90 degrees ({finite.min():g}..{finite.max():g})",
                        None)
            if finite.size > 1 and finite.min() == finite.max():
                return (f"{what} '{name}' has the same value ({finite[0]:g}) at every node: the file's coordinates "
                        "are missing or broken", f"'{name}' is constant ({finite[0]:g})")
        return None

    @property
    def shape(self) -> tuple[int, int]:
        return self.lat.shape if self.curvilinear else (self.lat.size, self.lon.size)

    def bounds(self, centre):
        """(lat min, lat max, lon min, lon max) of the nodes, longitudes wrapped around ``centre``."""
        lon = wrap(self.lon, centre)
        return (float(np.nanmin(self.lat)), float(np.nanmax(self.lat)),
                float(np.nanmin(lon)), float(np.nanmax(lon)))

    def spacing_m(self, centre) -> float:
        """The finest node spacing (m), roughly."""
        coslat = max(math.cos(math.radians(float(np.nanmean(self.lat)))), 0.05)
        if not self.curvilinear:
            dl = np.abs(np.diff(np.sort(self.lat)))
            dn = np.abs(np.diff(np.sort(wrap(self.lon, centre))))
            dl, dn = dl[dl > 0], dn[dn > 0]
            cands = [dl.min() * 111_320.0] if dl.size else []
            cands += [dn.min() * 111_320.0 * coslat] if dn.size else []
        else:
            lon = wrap(self.lon, centre)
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
        """isel indexers (ascending index arrays per dim) of the nodes
        covering the box (degrees; longitudes around ``centre``).

        Rectilinear: the nodes inside plus one beyond each side (sorted by
        value, duplicates dropped). Curvilinear: the nodes of every cell whose
        bounding box meets the box, plus one ring of nodes around them. Empty
        arrays when the box misses the grid."""
        if not self.curvilinear:
            return {self.dims[0]: _axis_window(self.lat, lat_lo, lat_hi),
                    self.dims[1]: _axis_window(wrap(self.lon, centre), lon_lo, lon_hi)}
        ny, nx = self.lat.shape
        empty = {self.dims[0]: np.array([], int), self.dims[1]: np.array([], int)}
        if ny < 2 or nx < 2:
            return empty
        rows, cols = [], []
        for r0 in range(0, ny - 1, _ROWS_PER_BLOCK):
            r1 = min(r0 + _ROWS_PER_BLOCK, ny - 1) + 1  # nodes r0..r1-1 span cells r0..r1-2
            lat = self.lat[r0:r1]
            lon = wrap(self.lon[r0:r1], centre)
            with np.errstate(invalid="ignore"):
                lat_min, lat_max = _cell_extremes(lat)
                lon_min, lon_max = _cell_extremes(lon)
                hit = ((lat_max >= lat_lo) & (lat_min <= lat_hi) & (lon_max >= lon_lo) & (lon_min <= lon_hi)
                       & (lon_max - lon_min < 180.0))  # a cell across the far-side seam spans ~360 degrees
            j, i = np.nonzero(hit)
            rows.append(j + r0)
            cols.append(i)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        if rows.size == 0:
            return empty
        # cells (j, i) have nodes j..j+1, i..i+1; one more ring of nodes around them
        j0, j1 = max(rows.min() - 1, 0), min(rows.max() + 2, ny - 1)
        i0, i1 = max(cols.min() - 1, 0), min(cols.max() + 2, nx - 1)
        return {self.dims[0]: np.arange(j0, j1 + 1), self.dims[1]: np.arange(i0, i1 + 1)}

    def window_coords(self, sel) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) of the window's nodes, each (rows, cols)."""
        iy, ix = sel[self.dims[0]], sel[self.dims[1]]
        if self.curvilinear:
            return self.lat[np.ix_(iy, ix)], self.lon[np.ix_(iy, ix)]
        lat, lon = np.meshgrid(self.lat[iy], self.lon[ix], indexing="ij")
        return lat, lon


def _coords(c) -> np.ndarray:
    return np.asarray(c.values, float)


def _cell_extremes(a):
    """Per-cell (min, max) over the four corner nodes of ``a`` (rows, cols),
    ignoring NaN corners; (rows - 1, cols - 1) each."""
    lo = np.fmin(np.fmin(a[:-1, :-1], a[1:, :-1]), np.fmin(a[:-1, 1:], a[1:, 1:]))
    hi = np.fmax(np.fmax(a[:-1, :-1], a[1:, :-1]), np.fmax(a[:-1, 1:], a[1:, 1:]))
    return lo, hi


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


# --------------------------------------------------------------------------- interpolation


@dataclass(frozen=True)
class Weights:
    """Interpolation from the N nodes of a window to Q query points:
    ``matrix`` is a (Q, N) sparse matrix holding only positive weights;
    ``shape`` is the query points' shape. A query point outside the nodes
    has an empty row and gives NaN."""

    matrix: object
    covered: np.ndarray  # (Q,) bool
    shape: tuple

    def apply(self, data) -> np.ndarray:
        """``data`` (..., rows, cols) on the window's nodes -> (..., *shape).
        A value is NaN where a node with a positive weight is NaN, or outside."""
        data = np.asarray(data, float)
        lead = data.shape[:-2]
        flat = data.reshape((-1, data.shape[-2] * data.shape[-1])).T  # (N, L)
        out = np.asarray(self.matrix @ flat)  # (Q, L)
        out[~self.covered] = np.nan
        return np.moveaxis(out, -1, 0).reshape(lead + self.shape)


def interpolation_weights(grid: Horizontal, sel, frame, qlat, qlon, key, file_name="") -> Weights:
    """Weights from the window ``sel`` of ``grid`` to the query points
    (``qlat``, ``qlon`` degrees, any shape): bilinear in longitude/latitude on
    a rectilinear grid; linear on a Delaunay triangulation of the window's
    nodes in the local frame (``frame``, m) on a curvilinear one."""
    qlat = np.asarray(qlat, float)
    qlon = np.asarray(qlon, float)
    shape = qlat.shape
    ny, nx = len(sel[grid.dims[0]]), len(sel[grid.dims[1]])
    centre = frame.origin_lon
    if not grid.curvilinear:
        idx, w, covered = _bilinear(grid.lat[sel[grid.dims[0]]], wrap(grid.lon[sel[grid.dims[1]]], centre),
                                    qlat.ravel(), wrap(qlon, centre).ravel())
    else:
        from scipy.spatial import Delaunay, QhullError

        lat, lon = grid.window_coords(sel)
        ok = np.isfinite(lat) & np.isfinite(lon)
        nodes = np.flatnonzero(ok.ravel())
        if nodes.size < 3:
            raise ScenarioError(key, f"{file_name}: fewer than 3 valid {grid.lat_name}/{grid.lon_name} nodes "
                                     "around the operating area")
        px, py = frame.to_local(lat.ravel()[nodes], lon.ravel()[nodes])
        qx, qy = frame.to_local(qlat.ravel(), qlon.ravel())
        try:
            tri = Delaunay(np.column_stack([px, py]))
        except QhullError:
            raise ScenarioError(key, f"{file_name}: the {grid.lat_name}/{grid.lon_name} nodes around the operating "
                                     "area are degenerate (all on one line or point); the file's coordinates "
                                     "look broken") from None
        q = np.column_stack([qx, qy])
        simplex = _find_simplex(tri, q)
        covered = simplex >= 0
        corners = tri.simplices[np.where(covered, simplex, 0)]  # (Q, 3)
        w = np.clip(_barycentric(tri.points[corners], q), 0.0, 1.0)
        idx = nodes[corners]
    return _sparse_weights(idx, w, covered, ny * nx, shape)


def _find_simplex(tri, q) -> np.ndarray:
    """The triangle of ``tri`` (a 2-D scipy Delaunay) holding each point of
    ``q`` (Q, 2), -1 outside. matplotlib's trapezoid map finds them in
    O(log n) each; scipy's own ``find_simplex`` first builds per-triangle
    transforms with one small LAPACK call each, which on a busy machine with
    a threaded BLAS takes seconds for a few hundred triangles."""
    import matplotlib.tri as mtri

    try:
        finder = mtri.Triangulation(tri.points[:, 0], tri.points[:, 1], tri.simplices).get_trifinder()
        return np.asarray(finder(q[:, 0], q[:, 1]), dtype=np.intp)
    except (ValueError, RuntimeError):  # a degenerate triangulation the trapezoid map refuses
        return tri.find_simplex(q)


def _barycentric(tri_xy, q) -> np.ndarray:
    """Barycentric coordinates (Q, 3) of the points ``q`` (Q, 2) in the
    triangles ``tri_xy`` (Q, 3, 2), by Cramer's rule."""
    a = tri_xy[:, 0]
    v0, v1, v2 = tri_xy[:, 1] - a, tri_xy[:, 2] - a, q - a
    det = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        b1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / det
        b2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / det
    out = np.column_stack([1.0 - b1 - b2, b1, b2])
    return np.where(np.isfinite(out), out, 0.0)


def _sparse_weights(idx, w, covered, n_nodes, shape) -> Weights:
    """A :class:`Weights` from per-query node indices and weights (Q, K)."""
    from scipy import sparse

    w = np.where(covered[:, None] & (w > _TINY_WEIGHT), w, 0.0)  # round-off on an edge is no weight
    total = w.sum(axis=1, keepdims=True)
    w = np.divide(w, total, out=w, where=total > 0)
    rows = np.repeat(np.arange(w.shape[0]), w.shape[1])
    m = sparse.csr_matrix((w.ravel(), (rows, idx.ravel())), shape=(w.shape[0], n_nodes))
    m.eliminate_zeros()
    return Weights(m, covered, shape)


def _bilinear(a, b, qa, qb):
    """Bilinear corner indices (Q, 4) into an (a.size, b.size) grid, their
    weights (Q, 4) and whether each query (Q,) is inside the grid."""
    na, nb = a.size, b.size
    ia, fa, oka = _locate_axis(a, qa)
    ib, fb, okb = _locate_axis(b, qb)
    ia1, ib1 = np.minimum(ia + 1, na - 1), np.minimum(ib + 1, nb - 1)
    idx = np.stack([ia * nb + ib, ia * nb + ib1, ia1 * nb + ib, ia1 * nb + ib1], axis=1)
    w = np.stack([(1 - fa) * (1 - fb), (1 - fa) * fb, fa * (1 - fb), fa * fb], axis=1)
    return idx, w, oka & okb


def _locate_axis(axis, q):
    """Lower index, fraction and inside-flag of ``q`` on the increasing ``axis``."""
    if axis.size == 1:
        return np.zeros(q.shape, int), np.zeros(q.shape), np.abs(q - axis[0]) <= 1e-9
    inside = (q >= axis[0]) & (q <= axis[-1])
    qc = np.clip(q, axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, qc, side="right") - 1, 0, axis.size - 2)
    f = (qc - axis[i]) / (axis[i + 1] - axis[i])
    return i, f, inside


# --------------------------------------------------------------------------- orientation


def grid_basis(lat, lon):
    """Unit vectors (east, north components) of the directions of increasing
    column index (x, "xi") and row index (y, "eta") at each node of a 2-D
    lon/lat grid (rows, cols): ``(e_x, e_y)``, each (2, rows, cols).

    Computed from the node positions on a sphere (central differences,
    one-sided at the edges); works for rotated, non-orthogonal and
    left-handed grids alike. A grid-relative vector (a, b) is
    ``a * e_x + b * e_y`` in east/north components."""
    lat = np.asarray(lat, float)
    lon = np.asarray(lon, float)

    def along(axis):
        if lat.shape[axis] < 2:
            return None
        dlat = np.gradient(lat, axis=axis)
        dlon = np.gradient(np.unwrap(lon, period=360.0, axis=axis), axis=axis)
        east = np.radians(dlon) * np.cos(np.radians(lat))
        north = np.radians(dlat)
        norm = np.hypot(east, north)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.stack([east / norm, north / norm])

    ex, ey = along(1), along(0)
    if ex is None and ey is None:
        raise ValueError("a grid needs at least 2 nodes along one axis to have an orientation")
    if ex is None:  # a single column: x is ey turned clockwise
        ex = np.stack([ey[1], -ey[0]])
    if ey is None:
        ey = np.stack([-ex[1], ex[0]])
    return ex, ey


def basis_from_angle(angle):
    """(e_x, e_y) of a grid whose x axis is turned ``angle`` (radians,
    counter-clockwise from east, ROMS's ``angle``) with y at +90 degrees."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c, s]), np.stack([-s, c])


# --------------------------------------------------------------------------- local grids


def _axis_nodes(lo, hi, resolution_m: float) -> int:
    return max(2, int(math.ceil((float(hi) - float(lo)) / resolution_m - 1e-9)) + 1)


def local_grid_shape(x_range, y_range, resolution_m: float) -> tuple[int, int]:
    """``(nx, ny)``: the node counts of :func:`local_grid`, without building it
    (a size to check before allocating; floats beyond 2**63 stay floats)."""
    def count(lo, hi):
        n = (float(hi) - float(lo)) / resolution_m
        return _axis_nodes(lo, hi, resolution_m) if n < 2.0 ** 62 else n

    return count(*x_range), count(*y_range)


def local_grid(x_range, y_range, resolution_m: float):
    """Regular node coordinates covering ``x_range`` x ``y_range`` (m) with a
    spacing of at most ``resolution_m`` (m); returns ``(x, y)`` 1-D arrays,
    both ends included, at least 2 nodes per axis."""
    def axis(lo, hi):
        return np.linspace(float(lo), float(hi), _axis_nodes(lo, hi, resolution_m))

    return axis(*x_range), axis(*y_range)


def regrid_regular(values, a, b, qa, qb):
    """Bilinear interpolation of ``values`` (..., na, nb) given on the regular
    (not necessarily uniform) increasing axes ``a`` (na,) and ``b`` (nb,), at
    the query coordinates ``qa``, ``qb`` (same shape Q). Returns (..., *Q).
    A query outside the grid, or next to a NaN node with a positive weight,
    gives NaN; a NaN node with zero weight does not matter."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    qa = np.asarray(qa, float)
    idx, w, covered = _bilinear(a, b, qa.ravel(), np.asarray(qb, float).ravel())
    return _sparse_weights(idx, w, covered, a.size * b.size, qa.shape).apply(values)


def box_perimeter(x_range, y_range, n=16):
    """(x, y) of ``n`` points per side along the edges of a box (m)."""
    xs = np.linspace(*x_range, n)
    ys = np.linspace(*y_range, n)
    px = np.concatenate([xs, xs, np.full(n, x_range[0]), np.full(n, x_range[1])])
    py = np.concatenate([np.full(n, y_range[0]), np.full(n, y_range[1]), ys, ys])
    return px, py
