"""The scenario file (TOML): load, validate, build the world.

Every key has a sane default, so an empty file is a valid scenario; the
embedded default (``models/data/default_scenario.toml``) is the paper's
setting: Gulf St Vincent coastline, 50 waypoints, 10 800 s, 3 to 6 evolving
Lamb vortices, static and moving obstacles.

Unknown keys, wrong types and out-of-range values raise :class:`ScenarioError`
naming the key (``current.u``); so do a start or goal on land, and sizes that
would not fit in memory (:mod:`models.limits`).

One module per job:

- :mod:`models.scenario.schema`: every key with its type, unit, default,
  range or choices and meaning (the one source of truth);
- :mod:`models.scenario.validation`: raw tables in, checked and defaulted
  configuration out;
- :mod:`models.scenario.world`: :class:`Scenario`, which builds the current,
  terrain, obstacles, bathymetry, network and vehicle from it;
- :mod:`models.scenario.loader`: :func:`load_scenario`, :func:`default_scenario`;
- :mod:`models.scenario.reference`: ``docs/scenario.md``, generated from the
  schema (``python -m models.scenario --reference docs/scenario.md``); read
  that for the complete reference.

Tables: top level ``seed``; ``[area]``, ``[vehicle]``, ``[current]`` (the
truth) and optional ``[forecast]`` (what planners believe), ``[[obstacles]]``,
``[random_obstacles]``, ``[coast]``, ``[bathymetry]``, ``[network]``,
``[mission]``, ``[sonar]``, ``[planners]``, ``[leg]`` (what ``synchron path`` plans).
The planners' problems are built from a scenario on the mission floor
(:mod:`mission.problems`): the world knows no planner.
"""
from models.errors import ScenarioError
from models.scenario.loader import (
           DEFAULT_SCENARIO_NAME,
           MAX_SCENARIO_BYTES,
           default_scenario,
           load_scenario,
)
from models.scenario.reference import reference_markdown
from models.scenario.schema import AREA_LIMIT_M, MAX_WAYPOINTS, MAX_WORLD_UPDATES
from models.scenario.world import Scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario", "default_scenario", "DEFAULT_SCENARIO_NAME",
           "MAX_SCENARIO_BYTES", "MAX_WAYPOINTS", "MAX_WORLD_UPDATES", "AREA_LIMIT_M", "reference_markdown"]
