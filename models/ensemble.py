"""Forecast ensembles: K current fields on one shared grid.

A :class:`CurrentEnsemble` holds K members, each a
:class:`models.ocean.GriddedCurrent` (the object the deterministic NetCDF
reader returns), all on the same ``(t, z, y, x)`` nodes:

- ``t``: seconds since the mission start; ``z``: depth, m, positive down;
  ``y``, ``x``: m north and east of the scenario's origin (local frame);
- velocities east, north and down in m/s; NaN where a member knows no current
  (land, below its sea floor, outside its file);
- member order: ``members[k]`` is the k-th index of the file's ensemble
  dimension, or the k-th file of ``members`` after expansion (patterns sorted
  by name); ``labels[k]`` names it (the dimension's coordinate value, or the
  file's name).

:meth:`CurrentEnsemble.stacked` gives all members as one (K, nt, nz, ny, nx,
3) array, :meth:`CurrentEnsemble.velocities` evaluates every member at
points, :meth:`CurrentEnsemble.mean` is the member mean (a GriddedCurrent; NaN
where any member is NaN: unknown in one member is unknown in the mean). Read
one with :func:`models.netcdf.load_ensemble`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from models.ocean import GriddedCurrent

__all__ = ["CurrentEnsemble"]


@dataclass(frozen=True, eq=False)
class CurrentEnsemble:
    """K current fields on one grid (see the module doc for units and order).

    members : tuple of :class:`GriddedCurrent`, K >= 1, all on the same nodes.
    labels : tuple of K str, one name per member, in member order.
    source : where they came from (file and variables).
    reading : lines saying how the reader built them (``synchron field`` prints them).
    """

    members: tuple
    labels: tuple
    source: str = ""
    reading: tuple = ()

    def __post_init__(self):
        members = tuple(self.members)
        labels = tuple(str(s) for s in self.labels)
        if not members:
            raise ValueError("an ensemble needs at least one member")
        if len(labels) != len(members):
            raise ValueError(f"an ensemble of {len(members)} members needs as many labels, got {len(labels)}")
        first = members[0]
        for k, m in enumerate(members):
            if not isinstance(m, GriddedCurrent):
                raise TypeError(f"member {k} is a {type(m).__name__}, not a GriddedCurrent")
            if any(a.shape != b.shape or not np.array_equal(a, b)
                   for a, b in ((m.t, first.t), (m.z, first.z), (m.y, first.y), (m.x, first.x))):
                raise ValueError(f"member {k} ({labels[k]}) is not on the grid of member 0 ({labels[0]})")
        object.__setattr__(self, "members", members)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "reading", tuple(self.reading))

    @property
    def K(self) -> int:  # noqa: N802 - the ensemble size's usual name
        """The number of members."""
        return len(self.members)

    @property
    def t(self) -> np.ndarray:
        """Times (s since the mission start), shared by every member."""
        return self.members[0].t

    @property
    def z(self) -> np.ndarray:
        """Depths (m, positive down), shared by every member."""
        return self.members[0].z

    @property
    def y(self) -> np.ndarray:
        """North coordinates (m, local frame), shared by every member."""
        return self.members[0].y

    @property
    def x(self) -> np.ndarray:
        """East coordinates (m, local frame), shared by every member."""
        return self.members[0].x

    def stacked(self) -> np.ndarray:
        """Every member's velocities: (K, nt, nz, ny, nx, 3), east/north/down m/s."""
        return np.stack([np.stack([m.u, m.v, m.w], axis=-1) for m in self.members])

    def velocities(self, points, t=0.0) -> np.ndarray:
        """Every member's velocity at ``points`` (..., 3) (m, local frame, depth
        positive down) and time ``t`` (s, scalar or broadcastable): (K, ..., 3) m/s."""
        return np.stack([m.velocity(points, t) for m in self.members])

    @cached_property
    def _mean(self) -> GriddedCurrent:
        first = self.members[0]
        u, v, w = (np.mean(np.stack([getattr(m, c) for m in self.members]), axis=0) for c in ("u", "v", "w"))
        return GriddedCurrent(t=first.t, z=first.z, y=first.y, x=first.x, u=u, v=v, w=w,
                              source=f"{self.source} (mean of {self.K} members)",
                              reading=self.reading + (f"ensemble: the mean of the {self.K} members is the field "
                                                      "the planners and the world use",))

    def mean(self) -> GriddedCurrent:
        """The member mean, a GriddedCurrent on the shared grid (NaN where any member is NaN)."""
        return self._mean

    def describe(self) -> dict:
        return {"kind": "ensemble", "source": self.source, "members": self.K, "labels": list(self.labels),
                "shape": [self.K] + self.members[0].describe()["shape"]}
