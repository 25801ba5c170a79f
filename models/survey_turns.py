"""Turns between survey lines and the order the lines are flown in.

A lawnmower pattern flies parallel lines in alternate senses; between two
lines ``d`` apart (m) the vehicle turns round on arcs of at least the turn
radius ``R`` (m: the ground speed over the yaw-rate limit, see
:func:`turn_radius`):

- ``d >= 2 R``: a *flat* turn, a quarter arc, a straight run across of
  ``d - 2 R`` and a quarter arc (a half circle of radius ``d / 2`` when the run
  would be shorter than one arc step); it reaches ``R`` (or ``d / 2``) beyond
  the line ends;
- ``d < 2 R``: a *bulb* (omega) turn, an arc away from the next line, an arc
  of more than half a circle round to it and an arc back, all of radius
  ``R``; it reaches ``R + sqrt(4 R^2 - (d / 2 + R)^2)`` beyond the line ends
  (at most 2.73 R) and ``d / 2 - R`` to the side.

Where the spacing ``s`` is below the turn diameter, flat turns need a jump of
``J = ceil(2 R / s)`` lines, so the lines are flown in a skipping order
(:func:`line_order`): blocks of ``2 h`` lines with ``h = J + 1`` flown
``0, h, 1, h + 1, ..., h - 1, 2 h - 1`` (jumps ``h`` and ``h - 1 = J``), the next
block mirrored, ``h, 0, h + 1, 1, ...``, so that the jump between blocks is
``h + 1``; the last block (2 h to 4 h - 1 lines) is interleaved over its own
size, and a pattern of fewer than 2 h lines uses bulb turns where its jumps stay
too short. The order with the least total
turn length among this one and the plain order with bulb turns is kept.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["turn_radius", "arc_points", "turn_points", "turn_reach", "turn_length", "line_order", "ARC_STEP_RAD",
           "TURN_MARGIN"]

#: arcs are sampled every this many radians (the shared evaluation sees each vertex as a corner
#: of yaw rate g / (R cos(step / 2)): 0.2 % above the arc's)
ARC_STEP_RAD = math.radians(7.5)
#: the turn radius is this much above the smallest one the yaw-rate limit allows
TURN_MARGIN = 1.15


def turn_radius(speed: float, max_yaw_rate: float, current_speed: float = 0.0) -> float:
    """The radius (m) of every turn: ``TURN_MARGIN`` times the smallest one
    the yaw-rate limit ``max_yaw_rate`` (rad/s) allows at the largest ground
    speed, the water speed ``speed`` plus ``current_speed`` (m/s)."""
    return TURN_MARGIN * (float(speed) + max(float(current_speed), 0.0)) / float(max_yaw_rate)


def arc_points(centre, radius: float, a0: float, a1: float) -> np.ndarray:
    """Points (k, 2) m on a circle of ``radius`` m round ``centre`` (2,) m
    from angle a0 to a1 (rad, either sense), both ends included, every at
    most :data:`ARC_STEP_RAD` apart."""
    n = max(1, int(math.ceil(abs(a1 - a0) / ARC_STEP_RAD - 1e-9)))
    a = np.linspace(a0, a1, n + 1)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def _flat(d: float, R: float) -> np.ndarray:
    chord = 2.0 * R * math.sin(0.5 * ARC_STEP_RAD)
    if d - 2.0 * R < chord:  # a run shorter than an arc step would be a sharp corner: a half circle
        r = 0.5 * d
        return arc_points((0.0, r), r, -0.5 * math.pi, 0.5 * math.pi)
    first = arc_points((0.0, R), R, -0.5 * math.pi, 0.0)
    last = arc_points((0.0, d - R), R, 0.0, 0.5 * math.pi)
    return np.concatenate([first, last])


def _bulb(d: float, R: float) -> np.ndarray:
    u2 = math.sqrt(max(4.0 * R * R - (0.5 * d + R) ** 2, 0.0))
    phi = math.atan2(0.5 * d + R, u2)  # direction from the first centre to the middle one
    c1, c2, c3 = (0.0, -R), (u2, 0.5 * d), (0.0, d + R)
    away = arc_points(c1, R, 0.5 * math.pi, phi)
    round_ = arc_points(c2, R, phi - math.pi, math.pi - phi)
    back = arc_points(c3, R, -phi, -0.5 * math.pi)
    return np.concatenate([away, round_[1:], back[1:]])


def turn_points(d: float, R: float) -> np.ndarray:
    """The turn from a line flown along +u ending at (0, 0) onto the line
    ``d > 0`` m to its left (w = d) flown along -u, starting at (0, d):
    points (k, 2) in (u, w), both ends included. Mirror u and w for the other
    cases."""
    if not d > 0:
        raise ValueError(f"lines must be apart, got d={d}")
    return _flat(d, R) if d >= 2.0 * R else _bulb(d, R)


def turn_reach(d: float, R: float) -> float:
    """How far (m) the turn of :func:`turn_points` reaches beyond the line ends."""
    if d >= 2.0 * R:
        chord = 2.0 * R * math.sin(0.5 * ARC_STEP_RAD)
        return 0.5 * d if d - 2.0 * R < chord else R
    return R + math.sqrt(max(4.0 * R * R - (0.5 * d + R) ** 2, 0.0))


def turn_length(d: float, R: float) -> float:
    """Length (m) of the turn between lines ``d`` m apart (the arcs, not their chords)."""
    if d >= 2.0 * R:
        chord = 2.0 * R * math.sin(0.5 * ARC_STEP_RAD)
        return 0.5 * math.pi * d if d - 2.0 * R < chord else math.pi * R + d - 2.0 * R
    phi = math.atan2(0.5 * d + R, math.sqrt(max(4.0 * R * R - (0.5 * d + R) ** 2, 0.0)))
    return R * (math.pi + 4.0 * (0.5 * math.pi - phi))


# --------------------------------------------------------------------------- the order of the lines


def _interleaved(m: int, mirrored: bool) -> list[int]:
    """0, h, 1, h + 1, ... over m lines (h = ceil(m / 2)); mirrored: h, 0, h + 1, 1, ..."""
    h = (m + 1) // 2
    low, high = list(range(h)), list(range(h, m))
    first, second = (high, low) if mirrored else (low, high)
    out = []
    for i in range(max(len(first), len(second))):
        out += first[i:i + 1] + second[i:i + 1]
    return out


def _cost(order: list[int], offsets: np.ndarray, R: float) -> float:
    return sum(turn_length(abs(offsets[b] - offsets[a]), R) for a, b in zip(order[:-1], order[1:]))


def _skipping(m: int, jump: int, offsets: np.ndarray, R: float) -> list[int]:
    h = jump + 1
    order: list[int] = []
    base = 0
    mirrored = False
    while m - base >= 4 * h:  # whole blocks while the rest stays at least one block long
        order += [base + i for i in _interleaved(2 * h, mirrored)]
        base += 2 * h
        mirrored = not mirrored
    r = m - base  # the last block: 2 h to 4 h - 1 lines (jumps of at least h - 1), or all of a short pattern
    tails = [[base + i for i in _interleaved(r, mir)] for mir in (False, True)]
    tails += [t[::-1] for t in tails]
    return order + min(tails, key=lambda t: _cost(order[-1:] + t, offsets, R))


def line_order(offsets, spacing: float, R: float) -> list[int]:
    """The order (indices into ``offsets``, m, increasing) to fly parallel
    lines ``spacing`` m apart with turns of radius ``R`` m: the plain order
    when the spacing allows flat turns, else the cheaper (total turn length)
    of the skipping order and the plain order with bulb turns (see the
    module docstring)."""
    offsets = np.asarray(offsets, float)
    m = len(offsets)
    plain = list(range(m))
    if m <= 2 or spacing >= 2.0 * R:
        return plain
    jump = int(math.ceil(2.0 * R / spacing - 1e-9))
    skip = _skipping(m, jump, offsets, R)
    return skip if _cost(skip, offsets, R) < _cost(plain, offsets, R) else plain
