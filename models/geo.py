"""Geographic <-> local metric frame.

The local frame is a transverse Mercator projection (WGS84 ellipsoid, scale
factor 1) centred on a scenario's origin: x is metres east and y metres north
of ``(origin_lat, origin_lon)``. Near the origin (tens of km) distances in this
frame are true to better than a part in 10^5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["LocalFrame"]


@dataclass(frozen=True)
class LocalFrame:
    """Transverse Mercator frame centred on ``(origin_lat, origin_lon)``.

    Parameters
    ----------
    origin_lat, origin_lon:
        Origin in degrees (WGS84; latitude north positive, longitude east
        positive). The origin maps to ``(x, y) = (0, 0)`` m.

    The pyproj transformers are built on first use and cached.
    """

    origin_lat: float
    origin_lon: float

    def __post_init__(self) -> None:
        lat, lon = float(self.origin_lat), float(self.origin_lon)
        object.__setattr__(self, "origin_lat", lat)  # plain floats (numpy scalars repr badly)
        object.__setattr__(self, "origin_lon", lon)
        if not (math.isfinite(lat) and -90.0 < lat < 90.0):
            raise ValueError(f"origin_lat must be in (-90, 90) degrees, got {self.origin_lat!r}")
        if not (math.isfinite(lon) and -180.0 <= lon <= 360.0):
            raise ValueError(f"origin_lon must be in [-180, 360] degrees, got {self.origin_lon!r}")

    @property
    def proj_string(self) -> str:
        """PROJ definition of the local frame (metres)."""
        return (
            f"+proj=tmerc +lat_0={self.origin_lat!r} +lon_0={self.origin_lon!r} "
            "+k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
        )

    @cached_property
    def _forward(self):
        import pyproj  # on first use: a command in local metres never imports it

        return pyproj.Transformer.from_crs("EPSG:4326", self.proj_string, always_xy=True)

    @cached_property
    def _inverse(self):
        import pyproj  # on first use: a command in local metres never imports it

        return pyproj.Transformer.from_crs(self.proj_string, "EPSG:4326", always_xy=True)

    def to_local(self, lat, lon):
        """Project geographic coordinates to the local frame.

        ``lat``, ``lon`` in degrees (scalars or arrays, broadcast together).
        Returns ``(x, y)`` in metres east / north of the origin: floats for
        scalar input, otherwise numpy arrays of the broadcast shape.
        """
        lat, lon = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
        x, y = self._forward.transform(lon, lat)
        return _like_input(x, lat.shape), _like_input(y, lat.shape)

    def to_geo(self, x, y):
        """Inverse of :meth:`to_local`.

        ``x``, ``y`` in metres (scalars or arrays, broadcast together).
        Returns ``(lat, lon)`` in degrees: floats for scalar input, otherwise
        numpy arrays of the broadcast shape.
        """
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        lon, lat = self._inverse.transform(x, y)
        return _like_input(lat, x.shape), _like_input(lon, x.shape)


def _like_input(values, shape: tuple[int, ...]):
    """A float for 0-d input, else an array of ``shape``."""
    arr = np.asarray(values, dtype=float)
    if shape == ():
        return float(arr)
    return arr.reshape(shape)
