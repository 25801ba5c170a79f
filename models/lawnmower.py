"""Lawnmower (boustrophedon) survey patterns over a polygon, clipped to the water.

:func:`lawnmower` turns a :class:`models.survey_areas.SurveyArea` into the
paths that survey it:

1. **The water.** Survey lines and turns stay in the *navigable water*: inside
   the operating area's box, farther than the clearance (plus 1 m) from land
   (the terrain's exact geometry), and, with a bathymetry, where the sea
   floor leaves room for the lines (constant depth: the floor at least
   ``bathymetry_clearance_m`` below them with a margin for its slope over a
   grid cell; altitude: the depth ``floor - altitude`` inside the vehicle's
   band and the floor known). The polygon's share of it is the water to
   survey (its *water*). Holes of the polygon are not surveyed but may be
   flown across; keep-out zones are land or obstacles.
2. **The lines** run along the area's direction (given, or the long side of
   the water's minimum rotated rectangle), ``spacing`` apart and centred on
   the water's width, so that the strips of half a spacing either side of the
   lines tile the water. Each line runs over the along-track extent of the
   water in its strip (so that every water point of the strip is within half
   a spacing of it: lines overshoot a slanted edge of the polygon), cut where
   it would leave the navigable water.
3. **Cells.** Where land (an island, a headland) or shallows split the lines,
   the lines are grouped into cells in which each line is one segment
   overlapping the next one's (the boustrophedon decomposition); each part of
   a MultiPolygon is surveyed on its own. Every cell becomes its own pattern
   (a task of its own for the route, sharing the area's weight by the water
   it covers).
4. **Turns** (:mod:`models.survey_turns`): radius ``R`` from the yaw-rate
   limit at the largest ground speed, flat turns or a skipping order where the
   spacing is below ``2 R``, bulb turns where a jump stays short. A turn
   happens beyond the farther of the two line ends; where it would leave the
   navigable water (the coast, the area's edge) it moves back along the lines
   until it fits (the lines then stop short: reported as uncovered water),
   and where no position fits, the cell is split there.
5. **Passes along the edge.** Where turns keep the lines from the edge of the
   navigable water (a coast, shallows, the operating box), up to three
   passes follow that edge inside the polygon, ``R``, ``R + spacing``, ...
   from it and rounded to the turn radius, each a pattern of its own (the
   headland passes of field-coverage planners).
6. **Small patterns dropped.** A pattern that on its own covers less than
   ``MIN_PATTERN_SHARE`` (0.5 %) of the area's water (a sliver of a pass along
   the edge, a cell cut off by a rock) is not worth a task of its own: such
   patterns are dropped, the smallest first, as long as the dropped ones
   together cover at most ``MAX_DROPPED_SHARE`` (1 %) of the water and one
   pattern remains; their water counts as uncovered and the notes say so.
   The area's weight is shared by the patterns kept.
7. **Coverage** is measured exactly: the water farther than half a spacing
   (+1 cm) from every flown survey line and pass (turns do not count) is the
   area's ``uncovered`` geometry (what no pattern can reach within the
   turning limits, e.g. the tip of an inlet narrower than the turn).

Units: metres, radians inside (x east, y north, z depth positive down).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely import affinity

from models.errors import ScenarioError
from models.survey_turns import ARC_STEP_RAD, line_order, turn_points, turn_radius

__all__ = ["Pattern", "AreaPatterns", "lawnmower", "navigable_water", "densified", "MAX_LINES", "LAND_MARGIN_M",
           "COVER_TOL_M", "MIN_PATTERN_SHARE", "MAX_DROPPED_SHARE"]

#: lines and turns keep this far inside the operating area's box, m
EDGE_M = 1.0
#: beyond the required clearance from land, m (the buffer polygon lies inside the true one by < 0.5 %)
LAND_MARGIN_M = 1.0
#: an area needing more lines than this is refused (the spacing is far too small for it)
MAX_LINES = 2000
#: at most this many passes along the edge of the navigable water (see _edge_passes)
MAX_PASSES = 3
#: a water point counts as covered within half a spacing plus this, m
COVER_TOL_M = 0.01
#: a pattern that covers less than this share of its area's water on its own is dropped (see _small_patterns) ...
MIN_PATTERN_SHARE = 0.005
#: ... as long as the dropped ones together cover at most this share of it
MAX_DROPPED_SHARE = 0.01


@dataclass(frozen=True)
class Pattern:
    """One lawnmower pattern: a path entered at ``points[0]`` and left at ``points[-1]``.

    points : (m, 3) the path (lines and turns), m.
    lines : the survey lines as flown, in flying order: polylines (k, 3), m
        (a straight line is its two ends; a pass along the water's edge is curved).
    weight : its share of the area's weight (by the water it covers).
    covered_m2 : the area's water its lines cover first, m^2.
    """

    area: str
    index: int
    points: np.ndarray
    lines: tuple
    weight: float
    covered_m2: float

    @property
    def entry(self) -> np.ndarray:
        return self.points[0]

    @property
    def exit(self) -> np.ndarray:
        return self.points[-1]

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @property
    def line_length_m(self) -> float:
        return float(sum(np.linalg.norm(np.diff(ln, axis=0), axis=1).sum() for ln in self.lines))


@dataclass(frozen=True)
class AreaPatterns:
    """What :func:`lawnmower` made of an area.

    patterns : the patterns (cells), each a path of its own.
    water : the polygon's navigable water (shapely, local m); uncovered : the
        part of it no survey line covers (within half a spacing + 1 cm).
    line_angle : the lines' direction, rad from +x; turn_radius_m : R, m.
    notes : what was adapted (turns moved back, cells split), for records.
    """

    area: object
    patterns: list
    water: object
    uncovered: object
    line_angle: float
    turn_radius_m: float
    notes: list = field(default_factory=list)

    @property
    def water_m2(self) -> float:
        return float(self.water.area)

    @property
    def uncovered_m2(self) -> float:
        return float(self.uncovered.area)

    @property
    def coverage(self) -> float:
        """Share of the water within half a spacing of a survey line (1 with no water)."""
        return 1.0 - self.uncovered_m2 / self.water_m2 if self.water_m2 > 0 else 1.0


# --------------------------------------------------------------------------- the water


def _floor_room(area, bathymetry, bathymetry_clearance_m: float, depth_range):
    """The region (shapely, m) over the bathymetry grid where the floor leaves room for the lines."""
    from models.terrain import cells_geometry

    x, y, D = bathymetry.x, bathymetry.y, bathymetry.depth
    if x.size < 3 or y.size < 3:
        raise ScenarioError(area.key, "the bathymetry grid is too small to survey over (fewer than 3 x 3 nodes)")
    if not (np.allclose(np.diff(x), x[1] - x[0]) and np.allclose(np.diff(y), y[1] - y[0])):
        raise ScenarioError(area.key, "surveying over a bathymetry needs its grid regular (the loaders regrid "
                                      "files onto one)")
    corners = np.stack([D[:-1, :-1], D[1:, :-1], D[:-1, 1:], D[1:, 1:]])
    with np.errstate(invalid="ignore"):
        lo, hi = np.min(corners, axis=0), np.max(corners, axis=0)
        step = float(max(np.max(np.diff(x)), np.max(np.diff(y))))
        slope = bathymetry.max_slope
        if area.altitude_m is None:  # unknown floor: the depth band only (as the shared evaluation judges it)
            blocked = lo - bathymetry_clearance_m - slope * step < area.depth_m
        else:
            need = bathymetry_clearance_m + 3.0 * slope * step
            if area.altitude_m < need:
                raise ScenarioError(f"{area.key}.altitude_m",
                                    f"{area.altitude_m:g} m is too low: the lines keep the bathymetry's clearance "
                                    f"({bathymetry_clearance_m:g} m) plus the floor's rise over a grid cell, "
                                    f"{need:.1f} m in all")
            blocked = ~np.isfinite(corners).all(axis=0) | (lo - area.altitude_m < depth_range[0]) \
                | (hi - area.altitude_m > depth_range[1])
    dx, dy = float(x[1] - x[0]), float(y[1] - y[0])
    grid = shapely.box(x[0], y[0], x[-1], y[-1])
    return grid.difference(cells_geometry(blocked, float(x[0]), float(y[0]), dx, dy)) if blocked.any() else grid


def navigable_water(area, *, x_range, y_range, reach_m: float, terrain=None, bathymetry=None,
                    depth_range=(0.0, 100.0), clearance_m: float = 10.0, bathymetry_clearance_m: float = 10.0):
    """Where the lines and turns of ``area`` may run (shapely, local m),
    within ``reach_m`` of the polygon: see the module docstring, step 1."""
    env = shapely.box(*area.geometry.bounds).buffer(reach_m, join_style="mitre")
    (x0, x1), (y0, y1) = x_range, y_range
    nav = shapely.box(x0 + EDGE_M, y0 + EDGE_M, x1 - EDGE_M, y1 - EDGE_M).intersection(env)
    if terrain is not None and terrain.has_land:
        grow = clearance_m + LAND_MARGIN_M
        land = shapely.clip_by_rect(terrain.land_geometry, *env.buffer(grow + 1.0).bounds)
        if not land.is_empty:
            nav = nav.difference(land.buffer(grow, quad_segs=16))
    if bathymetry is not None:
        nav = nav.intersection(_floor_room(area, bathymetry, bathymetry_clearance_m, depth_range))
    elif area.altitude_m is not None:
        raise ScenarioError(f"{area.key}.altitude_m", "needs a bathymetry (the [bathymetry] table); give depth_m "
                                                      "without one")
    shapely.prepare(nav)
    return nav


# --------------------------------------------------------------------------- lines and cells


def _intervals(geom) -> list[tuple[float, float]]:
    """The u-extents of a line geometry's parts along the line frame's u axis."""
    return [(b[0], b[2]) for b in (g.bounds for g in shapely.get_parts(geom)) if b[2] > b[0]]


def _merge(intervals, gap: float = 0.0) -> list[list[float]]:
    out: list[list[float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1] + gap:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _line_segments(water_r, nav_r, offset: float, spacing: float) -> list[list[float]]:
    """The segments (u0, u1) of the line at ``offset`` (line frame): over the
    water of its strip, in the navigable water, gaps in water bridged."""
    u0, _, u1, _ = water_r.bounds
    strip = shapely.box(u0 - 1.0, offset - 0.5 * spacing, u1 + 1.0, offset + 0.5 * spacing).intersection(water_r)
    need = _merge((g.bounds[0], g.bounds[2]) for g in shapely.get_parts(strip) if g.area > 0)
    pieces = []
    for a, b in need:
        pieces += _intervals(shapely.LineString([(a, offset), (b, offset)]).intersection(nav_r))
    segs = _merge(pieces)
    out = segs[:1]
    for a, b in segs[1:]:  # bridge a gap whose line stays in the water (a hole, a bay of the polygon)
        if nav_r.covers(shapely.LineString([(out[-1][1], offset), (a, offset)])):
            out[-1][1] = b
        else:
            out.append([a, b])
    return out


def _cells(rows) -> list[list[tuple]]:
    """Group the lines' segments (rows: (offset, [[u0, u1], ...]) by line)
    into cells of consecutive lines whose single segments overlap."""
    cells: list[list[tuple]] = []
    open_: list[int] = []
    for offset, segs in rows:
        last = {c: cells[c][-1] for c in open_}
        over = {(c, j) for c in open_ for j, (a, b) in enumerate(segs) if min(b, last[c][2]) > max(a, last[c][1])}
        new_open = []
        for j, (a, b) in enumerate(segs):
            mine = [c for c, jj in over if jj == j]
            if len(mine) == 1 and sum(1 for c, _ in over if c == mine[0]) == 1:
                cells[mine[0]].append((offset, a, b))
                new_open.append(mine[0])
            else:
                cells.append([(offset, a, b)])
                new_open.append(len(cells) - 1)
        open_ = new_open
    return cells


# --------------------------------------------------------------------------- turns and runs


def _fit_turn(a: dict, b: dict, sense: int, R: float, nav_r):
    """Where the turn from line ``a`` (flown in ``sense`` along u) onto line
    ``b`` fits in the navigable water: ``(t, curve (k, 2))`` in the line
    frame (t: the u at which both lines end), or None."""
    d = b["offset"] - a["offset"]
    shape = turn_points(abs(d), R)
    end = "hi" if sense > 0 else "lo"
    far = max(a["hi"], b["hi"]) if sense > 0 else min(a["lo"], b["lo"])
    near = max(a["lo"], b["lo"]) if sense > 0 else min(a["hi"], b["hi"])  # the lines' other ends
    room = sense * (far - near) - _min_run(R)

    def fits(t):
        curve = np.column_stack([t + sense * shape[:, 0], a["offset"] + math.copysign(1.0, d) * shape[:, 1]])
        runs = [shapely.LineString([(line[end], line["offset"]), (t, line["offset"])]) for line in (a, b)
                if sense * (t - line[end]) > 0]
        return curve if nav_r.covers(shapely.MultiLineString([curve, *[r.coords for r in runs]])) else None

    bad = None
    for back in _backs(room, R):
        curve = fits(far - sense * back)
        if curve is not None:
            break
        bad = back
    else:
        return None
    good = back
    if bad is not None:  # close in on the farthest position that fits
        for _ in range(6):
            mid = 0.5 * (bad + good)
            if fits(far - sense * mid) is not None:
                good = mid
            else:
                bad = mid
    t = far - sense * good
    return t, fits(t)


def _backs(room: float, R: float):
    """How far back (m) a turn is tried: 0, R/4, R/2, R, 2R ... and last ``room``."""
    back = 0.0
    while back < room:
        yield back
        back = 0.25 * R if back == 0.0 else 2.0 * back
    if room >= 0.0:
        yield room


def _min_run(R: float) -> float:
    """The shortest survey line, m: one arc step (shorter ones would be sharp corners)."""
    return 2.0 * R * math.sin(0.5 * ARC_STEP_RAD)


def _runs(cell, spacing: float, R: float, nav_r, notes: list) -> list[list[dict]]:
    """Fly a cell: its lines in the skipping order with alternate senses;
    returns runs (each a list of lines {offset, lo, hi, sense, turn}), split
    where no turn fits."""
    lines = [{"offset": o, "lo": a, "hi": b} for o, a, b in cell]
    order = line_order([ln["offset"] for ln in lines], spacing, R)
    runs = [[]]
    sense = 1
    for i, k in enumerate(order):
        line = dict(lines[k], sense=sense, turn=None)
        runs[-1].append(line)
        if i + 1 == len(order):
            break
        nxt = lines[order[i + 1]]
        fit = _fit_turn(line, nxt, sense, R, nav_r)
        if fit is None:
            notes.append(f"no turn fits between two lines {abs(nxt['offset'] - line['offset']):.0f} m apart: "
                         "the pattern is split there")
            runs.append([])
            sense = 1
            continue
        t, curve = fit
        if sense * (t - (line["hi"] if sense > 0 else line["lo"])) < -1e-6 or \
                sense * (t - (nxt["hi"] if sense > 0 else nxt["lo"])) < -1e-6:
            notes.append("a turn moved back along the lines to stay in the water (the lines stop short)")
        line["hi" if sense > 0 else "lo"] = t
        lines[order[i + 1]] = dict(nxt, **{"hi" if sense > 0 else "lo": t})
        line["turn"] = curve
        sense = -sense
    return [r for r in runs if r]


# --------------------------------------------------------------------------- patterns


def _long_axis(geom) -> float:
    """The direction (rad in [0, pi)) of the long side of the minimum rotated rectangle of ``geom``."""
    rect = shapely.oriented_envelope(geom)
    c = shapely.get_coordinates(rect)
    sides = np.diff(c[:3], axis=0) if len(c) >= 3 else np.diff(c, axis=0)
    k = int(np.argmax(np.hypot(sides[:, 0], sides[:, 1])))
    return math.atan2(sides[k, 1], sides[k, 0]) % math.pi


def _rotated(geom, angle: float):
    """``geom`` in the line frame (u along the lines, w across): rotated by -angle about the origin."""
    g = affinity.rotate(geom, -angle, origin=(0.0, 0.0), use_radians=True)
    shapely.prepare(g)
    return g


def _to_world(uw: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack([c * uw[:, 0] - s * uw[:, 1], s * uw[:, 0] + c * uw[:, 1]])


def _line_count(water_r, spacing: float) -> int:
    _, w0, _, w1 = water_r.bounds
    return max(1, int(math.ceil((w1 - w0) / spacing - 1e-9)))


def _rows(water_r, nav_r, spacing: float):
    """(offset, segments) of every line across the water (line frame)."""
    _, w0, _, w1 = water_r.bounds
    n = _line_count(water_r, spacing)
    offsets = 0.5 * (w0 + w1) + (np.arange(n) - 0.5 * (n - 1)) * spacing
    return [(float(o), _line_segments(water_r, nav_r, float(o), spacing)) for o in offsets]


def _run_track(run, angle: float):
    """The path (m, 2) and survey lines (each (2, 2)) of a run of lines, in the local frame."""
    pts, lines = [], []
    for line in run:
        a, b = (line["lo"], line["hi"]) if line["sense"] > 0 else (line["hi"], line["lo"])
        seg = np.array([[a, line["offset"]], [b, line["offset"]]])
        lines.append(_to_world(seg, angle))
        pts.append(seg if not pts else seg[1:])
        if line["turn"] is not None:
            pts.append(line["turn"][1:])
    return _to_world(np.concatenate(pts), angle), lines


def _edge_passes(area, nav, gap, R: float) -> list:
    """Tracks along the edge of the navigable water inside the polygon
    (coasts, shallows, the operating box) that cover water the lines leave
    (``gap``) where their turns keep them from the edge: curves ``R``,
    ``R + spacing``, ... (up to ``MAX_PASSES``) from the edge, each the edge
    of (nav eroded by the offset + R) dilated by R (curvature at most
    1 / R), resampled every arc step; a piece is kept when it covers at
    least 1 m^2 of what is still uncovered."""
    step = _min_run(R)
    tracks = []
    for j in range(MAX_PASSES):
        if gap.area < 1.0:
            break
        rounded = nav.buffer(-(2.0 * R + j * area.spacing_m), quad_segs=16).buffer(R, quad_segs=16)
        edge = shapely.line_merge(shapely.intersection(rounded.boundary, area.geometry))
        kept = []
        for piece in shapely.get_parts(edge):
            if piece.geom_type != "LineString" or piece.length < 4.0 * step:
                continue
            if piece.buffer(0.5 * area.spacing_m).intersection(gap).area < 1.0:
                continue
            n = int(math.ceil(piece.length / step))
            xy = shapely.get_coordinates(shapely.line_interpolate_point(piece, np.linspace(0.0, piece.length,
                                                                                           n + 1)))
            kept.append((xy, [xy]))
        if not kept:
            break
        tracks += kept
        gap = gap.difference(_covered([xy for xy, _ in kept], area.spacing_m))
    return tracks


def _depths(area, bathymetry, xy: np.ndarray) -> np.ndarray:
    if area.altitude_m is None:
        return np.full(len(xy), area.depth_m)
    return np.asarray(bathymetry.seafloor_depth(xy), float) - area.altitude_m


def densified(xy: np.ndarray, step_m: float) -> np.ndarray:
    """``xy`` (m, k) with points inserted so that no piece is longer than ``step_m``."""
    if not math.isfinite(step_m) or len(xy) < 2:
        return xy
    n = np.maximum(np.ceil(np.linalg.norm(np.diff(xy, axis=0), axis=1) / step_m).astype(int), 1)
    parts = [xy[i] + np.linspace(0.0, 1.0, k, endpoint=False)[:, None] * (xy[i + 1] - xy[i])
             for i, k in enumerate(n)]
    return np.concatenate(parts + [xy[-1:]])


def _covered(lines: list, spacing: float):
    """The water within half a spacing (+ COVER_TOL_M) of the survey lines (polylines (k, 2))."""
    if not lines:
        return shapely.Polygon()
    return shapely.union_all(shapely.buffer([shapely.LineString(ln) for ln in lines],
                                            0.5 * spacing + COVER_TOL_M, quad_segs=16))


def _patterns(area, tracks, bathymetry, water) -> tuple[list, object]:
    """Patterns of the tracks (path (m, 2), survey polylines) with their
    depths and weight shares (the water each covers first), and the water
    none covers."""
    step = math.inf
    if area.altitude_m is not None:  # follow the floor: a point at least every half grid cell
        step = 0.5 * float(min(np.min(np.diff(bathymetry.x)), np.min(np.diff(bathymetry.y))))
    covers = [_covered(lines, area.spacing_m).intersection(water) for _, lines in tracks]
    total = shapely.union_all(covers) if covers else shapely.Polygon()
    patterns, seen = [], shapely.Polygon()
    for i, ((xy, lines), cov) in enumerate(zip(tracks, covers)):
        xy = densified(xy, step)
        survey = tuple(np.column_stack([d, _depths(area, bathymetry, d)]) for d in
                       (densified(ln, step) for ln in lines))
        first = float(cov.difference(seen).area)
        seen = shapely.union_all([seen, cov])
        patterns.append(Pattern(area=area.name, index=i, points=np.column_stack([xy, _depths(area, bathymetry, xy)]),
                                lines=survey, weight=area.weight * first / total.area if total.area > 0 else 0.0,
                                covered_m2=first))
    return patterns, water.difference(total)


def _small_patterns(patterns: list) -> set:
    """The indices of the patterns to drop (module docstring, step 6): the
    smallest first (by the water each covers first), while each covers less
    than ``MIN_PATTERN_SHARE`` of what all cover, the dropped together at
    most ``MAX_DROPPED_SHARE``, and one pattern remains."""
    total = sum(p.covered_m2 for p in patterns)
    drop: set = set()
    lost = 0.0
    if total <= 0:
        return drop
    for p in sorted(patterns, key=lambda q: (q.covered_m2, q.index)):
        share = p.covered_m2 / total
        if share >= MIN_PATTERN_SHARE or lost + share > MAX_DROPPED_SHARE or len(drop) + 1 >= len(patterns):
            break
        drop.add(p.index)
        lost += share
    return drop


def _check_depth(area, depth_range) -> None:
    z0, z1 = depth_range
    if area.depth_m is not None and not (z0 <= area.depth_m <= z1):
        raise ScenarioError(f"{area.key}.depth_m", f"{area.depth_m:g} m lies outside the vehicle's depth band "
                                                   f"[{z0:g}, {z1:g}] m")


def _counted(notes: list) -> list:
    return [f"{notes.count(n)} x {n}" if notes.count(n) > 1 else n for n in dict.fromkeys(notes)]


def lawnmower(area, *, x_range, y_range, vehicle, current_speed: float = 0.0, terrain=None, bathymetry=None,
              clearance_m: float = 10.0, bathymetry_clearance_m: float = 10.0,
              turn_radius_m: float | None = None) -> AreaPatterns:
    """The lawnmower patterns of ``area`` (:class:`models.survey_areas.SurveyArea`)
    in the operating box ``x_range`` x ``y_range`` (m), for ``vehicle``
    (:class:`models.vehicle.VehicleLimits`) in a current of at most
    ``current_speed`` (m/s: sets the turn radius unless ``turn_radius_m``
    is given), clear of ``terrain``'s land by ``clearance_m`` (m) and of
    ``bathymetry``'s floor by ``bathymetry_clearance_m`` (m). See the module
    docstring. Raises :class:`models.errors.ScenarioError` naming the area's
    key when the area has no navigable water or its values cannot be flown."""
    _check_depth(area, vehicle.depth_range)
    R = float(turn_radius_m) if turn_radius_m else turn_radius(vehicle.speed, vehicle.max_yaw_rate, current_speed)
    s = area.spacing_m
    nav = navigable_water(area, x_range=x_range, y_range=y_range, reach_m=3.0 * R + s + 10.0, terrain=terrain,
                          bathymetry=bathymetry, depth_range=vehicle.depth_range, clearance_m=clearance_m,
                          bathymetry_clearance_m=bathymetry_clearance_m)
    water = area.geometry.intersection(nav)
    if not water.area > 0:
        raise ScenarioError(area.key, "the polygon has no navigable water (land and the clearance from it, the "
                                      "operating area's box, the sea floor)")
    angle = _long_axis(water) if area.line_angle is None else area.line_angle
    nav_r = _rotated(nav, angle)
    parts = [w for w in (_rotated(part.intersection(nav), angle) for part in shapely.get_parts(area.geometry))
             if w.area > 0]
    n_lines = sum(_line_count(w, s) for w in parts)
    if n_lines > MAX_LINES:
        raise ScenarioError(f"{area.key}.spacing_m", f"{s:g} m needs {n_lines} lines across the area; at most "
                                                     f"{MAX_LINES} are allowed")
    rows = [_rows(w, nav_r, s) for w in parts]
    notes: list = []
    tracks = []
    for part_rows in rows:
        for cell in _cells(part_rows):
            tracks += [_run_track(run, angle) for run in _runs(cell, s, R, nav_r, notes)]
    gap = water.difference(shapely.union_all([_covered(lines, s) for _, lines in tracks])) if tracks else water
    passes = _edge_passes(area, nav, gap, R)
    if passes:
        notes.append(f"{len(passes)} pass(es) along the edge of the navigable water cover what the lines' turns "
                     "leave near it")
    patterns, uncovered = _patterns(area, tracks + passes, bathymetry, water)
    small = _small_patterns(patterns)
    if small:
        lost = sum(p.covered_m2 for p in patterns if p.index in small) / max(water.area, 1e-12)
        patterns, uncovered = _patterns(area, [t for k, t in enumerate(tracks + passes) if k not in small],
                                        bathymetry, water)
        notes.append(f"{len(small)} pattern(s) dropped, each covering under {100 * MIN_PATTERN_SHARE:g} % of the "
                     f"water on its own ({100 * lost:.2f} % of it left uncovered): not worth a task of its own")
    if len(patterns) > 1:
        notes.append(f"{len(patterns)} patterns: the water is split (land, shallows, parts of the polygon) or "
                     "passes along its edge")
    return AreaPatterns(area=area, patterns=patterns, water=water, uncovered=uncovered, line_angle=angle,
                        turn_radius_m=R, notes=_counted(notes))
