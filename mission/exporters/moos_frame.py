"""MOOS-IvP's local frame: metres east/north of LatOrigin/LongOrigin as MOOS-IvP computes them.

MOOS-IvP built with ``USE_UTM`` (the default of its build scripts) takes local
coordinates as the UTM offsets from the origin in the origin's UTM zone
(``LatLong2LocalUTM``). These differ from synchron's local frame (a transverse
Mercator centred on the origin) by the UTM grid convergence and scale, which
is why the MOOS exports re-project rather than copying x, y.
"""
from __future__ import annotations

import numpy as np

from mission.exporters.common import lon180

__all__ = ["utm_zone", "moos_local", "moos_to_geo", "MoosLocal"]


def utm_zone(lat: float, lon: float) -> int:
    """The UTM zone of a position (with the Norway and Svalbard exceptions)."""
    lon = lon180(lon)
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat < 84.0 and 0.0 <= lon < 42.0:
        zone = 31 if lon < 9 else 33 if lon < 21 else 35 if lon < 33 else 37
    return min(zone, 60)


def _utm(frame):
    import pyproj

    zone = utm_zone(frame.origin_lat, frame.origin_lon)
    south = " +south" if frame.origin_lat < 0 else ""
    crs = f"+proj=utm +zone={zone}{south} +ellps=WGS84 +datum=WGS84 +units=m +no_defs"
    fwd = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    inv = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    e0, n0 = fwd.transform(lon180(frame.origin_lon), frame.origin_lat)
    return fwd, inv, e0, n0, zone


def moos_local(frame, lat, lon):
    """MOOS-IvP local coordinates (m east, m north of LatOrigin/LongOrigin =
    the frame's origin): UTM offsets in the origin's zone, as MOOS's geodesy
    computes them (``LatLong2LocalUTM``)."""
    fwd, _, e0, n0, _ = _utm(frame)
    lon = np.asarray(lon, float)
    lon = np.where((lon >= -180.0) & (lon <= 180.0), lon, (lon + 180.0) % 360.0 - 180.0)
    e, n = fwd.transform(lon, np.asarray(lat, float))
    return np.asarray(e) - e0, np.asarray(n) - n0


def moos_to_geo(frame, x, y):
    """Inverse of :func:`moos_local`: (lat, lon) degrees of MOOS local (x, y) m."""
    _, inv, e0, n0, _ = _utm(frame)
    lon, lat = inv.transform(np.asarray(x, float) + e0, np.asarray(y, float) + n0)
    return np.asarray(lat), np.asarray(lon)


class MoosLocal:
    """Synchron's local frame and MOOS's, both ways, for many calls (a live
    bridge converts every navigation fix): the projections are built once.

    frame : :class:`models.geo.LocalFrame` (the scenario's; its origin is MOOS's ``LatOrigin``/``LongOrigin``).
    """

    def __init__(self, frame):
        self.frame = frame
        self._fwd, self._inv, self._e0, self._n0, self.zone = _utm(frame)

    def to_moos(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """MOOS local (x, y) m of synchron local (x, y) m (arrays or scalars)."""
        lat, lon = self.frame.to_geo(x, y)
        lon = np.asarray(lon, float)
        lon = np.where((lon >= -180.0) & (lon <= 180.0), lon, (lon + 180.0) % 360.0 - 180.0)
        e, n = self._fwd.transform(lon, np.asarray(lat, float))
        return np.asarray(e) - self._e0, np.asarray(n) - self._n0

    def to_local(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Synchron local (x, y) m of MOOS local (x, y) m (arrays or scalars)."""
        lon, lat = self._inv.transform(np.asarray(x, float) + self._e0, np.asarray(y, float) + self._n0)
        return self.frame.to_local(lat, lon)

    def jacobian(self, x: float, y: float, step_m: float = 10.0) -> np.ndarray:
        """(2, 2): d(MOOS x, y) / d(local x, y) at local (x, y) m (the grid
        convergence and scale between the frames, by central differences):
        turns a local vector (a current, m/s) into MOOS's frame."""
        xs = np.array([x + step_m, x - step_m, x, x])
        ys = np.array([y, y, y + step_m, y - step_m])
        mx, my = self.to_moos(xs, ys)
        return np.array([[mx[0] - mx[1], mx[2] - mx[3]], [my[0] - my[1], my[2] - my[3]]]) / (2.0 * step_m)
