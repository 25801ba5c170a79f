"""Colours a reader can tell apart: the route plans' qualitative palette, and the colour difference that shows it.

- :data:`PLAN_COLOURS`: eight colours for the route plans of ``mission.png``
  and the animation, chosen to differ from each other by at least
  :data:`MIN_PLAN_DIFFERENCE` (CIE76 colour difference) and from the current's
  blue colour map, the moving obstacles' magenta and the black waypoints (the
  Okabe-Ito colours that are not blue, a wine, a brown and a light red);
- :func:`plan_colour`: the colour of route plan k (1-based); beyond eight the
  colours repeat, and the map labels each plan on its track;
- :func:`lab` and :func:`colour_difference`: sRGB to CIELAB (D65) and the
  CIE76 difference Delta E*ab (about 2.3 is just noticeable; 25 apart reads
  as another colour on a map).
"""
from __future__ import annotations

import numpy as np

__all__ = ["PLAN_COLOURS", "MIN_PLAN_DIFFERENCE", "plan_colour", "lab", "colour_difference"]

PLAN_COLOURS = ("#d55e00", "#009e73", "#882255", "#e69f00", "#999933", "#cc79a7", "#8c510a", "#ff4f4f")
#: the smallest CIE76 difference between two of :data:`PLAN_COLOURS` (tests hold the palette to it)
MIN_PLAN_DIFFERENCE = 25.0

#: sRGB (linear) to CIE XYZ, D65 white (IEC 61966-2-1)
_RGB_TO_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375],
                        [0.2126729, 0.7151522, 0.0721750],
                        [0.0193339, 0.1191920, 0.9503041]])
_D65 = np.array([0.95047, 1.0, 1.08883])


def plan_colour(k: int) -> str:
    """The colour of route plan ``k`` (1-based): :data:`PLAN_COLOURS` in turn."""
    return PLAN_COLOURS[(int(k) - 1) % len(PLAN_COLOURS)]


def lab(colour) -> np.ndarray:
    """CIELAB (L*, a*, b*) of a matplotlib colour (name, hex or RGB(A) tuple; alpha ignored)."""
    from matplotlib.colors import to_rgb

    rgb = np.asarray(to_rgb(colour), float)
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    xyz = _RGB_TO_XYZ @ linear / _D65
    eps = (6.0 / 29.0) ** 3
    f = np.where(xyz > eps, np.cbrt(xyz), xyz / (3.0 * (6.0 / 29.0) ** 2) + 4.0 / 29.0)
    return np.array([116.0 * f[1] - 16.0, 500.0 * (f[0] - f[1]), 200.0 * (f[1] - f[2])])


def colour_difference(a, b) -> float:
    """CIE76 colour difference Delta E*ab of two matplotlib colours."""
    return float(np.linalg.norm(lab(a) - lab(b)))
