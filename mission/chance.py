"""The chance constraint of TOM-P: the most weight with P_home >= 1 - eps.

A route planner (ACO, MILP, greedy, any registry planner) solves a
deterministic problem: edge times and a time budget. The chance-constrained
route is found with a **deterministic equivalent** and an **exact check**:

- each edge's time is taken as its members' mean plus a share ``lambda`` of
  its spread, ``t_e = mean_e + lambda * z * sigma_e`` with ``z`` the standard
  normal's (1 - eps) quantile and ``sigma_e`` the edge's spread (the members'
  standard deviation and the leg's independent path error, combined in
  quadrature): linear in the route, so the MILP takes it as it is. With
  ``lambda = 1`` it bounds the normal quantile of the route's time (a sum's
  standard deviation is at most the sum of the legs'), and is exact when the
  legs' errors are perfectly correlated;
- the chosen route is then checked by the members' route times
  (:meth:`mission.risk.EnsembleLegTimes.home`: the legs flown one after the
  other in each member, the tail fitted): its (1 - eps) quantile against what
  remains. The share is then set to what that route needed (its exact
  quantile less its mean, over ``z`` times its legs' spreads), which tightens
  the next search when the check failed (heavier tails, correlation; by at
  least a step of ``TIGHTEN``: a route that failed by a hair needs a share a
  little above its own) and loosens it when the legs' errors partly cancel,
  and the search is run again, at most ``rounds`` times (a route that passed
  is loosened once); the best route that passed the check is kept. A search
  that finds no route at all at a share above 1 is run again once at 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import stats

__all__ = ["ChanceConstraint", "ChancePlan"]


@dataclass
class ChancePlan:
    """What :meth:`ChanceConstraint.plan` chose.

    result : the planner's result for the chosen route (None: none passed).
    home : its P_home estimate (:class:`mission.risk.HomeEstimate`), or that
        of the last route tried when none passed (None when none was found).
    share : the spread share ``lambda`` of the search that found it.
    rounds : searches run.  tried : [(weight, p_home, share)] of each round.
    last : the last search's result (the planner's answer when none passed).
    """

    result: object | None
    home: object | None
    share: float
    rounds: int
    tried: list = field(default_factory=list)
    last: object | None = None

    @property
    def ok(self) -> bool:
        return self.result is not None and self.home is not None and self.home.ok


class ChanceConstraint:
    """Maximise weight subject to P_home >= 1 - ``risk`` (see the module docstring).

    risk : eps.  rounds : at most this many searches per plan.
    share : the first search's spread share (a mission passes on the last
        plan's share: the next plan usually needs about the same).
    max_share : the share is never set above this.
    """

    #: a failed check raises the share to at least (needed or the share tried) x (1 + TIGHTEN) + TIGHTEN
    TIGHTEN = 0.1
    #: when no search passes, further ones leave out the legs of the last route that some member flies in more
    #: than CRAWL_RATIO times their point time, at most CRAWL_SEARCHES of them (:meth:`plan`)
    CRAWL_RATIO = 3.0
    CRAWL_SEARCHES = 2

    def __init__(self, risk: float = 0.001, rounds: int = 3, share: float = 1.0, max_share: float = 4.0):
        if not 0.0 < risk < 1.0:
            raise ValueError(f"risk must be in (0, 1), got {risk}")
        self.risk = float(risk)
        self.rounds = max(int(rounds), 1)
        self.share = float(share)
        self.max_share = float(max_share)

    @property
    def z(self) -> float:
        """The standard normal's (1 - risk) quantile."""
        return float(stats.norm.ppf(1.0 - self.risk))

    @staticmethod
    def spreads(leg_times) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, n), spread (n, n)) s of each edge: the members' mean and
        their standard deviation combined with the leg's path error."""
        mean, std = leg_times.edge_moments()
        finite = np.isfinite(leg_times.point) & np.isfinite(std)
        path = leg_times.path_sigma * np.where(finite, leg_times.point, 0.0)
        spread = np.where(finite, np.sqrt(np.where(finite, std, 0.0) ** 2 + path * path), np.inf)
        np.fill_diagonal(spread, 0.0)
        return mean, spread

    def describe(self, share: float) -> str:
        """The deterministic equivalent a search used, in words (the record's ``equivalent``)."""
        return f"edge time = mean + {share:.3g} x {self.z:.2f} x spread"

    def equivalent(self, mean: np.ndarray, spread: np.ndarray, share: float) -> np.ndarray:
        """The deterministic edge times ``mean + share * z * spread`` (n, n) s."""
        with np.errstate(invalid="ignore"):
            T = mean + max(share, 0.0) * self.z * spread
        T[~np.isfinite(mean)] = np.inf
        np.fill_diagonal(T, 0.0)
        return T

    def plan(self, solve: Callable, leg_times, remaining_s: float, home: Callable | None = None) -> ChancePlan:
        """The chance-constrained route.

        solve(times (n, n), budget_s) -> a RouteResult (``success``,
        ``sequence``, ``score``): the route planner on the deterministic
        problem. leg_times : the edges' distributions (``edge_moments``,
        ``point``, ``path_sigma``, and ``home(seq, remaining_s, risk)``).
        home : the exact check of a sequence (default ``leg_times.home``).
        """
        check = home or (lambda seq: leg_times.home(seq, remaining_s, self.risk))
        mean, spread = self.spreads(leg_times)
        share = self.share
        best, best_home, best_share, last_home, res = None, None, share, None, None
        tried = []
        rounds = 0
        def attempt(times):
            """One search on ``times`` and the exact check of its route: (result, its estimate or None)."""
            r = solve(times, float(remaining_s))
            if not getattr(r, "success", False):
                return r, None
            est = check([int(v) for v in r.sequence])
            tried.append((float(r.score), float(est.p_home), float(share)))
            return r, est

        loosened = False
        for rounds in range(1, self.rounds + 1):
            res, h = attempt(self.equivalent(mean, spread, share))
            if h is None:
                if share > 1.0 and not loosened:
                    # no route at all at a share above 1 (passed on from the last plan): the exact check may
                    # still pass one the equivalent makes too slow (stress-80005: at a share of about 2.6 the
                    # fastest way home took 5124 s of the 5008 s left, its exact quantile was 4033 s, and the
                    # route was cut with 2450 s left at the destination); search once more at 1
                    loosened, share = True, 1.0
                    continue
                break
            seq = [int(v) for v in res.sequence]
            last_home = h
            passed_before = best is not None
            if h.ok and (best is None or res.score > best.score + 1e-9):
                best, best_home, best_share = res, h, share
            needed = self._needed_share(seq, mean, spread, h)
            if h.ok:
                if abs(needed - share) < 0.05 or needed > share or passed_before:
                    break  # the share it needed is the one it was found with (or more: it passed anyway), or a
                    # route passed already and was loosened once
                share = needed
            elif share >= self.max_share:
                break  # as tight as the search goes: nothing passes
            else:  # tighten, by at least a step: a route that just failed needs a share a little above its own
                share = min(max(needed, share) * (1.0 + self.TIGHTEN) + self.TIGHTEN, self.max_share)
        # no route passed: searches without the legs some plausible truth crawls along (one member in K
        # flying a leg CRAWL_RATIO times its point time caps P_home near 1 - 1/K whatever the budget, while the
        # equivalent's spread, shared over K, lets every search take it: stress-78008, weight 0 with 9414 s left)
        banned = np.zeros(mean.shape, bool)
        for _ in range(self.CRAWL_SEARCHES):
            if best is not None or not getattr(res, "success", False):
                break
            seq = [int(v) for v in res.sequence]
            a, b = np.asarray(seq[:-1], int), np.asarray(seq[1:], int)
            crawl = (leg_times.route_times(seq) > self.CRAWL_RATIO * leg_times.point[a, b]).any(axis=0)
            if not crawl.any():
                break
            banned[a[crawl], b[crawl]] = True
            times = self.equivalent(mean, spread, share)
            times[banned] = np.inf
            rounds += 1
            res, h = attempt(times)
            if h is not None:
                last_home = h
                if h.ok:
                    best, best_home, best_share = res, h, share
        self.share = best_share if best is not None else share
        return ChancePlan(best, best_home if best is not None else last_home, best_share if best is not None
                          else share, rounds, tried, res)

    def _needed_share(self, seq, mean, spread, h) -> float:
        """The share at which the equivalent time of ``seq`` equals its exact
        (1 - eps) quantile (within [0, max_share])."""
        a, b = np.asarray(seq[:-1], int), np.asarray(seq[1:], int)
        mu, sd = float(mean[a, b].sum()), float(spread[a, b].sum())
        if not math.isfinite(h.quantile_s):
            return self.max_share
        if sd <= 0.0:
            return 0.0
        return float(min(max((h.quantile_s - mu) / (self.z * sd), 0.0), self.max_share))
