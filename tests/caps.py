"""The one rule the wall-clock cap tests share: a planner given a cap of ``cap``
seconds stops within ``max(3 x cap, cap + 6 s)`` of wall time, set-up
included, or, when the machine is so busy that the wall clock ran away from the
process, within that much of its own CPU time.

Generous on purpose: the suite must pass on a busy machine (at a load of 10 on
2 cores a 2-s cap was measured ending after 5.4-6.5 s of wall time; at a load
of 12, 9.4 s and 13.5 s), and a planner that ignores its cap overruns it many
times over in work, not only in wall time (8-23 s of CPU at caps of 1-3 s
before the termination conditions). The CPU half of the rule is what a busy
machine cannot stretch: a planner stops when the wall clock says so, so its CPU
time is at most the wall time plus the work it does after noticing; a planner
that does not notice spends its whole (huge) work budget in CPU time too."""


def cap_limit_s(cap: float) -> float:
    """The most wall (or CPU) time (s) a run with a cap of ``cap`` s may take."""
    return max(3.0 * cap, cap + 6.0)


def within_cap(res, cap: float) -> bool:
    """Whether the planner result ``res`` (its ``wall_s`` and ``cpu_s``, s)
    kept a cap of ``cap`` s under the rule above."""
    limit = cap_limit_s(cap)
    return res.wall_s <= limit or (res.cpu_s is not None and res.cpu_s <= limit)
