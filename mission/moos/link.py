"""The live bridge's link to a vehicle in a MOOS community: its track, its drift, the paths handed to its helm.

:class:`VehicleLink` runs one thread beside the mission loop, on a
:class:`mission.moos.client.MoosClient` subscribed to
:data:`mission.moos.bridge_files.SUBSCRIBED`. For every navigation fix
(``NAV_X``, ``NAV_Y``, ``NAV_DEPTH``, ``NAV_HEADING``, ``NAV_SPEED`` of one
simulator tick) at least :data:`FIX_PERIOD_S` after the last one it

1. keeps the fix in the track, in synchron's local frame (MOOS's local
   frame is UTM offsets from the origin: :class:`MoosLocal` converts);
2. posts the true current at the fix's position and mission time as the
   simulator's drift, ``DRIFT_X`` / ``DRIFT_Y`` (m/s east / north in MOOS's
   frame), so that every simulated second the vehicle drifts in synchron's
   ocean (while the planners hold the interpreter, the refresh waits for
   them: tens of milliseconds of wall clock);
3. posts the planned depth of the path being flown, looked
   ``depth_lead_m`` ahead of where the vehicle is along it, to the helm's
   depth behaviour (``SYNCHRON_DEPTH_UPDATES``) when it changes.

It follows the helm's replies: ``IVPHELM_UPDATE_RESULT`` acknowledges a
hand-over (:class:`Handover`: the helm applied that very update), and the
path behaviour's endflag ``SYNCHRON_MODE = hold`` from the helm, after the
acknowledgement, says it reached the path's last point.

Times: MOOS time stamps (simulated seconds under ``MOOSTimeWarp``); mission
time is MOOS time less the time of the last fix before the first hand-over,
which deploys the vehicle (``MOOS_MANUAL_OVERRIDE = false``, ``DEPLOY =
true``): the mission's clock starts when the vehicle is given its first path,
as a vehicle is launched with its plan. Positions (m, 3): x east, y north, z
depth.
"""
from __future__ import annotations

import bisect
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from mission.exporters.thinning import rdp_mask, space_mask
from mission.moos import bridge_files as V
from mission.world import Flight
from models.polyline import project_onto_pieces, remainder

__all__ = ["VehicleLink", "Handover", "BridgeError", "FIX_PERIOD_S", "ACK_TIMEOUT_S", "NAV_TIMEOUT_WALL_S"]

#: the track keeps one fix per this many simulated seconds; the drift and the depth are refreshed with it
FIX_PERIOD_S = 1.0
#: simulated seconds the helm has to acknowledge a hand-over
ACK_TIMEOUT_S = 120.0
#: wall-clock seconds without a navigation fix after which the community counts as gone
NAV_TIMEOUT_WALL_S = 60.0
#: a path is handed to the helm thinned to within this (m) of the planned samples
THIN_TOLERANCE_M = 1.0
#: every this many simulated seconds the bridge asks every application for its iteration gaps
#: (``LOADCAST_REQ``) during the next :data:`LOADCAST_WINDOW_S` simulated seconds: a sample of how well the
#: helm and the simulator keep up with ``MOOSTimeWarp`` (``PHELMIVP_ITER_GAP``, 1 = on time)
LOADCAST_PERIOD_S, LOADCAST_WINDOW_S = 20.0, 2.0


class BridgeError(RuntimeError):
    """The community stopped answering as the bridge needs (the message says what)."""


class AlongPath:
    """Where the vehicle is along a path it follows (local m, (m, 3)): the
    horizontal distance along it of the point abreast of each fix, never
    going back, looked for within ``reach_m`` ahead of the last (a path that
    passes near itself is not jumped along), and the fix's distance from it."""

    def __init__(self, samples):
        self.samples = np.asarray(samples, float).reshape(-1, 3)
        self.cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(self.samples[:, :2], axis=0), axis=1))]
        #: the distance along the path reached (m) and the last fix's distance from the path (m)
        self.along_m = 0.0
        self.offset_m = math.nan

    def update(self, p, reach_m: float = 20.0) -> float:
        """Move on to the point abreast of the fix ``p`` (local m); the distance along (m)."""
        S, cum = self.samples, self.cum
        if len(S) < 2 or cum[-1] <= 0:
            self.offset_m = float(np.hypot(*(np.asarray(p, float)[:2] - S[-1, :2])))
            return self.along_m
        f, foot, _ = project_onto_pieces(S[:, :2], np.asarray(p, float)[:2])
        s = cum[:-1] + f * np.diff(cum)
        ok = (cum[:-1] <= self.along_m + reach_m) & (cum[1:] >= self.along_m - 1e-9)
        gap = np.where(ok, np.linalg.norm(foot - np.asarray(p, float)[:2], axis=1), np.inf)
        k = int(np.argmin(gap))
        if math.isfinite(gap[k]):
            self.along_m, self.offset_m = max(self.along_m, float(s[k])), float(gap[k])
        return self.along_m

    def at(self, along_m: float) -> np.ndarray:
        """The path's point (local m, 3) ``along_m`` (m) along it (its ends beyond them)."""
        return np.array([np.interp(along_m, self.cum, self.samples[:, i]) for i in range(3)])


@dataclass
class Handover:
    """One thing handed to the helm: a path (``kind`` "path": ``update`` is
    its ``points=...``) or a hold (``kind`` "hold": ``station_pt=...``).
    Times in mission seconds: ``t_s`` the mission loop's clock when it asked
    (where it planned from), ``posted_s`` the vehicle's when it was posted,
    ``acked_s`` when the helm applied it, ``completed_s`` when the helm
    reached its last point (paths). ``samples``: the rest of the path from
    where the vehicle was when it was posted (local m, full resolution: the
    depth profile)."""

    ident: int
    kind: str
    t_s: float
    posted_s: float
    points: int
    update: str = field(repr=False)
    samples: np.ndarray | None = field(default=None, repr=False)
    acked_s: float | None = None
    result: str | None = None
    completed_s: float | None = None
    #: where the vehicle is along ``samples`` (the depth it is given)
    along: AlongPath | None = field(default=None, repr=False)
    #: the through-water speed handed with a path (m/s; None: the behaviour's cruise speed)
    speed_m_s: float | None = None

    def describe(self) -> dict:
        return {"id": self.ident, "kind": self.kind, "t_s": self.t_s, "posted_s": self.posted_s,
                "points": self.points, "acked_s": self.acked_s, "result": self.result,
                "completed_s": self.completed_s, "speed_m_s": self.speed_m_s}


def parse_update_result(text: str) -> dict:
    """The fields of an ``IVPHELM_UPDATE_RESULT``
    (``bhv=..,var=..,time=..,result=..,val=<the update>``; the update may hold commas)."""
    head, _, val = text.partition(",val=")
    out = dict(kv.partition("=")[::2] for kv in head.split(","))
    out["val"] = val
    return out


def moos_points(frame, pts) -> str:
    """``x1,y1:x2,y2:...`` (MOOS local m, 2 decimals) of local points (K, >= 2) m."""
    P = np.asarray(pts, float).reshape(-1, np.shape(pts)[-1])
    mx, my = frame.to_moos(P[:, 0], P[:, 1])
    return ":".join(f"{a:.2f},{b:.2f}" for a, b in zip(np.atleast_1d(mx), np.atleast_1d(my)))


class VehicleLink:
    """The vehicle as the bridge sees it (see the module docstring).

    client : a connected :class:`~mission.moos.client.MoosClient`.
    frame : :class:`mission.exporters.moos_frame.MoosLocal` of the scenario.
    current : the true current field (``velocity(points (n, 3), t) -> (n, 3)`` m/s), or None: no drift posted.
    options : :class:`mission.exporters.common.ExportOptions` (capture radius: the spacing of handed points;
        ``depth_lead_m``).
    """

    def __init__(self, client, frame, current, options):
        self.client, self.frame, self.current, self.options = client, frame, current, options
        self._cv = threading.Condition()
        self._latest: dict = {}
        self._t: list[float] = []      # fix times (MOOS s)
        self._p: list[np.ndarray] = []  # fix positions (local m, 3)
        self._hs: list[list[float]] = []  # per fix: heading deg, speed m/s, depth commanded m, off the path m
        self._wall_fix = time.monotonic()
        self.origin: float | None = None
        self.handovers: list[Handover] = []
        self._pending: dict = {}        # (variable, update) -> Handover awaiting its acknowledgement
        self.current_handover: Handover | None = None
        self.drift_posts = 0
        self.drift_max_mps = 0.0
        self._depth_cmd = ""
        self._depth_z = math.nan
        self._jac = None
        self._loadcast_t = -math.inf  # MOOS time of the last LOADCAST_REQ
        self.error: Exception | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="synchron-bridge-link", daemon=True)

    # ------------------------------------------------------------------ the thread
    def start(self) -> "VehicleLink":
        for v in V.SUBSCRIBED:
            self.client.register(v)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    def _loop(self) -> None:
        try:
            while not self._stop.is_set():
                mail = self.client.wait_mail(0.5)
                with self._cv:
                    for m in mail:
                        self._on_mail(m)
                    fix = self._take_fix()
                    depth = self._depth_for(*fix) if fix is not None else None
                    self._cv.notify_all()
                if fix is not None:
                    self._post_drift(*fix)
                    self._ask_loadcast()
                if depth is not None:
                    self._post_depth(depth)
                if not self.client.connected and not self._stop.is_set():
                    raise BridgeError("the MOOSDB connection was lost")
        except Exception as exc:  # noqa: BLE001 - handed to the mission loop's next wait
            with self._cv:
                self.error = exc
                self._cv.notify_all()

    def _on_mail(self, m) -> None:
        if m.name in V.NAV_VARS:
            self._latest[m.name] = m
        elif m.name == V.UPDATE_RESULT and isinstance(m.value, str):
            r = parse_update_result(m.value)
            h = self._pending.pop((r.get("var"), r["val"]), None)
            if h is not None:
                h.acked_s, h.result = self._mission_t(m.time), r.get("result")
        elif m.name == V.MODE and m.value == "hold" and m.source != self.client.name:
            # the path behaviour's endflag: the latest acknowledged path not yet completed reached its end
            for h in reversed(self.handovers):
                if h.kind == "path" and h.acked_s is not None:
                    if h.completed_s is None:
                        h.completed_s = self._mission_t(m.time)
                    break

    def _take_fix(self):
        """A fix from the latest navigation mail (NAV_X and NAV_Y of one tick), if one is due."""
        x, y = self._latest.get("NAV_X"), self._latest.get("NAV_Y")
        if x is None or y is None or x.time != y.time or (self._t and x.time < self._t[-1] + FIX_PERIOD_S):
            return None
        lx, ly = self.frame.to_local(x.value, y.value)
        get = lambda k: float(self._latest[k].value) if k in self._latest else 0.0  # noqa: E731
        p = np.array([float(lx), float(ly), get("NAV_DEPTH")])
        self._t.append(float(x.time))
        self._p.append(p)
        self._hs.append([get("NAV_HEADING"), get("NAV_SPEED"), self._depth_z, math.nan])
        self._wall_fix = time.monotonic()
        return p, self._mission_t(x.time)

    def _ask_loadcast(self) -> None:
        """Every :data:`LOADCAST_PERIOD_S` of the vehicle's clock: ask every
        application for its iteration gaps for :data:`LOADCAST_WINDOW_S`."""
        t = self._t[-1]
        if t - self._loadcast_t >= LOADCAST_PERIOD_S:
            self._loadcast_t = t
            self.client.post("LOADCAST_REQ", f"app=all,duration={LOADCAST_WINDOW_S:g},thresh=0")

    def _post_drift(self, p: np.ndarray, t: float | None) -> None:
        """The true current at the fix ``p`` (local m), mission time ``t``, as
        the simulator's drift (in MOOS's frame; nothing before deploy)."""
        if t is None or self.current is None:
            return
        c = np.asarray(self.current.velocity(p[None], max(t, 0.0)), float).reshape(-1)[:2]
        if self._jac is None:  # the frames' rotation and scale: constant to 1e-3 over tens of km
            self._jac = self.frame.jacobian(float(p[0]), float(p[1]))
        dx, dy = self._jac @ c
        self.client.post("DRIFT_X", float(dx))
        self.client.post("DRIFT_Y", float(dy))
        self.drift_posts += 1
        self.drift_max_mps = max(self.drift_max_mps, float(np.hypot(dx, dy)))

    def _depth_for(self, p: np.ndarray, t: float | None) -> float | None:
        """(Under the lock.) The depth to command at the fix ``p``: the current path's, else None."""
        h = self.current_handover
        if t is None or h is None or h.kind != "path" or h.completed_s is not None:
            return None
        return self._planned_depth(h, p)

    def _planned_depth(self, h: Handover, p: np.ndarray) -> float:
        """(Under the lock.) The depth (m) of ``h``'s path ``depth_lead_m``
        ahead of the point abreast of the fix ``p``; the last fix's distance from the path is kept."""
        h.along.update(p)
        if self._hs and math.isfinite(h.along.offset_m):
            self._hs[-1][3] = h.along.offset_m
        return float(h.along.at(h.along.along_m + self.options.depth_lead_m)[2])

    def _post_depth(self, z: float) -> None:
        cmd = f"depth={max(z, 0.0):.1f}"
        if cmd != self._depth_cmd:
            self._depth_cmd, self._depth_z = cmd, max(z, 0.0)
            self.client.post(V.DEPTH_UPDATES, cmd)

    def offsets(self) -> np.ndarray:
        """Each fix's distance (m) from the path the helm was flying (its cross-track error; while it flew one)."""
        with self._cv:
            v = np.array([x[3] for x in self._hs], float)
        return v[np.isfinite(v)]

    # ------------------------------------------------------------------ clock and track (the mission loop's side)
    def _mission_t(self, moos_t: float) -> float | None:
        return None if self.origin is None else float(moos_t) - self.origin

    def _raise_if_broken(self) -> None:
        if self.error is not None:
            raise BridgeError(str(self.error)) from self.error
        if time.monotonic() - self._wall_fix > NAV_TIMEOUT_WALL_S:
            raise BridgeError(f"no navigation fix (NAV_X, NAV_Y) for {NAV_TIMEOUT_WALL_S:g} s of wall clock: "
                              "is uSimMarineV22 (or the vehicle) still running?")

    def first_fix(self, timeout_wall_s: float = NAV_TIMEOUT_WALL_S) -> np.ndarray:
        """Wait for the vehicle's first fix; its position (local m, 3)."""
        deadline = time.monotonic() + timeout_wall_s
        with self._cv:
            while not self._t:
                if self.error is not None:
                    raise BridgeError(str(self.error))
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BridgeError(f"no NAV_X/NAV_Y from the community within {timeout_wall_s:g} s of wall clock")
                self._cv.wait(min(left, 0.5))
            return self._p[-1].copy()

    def now(self) -> float:
        """Mission time (s) of the latest fix."""
        with self._cv:
            return self._t[-1] - self.origin

    def _at(self, t: float) -> np.ndarray:
        """The position (local m, 3) at mission time t, linear between fixes (held beyond the ends)."""
        T = self._t
        tm = t + self.origin
        k = bisect.bisect_right(T, tm)
        if k <= 0:
            return self._p[0].copy()
        if k >= len(T):
            return self._p[-1].copy()
        f = (tm - T[k - 1]) / max(T[k] - T[k - 1], 1e-12)
        return self._p[k - 1] + f * (self._p[k] - self._p[k - 1])

    def position_at(self, t: float) -> np.ndarray:
        with self._cv:
            return self._at(t)

    def flight(self, t_a: float, t_b: float) -> Flight:
        """The track flown from mission time ``t_a`` to ``t_b`` (s): the fixes
        between them and the positions at both ends, each piece's through-water
        speed the mean of its ends' ``NAV_SPEED`` (m/s: what its energy is counted at)."""
        with self._cv:
            lo = bisect.bisect_right(self._t, t_a + self.origin)
            hi = bisect.bisect_left(self._t, t_b + self.origin)
            inner_t = [x - self.origin for x in self._t[lo:hi]]
            pts = [self._at(t_a)] + self._p[lo:hi] + ([self._at(t_b)] if t_b > t_a else [])
            times = [t_a] + inner_t + ([t_b] if t_b > t_a else [])
            ends = [self._speed_at(t_a)] + [x[1] for x in self._hs[lo:hi]] + ([self._speed_at(t_b)] if t_b > t_a else [])
        v = np.array(ends, float)
        return Flight(np.array(pts, float), np.array(times, float), True, speeds=0.5 * (v[1:] + v[:-1]))

    def _speed_at(self, t: float) -> float:
        """``NAV_SPEED`` (m/s) of the last fix at or before mission time t (the first fix's before it)."""
        k = min(max(bisect.bisect_right(self._t, t + self.origin) - 1, 0), len(self._t) - 1)
        return float(self._hs[k][1]) if self._hs else 0.0

    def direction_at(self, t: float) -> np.ndarray:
        """The ground track's horizontal direction (2,) at mission time t (zero while the vehicle stays put)."""
        with self._cv:
            if len(self._t) < 2:
                return np.zeros(2)
            k = min(max(bisect.bisect_right(self._t, t + self.origin), 1), len(self._t) - 1)
            return (self._p[k] - self._p[k - 1])[:2].copy()

    def wait_until(self, t_stop: float, handover: Handover | None, t_from: float) -> tuple[float, bool]:
        """Block until the vehicle's clock reaches mission time ``t_stop`` or
        the helm completes ``handover`` (a path), whichever comes first;
        returns (the time reached, whether the path was completed). The time
        reached is never before ``t_from``."""
        with self._cv:
            while True:
                self._raise_if_broken()
                last = self._t[-1] - self.origin
                h = handover
                if h is not None and h.completed_s is not None and last >= min(h.completed_s, t_stop):
                    done = h.completed_s <= t_stop
                    return max(min(h.completed_s, t_stop), t_from), done
                if last >= t_stop:
                    return max(t_stop, t_from), False
                if h is not None and h.acked_s is None and last - h.posted_s > ACK_TIMEOUT_S:
                    raise BridgeError(f"the helm did not acknowledge {h.kind} hand-over {h.ident} within "
                                      f"{ACK_TIMEOUT_S:g} s: is pHelmIvP running with the bridge's behaviour file?")
                self._cv.wait(0.25)

    # ------------------------------------------------------------------ hand-overs
    def _new_handover(self, kind: str, t0: float, update: str, samples, points: int) -> tuple[Handover, bool]:
        """(Under the lock.) A hand-over, now the current one, awaiting its
        acknowledgement; and whether it is the first (the mission's clock starts
        now, at the last fix: :meth:`_deploy` once it is posted)."""
        first = self.origin is None
        if first:
            self.origin = self._t[-1]
        posted = self.client.moos_time() - self.origin
        h = Handover(len(self.handovers) + 1, kind, float(t0), float(posted), int(points), update,
                     None if samples is None else np.asarray(samples, float),
                     along=None if samples is None else AlongPath(samples))
        self.handovers.append(h)
        self._pending[(V.PATH_UPDATES if kind == "path" else V.HOLD_UPDATES, update)] = h
        self.current_handover = h
        return h, first

    def _deploy(self) -> None:
        """Hand control to the helm and start it (``MOOS_MANUAL_OVERRIDE = false``, ``DEPLOY = true``)."""
        self.client.post("MOOS_MANUAL_OVERRIDE", "false")
        self.client.post("DEPLOY", "true")

    def hand_path(self, samples, t0: float, speed: float | None = None) -> Handover:
        """Hand the helm the path ``samples`` (local m, (m, 3)) the mission loop
        follows from mission time ``t0``: its rest from where the vehicle is
        now, thinned to within :data:`THIN_TOLERANCE_M` with no two points
        closer than the capture radius (``points=pts={...},label=synchron_<id>``:
        every hand-over its own update), flown at ``speed`` (m/s through the
        water, ``# speed=...`` in the update; None: the behaviour's own, the
        cruise speed); the helm keeps station at its end.
        The first hand-over deploys the vehicle: the mission's clock starts."""
        S = np.asarray(samples, float)
        with self._cv:
            here = self._p[-1].copy()
        rest = remainder(S, here)
        keep = space_mask(rest, rdp_mask(rest, THIN_TOLERANCE_M), self.options.spacing_m)
        pts = rest[keep][1:]
        with self._cv:
            update = f"points=pts={{{moos_points(self.frame, pts)}}},label=synchron_{len(self.handovers) + 1}"
            if speed is not None:
                update += f" # speed={float(speed):.3f}"
            h, first = self._new_handover("path", t0, update, rest, len(pts))
            h.speed_m_s = None if speed is None else float(speed)
            z = self._planned_depth(h, here)
        self._post_depth(z)
        self.client.post(V.HOLD_UPDATES, f"station_pt={moos_points(self.frame, rest[-1:])}")
        self.client.post(V.PATH_UPDATES, update)
        self.client.post(V.MODE, "path")
        if first:
            self._deploy()
        return h

    def hand_hold(self, t0: float) -> Handover:
        """The helm keeps station where the vehicle is now (its last fix), from
        now on (the loop's clock, ``t0``, may be behind the vehicle's)."""
        with self._cv:
            here = self._p[-1].copy()
            h, first = self._new_handover("hold", t0, f"station_pt={moos_points(self.frame, [here])}", None, 1)
        self.client.post(V.HOLD_UPDATES, h.update)
        self.client.post(V.MODE, "hold")
        if first:
            self._deploy()
        return h

    def finish(self) -> None:
        """The mission is over: keep station (at the end of the path flown when
        the helm completed it, the destination; else where the vehicle is) and
        post ``SYNCHRON_DONE``."""
        h = self.current_handover
        if self.origin is not None and not (h is not None and h.kind == "path" and h.completed_s is not None):
            self.hand_hold(self.now())
        self.client.post(V.DONE, "true")

    def track(self) -> dict:
        """The whole track since deploy: per fix the mission time (s), local x,
        y, depth (m), heading (deg), speed (m/s), the depth commanded then (m)
        and the distance from the path the helm flew (m; None while it held station)."""
        with self._cv:
            k = bisect.bisect_left(self._t, self.origin) if self.origin is not None else len(self._t)
            P = np.array(self._p[k:], float).reshape(-1, 3)
            hs = np.array(self._hs[k:], float).reshape(-1, 4)
            t = [x - self.origin for x in self._t[k:]]
        nan_none = lambda a: [None if not math.isfinite(v) else float(v) for v in a]  # noqa: E731
        return {"t_s": t, "x": P[:, 0].tolist(), "y": P[:, 1].tolist(), "depth": P[:, 2].tolist(),
                "heading_deg": hs[:, 0].tolist(), "speed_mps": hs[:, 1].tolist(),
                "depth_commanded": nan_none(hs[:, 2]), "off_path_m": nan_none(hs[:, 3])}

