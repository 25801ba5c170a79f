"""Land / water map of the operating area, its signed distance and path checks.

A :class:`Terrain` is a cell-centred raster of map values over a rectangular
area of the local frame (x east, y north, metres; see :mod:`models.geo`):

* ``1`` water, ``0`` land/coast, values in between are *uncertain* (the paper's
  section 4.1 C fills them with [0.01, 0.3]);
* a cell is *forbidden* when its value is below ``blocked_below`` (0.5): land
  and uncertain cells are both forbidden, conservatively.

The raster may extend a margin beyond the area so that land just outside it
still counts in the signed distance; ``map_values`` and the grid coordinates
describe the area only.

Outside the area: with ``out_of_area_is_land=False`` (the default) a point
outside the area is judged by the raster where the raster covers it (the
margin) and is water beyond; with ``out_of_area_is_land=True`` everything
outside the area is forbidden and the area's edge acts as a coastline in the
signed distance.

Build one with :meth:`Terrain.open_water`, :meth:`Terrain.from_polygons`,
:meth:`Terrain.gulf_st_vincent` (real GSHHG coastline),
:meth:`Terrain.from_water_fraction` (an ocean model's land/sea mask) or
:meth:`Terrain.from_image` (k-means on an RGB map).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING, Iterable

import numpy as np
import shapely

from models.limits import check_memory

if TYPE_CHECKING:  # pragma: no cover
    import casadi

    from models.geo import LocalFrame

__all__ = [
    "GULF_ST_VINCENT_DEFAULT_ORIGIN",
    "NO_LAND_DISTANCE",
    "Raster",
    "Terrain",
    "cells_geometry",
    "kmeans_map_values",
    "load_gulf_st_vincent_lonlat",
]

#: Signed distance (m) reported where there is no forbidden cell at all.
NO_LAND_DISTANCE = 1e9

#: Peak memory per raster cell while a land raster is built and its signed
#: distance (with the exact coast band) and main water body computed
#: (measured: 116-122 B), bytes.
RASTER_BYTES_PER_CELL = 128
#: Peak memory per pixel while a map image is read and clustered, bytes.
IMAGE_BYTES_PER_PIXEL = 160

#: (origin_lat, origin_lon) in degrees: south-west corner of a 10 km x 10 km
#: default area (x, y in [0, 10000] m) on the Adelaide coast between Marino,
#: Hallett Cove and Port Stanvac; about 21 % land, one connected water body.
GULF_ST_VINCENT_DEFAULT_ORIGIN = (-35.10, 138.42)

_GULF_RESOURCE = ("models", "data/gulf_st_vincent_coast.geojson")


# --------------------------------------------------------------------------- raster


@dataclass(frozen=True, eq=False)
class Raster:
    """A cell-centred grid: ``values[j, i]`` is the cell whose centre is
    ``(x0 + (i + 0.5) dx, y0 + (j + 0.5) dy)``; row 0 is the south edge.

    ``x0``, ``y0``: west / south edge of the grid (m); ``dx``, ``dy``: cell size (m).
    """

    values: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float

    def __post_init__(self) -> None:
        if self.values.ndim != 2 or min(self.values.shape) < 2:
            raise ValueError(f"raster needs at least 2 x 2 cells, got shape {self.values.shape}")
        if not (self.dx > 0 and self.dy > 0):
            raise ValueError(f"cell size must be positive, got dx={self.dx}, dy={self.dy}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape

    @property
    def x_centres(self) -> np.ndarray:
        return self.x0 + (np.arange(self.shape[1]) + 0.5) * self.dx

    @property
    def y_centres(self) -> np.ndarray:
        return self.y0 + (np.arange(self.shape[0]) + 0.5) * self.dy

    @property
    def x1(self) -> float:
        return self.x0 + self.shape[1] * self.dx

    @property
    def y1(self) -> float:
        return self.y0 + self.shape[0] * self.dy

    def cell_lookup(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray, outside) -> np.ndarray:
        """``grid`` (same shape as ``values``) at the cells containing ``(x, y)``;
        ``outside`` where the point is off the raster or not finite."""
        ny, nx = self.shape
        with np.errstate(invalid="ignore"):
            fi = np.floor((x - self.x0) / self.dx)
            fj = np.floor((y - self.y0) / self.dy)
            inside = (fi >= 0) & (fi < nx) & (fj >= 0) & (fj < ny)
            i = np.where(inside, fi, 0).astype(np.intp)
            j = np.where(inside, fj, 0).astype(np.intp)
        return np.where(inside, grid.ravel()[j * nx + i], outside)

    def bilinear(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear interpolation of ``grid`` between cell centres at ``(x, y)``;
        points off the grid take the value at the nearest point of the grid.
        Non-finite input gives NaN."""
        finite = np.isfinite(x) & np.isfinite(y)
        if not finite.all():
            out = np.full(np.shape(x), np.nan)
            out[finite] = self.bilinear(grid, x[finite], y[finite])
            return out
        ny, nx = self.shape
        fx = np.minimum(np.maximum((x - self.x0) / self.dx - 0.5, 0.0), nx - 1.0)
        fy = np.minimum(np.maximum((y - self.y0) / self.dy - 0.5, 0.0), ny - 1.0)
        i = np.minimum(fx.astype(np.intp), nx - 2)
        j = np.minimum(fy.astype(np.intp), ny - 2)
        tx = fx - i
        ty = fy - j
        flat = grid.ravel()
        k = j * nx + i
        v00 = flat[k]
        v10 = flat[k + 1]
        v01 = flat[k + nx]
        v11 = flat[k + nx + 1]
        bottom = v00 + tx * (v10 - v00)
        top = v01 + tx * (v11 - v01)
        return bottom + ty * (top - bottom)


def _aligned_raster_spec(x_range, y_range, resolution_m: float, margin_m: float):
    """Cell size and padded extent for an area: cells of about ``resolution_m``
    that tile the area exactly, plus whole cells covering ``margin_m`` around it.

    Returns ``(x0, y0, dx, dy, nx, ny)`` of the padded raster.
    """
    if not resolution_m > 0:
        raise ValueError(f"resolution_m must be positive, got {resolution_m}")
    width = x_range[1] - x_range[0]
    height = y_range[1] - y_range[0]
    nx_area = max(2, int(round(width / resolution_m)))
    ny_area = max(2, int(round(height / resolution_m)))
    dx, dy = width / nx_area, height / ny_area
    pad_x = int(math.ceil(max(margin_m, 0.0) / dx))
    pad_y = int(math.ceil(max(margin_m, 0.0) / dy))
    return (
        x_range[0] - pad_x * dx,
        y_range[0] - pad_y * dy,
        dx,
        dy,
        nx_area + 2 * pad_x,
        ny_area + 2 * pad_y,
    )


def check_raster_memory(nx: int, ny: int, resolution_m: float, key: str = "") -> None:
    """Refuse (:class:`models.limits.MemoryLimitError`) a land raster of
    ``nx`` x ``ny`` cells of about ``resolution_m`` (m) that would not fit in
    the memory limit (:data:`RASTER_BYTES_PER_CELL` per cell)."""
    check_memory(key, f"a land raster of {nx} x {ny} cells ({resolution_m:g} m)",
                 float(nx) * float(ny) * RASTER_BYTES_PER_CELL,
                 "use a coarser resolution or a smaller area")


def rasterise(geometry, x0: float, y0: float, dx: float, dy: float, nx: int, ny: int) -> np.ndarray:
    """Map values (1 water, 0 land) of a cell-centred grid: a cell is land when
    its centre lies in (or on the boundary of) ``geometry`` (local metres)."""
    values = np.ones((ny, nx))
    if geometry is None or geometry.is_empty:
        return values
    xs = x0 + (np.arange(nx) + 0.5) * dx
    ys = y0 + (np.arange(ny) + 0.5) * dy
    gx, gy = np.meshgrid(xs, ys)
    shapely.prepare(geometry)
    values[shapely.intersects_xy(geometry, gx, gy)] = 0.0
    return values


def signed_distance_grid(forbidden: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """Signed distance (m) at cell centres to the boundary of the forbidden
    cells: positive in allowed cells, negative in forbidden ones.

    The boundary is taken half a cell from the centres (midway between an
    allowed and a forbidden centre), so the error is below one cell size.
    Without any forbidden (allowed) cell the grid is ``+NO_LAND_DISTANCE``
    (``-NO_LAND_DISTANCE``).
    """
    if not forbidden.any():
        return np.full(forbidden.shape, NO_LAND_DISTANCE)
    if forbidden.all():
        return np.full(forbidden.shape, -NO_LAND_DISTANCE)
    from scipy import ndimage  # here: a world without land never imports it

    half = 0.5 * min(dx, dy)
    to_forbidden = ndimage.distance_transform_edt(~forbidden, sampling=(dy, dx))
    to_allowed = ndimage.distance_transform_edt(forbidden, sampling=(dy, dx))
    return np.where(forbidden, half - to_allowed, to_forbidden - half)


def cells_geometry(forbidden: np.ndarray, x0: float, y0: float, dx: float, dy: float):
    """The union of the cells of a regular grid where ``forbidden`` (ny, nx)
    is True, as a shapely geometry (m): cell ``[j, i]`` is the closed square
    ``[x0 + i dx, x0 + (i + 1) dx] x [y0 + j dy, y0 + (j + 1) dy]`` (``x0``,
    ``y0``: the grid's west / south edge; ``dx``, ``dy``: cell size, m); one
    box per horizontal run of forbidden cells, then a union."""
    boxes = []
    for j in np.nonzero(forbidden.any(axis=1))[0]:
        row = np.concatenate([[False], forbidden[j], [False]])
        edges = np.flatnonzero(row[1:] != row[:-1])
        for i0, i1 in zip(edges[::2], edges[1::2]):
            boxes.append((x0 + i0 * dx, y0 + j * dy, x0 + i1 * dx, y0 + (j + 1) * dy))
    if not boxes:
        return shapely.Polygon()
    b = np.asarray(boxes)
    return shapely.union_all(shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3]))


def boundary_segments(geometry, max_vertices: int = 1) -> np.ndarray:
    """The straight segments (S, 2, 2) of a geometry's boundary (m)."""
    if geometry is None or geometry.is_empty:
        return np.zeros((0, 2, 2))
    out = []
    for ring in shapely.get_parts(shapely.boundary(geometry)):
        c = shapely.get_coordinates(ring)
        if len(c) >= 2:
            out.append(np.stack([c[:-1], c[1:]], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2, 2))


def _cells_touching_segments(raster: Raster, coords: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: the cells whose interior a segment of ``coords`` (S, 2,
    2) meets, found exactly among the cells of each segment's bounding box."""
    ny, nx = raster.shape
    out = np.zeros((ny, nx), dtype=bool)
    lo = coords.min(axis=1)
    hi = coords.max(axis=1)
    i0 = np.clip(np.floor((lo[:, 0] - raster.x0) / raster.dx).astype(int) - 1, 0, nx - 1)
    i1 = np.clip(np.floor((hi[:, 0] - raster.x0) / raster.dx).astype(int) + 1, 0, nx - 1)
    j0 = np.clip(np.floor((lo[:, 1] - raster.y0) / raster.dy).astype(int) - 1, 0, ny - 1)
    j1 = np.clip(np.floor((hi[:, 1] - raster.y0) / raster.dy).astype(int) + 1, 0, ny - 1)
    cand_i, cand_j, seg = [], [], []
    for k in range(len(coords)):
        J, I = np.mgrid[j0[k]:j1[k] + 1, i0[k]:i1[k] + 1]
        cand_i.append(I.ravel())
        cand_j.append(J.ravel())
        seg.append(np.full(I.size, k))
    ci, cj, sk = np.concatenate(cand_i), np.concatenate(cand_j), np.concatenate(seg)
    boxes = shapely.box(raster.x0 + ci * raster.dx, raster.y0 + cj * raster.dy,
                        raster.x0 + (ci + 1) * raster.dx, raster.y0 + (cj + 1) * raster.dy)
    # the segment meets the cell's interior (a coast along a cell edge leaves the cell alone: the land's
    # interior on the other side lies in the neighbour, which is flagged)
    hit = shapely.relate_pattern(boxes, shapely.linestrings(coords[sk]), "T********")
    out[cj[hit], ci[hit]] = True
    return out


# --------------------------------------------------------------------------- k-means


def _blueness(rgb: np.ndarray) -> np.ndarray:
    """How blue colours are: blue minus the mean of red and green."""
    return rgb[..., 2] - 0.5 * (rgb[..., 0] + rgb[..., 1])


def kmeans_map_values(
    colours: np.ndarray, k: int = 3, seed: int = 0, max_fit_pixels: int = 50_000
) -> np.ndarray:
    """Map values of ``colours`` (N, 3) RGB pixels by k-means (paper sec. 4.1 C).

    * water (1): the cluster whose centre is bluest (blue - (red + green) / 2);
    * land (0): the other cluster whose centre is farthest (RGB distance) from
      the water centre, i.e. least like water;
    * any remaining cluster is uncertain: ``0.01 + 0.29 (1 - min(d / d_land, 1))``,
      where ``d`` is the pixel colour's distance to the water centre and
      ``d_land`` the land centre's, so values lie in [0.01, 0.3] and pixels
      more like water get higher values.

    The clusters are fitted on at most ``max_fit_pixels`` pixels drawn with
    ``seed`` and every pixel is then assigned to its nearest centre. With fewer
    distinct colours than ``k``, ``k`` shrinks; a single colour is all water
    if it is bluish (blueness > 0), else all land.
    """
    from sklearn.cluster import KMeans

    colours = np.asarray(colours, dtype=float)
    rng = np.random.default_rng(seed)
    sample = colours
    if len(colours) > max_fit_pixels:
        sample = colours[rng.choice(len(colours), max_fit_pixels, replace=False)]
    k_eff = min(int(k), len(np.unique(sample, axis=0)))
    if k_eff < 2:
        return np.full(len(colours), 1.0 if _blueness(sample[0]) > 0 else 0.0)
    km = KMeans(n_clusters=k_eff, n_init=4, random_state=seed).fit(sample)
    centres = km.cluster_centers_
    labels = km.predict(colours)
    water = int(np.argmax(_blueness(centres)))
    centre_dist = np.linalg.norm(centres - centres[water], axis=1)
    centre_dist[water] = -np.inf
    land = int(np.argmax(centre_dist))
    pixel_dist = np.linalg.norm(colours - centres[water], axis=1)
    values = 0.01 + 0.29 * (1.0 - np.minimum(pixel_dist / centre_dist[land], 1.0))
    values[labels == water] = 1.0
    values[labels == land] = 0.0
    return values


def _load_rgb(path_or_array) -> np.ndarray:
    """An (H, W, 3) float RGB array from an image path or array (alpha dropped)."""
    if isinstance(path_or_array, np.ndarray):
        rgb = np.asarray(path_or_array, dtype=float)
    else:
        from PIL import Image

        try:
            with Image.open(path_or_array) as img:
                width, height = img.size
                check_memory("", f"a map image of {width} x {height} pixels",
                             float(width) * float(height) * IMAGE_BYTES_PER_PIXEL, "use a smaller image")
                rgb = np.asarray(img.convert("RGB"), dtype=float)
        except (OSError, SyntaxError, Image.DecompressionBombError) as exc:  # PIL's errors for unreadable files
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise ValueError(f"cannot read {path_or_array} as an image: {reason}") from None
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4):
        raise ValueError(f"expected an RGB(A) image of shape (H, W, 3|4), got {rgb.shape}")
    if min(rgb.shape[:2]) < 2:
        raise ValueError(f"the map image has {rgb.shape[1]} x {rgb.shape[0]} pixels; at least 2 x 2 are needed")
    return rgb[..., :3]


# --------------------------------------------------------------------------- coastline data


@lru_cache(maxsize=1)
def load_gulf_st_vincent_lonlat():
    """The packaged GSHHG extract as ``(land, bbox)``: ``land`` is a shapely
    geometry in (lon, lat) degrees (level-1 land minus level-2 lakes) and
    ``bbox`` the extract's coverage ``(lon_min, lat_min, lon_max, lat_max)``."""
    package, name = _GULF_RESOURCE
    text = resources.files(package).joinpath(name).read_text(encoding="utf-8")
    collection = json.loads(text)
    by_level: dict[int, list] = {}
    for feature in collection["features"]:
        level = int(feature["properties"]["level"])
        by_level.setdefault(level, []).append(shapely.geometry.shape(feature["geometry"]))
    land = shapely.union_all(by_level.get(1, []))
    lakes = by_level.get(2, [])
    if lakes:
        land = land.difference(shapely.union_all(lakes))
    return land, tuple(collection["bbox"])


def _project_lonlat(geometry, frame: "LocalFrame"):
    """A (lon, lat) geometry in the local frame (metres)."""

    def to_xy(coords: np.ndarray) -> np.ndarray:
        x, y = frame.to_local(coords[:, 1], coords[:, 0])
        return np.column_stack([x, y])

    return shapely.transform(geometry, to_xy)


def _area_lonlat_bounds(frame: "LocalFrame", x_range, y_range, samples: int = 9):
    """Lon/lat bounding box of a local rectangle (edges sampled)."""
    t = np.linspace(0.0, 1.0, samples)
    xs = x_range[0] + t * (x_range[1] - x_range[0])
    ys = y_range[0] + t * (y_range[1] - y_range[0])
    ex = np.concatenate([xs, xs, np.full(samples, x_range[0]), np.full(samples, x_range[1])])
    ey = np.concatenate([np.full(samples, y_range[0]), np.full(samples, y_range[1]), ys, ys])
    lat, lon = frame.to_geo(ex, ey)
    return lon.min(), lat.min(), lon.max(), lat.max()


# --------------------------------------------------------------------------- terrain


def _as_range(values, name: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in values)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ValueError(f"{name} must be two finite increasing numbers (m), got {values!r}")
    return lo, hi


def _split_xy(points) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=float)
    if p.ndim == 0 or p.shape[-1] not in (2, 3):
        raise ValueError(f"points must have shape (..., 2) or (..., 3), got {p.shape}")
    return p[..., 0], p[..., 1]


@dataclass(frozen=True, eq=False)
class Terrain:
    """Land / water map over ``x_range`` x ``y_range`` (local metres).

    Use the classmethod builders; the signed-distance grid and the casadi
    function are computed on first use and cached.

    Attributes
    ----------
    x_range, y_range:
        The area, ``(min, max)`` in metres.
    raster:
        The map values on a cell-centred grid covering the area (and possibly a
        margin around it); see :class:`Raster`.
    blocked_below:
        Cells with a value below this are forbidden (land and uncertain).
    out_of_area_is_land:
        Whether everything outside the area is forbidden (see module doc).
    """

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    raster: Raster
    blocked_below: float = 0.5
    out_of_area_is_land: bool = False
    #: the land as a shapely geometry in local metres when the map was built
    #: from polygons (None: the forbidden raster cells are the land)
    geometry: object = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "x_range", _as_range(self.x_range, "x_range"))
        object.__setattr__(self, "y_range", _as_range(self.y_range, "y_range"))
        self._area_slices()  # validates that the raster tiles the area

    # ---------------------------------------------------------------- builders

    @classmethod
    def open_water(
        cls, x_range, y_range, resolution_m: float = 20.0, *, out_of_area_is_land: bool = False
    ) -> "Terrain":
        """No land anywhere; ``resolution_m`` (m) only sets the nominal grid."""
        x_range, y_range = _as_range(x_range, "x_range"), _as_range(y_range, "y_range")
        x0, y0, dx, dy, nx, ny = _aligned_raster_spec(x_range, y_range, resolution_m, 0.0)
        values = np.broadcast_to(np.float64(1.0), (ny, nx))  # no memory, read-only
        return cls(x_range, y_range, Raster(values, x0, y0, dx, dy), out_of_area_is_land=out_of_area_is_land)

    @classmethod
    def from_polygons(
        cls,
        polygons_xy: Iterable | object,
        x_range,
        y_range,
        resolution_m: float = 20.0,
        *,
        margin_m: float = 2000.0,
        out_of_area_is_land: bool = False,
    ) -> "Terrain":
        """Land given as shapely polygons in local metres (one geometry or an iterable).

        The raster has cells of about ``resolution_m`` (m) and extends
        ``margin_m`` (m) beyond the area so land just outside still counts.
        """
        x_range, y_range = _as_range(x_range, "x_range"), _as_range(y_range, "y_range")
        if isinstance(polygons_xy, shapely.Geometry):
            geometry = polygons_xy
        else:
            geometry = shapely.union_all(list(polygons_xy))
        x0, y0, dx, dy, nx, ny = _aligned_raster_spec(x_range, y_range, resolution_m, margin_m)
        check_raster_memory(nx, ny, resolution_m)
        geometry = shapely.clip_by_rect(geometry, x0, y0, x0 + nx * dx, y0 + ny * dy)
        values = rasterise(geometry, x0, y0, dx, dy, nx, ny)
        return cls(x_range, y_range, Raster(values, x0, y0, dx, dy), out_of_area_is_land=out_of_area_is_land,
                   geometry=geometry)

    @classmethod
    def gulf_st_vincent(
        cls,
        frame: "LocalFrame",
        x_range,
        y_range,
        resolution_m: float = 20.0,
        *,
        margin_m: float = 3000.0,
        out_of_area_is_land: bool = False,
    ) -> "Terrain":
        """The real Gulf St Vincent coastline (packaged GSHHG full-resolution
        extract, lon 137.5-138.7 E, lat 34.4-35.8 S) projected with ``frame``.

        The area (local metres) must lie inside the extract's coverage; land up
        to ``margin_m`` (m) around it is rasterised too (beyond the coverage
        the margin is water).
        """
        x_range, y_range = _as_range(x_range, "x_range"), _as_range(y_range, "y_range")
        land_ll, (lon_min, lat_min, lon_max, lat_max) = load_gulf_st_vincent_lonlat()
        a_lon0, a_lat0, a_lon1, a_lat1 = _area_lonlat_bounds(frame, x_range, y_range)
        if a_lon0 < lon_min or a_lon1 > lon_max or a_lat0 < lat_min or a_lat1 > lat_max:
            raise ValueError(
                f"area spans lon {a_lon0:.4f}..{a_lon1:.4f}, lat {a_lat0:.4f}..{a_lat1:.4f}: outside the "
                f"Gulf St Vincent coastline data (lon {lon_min}..{lon_max}, lat {lat_min}..{lat_max})"
            )
        x0, y0, dx, dy, nx, ny = _aligned_raster_spec(x_range, y_range, resolution_m, margin_m)
        check_raster_memory(nx, ny, resolution_m)
        b_lon0, b_lat0, b_lon1, b_lat1 = _area_lonlat_bounds(frame, (x0, x0 + nx * dx), (y0, y0 + ny * dy))
        pad = 0.01  # degrees, so that the local clip below is the exact one
        near = shapely.clip_by_rect(land_ll, b_lon0 - pad, b_lat0 - pad, b_lon1 + pad, b_lat1 + pad)
        land_xy = shapely.clip_by_rect(_project_lonlat(near, frame), x0, y0, x0 + nx * dx, y0 + ny * dy)
        values = rasterise(land_xy, x0, y0, dx, dy, nx, ny)
        return cls(x_range, y_range, Raster(values, x0, y0, dx, dy), out_of_area_is_land=out_of_area_is_land,
                   geometry=land_xy)

    @classmethod
    def from_water_fraction(
        cls,
        water,
        x_range,
        y_range,
        resolution_m: float = 20.0,
        *,
        margin_m: float = 2000.0,
        out_of_area_is_land: bool = False,
    ) -> "Terrain":
        """Land from a map of the fraction of water, e.g. an ocean model's
        land/sea mask interpolated between its nodes.

        ``water(X, Y)`` gives, at local points (m, arrays of one shape), the
        fraction of water: 1 water, 0 land, NaN unknown. Cells of about
        ``resolution_m`` (m) take it as their map value (forbidden below 0.5:
        the coast lies half-way between a land node and a water node).
        Unknown cells inside the area are forbidden; in the ``margin_m`` (m)
        around it they are water, as beyond any raster.
        """
        x_range, y_range = _as_range(x_range, "x_range"), _as_range(y_range, "y_range")
        x0, y0, dx, dy, nx, ny = _aligned_raster_spec(x_range, y_range, resolution_m, margin_m)
        check_raster_memory(nx, ny, resolution_m)
        X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dy)
        values = np.clip(np.asarray(water(X, Y), float), 0.0, 1.0)
        in_area = (X >= x_range[0]) & (X <= x_range[1]) & (Y >= y_range[0]) & (Y <= y_range[1])
        values = np.where(np.isfinite(values), values, np.where(in_area, 0.0, 1.0))
        return cls(x_range, y_range, Raster(values, x0, y0, dx, dy), out_of_area_is_land=out_of_area_is_land)

    @classmethod
    def from_image(
        cls,
        path_or_array,
        x_range,
        y_range,
        k: int = 3,
        seed: int = 0,
        *,
        out_of_area_is_land: bool = False,
    ) -> "Terrain":
        """An RGB map image (path or (H, W, 3|4) array) stretched over the area.

        One cell per pixel; image row 0 is the north edge, column 0 the west
        edge. Pixels are clustered by :func:`kmeans_map_values` (k clusters,
        seeded) into water (1), land (0) and uncertain ([0.01, 0.3]).
        """
        x_range, y_range = _as_range(x_range, "x_range"), _as_range(y_range, "y_range")
        rgb = _load_rgb(path_or_array)
        height, width = rgb.shape[:2]
        values = kmeans_map_values(rgb.reshape(-1, 3), k=k, seed=seed).reshape(height, width)[::-1]
        dx = (x_range[1] - x_range[0]) / width
        dy = (y_range[1] - y_range[0]) / height
        raster = Raster(np.ascontiguousarray(values), x_range[0], y_range[0], dx, dy)
        return cls(x_range, y_range, raster, out_of_area_is_land=out_of_area_is_land)

    # ---------------------------------------------------------------- grid views

    def _area_slices(self) -> tuple[slice, slice]:
        """Row / column slices of the raster that cover exactly the area."""
        if "slices" not in self._cache:
            r = self.raster
            fi0, fi1 = (self.x_range[0] - r.x0) / r.dx, (self.x_range[1] - r.x0) / r.dx
            fj0, fj1 = (self.y_range[0] - r.y0) / r.dy, (self.y_range[1] - r.y0) / r.dy
            idx = [int(round(v)) for v in (fi0, fi1, fj0, fj1)]
            if not np.allclose([fi0, fi1, fj0, fj1], idx, atol=1e-6) or idx[0] < 0 or idx[2] < 0 \
                    or idx[1] > r.shape[1] or idx[3] > r.shape[0]:
                raise ValueError("the raster must cover the area with whole cells aligned to its edges")
            self._cache["slices"] = (slice(idx[2], idx[3]), slice(idx[0], idx[1]))
        return self._cache["slices"]

    @property
    def map_values(self) -> np.ndarray:
        """(ny, nx) map values over the area, row 0 south: 1 water, 0 land, between uncertain."""
        rows, cols = self._area_slices()
        view = self.raster.values[rows, cols]
        view.flags.writeable = False
        return view

    @property
    def x_grid(self) -> np.ndarray:
        """(nx,) x of the cell centres of ``map_values`` (m)."""
        return self.raster.x_centres[self._area_slices()[1]]

    @property
    def y_grid(self) -> np.ndarray:
        """(ny,) y of the cell centres of ``map_values`` (m)."""
        return self.raster.y_centres[self._area_slices()[0]]

    @property
    def cell_size(self) -> tuple[float, float]:
        """(dx, dy) of the grid cells (m)."""
        return self.raster.dx, self.raster.dy

    @property
    def forbidden_grid(self) -> np.ndarray:
        """(ny, nx) bool over the area: cells with value < ``blocked_below``."""
        rows, cols = self._area_slices()
        return self._forbidden[rows, cols]

    @property
    def signed_distance_grid(self) -> np.ndarray:
        """(ny, nx) signed distance (m) at the cell centres of the area
        (positive in water), ignoring ``out_of_area_is_land``."""
        rows, cols = self._area_slices()
        return self.signed_distance_raster[rows, cols]

    @property
    def has_land(self) -> bool:
        """Whether any cell of the raster (area or margin) is forbidden, or the
        land geometry has any part (a spit thinner than a cell included)."""
        if "has_land" not in self._cache:
            values = self.raster.values
            # a broadcast open-water raster has one distinct element: check it alone
            probe = values if values.strides != (0, 0) else values[:1, :1]
            self._cache["has_land"] = bool((probe < self.blocked_below).any()) or (
                self.geometry is not None and not self.geometry.is_empty)
        return self._cache["has_land"]

    @property
    def land_fraction(self) -> float:
        """Fraction of the area's cells that are forbidden."""
        return float(self.forbidden_grid.mean()) if self.has_land else 0.0

    @property
    def _forbidden(self) -> np.ndarray:
        if "forbidden" not in self._cache:
            self._cache["forbidden"] = np.asarray(self.raster.values < self.blocked_below)
        return self._cache["forbidden"]

    @property
    def _touch(self) -> np.ndarray:
        """The forbidden cells and every cell the land geometry touches: no
        land hides in a cell outside this set (a spit thinner than a cell
        included)."""
        if "touch" not in self._cache:
            f = self._forbidden
            if self.geometry is not None and not self.geometry.is_empty:
                coords = self.boundary_segment_coords
                if len(coords):
                    f = f | _cells_touching_segments(self.raster, coords)
            self._cache["touch"] = f
        return self._cache["touch"]

    @property
    def signed_distance_raster(self) -> np.ndarray:
        """Signed distance (m, read-only) at the centre of every cell of the
        raster (the area and its margin; :attr:`signed_distance_grid` is the
        area's part): the distance transform of the
        forbidden cells, replaced near the coast (two cells) by the exact
        distance to the land geometry where there is one, and never positive
        in a cell the land touches (so that a spit thinner than a cell still
        shows in the interpolated field)."""
        if "sd" not in self._cache:
            r = self.raster
            if self.has_land:
                sd = signed_distance_grid(self._forbidden, r.dx, r.dy)
                if self.geometry is not None and not self.geometry.is_empty:
                    touch = self._touch
                    band = (np.abs(sd) < 2.0 * max(r.dx, r.dy)) | touch
                    jj, ii = np.nonzero(band)
                    sd[jj, ii] = self._exact_signed_distance(r.x_centres[ii], r.y_centres[jj])
                    sd = np.where(touch, np.minimum(sd, 0.0), sd)
            else:  # one value everywhere: a read-only broadcast, whatever the raster's size
                sd = np.broadcast_to(np.float64(NO_LAND_DISTANCE), r.shape)
            sd.flags.writeable = False
            self._cache["sd"] = sd
        return self._cache["sd"]

    def _exact_signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Exact signed distance (m) of points to the land geometry (positive in
        water): the compiled distance to the boundary segments
        (:meth:`coast_index`), the same values as :meth:`_exact_signed_distance_shapely`."""
        from models._compiled_physics import coast_signed_distance

        return coast_signed_distance(self.coast_index, x, y).reshape(np.shape(x))

    def exact_signed_distance(self, xy) -> np.ndarray:
        """Exact signed distance (m) of points (..., 2+) to the land geometry,
        positive in water (without land: ``NO_LAND_DISTANCE``)."""
        x, y = _split_xy(xy)
        if not self.has_land:
            return np.full(np.shape(x), NO_LAND_DISTANCE)
        return self._exact_signed_distance(np.asarray(x, float), np.asarray(y, float))

    def _exact_signed_distance_shapely(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The definition of :meth:`_exact_signed_distance` by shapely (GEOS)."""
        if "boundary" not in self._cache:
            b = shapely.boundary(self.land_geometry)
            shapely.prepare(b)
            self._cache["boundary"] = b
        d = shapely.distance(shapely.points(x, y), self._cache["boundary"]) if len(x) else np.zeros(0)
        d = np.where(np.isfinite(d), d, NO_LAND_DISTANCE)
        inside = shapely.intersects_xy(self.land_geometry, x, y)
        return np.where(inside, -d, d)

    # ---------------------------------------------------------------- queries

    def _box_distance(self, x: np.ndarray, y: np.ndarray):
        """Distance (m) to the area's edge: positive inside, negative outside
        (outside: minus the largest per-axis excess, a lower bound of the true
        distance). Used when ``out_of_area_is_land``."""
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.minimum(np.minimum(x - x0, x1 - x), np.minimum(y - y0, y1 - y))

    def is_land(self, xy) -> np.ndarray:
        """Whether points are forbidden (land or uncertain), bool of shape ``xy.shape[:-1]``.

        ``xy``: (..., 2) or (..., 3) in metres (z ignored). A map built from
        polygons answers exactly (:meth:`contains`); a raster map by the cell
        containing the point. Off the raster: water, unless
        ``out_of_area_is_land``. Non-finite points are forbidden.
        """
        x, y = _split_xy(xy)
        if self.geometry is not None:
            return self.contains(xy)
        if self.has_land:
            result = self.raster.cell_lookup(self._forbidden, x, y, outside=False)
        else:
            result = np.zeros(np.shape(x), dtype=bool)
        result = result | ~(np.isfinite(x) & np.isfinite(y))
        if self.out_of_area_is_land:
            with np.errstate(invalid="ignore"):
                result |= ~(self._box_distance(x, y) >= 0.0)
        return result

    def signed_distance(self, xy) -> np.ndarray:
        """Signed distance (m) to the nearest forbidden region, shape ``xy.shape[:-1]``.

        Positive in water, negative inside land; bilinear between cell
        centres of the grid from ``scipy.ndimage.distance_transform_edt``
        (accurate to about one cell). Off the raster the nearest grid value is
        used. Without land: ``NO_LAND_DISTANCE`` (1e9). With
        ``out_of_area_is_land`` the distance to the area's edge also bounds it.
        """
        x, y = _split_xy(xy)
        if self.has_land:
            sd = self.raster.bilinear(self.signed_distance_raster, x, y)
        else:
            sd = np.full(np.shape(x), NO_LAND_DISTANCE)
        if self.out_of_area_is_land:
            sd = np.minimum(sd, self._box_distance(x, y))
        return sd

    def in_main_water(self, xy, clearance_m: float = 0.0) -> np.ndarray:
        """Whether points lie in the largest connected body of water whose
        cells are more than ``clearance_m`` (m) from land: bool of shape
        ``xy.shape[:-1]``. Waypoints drawn there can all reach each other."""
        x, y = _split_xy(xy)
        if not self.has_land:
            return ~self.is_land(xy)
        key = ("main_water", float(clearance_m))
        if key not in self._cache:
            from scipy import ndimage

            free = self.signed_distance_raster > clearance_m
            labels, n = ndimage.label(free)
            if n == 0:
                main = np.zeros_like(free)
            else:
                sizes = ndimage.sum(free, labels, range(1, n + 1))
                main = labels == (1 + int(np.argmax(sizes)))
            self._cache[key] = main
        inside = self.raster.cell_lookup(self._cache[key], x, y, outside=False)
        return inside & (self.signed_distance(xy) > clearance_m)

    def segment_hits_land(self, a, b, step_m: float | None = None) -> np.ndarray:
        """Whether the straight segments ``a -> b`` touch a forbidden cell.

        ``a``, ``b``: (..., 2) or (..., 3) in metres, broadcast together (z
        ignored). Each segment is sampled (ends included) every ``step_m``
        metres, by default half the smaller cell size. Returns bool of the
        broadcast shape without the last axis.
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        ax, ay = _split_xy(a)
        bx, by = _split_xy(b)
        ax, ay, bx, by = np.broadcast_arrays(ax, ay, bx, by)
        shape = ax.shape
        if not self.has_land and not self.out_of_area_is_land:
            return ~(np.isfinite(ax) & np.isfinite(ay) & np.isfinite(bx) & np.isfinite(by))
        step = float(step_m) if step_m is not None else 0.5 * min(self.cell_size)
        if not step > 0:
            raise ValueError(f"step_m must be positive, got {step_m}")
        ax, ay = ax.ravel(), ay.ravel()
        dx, dy = bx.ravel() - ax, by.ravel() - ay
        length = np.hypot(dx, dy)
        finite = np.isfinite(length)
        if not finite.all():  # non-finite segments hit; sample them as points at 0
            ax, ay, dx, dy = (np.where(finite, v, 0.0) for v in (ax, ay, dx, dy))
            length = np.where(finite, length, 0.0)
        if len(length) == 0:
            return np.zeros(shape, dtype=bool)
        counts = np.ceil(length / step).astype(np.intp) + 1  # samples per segment, ends included
        first = np.cumsum(counts) - counts
        seg = np.repeat(np.arange(len(counts)), counts)
        t = (np.arange(len(seg)) - first[seg]) / np.maximum(counts - 1, 1)[seg]
        points = np.stack([ax[seg] + t * dx[seg], ay[seg] + t * dy[seg]], axis=-1)
        hits = np.logical_or.reduceat(self.is_land(points), first)
        return (hits | ~finite).reshape(shape)

    # ---------------------------------------------------------------- exact geometry

    @property
    def land_geometry(self):
        """The forbidden region over the raster's extent as a shapely geometry
        in local metres: the polygons the map was built from, or the union of
        the forbidden cells (land and uncertain) of a raster map; empty
        without land. (Outside the area with ``out_of_area_is_land`` is not
        included: :meth:`segment_clearance` adds it.)"""
        if "land_geometry" not in self._cache:
            if not self.has_land:
                g = shapely.Polygon()
            elif self.geometry is not None:
                g = self.geometry
            else:
                r = self.raster
                g = cells_geometry(self._forbidden, r.x0, r.y0, r.dx, r.dy)
            shapely.prepare(g)
            self._cache["land_geometry"] = g
        return self._cache["land_geometry"]

    @property
    def _boundary_tree(self):
        """STRtree of the land's boundary as short segments, and the segments."""
        if "boundary_tree" not in self._cache:
            coords = boundary_segments(self.land_geometry)
            lines = shapely.linestrings(coords) if len(coords) else np.zeros(0, dtype=object)
            self._cache["boundary_tree"] = (shapely.STRtree(lines), coords)
        return self._cache["boundary_tree"]

    @property
    def boundary_segment_coords(self) -> np.ndarray:
        """(S, 2, 2) end points (m) of the land boundary's straight segments."""
        return self._boundary_tree[1]

    @property
    def coast_index(self):
        """The land's boundary segments in a uniform bucket grid
        (:class:`models._compiled_physics.CoastIndex`): the compiled exact
        distance and point-in-land queries of the shared evaluation."""
        if "coast_index" not in self._cache:
            from models._compiled_physics import coast_index

            self._cache["coast_index"] = coast_index(self.boundary_segment_coords, self.land_geometry)
        return self._cache["coast_index"]

    @property
    def touch_distance_grid(self) -> np.ndarray:
        """Distance (m, read-only) from each cell centre of the raster to the
        nearest centre of a cell that touches land (0 on those): the basis of
        :meth:`clearance_lower_bound`."""
        if "touch_edt" not in self._cache:
            touch = self._touch
            if touch.any():
                from scipy import ndimage

                F = ndimage.distance_transform_edt(~touch, sampling=(self.raster.dy, self.raster.dx))
            else:
                F = np.full(touch.shape, NO_LAND_DISTANCE)
            F.flags.writeable = False
            self._cache["touch_edt"] = F
        return self._cache["touch_edt"]

    @property
    def land_kernel_args(self) -> tuple:
        """What the compiled land stage (:func:`models._compiled_physics.land_stage`)
        reads of this terrain, built once: ``(has_land, out_of_area_is_land,
        area (x0, x1, y0, y1) m, raster (x0, y0, dx, dy) m,``
        :attr:`touch_distance_grid`, :attr:`signed_distance_raster`, then the
        arrays of :attr:`coast_index` ``)`` (placeholders where there is no land)."""
        if "kernel_args" not in self._cache:
            r = self.raster
            has = bool(self.has_land)
            if has:
                F = np.ascontiguousarray(self.touch_distance_grid, float)
                SD = np.ascontiguousarray(self.signed_distance_raster, float)
                coast = self.coast_index
            else:
                from models._compiled_physics import coast_index

                F = SD = np.zeros((2, 2))
                coast = coast_index(np.zeros((0, 2, 2)), None)
            (x0, x1), (y0, y1) = self.x_range, self.y_range
            self._cache["kernel_args"] = (has, bool(self.out_of_area_is_land), np.array([x0, x1, y0, y1], float),
                                          np.array([r.x0, r.y0, r.dx, r.dy], float), F, SD) + coast.args
        return self._cache["kernel_args"]

    def clearance_lower_bound(self, xy) -> np.ndarray:
        """A proven lower bound (m) of the distance from points to the land
        (the exact geometry), shape ``xy.shape[:-1]``; -inf off the raster.

        Cells that touch land are flagged and ``F`` is the exact distance from
        each cell centre to the nearest flagged centre. F is 1-Lipschitz, so
        its bilinear interpolant is within half a cell diagonal of it, and
        every land point lies within half a diagonal of a flagged centre:
        ``distance >= bilinear(F) - diagonal``. (With ``out_of_area_is_land``
        the distance to the area's edge bounds it too.)"""
        x, y = _split_xy(xy)
        if not self.has_land:
            lb = np.full(np.shape(x), NO_LAND_DISTANCE)
        else:
            r = self.raster
            lb = r.bilinear(self.touch_distance_grid, x, y) - math.hypot(r.dx, r.dy)
            with np.errstate(invalid="ignore"):
                off = ~((x >= r.x0) & (x <= r.x1) & (y >= r.y0) & (y <= r.y1))
            lb = np.where(off | ~np.isfinite(lb), -np.inf, lb)
        if self.out_of_area_is_land:
            lb = np.minimum(lb, self._box_distance(x, y))
        return lb

    def contains(self, xy) -> np.ndarray:
        """Whether points (..., 2|3) lie in the land geometry (exact; the
        boundary counts as land; outside the area too with
        ``out_of_area_is_land``). Non-finite points count as land."""
        x, y = _split_xy(xy)
        x, y = np.broadcast_arrays(np.atleast_1d(x), np.atleast_1d(y))
        ok = np.isfinite(x) & np.isfinite(y)
        out = ~ok
        if self.has_land and ok.any():
            out[ok] = shapely.intersects_xy(self.land_geometry, x[ok], y[ok])
        if self.out_of_area_is_land:
            with np.errstate(invalid="ignore"):
                out |= ~(self._box_distance(x, y) >= 0.0)
        return out.reshape(np.shape(_split_xy(xy)[0]))

    def segment_clearance(self, a, b) -> np.ndarray:
        """Exact signed clearance (m) of straight segments a -> b (..., 2|3)
        from the land geometry: the distance from the segment to the land
        when it stays in water, minus the distance to the coast when it lies
        inside land, and 0 when it touches or crosses the coast. Shape: the
        broadcast shape without the last axis."""
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        ax, ay = _split_xy(a)
        bx, by = _split_xy(b)
        ax, ay, bx, by = np.broadcast_arrays(ax, ay, bx, by)
        shape = ax.shape
        out = np.full(shape, NO_LAND_DISTANCE).ravel()
        finite = (np.isfinite(ax) & np.isfinite(ay) & np.isfinite(bx) & np.isfinite(by)).ravel()
        if self.has_land and finite.any():
            tree, coords = self._boundary_tree
            pa = np.stack([ax.ravel()[finite], ay.ravel()[finite]], -1)
            pb = np.stack([bx.ravel()[finite], by.ravel()[finite]], -1)
            d = np.full(len(pa), NO_LAND_DISTANCE)
            if len(coords):
                lines = shapely.linestrings(np.stack([pa, pb], 1))
                (qi, _), dist = tree.query_nearest(lines, return_distance=True, all_matches=False)
                np.minimum.at(d, qi, dist)
            inside = shapely.contains_xy(self.land_geometry, pa[:, 0], pa[:, 1]) & (d > 0)
            out[np.nonzero(finite)[0]] = np.where(inside, -d, d)
        out[~finite] = -NO_LAND_DISTANCE
        out = out.reshape(shape)
        if self.out_of_area_is_land:
            out = np.minimum(out, np.minimum(self._box_distance(ax, ay), self._box_distance(bx, by)))
        return out

    def casadi_signed_distance(self, max_nodes: int = 200) -> "casadi.Function":
        """A casadi Function ``sd(x, y) -> signed distance (m)`` for NLP planners.

        Scalar inputs (m). A cubic B-spline (``casadi.interpolant(...,
        'bspline', ...)``) through :meth:`signed_distance` sampled on a grid
        over the area plus two nodes of margin, at most ``max_nodes`` nodes per
        axis (fitting cost grows fast with the grid: ~0.4 s at 200 x 200).
        Without land: the constant ``NO_LAND_DISTANCE``. With
        ``out_of_area_is_land`` the area-edge distance bounds it (``fmin``).
        Cached per ``max_nodes``.
        """
        key = ("casadi", int(max_nodes))
        if key not in self._cache:
            self._cache[key] = self._build_casadi(int(max_nodes))
        return self._cache[key]

    def _build_casadi(self, max_nodes: int):
        import casadi as ca

        x = ca.MX.sym("x")
        y = ca.MX.sym("y")
        if self.has_land:
            xs, ys = self._casadi_nodes(max_nodes)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            values = self.signed_distance(np.stack([gx, gy], axis=-1))
            spline = ca.interpolant("sd_spline", "bspline", [xs, ys], values.ravel(order="F"))
            expr = spline(ca.vertcat(x, y))
        else:
            expr = ca.MX(NO_LAND_DISTANCE)
        if self.out_of_area_is_land:
            (x0, x1), (y0, y1) = self.x_range, self.y_range
            expr = ca.fmin(expr, ca.fmin(ca.fmin(x - x0, x1 - x), ca.fmin(y - y0, y1 - y)))
        return ca.Function("sd", [x, y], [expr], ["x", "y"], ["sd"])

    def _casadi_nodes(self, max_nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Spline nodes (m): about one per cell, at most ``max_nodes`` per axis,
        over the area plus two node spacings, within the raster."""
        if max_nodes < 4:
            raise ValueError(f"max_nodes must be at least 4, got {max_nodes}")
        r = self.raster
        axes = []
        for (lo, hi), cell, (rlo, rhi) in (
            (self.x_range, r.dx, (r.x0 + 0.5 * r.dx, r.x1 - 0.5 * r.dx)),
            (self.y_range, r.dy, (r.y0 + 0.5 * r.dy, r.y1 - 0.5 * r.dy)),
        ):
            n = min(max_nodes, int(math.ceil((hi - lo) / cell)) + 5)
            spacing = (hi - lo) / max(n - 5, 1)
            axes.append(np.linspace(max(lo - 2 * spacing, rlo), min(hi + 2 * spacing, rhi), n))
        return axes[0], axes[1]
