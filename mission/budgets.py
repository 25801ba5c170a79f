"""The planners' budgets of a mission, from the scenario's ``[planners]`` table.

Two modes (``[planners] budget``):

- ``"work"`` (the default, deterministic): every planner runs its own work
  budget (its iteration parameters) and the wall-clock cap
  (``route_cap_s``, ``path_cap_s``) is only a safety net far above it; a
  seed gives the same mission on any machine, idle or loaded.
- ``"wall"`` (real time, as on board): the deadlines ``route_budget_s`` and
  ``path_budget_s`` rule; planners trade work for time.
"""
from __future__ import annotations

from planners.base import Termination

__all__ = ["MODES", "planner_budgets"]

MODES = ("work", "wall")


def planner_budgets(planners_cfg: dict, realtime: bool | None = None) -> tuple[Termination, Termination]:
    """(route budget, path budget) of one TOM-P / LOP-P call; ``realtime``
    overrides the table's ``budget`` mode when given."""
    rt = planners_cfg.get("budget", "work") == "wall" if realtime is None else bool(realtime)
    if rt:
        return (Termination(planners_cfg["route_budget_s"], realtime=True),
                Termination(planners_cfg["path_budget_s"], realtime=True))
    return (Termination(planners_cfg.get("route_cap_s", 60.0)),
            Termination(planners_cfg.get("path_cap_s", 30.0)))
