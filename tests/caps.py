"""The one rule the wall-clock cap tests share: a planner given a cap of ``cap``
seconds stops within ``max(3 x cap, cap + 6 s)`` of wall time, set-up
included. Generous on purpose: the suite must pass on a busy machine (at a
load of 10 on 2 cores a 2-s cap was measured ending after 5.4-6.5 s), and a planner that ignores its cap overruns it
many times over (8-23 s at caps of 1-3 s before the termination conditions)."""


def cap_limit_s(cap: float) -> float:
    """The most wall time (s) a run with a cap of ``cap`` s may take."""
    return max(3.0 * cap, cap + 6.0)


def within_cap(wall_s: float, cap: float) -> bool:
    return wall_s <= cap_limit_s(cap)
