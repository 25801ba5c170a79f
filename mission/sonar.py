"""The simulated forward-looking sonar and the obstacle tracker behind the belief.

A sweep at time t from the vehicle's position sees the true obstacles whose
surface lies within ``range_m`` and inside the horizontal field of view
``fov_deg`` centred on the vehicle's track; each seen obstacle's centre is
measured with Gaussian noise ``sigma_m`` per horizontal axis. The tracker
turns sweeps into the belief LOP-P plans with (measured centres with sigma
``sigma_m``; the unseen ones predicted from the last belief, drifting in the
believed current with growing uncertainty, eq. 5) and reports the *events*
that may call for an immediate re-plan (Fig. 3): an obstacle seen for the
first time on this leg, or measured outside the uncertainty the belief gave it
(``|measured - predicted| > k_sigma * sigma_predicted + 3 sigma_m``).

Defaults (scenario ``[sonar]``) are those of a long-range forward-looking
imaging sonar carried by AUVs, the Teledyne BlueView M450-130 (manufacturer's
data sheet: 450 kHz, 450 m maximum range, 130 deg horizontal field of view,
up to 15 Hz). The simulation sweeps every ``sweep_period_s`` (10 s: 25 m of
travel at 2.5 m/s, far inside the range), not at the ping rate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models import linalg

__all__ = ["Sonar", "in_view"]


def in_view(position, heading, centres, radius, range_m: float, fov_deg: float) -> np.ndarray:
    """Which obstacles (centres (K, 3) m, radius (K,) m) a sweep from
    ``position`` (3,) m looking along ``heading`` (2,) (any length; zero: all
    round) sees: surface within ``range_m`` horizontally, and the direction to
    the centre within half the field of view ``fov_deg`` of the heading (an
    obstacle the vehicle is inside or touching is always seen). Returns (K,) bool."""
    c = np.asarray(centres, float).reshape(-1, 3)
    rel = c[:, :2] - np.asarray(position, float)[:2]
    dist = np.linalg.norm(rel, axis=1)
    r = np.asarray(radius, float)
    seen = dist - r <= range_m
    h = np.asarray(heading, float)[:2]
    hn = linalg.norm(h)
    if fov_deg >= 360.0 or hn < 1e-12:
        return seen
    cos_angle = linalg.dot(rel, h) / np.maximum(dist * hn, 1e-12)
    # the obstacle's angular half-width widens the cone: a big sphere at the edge is still seen
    half = np.radians(0.5 * fov_deg) + np.arcsin(np.clip(r / np.maximum(dist, 1e-12), 0.0, 1.0))
    ahead = cos_angle >= np.cos(np.minimum(half, np.pi))
    return seen & (ahead | (dist <= r))


@dataclass(frozen=True)
class Sonar:
    """The sonar of scenario ``[sonar]``: range_m (m), fov_deg (deg),
    sweep_period_s (s), sigma_m (m)."""

    range_m: float = 450.0
    fov_deg: float = 130.0
    sweep_period_s: float = 10.0
    sigma_m: float = 5.0

    @classmethod
    def from_config(cls, cfg: dict) -> "Sonar":
        s = cfg["sonar"]
        return cls(float(s["range_m"]), float(s["fov_deg"]), float(s["sweep_period_s"]), float(s["sigma_m"]))

    def sees(self, position, heading, centres, radius) -> np.ndarray:
        """(K,) bool: the obstacles of a sweep (see :func:`in_view`)."""
        return in_view(position, heading, centres, radius, self.range_m, self.fov_deg)

    def surprise(self, measured, predicted, predicted_sigma, k_sigma: float) -> np.ndarray:
        """(K,) bool: measured centres (K, 3) m outside the predicted ones'
        uncertainty, ``k_sigma`` predicted sigma (m) plus three sigma of the
        measurement itself."""
        gap = np.linalg.norm(np.asarray(measured)[:, :2] - np.asarray(predicted)[:, :2], axis=1)
        return gap > k_sigma * np.asarray(predicted_sigma, float) + 3.0 * self.sigma_m
