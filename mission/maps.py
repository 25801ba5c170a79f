"""The world on a map (matplotlib): current, land, obstacles, paths, labels and legends.

Shared by every map synchron draws (``mission.png``, ``leg_adaptation.png``,
``synchron path --out``'s ``leg.png``, the mission animation and the
comparison figures), so they look alike and each mark is explained once:

- :func:`draw_current`: the current speed (m/s) as a colour map and its
  direction as arrows at a stated time and depth, with an arrow scale
  (``quiverkey``); :func:`current_colourbar` names the colour map;
- :func:`draw_land`: the land as vector polygons: the terrain's own polygons
  (``Terrain.geometry``, e.g. the GSHHG coastline), or for a raster-only
  terrain (an image) the contour of its forbidden cells;
- :func:`draw_obstacles`: obstacles at one time, static and moving apart, with
  their uncertainty (radius + k sigma) as dashed rings;
- :func:`label_points`: text labels each put where it overlaps no other
  label and no marker (:func:`marker_boxes`), deterministically;
- :func:`unique_legend`: a legend with one entry per label, so that every
  labelled mark is named exactly once.

Every mark is drawn with a label (``"_..."`` only for marks a colour bar or an
arrow key names), which is what the figure tests check. Coordinates are the
local frame: x east, y north, metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SPEED_CMAP", "LAND_COLOUR", "COAST_COLOUR", "STATIC_COLOUR", "MOVING_COLOUR", "CurrentLayer",
           "speed_limits", "arrow_grid", "draw_current", "current_colourbar", "draw_land", "land_paths",
           "draw_obstacles", "label_points", "marker_boxes", "in_view", "unique_legend", "nice_number", "view_box",
           "map_figsize", "set_map_axes", "set_map_title", "unnamed_marks"]

#: colour map of the current speed (light: slack water, darker: stronger current); the
#: darkest blues are left out so that the black arrows show everywhere
SPEED_CMAP = "synchron_speed"
LAND_COLOUR = "#e3d9c1"
COAST_COLOUR = "#5b4a32"
STATIC_COLOUR = "#2b2b2b"
MOVING_COLOUR = "#c2185b"


def _register_speed_cmap() -> None:
    import matplotlib as mpl
    from matplotlib.colors import LinearSegmentedColormap

    if SPEED_CMAP not in mpl.colormaps:
        blues = mpl.colormaps["Blues"]
        mpl.colormaps.register(LinearSegmentedColormap.from_list(SPEED_CMAP, blues(np.linspace(0.0, 0.72, 256))))


@dataclass
class CurrentLayer:
    """What :func:`draw_current` drew: the speed image (for a colour bar),
    the arrows, the arrow key, and the arrow scale (m/s per metre of arrow)."""

    image: object
    quiver: object
    key: object
    scale: float
    vmax: float
    t_s: float
    depth_m: float


def nice_number(v: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above ``v`` (> 0): an arrow key's speed."""
    if not v > 0 or not math.isfinite(v):
        return 0.0
    e = math.floor(math.log10(v))
    for m in (5.0, 2.0, 1.0):
        if m * 10 ** e <= v * (1 + 1e-9):
            return m * 10 ** e
    return 10 ** e


def _velocity_grid(field, xs, ys, t, depth):
    X, Y = np.meshgrid(xs, ys)
    V = np.asarray(field.velocity(np.stack([X, Y, np.full_like(X, depth)], -1), float(t)))
    return X, Y, V[..., 0], V[..., 1]


def speed_limits(field, x_range, y_range, times, depth: float, n: int = 60) -> float:
    """The largest horizontal current speed (m/s) over a grid of the box at
    the given times: a colour scale shared by several panels or frames."""
    xs = np.linspace(*x_range, n)
    ys = np.linspace(*y_range, n)
    top = 0.0
    for t in np.atleast_1d(times):
        _, _, u, v = _velocity_grid(field, xs, ys, t, depth)
        top = max(top, float(np.nanmax(np.hypot(u, v))))
    return top


def arrow_grid(x_range, y_range, n_arrows: int):
    """Arrow positions on square cells: about ``n_arrows`` along the longer side."""
    spacing = max(np.ptp(x_range), np.ptp(y_range)) / max(n_arrows, 1)
    nx = max(int(np.ptp(x_range) // spacing), 1)
    ny = max(int(np.ptp(y_range) // spacing), 1)
    xa = x_range[0] + (np.ptp(x_range) - (nx - 1) * spacing) / 2 + spacing * np.arange(nx)
    ya = y_range[0] + (np.ptp(y_range) - (ny - 1) * spacing) / 2 + spacing * np.arange(ny)
    return xa, ya, float(spacing)


def draw_current(ax, field, x_range, y_range, t: float = 0.0, depth: float = 10.0, *, n_grid: int = 160,
                 n_arrows: int = 18, vmax: float | None = None, scale: float | None = None,
                 cmap: str = SPEED_CMAP, key_xy=(0.97, 1.025), label: str = "current",
                 terrain=None) -> CurrentLayer:
    """The current at time ``t`` (s) and depth ``depth`` (m) over the box.

    Speed as a colour map from 0 to ``vmax`` (m/s; default this map's
    maximum); arrows on square cells (about ``n_arrows`` along the longer
    side), black with a white edge so they show on light and dark water,
    scaled so that the mean speed is 0.7 of the spacing and the fastest at most
    1.5 of it, unless ``scale`` (m/s per metre of arrow) is given (share it
    between panels). The arrow key (above the axes' right corner, ``key_xy``
    in axes fraction) shows a round speed. No arrows on land of ``terrain``.
    """
    _register_speed_cmap()
    xs = np.linspace(*x_range, n_grid)
    ys = np.linspace(*y_range, n_grid)
    _, _, u, v = _velocity_grid(field, xs, ys, t, depth)
    speed = np.hypot(u, v)
    top = float(np.nanmax(speed)) if speed.size else 0.0
    vmax = max(vmax if vmax is not None else top, 1e-6)
    im = ax.imshow(speed, origin="lower", extent=[*x_range, *y_range], cmap=cmap, vmin=0.0, vmax=vmax,
                   aspect="equal", interpolation="bilinear", zorder=0, label="_current speed")
    _draw_no_data(ax, xs, ys, ~np.isfinite(speed))
    xa, ya, spacing = arrow_grid(x_range, y_range, n_arrows)
    XA, YA, ua, va = _velocity_grid(field, xa, ya, t, depth)
    if terrain is not None and getattr(terrain, "has_land", False):
        wet = ~terrain.is_land(np.stack([XA, YA], -1))
        XA, YA, ua, va = XA[wet], YA[wet], ua[wet], va[wet]
    sa = np.hypot(ua, va)
    if scale is None:
        mean = float(np.nanmean(sa)) if sa.size else 0.0
        mean = mean if np.isfinite(mean) else 0.0
        scale = max(mean / (0.7 * spacing), float(np.nanmax(sa, initial=0.0)) / (1.5 * spacing), 1e-9)
    q = ax.quiver(XA, YA, ua, va, color="black", edgecolor="white", linewidth=0.3, angles="xy", scale_units="xy",
                  scale=scale, units="inches", width=0.016, headwidth=3.5, headlength=4.0, headaxislength=3.5,
                  minlength=0.5, pivot="middle", zorder=3, label=f"_{label} arrows")
    ref = nice_number(min(0.8 * vmax, 1.2 * scale * spacing))
    key = ax.quiverkey(q, *key_xy, ref, f"{ref:g} m/s", labelpos="W", coordinates="axes",
                       fontproperties={"size": 8}) if ref > 0 else None
    return CurrentLayer(im, q, key, scale, vmax, float(t), float(depth))


def _draw_no_data(ax, xs, ys, missing) -> None:
    """Where the field has no value (a gridded field's masked cells: land in
    its file, or cells beside it), a hatched patch named in the legend. It
    lies under the speed image, grown by two grid cells: it shows where the
    image has no value, up to the image's edge."""
    if not missing.any():
        return
    import contourpy
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path
    from scipy.ndimage import binary_dilation

    grown = binary_dilation(missing, iterations=2)
    gen = contourpy.contour_generator(xs, ys, grown.astype(float), fill_type=contourpy.FillType.OuterCode)
    points, codes = gen.filled(0.5, 1.5)
    paths = [Path(p, c) for p, c in zip(points, codes) if len(p)]
    if paths:
        ax.add_patch(PathPatch(Path.make_compound_path(*paths), facecolor="0.93", edgecolor="0.6", hatch="////",
                               lw=0.0, zorder=-0.5, label="no current data (the field's masked cells)"))


def current_colourbar(fig, ax, layer: CurrentLayer, what: str = "current speed", **kw):
    """A colour bar naming the current speed map: ``what (m/s), t = .. s, z m depth``."""
    cax = ax.inset_axes([1.025, 0.0, 0.035, 1.0])  # as tall as the map, whatever its aspect
    cb = fig.colorbar(layer.image, cax=cax, **kw)
    cb.set_label(f"{what} (m/s), t = {layer.t_s:.0f} s, {layer.depth_m:g} m depth")
    return cb


# --------------------------------------------------------------------------- land


def _ring_path(coords):
    from matplotlib.path import Path

    c = np.asarray(coords, float)[:, :2]
    codes = np.full(len(c), Path.LINETO, dtype=Path.code_type)
    codes[0] = Path.MOVETO
    codes[-1] = Path.CLOSEPOLY
    return Path(c, codes)


def land_paths(terrain) -> list:
    """matplotlib Paths of the land (local metres): the terrain's polygons
    when it has them, else the filled contour of its forbidden cells."""
    from matplotlib.path import Path

    if terrain is None or not getattr(terrain, "has_land", False):
        return []
    geom = getattr(terrain, "geometry", None)
    paths = []
    if geom is not None and not geom.is_empty:
        polys = getattr(geom, "geoms", [geom])
        for p in polys:
            if p.geom_type != "Polygon" or p.is_empty:
                continue
            rings = [_ring_path(p.exterior.coords)] + [_ring_path(r.coords) for r in p.interiors]
            paths.append(Path.make_compound_path(*rings))
        return paths
    import contourpy

    M = np.asarray(terrain.map_values, float)
    gen = contourpy.contour_generator(terrain.x_grid, terrain.y_grid, M, fill_type=contourpy.FillType.OuterCode)
    points, codes = gen.filled(-1.0, float(terrain.blocked_below))
    return [Path(p, c) for p, c in zip(points, codes) if len(p)]


def draw_land(ax, terrain, label: str = "land", view=None):
    """The land as one vector patch (filled, outlined coastline); None in open
    water, or when no land lies in ``view`` ((x0, x1), (y0, y1)) m."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    paths = land_paths(terrain)
    if view is not None:
        (x0, x1), (y0, y1) = view
        box = Path([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], closed=True)
        paths = [p for p in paths if p.intersects_path(box, filled=True)]
    if not paths:
        return None
    patch = PathPatch(Path.make_compound_path(*paths), facecolor=LAND_COLOUR, edgecolor=COAST_COLOUR, lw=0.8,
                      zorder=2, label=label)
    ax.add_patch(patch)
    return patch


# --------------------------------------------------------------------------- obstacles


def draw_obstacles(ax, centres, radius, sigma, moving, k_sigma: float = 3.0, *, when: str = "",
                   filled: bool = True, alpha: float = 0.85, zorder: float = 4) -> list:
    """Obstacles at one time: discs of the nominal radius (static dark, moving
    magenta; outlines only with ``filled=False``) and, where sigma > 0, dashed
    rings at radius + ``k_sigma`` sigma. Centres (K, 2+) m, radius and sigma
    (K,) m, moving (K,) bool; ``when`` ends each label (" at t = 0 s").
    Returns the collections drawn, labelled ``static obstacle{when}``,
    ``moving obstacle{when}`` and ``uncertainty{when}: radius + k sigma``."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    C = np.asarray(centres, float)
    C = C.reshape(-1, C.shape[-1]) if C.size else np.zeros((0, 3))
    R = np.asarray(radius, float).reshape(-1)
    S = np.asarray(sigma, float).reshape(-1)
    M = np.asarray(moving, bool).reshape(-1)
    out = []
    for sel, colour, kind in ((~M, STATIC_COLOUR, "static"), (M, MOVING_COLOUR, "moving")):
        if not sel.any():
            continue
        discs = [Circle((c[0], c[1]), r) for c, r in zip(C[sel], R[sel])]
        pc = PatchCollection(discs, facecolor=colour if filled else "none", edgecolor=colour,
                             lw=0.8 if filled else 1.4, alpha=alpha, zorder=zorder, label=f"{kind} obstacle{when}")
        ax.add_collection(pc)
        out.append(pc)
    unc = S > 0
    if unc.any():
        rings = [Circle((c[0], c[1]), r + k_sigma * s) for c, r, s in zip(C[unc], R[unc], S[unc])]
        rc = PatchCollection(rings, facecolor="none", edgecolor="0.15", lw=0.8, linestyle=(0, (3, 2)),
                             zorder=zorder, label=f"uncertainty{when}: radius + {k_sigma:g}\u03c3")
        ax.add_collection(rc)
        out.append(rc)
    return out


# --------------------------------------------------------------------------- labels and legends


#: candidate label positions: gaps (points) from the labelled point to the label's nearest corner or edge,
#: and directions (degrees from east), the diagonals first
_LABEL_GAPS_PT = (5.0, 9.0, 14.0, 21.0, 30.0, 42.0)
_LABEL_DIRECTIONS_DEG = (45.0, 135.0, 315.0, 225.0, 90.0, 270.0, 0.0, 180.0)
#: a label this far (points) from its point gets a thin leader line
_LEADER_FROM_PT = 12.0


def marker_boxes(ax) -> list:
    """Display-space boxes (matplotlib ``Bbox``) of every marker the lines of
    ``ax`` draw (marker size plus edge), and of every small patch of its
    patch collections (obstacle discs, uncertainty rings): what labels keep off."""
    from matplotlib.transforms import Bbox

    boxes = []
    scale = ax.figure.dpi / 72.0
    for ln in ax.lines:
        if not ln.get_visible() or ln.get_marker() in (None, "", " ", "None", "none"):
            continue
        half = 0.5 * (float(ln.get_markersize()) + float(ln.get_markeredgewidth())) * scale
        xy = np.column_stack([np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)])
        for x, y in ln.get_transform().transform(xy):
            if np.isfinite(x) and np.isfinite(y):
                boxes.append(Bbox.from_extents(x - half, y - half, x + half, y + half))
    axes_w = ax.bbox.width
    for coll in ax.collections:
        if not coll.get_visible() or type(coll).__name__ != "PatchCollection":
            continue
        for path in coll.get_paths():
            v = coll.get_transform().transform(path.vertices)
            box = Bbox.from_extents(*v.min(0), *v.max(0))
            if box.width < 0.25 * axes_w:
                boxes.append(box)
    return boxes


def _overlap_area(box, others) -> float:
    return float(sum(max(0.0, min(box.x1, o.x1) - max(box.x0, o.x0)) * max(0.0, min(box.y1, o.y1) - max(box.y0, o.y0))
                     for o in others))


def _label_box(cx: float, cy: float, w: float, h: float):
    from matplotlib.transforms import Bbox

    return Bbox.from_extents(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


def _best_place(p, w: float, h: float, hard: list, soft: list, inside, scale: float):
    """The centre (display) of a w x h label for the point ``p``: the first
    candidate around it clear of ``hard`` and ``soft`` boxes inside the axes,
    else the first clear of ``hard``, else the one overlapping them least."""
    best, best_cost = None, None
    for tier in (hard + soft, hard, None):
        for gap in _LABEL_GAPS_PT:
            for ang in np.radians(_LABEL_DIRECTIONS_DEG):
                c, s_ = np.cos(ang), np.sin(ang)
                dx = gap * scale * c + np.sign(np.round(c, 6)) * w / 2
                dy = gap * scale * s_ + np.sign(np.round(s_, 6)) * h / 2
                box = _label_box(p[0] + dx, p[1] + dy, w, h)
                if not (inside.x0 <= box.x0 and box.x1 <= inside.x1 and inside.y0 <= box.y0 and box.y1 <= inside.y1):
                    continue
                if tier is not None:
                    if _overlap_area(box, tier) == 0.0:
                        return p[0] + dx, p[1] + dy
                    continue
                cost = _overlap_area(box, hard)
                if best_cost is None or cost < best_cost:
                    best, best_cost = (p[0] + dx, p[1] + dy), cost
    return best if best is not None else (p[0], p[1])


def label_points(ax, xy, texts, *, fontsize: float = 8, avoid_xy=None, edge_colours=None) -> list:
    """Put ``texts`` next to the points ``xy`` (N, 2), each on the first of a
    fixed set of positions around its point (gaps of 5 to 42 pt, the
    diagonals first) where it overlaps no other label, no marker and no small
    patch of the axes (:func:`marker_boxes`) and, where it can, none of the
    points ``avoid_xy`` (M, 2) (a path); deterministic: the same picture every
    time. Labels set off their point get a thin leader line.
    ``edge_colours``: the label boxes' edge colours (default grey). Returns
    the Text objects. Call it last, once the axes limits and the layout are
    final."""
    P = np.asarray(xy, float).reshape(-1, 2)
    if not len(P):
        return []
    fig = ax.figure
    fig.canvas.draw()  # final layout before measuring
    renderer = fig.canvas.get_renderer()
    scale = fig.dpi / 72.0
    hard = marker_boxes(ax)
    soft = []
    if avoid_xy is not None:
        for x, y in ax.transData.transform(np.asarray(avoid_xy, float).reshape(-1, 2)):
            soft.append(_label_box(x, y, 2.0, 2.0))
    to_data = ax.transData.inverted()
    pad = 0.12 * fontsize * scale
    labels = []
    style = {"fontsize": fontsize, "ha": "center", "va": "center", "zorder": 9}
    for k, (p, t) in enumerate(zip(P, texts)):
        box = {"boxstyle": "round,pad=0.12", "fc": "white", "ec": "0.45" if edge_colours is None else edge_colours[k],
               "lw": 0.6, "alpha": 0.92}
        probe = ax.text(p[0], p[1], str(t), **style)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        w, h = ext.width + 2 * pad + 2.0, ext.height + 2 * pad + 2.0
        pd = ax.transData.transform(p)
        cx, cy = _best_place(pd, w, h, hard, soft, ax.bbox, scale)
        far = np.hypot(cx - pd[0], cy - pd[1]) > _LEADER_FROM_PT * scale + 0.5 * max(w, h)
        labels.append(ax.annotate(str(t), xy=(p[0], p[1]), xytext=tuple(to_data.transform((cx, cy))),
                                  textcoords="data", bbox=box, annotation_clip=False,
                                  arrowprops={"arrowstyle": "-", "color": "0.2", "lw": 0.5, "shrinkA": 0,
                                              "shrinkB": 2} if far else None, **style))
        hard.append(_label_box(cx, cy, w, h))
    return labels


def _map_axes(target) -> list:
    """The axes of a figure (colour bars left out), or [ax]."""
    if hasattr(target, "get_legend_handles_labels"):
        return [target]
    return [a for a in target.axes if not hasattr(a, "_colorbar")]


def in_view(artist, ax, renderer=None) -> bool:
    """Whether any part of a mark lies inside the axes ``ax`` (display
    space; each path of a patch collection on its own): a mark drawn wholly
    outside the view, or a line without data, is not shown, so no legend
    names it."""
    from matplotlib.collections import PatchCollection
    from matplotlib.lines import Line2D

    renderer = renderer or ax.figure.canvas.get_renderer()
    if isinstance(artist, Line2D) and len(artist.get_xdata()) == 0:
        return False  # nothing drawn (a box plot's fliers when there is no outlier)
    if isinstance(artist, PatchCollection):
        t = artist.get_transform()
        for path in artist.get_paths():
            v = t.transform(path.vertices)
            lo, hi = v.min(0), v.max(0)
            if lo[0] <= ax.bbox.x1 and hi[0] >= ax.bbox.x0 and lo[1] <= ax.bbox.y1 and hi[1] >= ax.bbox.y0:
                return True
        return False
    try:
        box = artist.get_window_extent(renderer)
    except (AttributeError, TypeError, ValueError, RuntimeError):
        return True  # a container or a proxy: shown
    if box is None or not np.all(np.isfinite(box.extents)):
        return True
    return box.x0 <= ax.bbox.x1 and box.x1 >= ax.bbox.x0 and box.y0 <= ax.bbox.y1 and box.y1 >= ax.bbox.y0


def unique_legend(target, extra: list | None = None, placeholders: bool = False, **kw):
    """A legend with one entry per distinct label of the marks of ``target``
    (an Axes, or a Figure: all its axes, as a figure legend; with a
    constrained layout ``loc="outside lower center"`` puts it under the
    panels), plus ``extra`` proxy handles; marks labelled ``_...`` and marks
    not shown (:func:`in_view`: drawn wholly outside their axes, or lines
    without data, unless ``placeholders``: an animation's lines, filled
    frame by frame) are left out."""
    import warnings

    from matplotlib.lines import Line2D

    seen = {}
    for a in _map_axes(target):
        with warnings.catch_warnings():  # contour sets have no legend handler: callers pass a proxy in extra
            warnings.filterwarnings("ignore", message="Legend does not support handles for")
            handles, labels = a.get_legend_handles_labels()
        for h, lab in zip(handles, labels):
            shown = in_view(h, a) or (placeholders and isinstance(h, Line2D) and len(h.get_xdata()) == 0)
            if lab and not lab.startswith("_") and lab not in seen and shown:
                seen[lab] = h
    for h in extra or []:
        seen.setdefault(h.get_label(), h)
    if not seen:
        return None
    kw.setdefault("fontsize", 8)
    kw.setdefault("framealpha", 0.92)
    return target.legend(list(seen.values()), list(seen), **kw)


def set_map_title(ax, text: str, fontsize: float = 10):
    """A map's title (returned, a Text), left-aligned and high enough to
    clear the arrow key above the right corner."""
    return ax.set_title(text, fontsize=fontsize, loc="left", pad=22)


def view_box(points, limits, margin_m: float, discs=None, min_size_m: float = 0.0):
    """((x0, x1), (y0, y1)) m around ``points`` (N, 2+) grown by ``margin_m``,
    at least ``min_size_m`` wide and tall, then grown again to hold whole
    every disc ``(centres (K, 2+), reach (K,))`` that reaches into it (an
    obstacle is never cut in half), clipped to ``limits``."""
    P = np.asarray(points, float).reshape(-1, np.shape(points)[-1])[:, :2]
    lo = P.min(0) - margin_m
    hi = P.max(0) + margin_m
    grow = np.maximum(min_size_m - (hi - lo), 0.0) / 2
    lo, hi = lo - grow, hi + grow
    if discs is not None and len(discs[0]):
        C = np.asarray(discs[0], float).reshape(len(discs[1]), -1)[:, :2]
        r = np.asarray(discs[1], float).reshape(-1)
        inside = np.zeros(len(r), bool)
        for _ in range(len(r)):  # a disc taken in may bring the box to touch another
            touch = np.all((C + r[:, None] >= lo) & (C - r[:, None] <= hi), axis=1)
            if not (touch & ~inside).any():
                break
            inside |= touch
            lo = np.minimum(lo, (C[inside] - r[inside, None]).min(0) - 0.05 * margin_m)
            hi = np.maximum(hi, (C[inside] + r[inside, None]).max(0) + 0.05 * margin_m)
    (ax0, ax1), (ay0, ay1) = limits
    return (max(ax0, lo[0]), min(ax1, hi[0])), (max(ay0, lo[1]), min(ay1, hi[1]))


def map_figsize(x_range, y_range, width_in: float = 8.0, extra_h_in: float = 2.0, ncols: int = 1) -> tuple:
    """A figure size (in) for ``ncols`` maps of the box side by side: their
    height follows the box's aspect (between 2.5 and 8 in), plus
    ``extra_h_in`` for the title and the legend under them."""
    map_w = (width_in - 1.6) / ncols
    map_h = float(np.clip(map_w * np.ptp(y_range) / max(np.ptp(x_range), 1e-9), 2.5, 8.0))
    return width_in, map_h + extra_h_in


def set_map_axes(ax, x_range, y_range) -> None:
    """Limits, equal aspect and axis labels of a map in the local frame."""
    ax.set_xlim(*x_range)
    ax.set_ylim(*y_range)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")


def _flat(container) -> list:
    """The artists of a container (an errorbar's holds tuples of cap lines and bar collections)."""
    out = []
    for p in container:
        out += _flat(p) if isinstance(p, (tuple, list)) else [] if p is None else [p]
    return out


def unnamed_marks(fig) -> list[str]:
    """The marks of ``fig`` that no legend entry (by label, or the label of
    the bar container they belong to), colour bar (its mappable, or an image
    on the same colour map and limits) or arrow key
    (its quiver) names: what a reader could not decode. Texts (labels,
    titles, contour labels) and their leader lines name themselves and are not
    counted; nor are empty marks (a line without data)."""
    from matplotlib.collections import Collection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, Patch
    from matplotlib.quiver import Quiver, QuiverKey

    every = [a for ax in fig.axes for a in [ax, *ax.child_axes]]
    legends = [a.get_legend() for a in every if a.get_legend() is not None] + list(fig.legends)
    names = {t.get_text() for leg in legends for t in leg.get_texts()}
    bars = [a._colorbar.mappable for a in every if hasattr(a, "_colorbar")]
    mappables = {id(m) for m in bars}
    scales = {(m.get_cmap().name, tuple(np.round(m.get_clim(), 12))) for m in bars if m.get_clim()[0] is not None}

    def shares_a_bar(a) -> bool:  # one colour bar names every image drawn on its colour scale
        return isinstance(a, AxesImage) and (a.get_cmap().name, tuple(np.round(a.get_clim(), 12))) in scales
    out = []
    for ax in every:
        if hasattr(ax, "_colorbar") or not ax.get_visible():
            continue
        keyed = {id(k.Q) for k in ax.get_children() if isinstance(k, QuiverKey)}
        in_named = {id(p) for c in ax.containers if c.get_label() in names for p in _flat(c)}
        spines = set(map(id, ax.spines.values()))
        for a in ax.get_children():
            if a is ax.patch or id(a) in spines or not a.get_visible() or id(a) in in_named:
                continue
            if not isinstance(a, (Line2D, Collection, Patch, AxesImage)) or isinstance(a, FancyArrowPatch):
                continue  # FancyArrowPatch: a label's leader line
            if isinstance(a, Line2D) and len(a.get_xdata()) == 0:
                continue
            if isinstance(a, Collection) and not isinstance(a, Quiver) and len(a.get_paths()) == 0:
                continue
            if not in_view(a, ax):
                continue  # drawn wholly outside the view: not seen
            if id(a) in mappables or shares_a_bar(a) or (isinstance(a, Quiver) and id(a) in keyed) \
                    or a.get_label() in names:
                continue
            out.append(f"{type(a).__name__} {a.get_label()!r} in axes '{ax.get_title(loc='left') or ax.get_title()}'")
    return out
