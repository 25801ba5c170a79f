"""The scenario loader: a TOML file (or text, or the embedded default) read, parsed and validated.

:func:`load_scenario` refuses what is not a scenario file (missing, a folder,
too large, not UTF-8, not TOML) with one :class:`models.errors.ScenarioError`
line, then validates it (:func:`models.scenario.validation.validate`) into a
:class:`models.scenario.world.Scenario`.
"""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from models.errors import ScenarioError, shown
from models.scenario.validation import validate
from models.scenario.world import Scenario

__all__ = ["load_scenario", "default_scenario", "DEFAULT_SCENARIO_NAME", "MAX_SCENARIO_BYTES"]

DEFAULT_SCENARIO_NAME = "default_scenario.toml"
#: a scenario file larger than this is refused (a 300-waypoint list is a few kB)
MAX_SCENARIO_BYTES = 10_000_000


def _parse(text: str, source: str) -> dict:
    """The TOML tables of a scenario's text (ScenarioError, one line, when it is not TOML)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        detail = " ".join(str(exc).split())
        raise ScenarioError("", f"{source} is not valid TOML (a scenario file is TOML): {shown(detail, 160)}") from None
    except RecursionError:
        raise ScenarioError("", f"{source}: arrays or tables nested too deeply") from None


def load_scenario(path=None, text: str | None = None) -> Scenario:
    """Load and validate a scenario file (or TOML text); no argument gives the default."""
    if path is None and text is None:
        return default_scenario()
    if text is None:
        p = Path(path)
        if not p.exists():
            raise ScenarioError("", f"scenario file not found: {p}")
        if not p.is_file():
            raise ScenarioError("", f"not a scenario file (a folder or a device): {p}")
        try:
            if p.stat().st_size > MAX_SCENARIO_BYTES:
                raise ScenarioError("", f"{p} is larger than {MAX_SCENARIO_BYTES // 1_000_000} MB: not a scenario "
                                        "file")
            data = p.read_bytes()
        except OSError as exc:
            raise ScenarioError("", f"cannot read scenario file {p}: {exc.strerror or exc}") from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError("", f"{p} is not a text (UTF-8) file: byte {exc.start} cannot be decoded") from None
        return Scenario(validate(_parse(text, str(p))), source=str(p), base_dir=p.resolve().parent)
    return Scenario(validate(_parse(text, "<text>")), source="<text>")


def default_scenario() -> Scenario:
    """The embedded default: the paper's section 4.3 setting in Gulf St Vincent."""
    text = resources.files("models").joinpath("data", DEFAULT_SCENARIO_NAME).read_text(encoding="utf-8")
    return Scenario(validate(_parse(text, "<default>")), source="<default>")
