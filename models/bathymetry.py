"""The sea floor: depth below the surface on a regular local grid.

:class:`Bathymetry` holds the sea-floor depth ``depth[j, i]`` (m, positive
down; negative where the ground stands above sea level, NaN where unknown) at
the nodes ``(x[i], y[j])`` of a regular grid in the local frame (m, x east, y
north). Queries are bilinear and vectorised; outside the grid the nearest edge
value holds.

Sources:

- :meth:`Bathymetry.from_netcdf`: GEBCO-style ``elevation`` (m, negative
  below sea level) or ETOPO ``z`` or a positive-down ``depth``/``deptho``/``h``,
  on a lon/lat grid;
- :meth:`Bathymetry.from_current_file`: the floor of an ocean model's own
  current file (ROMS ``h`` and its land mask...);
- :meth:`Bathymetry.from_geotiff`: a single-band GeoTIFF DEM in EPSG:4326 (or
  any EPSG coordinate system pyproj knows), read with ``tifffile``;
- :meth:`Bathymetry.synthetic`: a plane slope, a Gaussian seamount or a flat
  floor, for tests and demos.

Files are cut to the area plus a margin and re-gridded onto the local grid
(see :mod:`models.netcdf`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.errors import ScenarioError
from models.limits import check_memory

__all__ = ["Bathymetry", "ELEVATION_NAMES", "CURRENT_FILE_NAMES"]

#: Variable names tried (case-insensitive, in order) when none is given.
ELEVATION_NAMES = ("elevation", "z", "Band1", "topo", "topography", "height", "bathymetry", "bathy", "elev",
                   "depth", "deptho", "h")

#: Sea-floor variables of ocean models' own files (positive down), tried in order.
CURRENT_FILE_NAMES = ("h", "deptho", "bathy_metry", "ht", "hu")

_DEPTH_LIKE_NAMES = ("depth", "deptho", "h", "bathy_depth", "bathy_metry", "ht", "hu")

#: peak memory per node while a local bathymetry grid is built (node
#: coordinates, their projection, the interpolation and the depths), bytes
GRID_BYTES_PER_NODE = 96


def _check_grid_memory(nx: int, ny: int, what: str, hint: str) -> None:
    """Refuse a grid of nx x ny nodes that would not fit in the memory limit
    (:class:`models.limits.MemoryLimitError`)."""
    check_memory("", f"{what} of {nx} x {ny} nodes", float(nx) * float(ny) * GRID_BYTES_PER_NODE, hint)


@dataclass(frozen=True)
class Bathymetry:
    """Sea-floor depth on a regular local grid.

    x : (nx,) increasing node coordinates, m east of the origin.
    y : (ny,) increasing node coordinates, m north of the origin.
    depth : (ny, nx) sea-floor depth, m, positive down (negative: land above
        sea level; NaN: unknown).
    source : where it came from (for records).
    """

    x: np.ndarray
    y: np.ndarray
    depth: np.ndarray
    source: str = ""

    def __post_init__(self):
        for name in ("x", "y"):
            a = np.atleast_1d(np.asarray(getattr(self, name), float))
            if a.ndim != 1 or a.size < 1 or (a.size > 1 and np.any(np.diff(a) <= 0)):
                raise ValueError(f"bathymetry: {name} must be a 1-D increasing array")
            object.__setattr__(self, name, a)
        d = np.asarray(self.depth, float)
        if d.shape != (self.y.size, self.x.size):
            raise ValueError(f"bathymetry: depth has shape {d.shape}, expected {(self.y.size, self.x.size)}")
        object.__setattr__(self, "depth", d)

    # ------------------------------------------------------------------ queries
    def seafloor_depth(self, xy) -> np.ndarray:
        """Sea-floor depth (m, positive down) at ``xy`` (..., 2) or (..., 3) m
        (a third column is ignored); bilinear, NaN next to unknown nodes.
        Returns an array of shape ``xy.shape[:-1]`` (a float for one point)."""
        p = np.asarray(xy, float)
        if p.shape[-1] not in (2, 3):
            raise ValueError(f"points must have a last axis of 2 or 3, got shape {p.shape}")
        shape = p.shape[:-1]
        flat = p.reshape(-1, p.shape[-1])
        iy, fy = _locate(self.y, flat[:, 1])
        ix, fx = _locate(self.x, flat[:, 0])
        d = self.depth
        iy1 = np.minimum(iy + 1, self.y.size - 1)
        ix1 = np.minimum(ix + 1, self.x.size - 1)
        out = ((1 - fy) * ((1 - fx) * d[iy, ix] + fx * d[iy, ix1])
               + fy * ((1 - fx) * d[iy1, ix] + fx * d[iy1, ix1]))
        return float(out[0]) if shape == () else out.reshape(shape)

    def max_depth_at(self, xy, clearance_m: float = 0.0) -> np.ndarray:
        """The deepest the vehicle may go at ``xy`` (m, positive down): the sea
        floor less ``clearance_m`` (m). Negative where even the surface is too
        shallow; NaN where the floor is unknown."""
        return self.seafloor_depth(xy) - float(clearance_m)

    @property
    def max_slope(self) -> float:
        """An upper bound of the bilinear sea floor's slope (m per m) over the
        grid: between two points ``d`` apart the floor differs by at most
        ``max_slope * d``."""
        d = self.depth
        sx = np.abs(np.diff(d, axis=1)) / np.diff(self.x)[None, :] if self.x.size > 1 else np.zeros((1, 1))
        sy = np.abs(np.diff(d, axis=0)) / np.diff(self.y)[:, None] if self.y.size > 1 else np.zeros((1, 1))
        mx = float(np.nanmax(sx)) if np.isfinite(sx).any() else 0.0
        my = float(np.nanmax(sy)) if np.isfinite(sy).any() else 0.0
        return float(np.hypot(mx, my))

    def is_land(self, xy) -> np.ndarray:
        """True where the floor is at or above sea level (depth <= 0)."""
        with np.errstate(invalid="ignore"):
            return np.asarray(self.seafloor_depth(xy)) <= 0.0

    @property
    def depth_range(self) -> tuple[float, float]:
        """(shallowest, deepest) known node depth, m."""
        return float(np.nanmin(self.depth)), float(np.nanmax(self.depth))

    def describe(self) -> dict:
        lo, hi = self.depth_range
        return {"kind": "bathymetry", "source": self.source, "shape": [int(self.y.size), int(self.x.size)],
                "x": [float(self.x[0]), float(self.x[-1])], "y": [float(self.y[0]), float(self.y[-1])],
                "depth_m": [lo, hi]}

    # ------------------------------------------------------------------ sources
    @classmethod
    def synthetic(cls, x_range, y_range, kind: str = "slope", *, resolution_m: float = 50.0,
                  shallow_m: float = 20.0, deep_m: float = 200.0, axis: str = "x",
                  centre=None, height_m: float | None = None, radius_m: float | None = None) -> "Bathymetry":
        """A made-up sea floor on the box (m).

        - ``"slope"``: a plane from ``shallow_m`` at the low end of ``axis``
          ("x" or "y") to ``deep_m`` at the high end;
        - ``"seamount"``: a floor at ``deep_m`` with a Gaussian mount of
          ``height_m`` (default 0.8 x deep) and standard deviation ``radius_m``
          (default 1/6 of the box's smaller side) at ``centre`` (default the
          box centre); a mount taller than ``deep_m`` breaks the surface (land);
        - ``"flat"``: ``deep_m`` everywhere.
        """
        from models.netcdf import local_grid

        x, y = local_grid(x_range, y_range, resolution_m)
        _check_grid_memory(len(x), len(y), f"a {resolution_m:g} m bathymetry grid", "use a coarser resolution")
        X, Y = np.meshgrid(x, y)
        if kind == "slope":
            if axis not in ("x", "y"):
                raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
            s = X if axis == "x" else Y
            lo, hi = (x[0], x[-1]) if axis == "x" else (y[0], y[-1])
            depth = shallow_m + (deep_m - shallow_m) * (s - lo) / (hi - lo)
        elif kind == "seamount":
            cx, cy = centre if centre is not None else ((x[0] + x[-1]) / 2, (y[0] + y[-1]) / 2)
            h = 0.8 * deep_m if height_m is None else float(height_m)
            r = min(x[-1] - x[0], y[-1] - y[0]) / 6 if radius_m is None else float(radius_m)
            depth = deep_m - h * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * r * r))
        elif kind == "flat":
            depth = np.full(X.shape, float(deep_m))
        else:
            raise ValueError(f"unknown synthetic bathymetry kind {kind!r}; known: slope, seamount, flat")
        return cls(x, y, depth, source=f"synthetic:{kind}")

    @classmethod
    def from_netcdf(cls, path, frame, x_range, y_range, *, var: str | None = None,
                    key: str = "bathymetry.path", margin_m: float = 1000.0,
                    resolution_m: float | None = None, names=ELEVATION_NAMES) -> "Bathymetry":
        """Read a lon/lat bathymetry grid (GEBCO, ETOPO, a model's ``h``...).

        ``var`` names the variable (default: the first of ``names``,
        :data:`ELEVATION_NAMES`). The sign is read from the variable: a
        ``positive = "down"`` attribute, a ``sea_floor_depth...`` standard
        name or a depth-like name (depth, deptho, h) means depth; anything else
        is an elevation (negative below sea level) and is negated. Units m (or
        km). ``resolution_m`` defaults to half the file's spacing, between 1/512
        and 1/8 of the area's larger side.
        """
        from models.netcdf import load_field_2d

        x, y, values, info = load_field_2d(path, frame=frame, x_range=x_range, y_range=y_range,
                                           names=names, key=key, var=var, margin_m=margin_m,
                                           resolution_m=resolution_m)
        attrs = info["attrs"]
        units = str(attrs.get("units", "m")).strip().lower()
        factor = {"km": 1000.0, "cm": 0.01}.get(units, 1.0)
        positive = str(attrs.get("positive", "")).strip().lower()
        sn = info["standard_name"].lower()
        depth_like = (positive == "down" or sn.startswith(("sea_floor_depth", "model_sea_floor_depth"))
                      or (positive != "up" and info["name"].lower() in _DEPTH_LIKE_NAMES))
        depth = values * factor * (1.0 if depth_like else -1.0)
        if np.all(np.isnan(depth)):
            raise ScenarioError(key, f"{info['file'].name}: no bathymetry values over the operating area")
        return cls(x, y, depth, source=f"{info['file'].name}:{info['name']}")

    @classmethod
    def from_current_file(cls, path, frame, x_range, y_range, *, var: str | None = None,
                          key: str = "current.path", margin_m: float = 1000.0,
                          resolution_m: float | None = None) -> "Bathymetry":
        """The sea floor an ocean model's current file carries: ROMS/CROCO
        ``h``, NEMO ``bathy_metry``, CMEMS ``deptho``, MOM ``ht`` (the first of
        :data:`CURRENT_FILE_NAMES`, or ``var``), positive down. ``path`` is the
        current's file or files. Where the file's land/sea mask says land
        (ROMS keeps a minimum depth there) the floor is at 0 m, the shore."""
        from models.netcdf import load_water_map

        b = cls.from_netcdf(path, frame, x_range, y_range, var=var, key=key, margin_m=margin_m,
                            resolution_m=resolution_m, names=CURRENT_FILE_NAMES)
        X, Y = np.meshgrid(b.x, b.y)
        water = load_water_map(path, frame=frame, qx=X, qy=Y, key=key, margin_m=margin_m)
        if water is None:
            return b
        with np.errstate(invalid="ignore"):
            depth = np.where(water < 0.5, 0.0, b.depth)
        return cls(b.x, b.y, depth, source=b.source + "+mask")

    @classmethod
    def from_geotiff(cls, path, frame, x_range, y_range, *, band: int = 0, positive: str = "up",
                     key: str = "bathymetry.path", margin_m: float = 1000.0,
                     resolution_m: float | None = None) -> "Bathymetry":
        """Read a GeoTIFF DEM (north-up, no rotation; EPSG:4326 or another EPSG
        coordinate system).

        ``band``: the 0-based band of a multi-band image. ``positive``: "up"
        when the pixels are elevations (the usual DEM, negative below sea
        level), "down" when they are depths. The GDAL_NODATA tag and NaN pixels
        become NaN. Units must be metres.
        """
        import tifffile

        p = Path(path)
        if not p.exists():
            raise ScenarioError(key, f"file not found: {p}")
        if positive not in ("up", "down"):
            raise ValueError(f"positive must be 'up' or 'down', got {positive!r}")
        try:
            with tifffile.TiffFile(p) as tif:
                geo = tif.geotiff_metadata
                page = tif.pages[0]
                nodata_tag = page.tags.get(42113)
                nrow, ncol, axes = int(page.imagelength), int(page.imagewidth), str(page.axes)
        except Exception as exc:  # noqa: BLE001 - any reader failure is bad input
            raise ScenarioError(key, f"cannot read {p} as a TIFF: {exc}") from None
        if not geo:
            raise ScenarioError(key, f"{p.name} has no GeoTIFF georeferencing tags")
        crs = _geotiff_crs(geo, key, p)
        col_of, row_of = _geotiff_axes(geo, key, p)  # pixel centre coordinates in the file's CRS
        cols = col_of(np.arange(ncol))
        rows = row_of(np.arange(nrow))
        to_file = _transformer(frame, crs)
        geographic = crs.is_geographic

        # the area plus margin in the file's coordinates -> a pixel window
        from models.netcdf import box_perimeter, local_grid, regrid_regular

        x_range = (float(min(x_range)), float(max(x_range)))
        y_range = (float(min(y_range)), float(max(y_range)))
        px, py = box_perimeter((x_range[0] - margin_m, x_range[1] + margin_m),
                            (y_range[0] - margin_m, y_range[1] + margin_m))
        bx, by = to_file(px, py)
        if geographic:
            bx = _wrap_to(bx, cols)
        c_idx = _index_window(cols, bx.min(), bx.max())
        r_idx = _index_window(rows, by.min(), by.max())
        if c_idx.size < 2 or r_idx.size < 2:
            raise ScenarioError(key, f"{p.name}: the operating area is outside the image's coverage "
                                     f"(x {cols.min():.5f}..{cols.max():.5f}, y {rows.min():.5f}..{rows.max():.5f} "
                                     f"in {crs.name})")
        _check_grid_memory(c_idx.size, r_idx.size, f"the window of {p.name} over the area", "use a smaller area")
        data = _read_window(p, axes, band, r_idx, c_idx, key)
        if nodata_tag is not None:
            try:
                nodata = float(str(nodata_tag.value).strip().strip("\x00"))
                data[data == nodata] = np.nan
            except ValueError:
                pass
        # ascending axes for interpolation
        rv, cv = rows[r_idx], cols[c_idx]
        ro, co = np.argsort(rv), np.argsort(cv)
        data, rv, cv = data[np.ix_(ro, co)], rv[ro], cv[co]
        span = max(x_range[1] - x_range[0], y_range[1] - y_range[0], 1.0)
        if resolution_m is None:
            step = min(np.min(np.diff(cv)), np.min(np.diff(rv)))
            if geographic:
                step *= 111_320.0 * max(math.cos(math.radians(frame.origin_lat)), 0.05)
            resolution_m = min(max(step / 2.0, span / 512.0), span / 8.0)
        x, y = local_grid(x_range, y_range, float(resolution_m))
        _check_grid_memory(len(x), len(y), f"a {resolution_m:g} m bathymetry grid", "use a coarser resolution")
        X, Y = np.meshgrid(x, y)
        qx, qy = to_file(X, Y)
        if geographic:
            qx = _wrap_to(qx, cols)
        values = regrid_regular(data, rv, cv, qy, qx)
        if np.all(np.isnan(values)):
            raise ScenarioError(key, f"{p.name}: no bathymetry values over the operating area")
        depth = -values if positive == "up" else values
        return cls(x, y, depth, source=f"{p.name}:band{band}")


# --------------------------------------------------------------------------- helpers


def _locate(grid, q):
    """Lower node index and fraction of ``q`` on ``grid`` (clamped to the ends)."""
    if grid.size == 1:
        return np.zeros(q.shape, int), np.zeros(q.shape)
    q = np.clip(q, grid[0], grid[-1])
    i = np.clip(np.searchsorted(grid, q, side="right") - 1, 0, grid.size - 2)
    return i, (q - grid[i]) / (grid[i + 1] - grid[i])


def _index_window(coords, lo, hi) -> np.ndarray:
    """Indices of the 1-D pixel-centre ``coords`` (monotonic) spanning
    [lo, hi], plus one pixel beyond each side."""
    inside = np.nonzero((coords >= lo) & (coords <= hi))[0]
    if inside.size == 0:
        # the box may fall between two pixel centres
        below = np.nonzero(coords < lo)[0]
        above = np.nonzero(coords > hi)[0]
        if below.size == 0 or above.size == 0:
            return np.array([], int)
        near = [below[np.argmax(coords[below])], above[np.argmin(coords[above])]]
        return np.arange(min(near), max(near) + 1)
    i0, i1 = max(inside.min() - 1, 0), min(inside.max() + 1, coords.size - 1)
    return np.arange(i0, i1 + 1)


def _wrap_to(lon, cols):
    """Longitudes shifted by multiples of 360 into the image's longitude span."""
    lo = float(np.min(cols))
    return lo + np.mod(np.asarray(lon, float) - lo, 360.0)


def _geotiff_crs(geo: dict, key, p):
    import pyproj

    model = int(geo.get("GTModelTypeGeoKey", 0) or 0)
    code = None
    if model == 2:  # geographic
        code = int(geo.get("GeographicTypeGeoKey", 4326) or 4326)
        if code == 32767:  # user-defined: assume WGS84 lon/lat
            code = 4326
    elif model == 1:  # projected
        code = int(geo.get("ProjectedCSTypeGeoKey", 0) or 0)
        if code in (0, 32767):
            raise ScenarioError(key, f"{p.name}: user-defined projected coordinate systems are not supported; "
                                     "reproject the image to EPSG:4326")
    else:
        code = 4326  # no model type: the common case of an untagged lon/lat DEM
    try:
        return pyproj.CRS.from_epsg(code)
    except Exception as exc:  # noqa: BLE001
        raise ScenarioError(key, f"{p.name}: unknown coordinate system EPSG:{code}: {exc}") from None


def _geotiff_axes(geo: dict, key, p):
    """Functions giving the CRS coordinate of column i / row j pixel centres."""
    area = int(geo.get("GTRasterTypeGeoKey", 1) or 1) != 2  # PixelIsArea (default) vs PixelIsPoint
    off = 0.5 if area else 0.0
    if "ModelTransformation" in geo:
        m = np.asarray(geo["ModelTransformation"], float).reshape(4, 4)
        if abs(m[0, 1]) > 0 or abs(m[1, 0]) > 0:
            raise ScenarioError(key, f"{p.name}: rotated GeoTIFFs are not supported")
        sx, x0, sy, y0 = m[0, 0], m[0, 3], m[1, 1], m[1, 3]
        return (lambda i: x0 + (i + off) * sx), (lambda j: y0 + (j + off) * sy)
    if "ModelPixelScale" not in geo or "ModelTiepoint" not in geo:
        raise ScenarioError(key, f"{p.name}: GeoTIFF without ModelPixelScale/ModelTiepoint or ModelTransformation")
    sx, sy = float(geo["ModelPixelScale"][0]), float(geo["ModelPixelScale"][1])
    tp = [float(v) for v in geo["ModelTiepoint"][:6]]
    I, J, X, Y = tp[0], tp[1], tp[3], tp[4]
    return (lambda i: X + (i + off - I) * sx), (lambda j: Y - (j + off - J) * sy)


def _transformer(frame, crs):
    """(x, y) local m -> the image's (X, Y) (lon/lat degrees or metres)."""
    import pyproj

    t = pyproj.Transformer.from_crs(pyproj.CRS.from_proj4(frame.proj_string), crs, always_xy=True)

    def to_file(x, y):
        X, Y = t.transform(np.asarray(x, float), np.asarray(y, float))
        return np.asarray(X, float), np.asarray(Y, float)

    return to_file


def _read_window(p: Path, axes: str, band: int, r_idx, c_idx, key) -> np.ndarray:
    """The (rows, cols) pixels of one band of the first image as float64,
    memory-mapped when the image is uncompressed. ``axes`` is tifffile's axes
    string of the page (e.g. "YX", "YXS", "SYX")."""
    import tifffile

    try:
        try:
            img = tifffile.memmap(p, page=0, mode="r")
        except Exception:  # noqa: BLE001 - compressed or tiled: read it whole
            img = tifffile.imread(p, key=0)
    except Exception as exc:  # noqa: BLE001
        raise ScenarioError(key, f"cannot read the pixels of {p}: {exc}") from None
    if "S" in axes and img.ndim == 3:
        k = axes.index("S")
        if not 0 <= band < img.shape[k]:
            raise ScenarioError(key, f"{p.name} has {img.shape[k]} bands; band {band} does not exist")
        img = np.take(img, band, axis=k) if k != 2 else img[..., band]
    elif band != 0:
        raise ScenarioError(key, f"{p.name} has one band; band {band} does not exist")
    return np.array(img[r_idx[0]:r_idx[-1] + 1, c_idx[0]:c_idx[-1] + 1], dtype=float)
