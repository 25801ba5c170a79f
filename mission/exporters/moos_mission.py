"""MOOS-IvP: a complete simulated mission, ``.moos`` + its ``.bhv``, that ``pAntler`` flies as it is.

The ``.moos`` file (:mod:`mission.moos.mission_file`) configures MOOSDB,
pLogger, uSimMarineV22, pMarinePIDV22, pHelmIvP, pNodeReporter and
uTimerScript from the record's vehicle; the ``.bhv`` beside it is the
``moos`` format's (:mod:`mission.exporters.moos`).
"""
from __future__ import annotations

from pathlib import Path

from mission.exporters.common import ExportOptions, Mission, Route
from mission.exporters.moos import bhv_text
from mission.io import atomic_write_text

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write"]

NAME = "moos-mission"
EXTENSION = ".moos"
SUMMARY = "MOOS-IvP mission (.moos, plain, no nsplug) + its behaviour file (.bhv), simulated vehicle"
EXTRA_SUFFIXES = (".bhv",)  # written beside the .moos (checked before any work)


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    """``out`` (.moos) and ``out.with_suffix('.bhv')``."""
    from mission.moos.mission_file import mission_text

    bhv = out.with_suffix(".bhv")
    behaviours = bhv_text(m, route, options, origin_file=out.with_suffix(".moos_origin").name)
    text = mission_text(m, route, options, bhv_name=bhv.name)  # both fail before anything is written
    return [atomic_write_text(out, text), atomic_write_text(bhv, behaviours)]
