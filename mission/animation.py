"""The mission as an animation (``synchron run --animate``): ``mission.mp4``
where ffmpeg exists (matplotlib.animation's FFMpegWriter), else
``mission.gif`` (frames blitted with matplotlib, written with Pillow).

Each frame is one moment t of the mission (evenly spaced, plus every moment
LOP-P re-planned, so no re-plan is skipped) and shows

- the true current at t (speed colour map, arrows, arrow key) at the
  vehicle's working depth, over the vector coastline;
- the vehicle, the track flown so far, the LOP-P path it is following (the
  plan of that moment, from the record's per-leg ``plans``) and, for a few
  frames after a re-plan, the path it replaced; the rest of the TOM-P route
  (the active route plan's waypoints still ahead);
- the true obstacles at t (filled), the obstacles as the planners believe
  them (dashed ring: believed centre, radius + 3 sigma), the sonar's range
  around the vehicle and the obstacles inside it (sonar contacts).

Believed obstacles come from the record when it holds them (per plan
``obstacles``: ``centres``, ``radius``, ``sigma``; ``contacts``: indices);
otherwise they are the scenario's prior belief (moving ones drifting in the
forecast, uncertainty growing, no sonar updates), and the legend says so.
True obstacles are rebuilt from the scenario and the record's seed
(:class:`mission.world.World`), exactly as the mission drew them.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mission.maps import (
    MOVING_COLOUR,
    STATIC_COLOUR,
    current_colourbar,
    draw_current,
    draw_land,
    map_figsize,
    set_map_axes,
    set_map_title,
    unique_legend,
)

__all__ = ["MissionAnimator", "write_animation", "animation_path", "frame_times", "vehicle_track", "plan_at"]

_AFTER_REPLAN_FRAMES = 4  # the replaced path stays visible this many frames


def vehicle_track(rec: dict) -> tuple[np.ndarray, np.ndarray]:
    """(times (M,) s, positions (M, 3) m) of the flown track, legs joined."""
    T, P = [], []
    for leg in rec.get("legs") or []:
        p = np.asarray(leg.get("path") or [], float).reshape(-1, 3)
        t = np.asarray(leg.get("times") or [], float)
        if len(p) and len(t) == len(p):
            T.append(t)
            P.append(p)
    if not T:
        return np.zeros(0), np.zeros((0, 3))
    t, p = np.concatenate(T), np.vstack(P)
    order = np.argsort(t, kind="stable")
    return t[order], p[order]


def _plan_events(rec: dict) -> list:
    """[(t s, leg index, plan index within the leg, kept_new)] of every LOP-P plan, in time order."""
    ev = []
    for k, leg in enumerate(rec.get("legs") or []):
        for i, p in enumerate(leg.get("plans") or []):
            ev.append((float(p["t_s"]), k, i, bool(p.get("kept_new", True))))
    return sorted(ev)


def frame_times(rec: dict, n_frames: int = 120) -> np.ndarray:
    """Frame moments, s: ``n_frames`` evenly over the flown time plus every plan's moment."""
    t, _ = vehicle_track(rec)
    if not len(t):
        return np.zeros(1)
    even = np.linspace(t[0], t[-1], max(int(n_frames), 2))
    return np.unique(np.r_[even, [e[0] for e in _plan_events(rec) if t[0] <= e[0] <= t[-1]]])


def plan_at(rec: dict, t: float):
    """(leg index, plan index, plan dict) of the LOP-P plan followed at time t, or None."""
    events = [e for e in _plan_events(rec) if e[0] <= t + 1e-9]
    if not events:
        return None
    _, k, i, _ = events[-1]
    return k, i, rec["legs"][k]["plans"][i]


class MissionAnimator:
    """A figure and its ``draw(t)`` (see the module docstring)."""

    def __init__(self, rec: dict, scenario, n_frames: int = 120, dpi: int = 80):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        from mission.world import World

        self.rec = rec
        self.scenario = scenario
        self.dpi = dpi
        self.times = frame_times(rec, n_frames)
        self.track_t, self.track_p = vehicle_track(rec)
        self.events = _plan_events(rec)
        world = World(scenario, int(rec.get("seed", scenario.seed)))
        self.truth = world.truth_obstacles
        self.sonar_m = float(world.sonar.range_m)
        self.prior = scenario.obstacles()
        self.current = scenario.current()
        self.terrain = scenario.terrain()
        xr, yr = scenario.x_range, scenario.y_range
        self.xr, self.yr = xr, yr
        wp = np.asarray(rec["network"]["waypoints"], float)
        self.wp = wp
        self.depth = float(np.round(np.median(self.track_p[:, 2]))) if len(self.track_p) else 10.0
        vmax = _speed_top(self.current, xr, yr, self.times, self.depth)
        self.fig, ax = plt.subplots(figsize=map_figsize(xr, yr, width_in=8.0, extra_h_in=2.3), dpi=dpi,
                                    layout="constrained")
        self.ax = ax
        self.layer = draw_current(ax, self.current, xr, yr, float(self.times[0]), self.depth, vmax=vmax, n_grid=90,
                                  terrain=self.terrain)
        self.cbar = current_colourbar(self.fig, ax, self.layer, what="true current speed")
        self.cbar.set_label(f"true current speed (m/s) at the frame's time, {self.depth:g} m depth")
        draw_land(ax, self.terrain)
        ax.plot(wp[:, 0], wp[:, 1], "o", ms=3.5, mfc="white", mec="0.3", mew=0.7, zorder=5, label="waypoint")
        s, e = rec["network"]["start"] - 1, rec["network"]["end"] - 1
        ax.plot(*wp[s, :2], "^", ms=10, color="#2e7d32", mec="white", zorder=8, label=f"start (waypoint {s + 1})")
        ax.plot(*wp[e, :2], "s", ms=9, color="#6a1b9a", mec="white", zorder=8,
                label=f"destination (waypoint {e + 1})")
        (self.route_line,) = ax.plot([], [], ":", color="0.15", lw=1.0, zorder=5, label="TOM-P route ahead")
        (self.trail,) = ax.plot([], [], "-", color="#b71c1c", lw=1.6, zorder=6, label="flown track")
        (self.old_plan,) = ax.plot([], [], "-", color="0.45", lw=1.2, alpha=0.8, zorder=6,
                                   label="path before the last re-plan")
        (self.plan_line,) = ax.plot([], [], "--", color="#e65100", lw=2.0, zorder=7, label="LOP-P path followed")
        (self.vehicle,) = ax.plot([], [], "o", ms=9, color="#ffca28", mec="black", mew=1.2, zorder=9,
                                  label="vehicle")
        (self.sonar,) = ax.plot([], [], "-", color="#f9a825", lw=0.9, alpha=0.9, zorder=5,
                                label=f"sonar range ({self.sonar_m:.0f} m)")
        self.dynamic = []
        set_map_axes(ax, xr, yr)
        self.title = set_map_title(ax, "")
        has_belief = any("obstacles" in (p or {}) for leg in rec.get("legs") or [] for p in leg.get("plans") or [])
        self.belief_label = ("believed obstacle: radius + 3\u03c3" if has_belief
                             else "believed obstacle (prior: forecast drift, no sonar): radius + 3\u03c3")
        proxies = []
        if len(self.truth):
            proxies += [Patch(facecolor=STATIC_COLOUR, label="true static obstacle")]
            if self.truth.any_moving:
                proxies += [Patch(facecolor=MOVING_COLOUR, label="true moving obstacle")]
            proxies += [Patch(facecolor="none", edgecolor="0.1", ls="--", label=self.belief_label),
                        Line2D([], [], ls="none", marker="o", ms=10, mfc="none", mec="#fdd835", mew=2.0,
                               label="sonar contact (in range)")]
        unique_legend(self.fig, extra=proxies, placeholders=True, loc="outside lower center", ncol=2, fontsize=7)
        self.draw(float(self.times[0]))
        self.fig.canvas.draw()
        self.fig.set_layout_engine("none")  # the layout is fixed now: frames only move marks

    # ------------------------------------------------------------------ one frame
    def position(self, t: float) -> np.ndarray:
        if not len(self.track_t):
            return self.wp[self.rec["network"]["start"] - 1]
        return np.array([np.interp(t, self.track_t, self.track_p[:, c]) for c in range(3)])

    def _believed(self, t: float, plan):
        """(centres, radius, sigma, contacts or None) believed at t."""
        ob = (plan or {}).get("obstacles")
        if ob:
            c = np.asarray(ob["centres"], float)
            return c, np.asarray(ob.get("radius", self.prior.radius), float), np.asarray(ob["sigma"], float), \
                (plan or {}).get("contacts")
        st = self.prior.at(t)
        return st.centres, st.radius, st.sigma, None

    def draw(self, t: float) -> None:
        """Update every moving mark to time t (s)."""
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Circle

        ax = self.ax
        for a in self.dynamic:
            a.remove()
        self.dynamic = []
        # the current
        xs = np.linspace(*self.xr, self.layer.image.get_array().shape[1])
        ys = np.linspace(*self.yr, self.layer.image.get_array().shape[0])
        X, Y = np.meshgrid(xs, ys)
        V = np.asarray(self.current.velocity(np.stack([X, Y, np.full_like(X, self.depth)], -1), t))
        self.layer.image.set_data(np.hypot(V[..., 0], V[..., 1]))
        q = self.layer.quiver
        off = q.get_offsets()
        Va = np.asarray(self.current.velocity(np.column_stack([off, np.full(len(off), self.depth)]), t))
        q.set_UVC(Va[:, 0], Va[:, 1])
        # the vehicle and its paths
        pos = self.position(t)
        self.vehicle.set_data([pos[0]], [pos[1]])
        past = self.track_t <= t
        trail = np.vstack([self.track_p[past], pos]) if len(self.track_p) else pos[None]
        self.trail.set_data(trail[:, 0], trail[:, 1])
        now = plan_at(self.rec, t)
        label = ""
        if now is not None:
            k, i, plan = now
            P = np.asarray(plan["path"], float)
            ahead = _ahead_of(P, pos)
            self.plan_line.set_data(ahead[:, 0], ahead[:, 1])
            leg = self.rec["legs"][k]
            recent = [e for e in self.events if e[1] == k and e[2] == i][0]
            frames_since = int(np.sum((self.times > recent[0]) & (self.times <= t)))
            if i > 0 and frames_since < _AFTER_REPLAN_FRAMES:
                prev = np.asarray(leg["plans"][i - 1]["path"], float)
                self.old_plan.set_data(prev[:, 0], prev[:, 1])
                label = f"; LOP-P re-plan {i} at t = {recent[0]:.0f} s: " + ("new path kept" if recent[3]
                                                                             else "old path kept")
            else:
                self.old_plan.set_data([], [])
            self._route_ahead(leg)
            edge = leg["edge"]
            label = (f"t = {t:.0f} s, leg {k + 1} ({edge[0]}-{edge[1]}), route plan M_SEQ-{leg.get('plan', 0) + 1}"
                     + label)
        else:
            label = f"t = {t:.0f} s"
        self.title.set_text(label)
        ang = np.linspace(0, 2 * np.pi, 90)
        self.sonar.set_data(pos[0] + self.sonar_m * np.cos(ang), pos[1] + self.sonar_m * np.sin(ang))
        # obstacles: the truth, the belief, the contacts
        if len(self.truth):
            st = self.truth.at(t)
            for sel, colour, name in ((~self.truth.moving, STATIC_COLOUR, "true static obstacle"),
                                      (self.truth.moving, MOVING_COLOUR, "true moving obstacle")):
                if sel.any():
                    pc = PatchCollection([Circle(c[:2], r) for c, r in zip(st.centres[sel], st.radius[sel])],
                                         facecolor=colour, edgecolor=colour, alpha=0.85, zorder=4, label=name)
                    ax.add_collection(pc)
                    self.dynamic.append(pc)
            c, r, s, contacts = self._believed(t, now[2] if now else None)
            pc = PatchCollection([Circle(cc[:2], rr + 3.0 * ss) for cc, rr, ss in zip(c, r, s)], facecolor="none",
                                 edgecolor="0.1", lw=0.8, linestyle=(0, (3, 2)), zorder=4, label=self.belief_label)
            ax.add_collection(pc)
            self.dynamic.append(pc)
            if contacts is None:
                contacts = np.flatnonzero(np.linalg.norm(st.centres[:, :2] - pos[:2], axis=1) <= self.sonar_m)
            contacts = np.asarray(contacts, int)
            if contacts.size:
                ring = PatchCollection([Circle(st.centres[j, :2], st.radius[j] * 1.35 + 25.0) for j in contacts],
                                       facecolor="none", edgecolor="#fdd835", lw=2.0, zorder=5,
                                       label="sonar contact (in range)")
                ax.add_collection(ring)
                self.dynamic.append(ring)

    def _route_ahead(self, leg) -> None:
        plans = self.rec.get("route_plans") or []
        p = leg.get("plan", 0)
        seq = plans[p].get("sequence") if p < len(plans) else None
        if not seq or leg["edge"][1] not in seq:
            self.route_line.set_data([], [])
            return
        rest = seq[seq.index(leg["edge"][1]):]
        pts = self.wp[np.asarray(rest) - 1]
        self.route_line.set_data(pts[:, 0], pts[:, 1])

    # ------------------------------------------------------------------ the file
    def _map_marks(self) -> list:
        """Everything drawn inside the map, bottom first (redrawn each frame)."""
        ax = self.ax
        marks = [*ax.images, *ax.collections, *ax.patches, *ax.lines]
        return sorted(marks, key=lambda a: a.get_zorder()) + [ax.title, ax._left_title]

    def frames(self):
        """The frames as (H, W, 4) uint8 RGBA arrays, one per ``times``: the
        axes, colour bar and legend are rendered once; each frame restores
        that background and draws only the map's marks (blitting)."""
        canvas = self.fig.canvas
        for a in self._map_marks():
            a.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(self.fig.bbox)
        for t in self.times:
            self.draw(float(t))
            canvas.restore_region(background)
            for a in self._map_marks():
                a.set_animated(True)
                self.ax.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba()).copy()

    def save(self, out_stem, fps: int = 8) -> Path:
        """Write ``out_stem.mp4`` (ffmpeg) or ``out_stem.gif`` (Pillow) atomically; returns the path."""
        from matplotlib import animation

        from mission.io import atomic_write_with

        out = animation_path(out_stem)
        if out.suffix == ".mp4":
            anim = animation.FuncAnimation(self.fig, lambda i: self.draw(float(self.times[i])),
                                           frames=len(self.times), blit=False, repeat=False)
            writer = animation.FFMpegWriter(fps=fps, bitrate=1800)

            def write_mp4(tmp):
                import subprocess

                try:
                    anim.save(tmp, writer=writer, dpi=self.dpi)
                except subprocess.CalledProcessError as exc:  # e.g. no space left: an output error
                    raise OSError(0, f"ffmpeg failed (exit status {exc.returncode})") from None

            return atomic_write_with(out, write_mp4, suffix=".mp4")
        from PIL import Image

        images = [Image.fromarray(f[..., :3]).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
                  for f in self.frames()]

        def write(tmp):
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=int(round(1000 / fps)), loop=0)

        return atomic_write_with(out, write, suffix=".gif")

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def _ahead_of(P: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The part of the path P (K, 3) from the sample closest to ``pos`` on, with ``pos`` in front."""
    k = int(np.argmin(np.linalg.norm(P[:, :2] - pos[:2], axis=1)))
    return np.vstack([pos[None], P[k + 1:]]) if k + 1 < len(P) else np.vstack([pos[None], P[-1:]])


def _speed_top(field, xr, yr, times, depth) -> float:
    from mission.maps import speed_limits

    pick = np.asarray(times)[np.linspace(0, len(times) - 1, min(len(times), 8)).astype(int)]
    return speed_limits(field, xr, yr, pick, depth, n=40)


def animation_path(out_stem) -> Path:
    """The file :func:`write_animation` writes for ``out_stem``: ``.mp4`` where ffmpeg exists, else ``.gif``."""
    from matplotlib import animation

    return Path(out_stem).with_suffix(".mp4" if animation.writers.is_available("ffmpeg") else ".gif")


def write_animation(rec: dict, scenario, out_stem, n_frames: int = 120, fps: int = 8) -> Path:
    """Animate a mission record (see the module docstring); returns the file written."""
    anim = MissionAnimator(rec, scenario, n_frames=n_frames)
    try:
        return anim.save(out_stem, fps=fps)
    finally:
        anim.close()
