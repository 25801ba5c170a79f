"""Turns a real vehicle can fly at the corners between legs.

Where a leg begins at rest (synchron plans each leg from the heading the
vehicle arrived with, except where there is no room to turn at its waypoint;
older records planned every leg from a waypoint with any heading) consecutive
legs may meet at a sharp corner (up to a reversal); a vehicle with a turning
radius R cannot follow it, and a waypoint behaviour that only starts turning
inside its capture radius overshoots by up to 2 R. :func:`corner_turn`
replaces such a corner by a manoeuvre of three arcs of radius R (away from
the turn by alpha, towards it by theta + alpha + beta, back by beta): it
leaves the incoming line ``lead`` before the corner, passes within the capture
radius of the corner (the waypoint), and joins the outgoing line heading
along it. Among these it takes the one that stays closest to the two lines
(the largest distance of the manoeuvre from the planned corner's two pieces,
the cross-track a flight measures), searched on a grid in units of R.
Corners that need no manoeuvre (a turn the capture radius already
anticipates) are left alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models import linalg

__all__ = ["Turn", "corner_turn", "MIN_TURN_DEG"]

#: corners turning less than this (deg) are left to the helm
MIN_TURN_DEG = 30.0
_LEADS = np.linspace(0.0, 4.0, 41)           # manoeuvre start before the corner, in R
_ALPHAS = np.radians(np.arange(0.0, 91.0, 2.0))
_BETAS = np.radians(np.arange(0.0, 121.0, 1.0))
_SAMPLES = 48                                 # points per arc when judging a candidate


@dataclass(frozen=True)
class Turn:
    """A corner manoeuvre in the corner's frame scaled by R (x along the
    incoming line, the corner at the origin, turning left): ``lead``,
    ``alpha``, ``beta`` (rad) and ``theta`` (the turn, rad), ``deviation``
    (largest distance from the corner's two pieces) and ``miss`` (closest
    approach to the corner), both in R."""

    theta: float
    lead: float
    alpha: float
    beta: float
    deviation: float
    miss: float

    def points(self, step: float) -> np.ndarray:
        """The manoeuvre (R units, corner frame) sampled every ``step`` (in R)
        along its length, from its start on the incoming line to its end on the
        outgoing one."""
        arcs = [(-1.0, self.alpha), (1.0, self.theta + self.alpha + self.beta), (-1.0, self.beta)]
        total = sum(a for _, a in arcs)
        n = max(int(np.ceil(total / step)), 1)
        return _arc_path(np.array([-self.lead]), arcs, np.linspace(0.0, total, n + 1))


def _arc_path(x0: np.ndarray, arcs, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` (R units) along consecutive unit-radius
    arcs ``[(sign, angle)]`` from (x0, 0) heading +x; returns (len(s), 2)."""
    x, y, h = float(x0[0]), 0.0, 0.0
    out = np.empty((len(s), 2))
    done = 0.0
    for sign, ang in arcs:
        sel = (s >= done - 1e-12) & (s <= done + ang + 1e-12)
        u = s[sel] - done
        out[sel, 0] = x + sign * (np.sin(h + sign * u) - np.sin(h))
        out[sel, 1] = y - sign * (np.cos(h + sign * u) - np.cos(h))
        x, y = x + sign * (np.sin(h + sign * ang) - np.sin(h)), y - sign * (np.cos(h + sign * ang) - np.cos(h))
        h += sign * ang
        done += ang
    return out


def _ends(theta: float):
    """End points (lead, alpha, beta grid) of every candidate: x, y arrays."""
    L, A, B = np.meshgrid(_LEADS, _ALPHAS, _BETAS, indexing="ij")
    x, y, h = -L, np.zeros_like(L), np.zeros_like(L)
    for sign, ang in ((-1.0, A), (1.0, theta + A + B), (-1.0, B)):
        x, y = x + sign * (np.sin(h + sign * ang) - np.sin(h)), y - sign * (np.cos(h + sign * ang) - np.cos(h))
        h = h + sign * ang
    return x, y


def _deviation(P: np.ndarray, theta: float) -> np.ndarray:
    """Distance (R units) of points P (..., 2) from the incoming ray (x <= 0
    on the x axis) and the outgoing ray (direction theta) of a corner at the origin."""
    x, y = P[..., 0], P[..., 1]
    r = np.hypot(x, y)
    d_in = np.where(x <= 0, np.abs(y), r)
    c, s = np.cos(theta), np.sin(theta)
    along = x * c + y * s
    d_out = np.where(along >= 0, np.abs(x * s - y * c), r)
    return np.minimum(d_in, d_out)


def _search(theta: float, miss: float, before: float, after: float) -> Turn | None:
    """The best manoeuvre for a left turn ``theta`` (rad) passing within
    ``miss`` of the corner, leaving at most ``before`` and joining at most
    ``after`` from it (all in R), or None."""
    x, y = _ends(theta)
    c, s = np.cos(theta), np.sin(theta)
    off = x * s - y * c                       # signed distance of the end from the outgoing line
    along = x * c + y * s
    flip = np.signbit(off[..., :-1]) != np.signbit(off[..., 1:])
    li, ai, bi = np.nonzero(flip)
    if not len(li):
        return None
    f = off[li, ai, bi] / (off[li, ai, bi] - off[li, ai, bi + 1])
    beta = _BETAS[bi] + f * (_BETAS[bi + 1] - _BETAS[bi])
    end_along = along[li, ai, bi] + f * (along[li, ai, bi + 1] - along[li, ai, bi])
    lead, alpha = _LEADS[li], _ALPHAS[ai]
    ok = (lead <= before) & (end_along >= 0) & (end_along <= after)
    if not ok.any():
        return None
    lead, alpha, beta = lead[ok], alpha[ok], beta[ok]
    P = _sampled(lead, alpha, beta, theta)                  # (n, m, 2)
    dev = _deviation(P, theta).max(axis=1)
    gap = np.hypot(P[..., 0], P[..., 1]).min(axis=1)
    dev = np.where(gap <= miss, dev, np.inf)
    k = int(np.argmin(dev))
    if not np.isfinite(dev[k]):
        return None
    return Turn(theta, float(lead[k]), float(alpha[k]), float(beta[k]), float(dev[k]), float(gap[k]))


def _sampled(lead, alpha, beta, theta: float) -> np.ndarray:
    """(n, 3 * _SAMPLES + 1, 2): candidates' points, each arc sampled evenly (R units)."""
    n = len(lead)
    x, y, h = -lead, np.zeros(n), np.zeros(n)
    pts = [np.stack([x, y], -1)[:, None]]
    frac = np.linspace(0.0, 1.0, _SAMPLES + 1)[1:]
    for sign, ang in ((-1.0, alpha), (1.0, theta + alpha + beta), (-1.0, beta)):
        u = ang[:, None] * frac[None]
        hh = h[:, None]
        px = x[:, None] + sign * (np.sin(hh + sign * u) - np.sin(hh))
        py = y[:, None] - sign * (np.cos(hh + sign * u) - np.cos(hh))
        pts.append(np.stack([px, py], -1))
        x, y, h = px[:, -1], py[:, -1], h + sign * ang
    return np.concatenate(pts, axis=1)


def corner_turn(u_in, u_out, radius_m: float, miss_m: float, before_m: float, after_m: float):
    """A manoeuvre for the corner from direction ``u_in`` to ``u_out`` (unit
    2-vectors), as (points (n, 2) relative to the corner, m, every at most
    ``miss_m`` apart, from the manoeuvre's start to its end; the index of the
    point closest to the corner; the Turn), or None when the corner needs
    none or no manoeuvre fits within ``before_m`` / ``after_m`` of it."""
    u_in = np.asarray(u_in, float)
    u_out = np.asarray(u_out, float)
    theta = float(np.arctan2(u_in[0] * u_out[1] - u_in[1] * u_out[0], float(linalg.dot(u_in, u_out))))
    if abs(np.degrees(theta)) < MIN_TURN_DEG:
        return None
    R = float(radius_m)
    turn = _search(abs(theta), miss_m / R, before_m / R, after_m / R)
    if turn is None:
        return None
    P = turn.points(0.5 * miss_m / R) * R
    if theta < 0:
        P[:, 1] = -P[:, 1]
    rot = np.array([[u_in[0], -u_in[1]], [u_in[1], u_in[0]]])
    P = linalg.matmul(P, rot.T)
    return P, int(np.argmin(np.hypot(P[:, 0], P[:, 1]))), turn
