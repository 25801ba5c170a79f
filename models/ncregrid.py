"""From a file's nodes to the scenario's regular local grid (for :mod:`models.netcdf`).

The reader gathers a field's values on the file's own nodes as
:class:`Part` s (east and north components, m/s, on one window of one
horizontal grid; a staggered pair gives two parts that add up). This module
interpolates them onto a regular grid of the local frame
(:func:`models.ncgrid.interpolation_weights`: bilinear on lon/lat grids,
linear on a triangulation of curvilinear ones) and chooses that grid's
spacing:

- **The default resolution keeps the file's values.** It starts at half the
  file's node spacing (between 1/256 and 1/8 of the area's larger side) and is
  refined until the regridded field, evaluated at every file node inside the
  area, reproduces the file's east/north velocity there within
  :data:`NODE_TOLERANCE` (1 %) of the largest speed at those nodes (over every
  time and level; nodes where the regridded field is unknown, next to land,
  are not counted), or until the grid would hold more than
  :data:`AUTO_MAX_VALUES` values per component (then a warning and the
  reading say so: set ``resolution_m`` to go finer, up to :data:`MAX_VALUES`).
- An explicit ``resolution_m`` is used as given; the reading reports its
  error at the nodes all the same. One that would make more than
  :data:`MAX_VALUES` values per component is refused before anything is
  allocated (naming the key and the finest spacing the area allows).

Lengths in metres, speeds in m/s. Bad input raises
:class:`models.errors.ScenarioError` naming the scenario key.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from models.errors import ScenarioError
from models.ncfiles import sibling_key
from models.ncgrid import (
    Horizontal,
    box_perimeter,
    interpolation_weights,
    local_grid,
    local_grid_shape,
    regrid_regular,
    wrap,
)

__all__ = ["Part", "Regridded", "Target", "NODE_TOLERANCE", "MAX_VALUES", "AUTO_MAX_VALUES", "cutout", "check_coverage",
           "start_resolution", "regrid", "choose_resolution", "scalar_on", "refuse_too_fine", "values_limit",
           "FIELD_BYTES_PER_VALUE"]

#: the default resolution reproduces the file's velocities at its nodes within
#: this fraction of their largest speed
NODE_TOLERANCE = 0.01

#: Largest number of values per velocity component the re-gridded field may
#: hold (fewer under a smaller memory limit, :func:`values_limit`); finer
#: automatic grids are coarsened to stay below it, a finer ``resolution_m`` is refused.
MAX_VALUES = 20_000_000

#: The automatic resolution refines no further than this many values per
#: component (times x levels x nodes: about 100 MB for the field's three components)
AUTO_MAX_VALUES = 4_000_000

#: Bytes a run takes per regridded value of one component, all told: the three
#: components, the interpolation and the kernels' stacked copy (``synchron path``
#: on a 19 m WCOFS grid of 1.9e7 values per component peaked 1.7 GB above the
#: libraries): the memory limit (:mod:`models.limits`) caps the values at
#: limit / this, below :data:`MAX_VALUES` at the default 1.5 GB
FIELD_BYTES_PER_VALUE = 96

_MAX_REFINEMENTS = 8


def values_limit(max_values: int = MAX_VALUES) -> int:
    """The most values per component a regridded field may hold: ``max_values``,
    or fewer where the memory limit (``SYNCHRON_MEMORY_LIMIT_GB``) is smaller."""
    from models.limits import memory_limit_bytes

    return int(min(max_values, memory_limit_bytes() / FIELD_BYTES_PER_VALUE))


@dataclass
class Part:
    """Values on the window ``sel`` of the file grid ``grid``: ``east`` and
    ``north`` (nt, nz, rows, cols), m/s; ``north`` None for a scalar (w)."""

    grid: Horizontal
    sel: dict
    east: np.ndarray
    north: np.ndarray | None = None


@dataclass
class Regridded:
    """Parts on a regular local grid ``x``, ``y`` (m) of spacing ``res`` (m):
    the summed ``east``, ``north`` (nt, nz, ny, nx); ``error`` (m/s), the
    largest difference at the file's nodes in the area; ``top`` (m/s), the
    largest speed there; ``nodes``, how many were compared; ``limited``,
    whether the memory bound kept the grid coarser than asked."""

    x: np.ndarray
    y: np.ndarray
    res: float
    east: np.ndarray
    north: np.ndarray
    error: float
    top: float
    nodes: int
    limited: bool
    target: object = None  # the Target (grid and weights) the parts were regridded on

    @property
    def within_tolerance(self) -> bool:
        return self.nodes == 0 or self.error <= NODE_TOLERANCE * self.top

    def note(self, given: bool) -> str:
        """One line for ``synchron field``: the grid and how well it keeps the file's values."""
        spacing = max(float(np.diff(a).max()) if a.size > 1 else 0.0 for a in (self.x, self.y))
        head = f"regrid: {spacing:.4g} m local grid ({self.x.size} x {self.y.size} nodes)" + \
            (" (resolution_m)" if given else "")
        if self.nodes == 0:
            return head + "; no node of the file lies in the area (it is inside one of the file's cells)"
        share = 100.0 * self.error / self.top if self.top > 0 else 0.0
        line = (f"{head}; at the file's {self.nodes} nodes in the area its values are reproduced within "
                f"{self.error:.4f} m/s ({share:.2f} % of their largest speed, {self.top:.3f} m/s)")
        if self.limited and not self.within_tolerance:
            line += "; the size bound keeps the grid from being finer (set resolution_m, or a smaller area)"
        return line


# --------------------------------------------------------------------------- the window and the coverage


def _area_text(frame, x_range, y_range):
    alat, alon = frame.to_geo(*box_perimeter(x_range, y_range))
    alon = wrap(alon, frame.origin_lon)
    return f"lat {alat.min():.4f}..{alat.max():.4f}, lon {alon.min():.4f}..{alon.max():.4f}"


def _cover_text(grid, centre):
    b = grid.bounds(centre)
    return f"lat {b[0]:.4f}..{b[1]:.4f}, lon {b[2]:.4f}..{b[3]:.4f}"


def cutout(grid: Horizontal, frame, x_range, y_range, margin_m, label, key) -> dict:
    """isel indexers of the file's nodes over the operating box plus
    ``margin_m``; raises when the box is outside the file's coverage."""
    centre = frame.origin_lon
    px, py = box_perimeter((x_range[0] - margin_m, x_range[1] + margin_m),
                           (y_range[0] - margin_m, y_range[1] + margin_m))
    plat, plon = frame.to_geo(px, py)
    plon = wrap(plon, centre)
    sel = grid.window(float(plat.min()), float(plat.max()), float(plon.min()), float(plon.max()), centre)
    if any(len(v) == 0 for v in sel.values()):
        raise ScenarioError(key, f"{label}: the operating area ({_area_text(frame, x_range, y_range)}) is "
                                 f"outside the file's coverage ({_cover_text(grid, centre)})")
    if any(len(v) < 2 for v in sel.values()) and not grid.curvilinear:
        raise ScenarioError(key, f"{label}: the file has fewer than 2 nodes per horizontal axis over the "
                                 "operating area")
    return sel


def start_resolution(grid: Horizontal, frame, x_range, y_range, resolution_m, key) -> float:
    """The first spacing (m) to try: ``resolution_m``, else half the file's
    node spacing, between 1/256 and 1/8 of the area's larger side."""
    if resolution_m is not None:
        res = float(resolution_m)
        if not res > 0:
            raise ScenarioError(key, f"the grid resolution must be positive, got {resolution_m}")
        return res
    span = max(x_range[1] - x_range[0], y_range[1] - y_range[0], 1.0)
    return min(max(grid.spacing_m(frame.origin_lon) / 2.0, span / 256.0), span / 8.0)


def check_coverage(grid: Horizontal, frame, x_range, y_range, res, label, key) -> None:
    """Raise when the file covers none of the area; warn when it covers only
    part of it (the rest is NaN)."""
    x, y = local_grid(x_range, y_range, max(res, max(x_range[1] - x_range[0], y_range[1] - y_range[0]) / 256.0))
    X, Y = np.meshgrid(x, y)
    qlat, qlon = frame.to_geo(X, Y)
    qlon = wrap(qlon, frame.origin_lon)
    b = grid.bounds(frame.origin_lon)
    inside = (qlat >= b[0]) & (qlat <= b[1]) & (qlon >= b[2]) & (qlon <= b[3])
    if not inside.any():
        raise ScenarioError(key, f"{label}: the operating area ({_area_text(frame, x_range, y_range)}) is "
                                 f"outside the file's coverage ({_cover_text(grid, frame.origin_lon)})")
    if not inside.all():
        warnings.warn(f"{key}: {label} covers only part of the operating area "
                      f"({_area_text(frame, x_range, y_range)}; file: {_cover_text(grid, frame.origin_lon)}); "
                      "the rest is unknown (NaN)", stacklevel=5)


# --------------------------------------------------------------------------- regridding


def _values(x_range, y_range, res, n_layers) -> float:
    nx, ny = local_grid_shape(x_range, y_range, res)
    return float(nx) * float(ny) * n_layers


def refuse_too_fine(x_range, y_range, res, n_layers, key, max_values=MAX_VALUES) -> None:
    """Raise :class:`models.limits.MemoryLimitError` naming the resolution key
    (``current.resolution_m`` for ``current.path``) when an explicit spacing
    ``res`` (m) would make more than ``max_values`` values per component, with
    the finest spacing the area allows; checked before anything is allocated."""
    from models.errors import shown_number
    from models.limits import MemoryLimitError

    max_values = values_limit(max_values)
    values = _values(x_range, y_range, res, n_layers)
    if values <= max_values:
        return
    nx, ny = local_grid_shape(x_range, y_range, res)
    finest = res * (values / max_values) ** 0.5
    while _values(x_range, y_range, finest, n_layers) > max_values:
        finest *= 1.01
    raise MemoryLimitError(sibling_key(key, "resolution_m"),
                           f"{shown_number(res)} m makes a {nx:.6g} x {ny:.6g} node grid x {n_layers} times and "
                           f"levels = {values:.3g} values per component, over the limit of {max_values:,} "
                           f"(models.ncregrid: MAX_VALUES and the memory limit); the finest spacing this area allows "
                           f"is about "
                           f"{finest:.3g} m")


class Target:
    """The regular grid of one spacing and the interpolation weights of every part onto it.

    ``explicit``: ``res`` is the user's, refused when too fine
    (:func:`refuse_too_fine`); otherwise the grid is coarsened (``limited``)
    until it holds at most ``max_values`` values per component."""

    def __init__(self, frame, x_range, y_range, res, n_layers, key, label, max_values=MAX_VALUES,
                 explicit=False):
        if explicit:
            refuse_too_fine(x_range, y_range, res, n_layers, key, max_values)
        max_values = values_limit(max_values)
        limited = False
        while _values(x_range, y_range, res, n_layers) > max_values \
                and max(local_grid_shape(x_range, y_range, res)) > 2:
            res *= 1.5
            limited = True
        x, y = local_grid(x_range, y_range, res)
        X, Y = np.meshgrid(x, y)
        self.qlat, qlon = frame.to_geo(X, Y)
        self.qlon = wrap(qlon, frame.origin_lon)
        self.x, self.y, self.res, self.limited = x, y, res, limited
        self.frame, self.key, self.label = frame, key, label

    def weights(self, part: Part):
        return interpolation_weights(part.grid, part.sel, self.frame, self.qlat, self.qlon, self.key, self.label)


def _node_error(part: Part, target: Target, east, north, x_range, y_range):
    """(largest vector difference, largest speed, nodes compared) of the
    regridded part ``east``, ``north`` against its own values at its nodes in the area."""
    lat, lon = part.grid.window_coords(part.sel)
    px, py = target.frame.to_local(lat, lon)
    eps = 1e-6 * max(x_range[1] - x_range[0], y_range[1] - y_range[0], 1.0)
    inside = ((px >= x_range[0] - eps) & (px <= x_range[1] + eps) & (py >= y_range[0] - eps)
              & (py <= y_range[1] + eps))
    if not inside.any():
        return 0.0, 0.0, 0
    fe, fn = part.east[..., inside], part.north[..., inside]
    re = regrid_regular(east, target.y, target.x, py[inside], px[inside])
    rn = regrid_regular(north, target.y, target.x, py[inside], px[inside])
    diff = np.hypot(re - fe, rn - fn)
    ok = np.isfinite(diff)
    speed = np.hypot(fe, fn)
    top = float(np.nanmax(speed)) if np.isfinite(speed).any() else 0.0
    return (float(diff[ok].max()) if ok.any() else 0.0), top, int(np.count_nonzero(ok.any(axis=(0, 1))))


def regrid(parts, frame, x_range, y_range, res, key, label, max_values=MAX_VALUES, explicit=False) -> Regridded:
    """The vector parts summed on the regular grid of spacing ``res`` (m)
    (coarser if it would hold more than ``max_values`` values per
    component, or refused if ``explicit``), with their errors at the file's nodes."""
    n_layers = parts[0].east.shape[0] * parts[0].east.shape[1]
    target = Target(frame, x_range, y_range, res, n_layers, key, label, max_values, explicit)
    east = north = None
    error = top = 0.0
    nodes = 0
    for part in parts:
        W = target.weights(part)
        e, n = W.apply(part.east), W.apply(part.north)
        err, tp, nn = _node_error(part, target, e, n, x_range, y_range)
        error, top, nodes = max(error, err), max(top, tp), nodes + nn
        east = e if east is None else east + e
        north = n if north is None else north + n
    return Regridded(target.x, target.y, target.res, east, north, error, top, nodes, target.limited, target)


def scalar_on(target: Target, part: Part) -> np.ndarray:
    """A scalar part (w) on the regular grid of ``target``."""
    return target.weights(part).apply(part.east)


def choose_resolution(parts, frame, x_range, y_range, res, given: bool, key, label) -> Regridded:
    """The parts regridded at ``res`` (m) when ``given``, else at the coarsest
    spacing from ``res`` down that keeps the file's values at its nodes within
    :data:`NODE_TOLERANCE` of their largest speed (the error shrinks about in
    proportion to the spacing, so each step aims at the tolerance with a margin)."""
    if given:
        return regrid(parts, frame, x_range, y_range, res, key, label, explicit=True)
    out = regrid(parts, frame, x_range, y_range, res, key, label, AUTO_MAX_VALUES)
    for _ in range(_MAX_REFINEMENTS):
        if out.within_tolerance or out.limited:
            break
        factor = min(max(0.8 * NODE_TOLERANCE * out.top / out.error, 1.0 / 8.0), 1.0 / 1.5)
        out = regrid(parts, frame, x_range, y_range, out.res * factor, key, label, AUTO_MAX_VALUES)
    if not out.within_tolerance:
        warnings.warn(f"{key}: {label}: the automatic regrid stops at {out.res:.4g} m (the size bound of "
                      f"{AUTO_MAX_VALUES:,} values per component); it keeps the file's values at its nodes within "
                      f"{100 * out.error / out.top:.2f} % of their largest speed, not "
                      f"{100 * NODE_TOLERANCE:g} %; set resolution_m to choose the spacing", stacklevel=4)
    return out
