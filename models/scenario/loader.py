"""The scenario loader: a TOML file (or text, or the embedded default) read, parsed and validated.

:func:`load_scenario` refuses what is not a scenario file (missing, a folder,
too large, not UTF-8, not TOML) with one :class:`models.errors.ScenarioError`
line, puts the file's keys onto its base (:func:`on_base`), then validates it
(:func:`models.scenario.validation.validate`) into a
:class:`models.scenario.world.Scenario`.

One default scenario, with or without a file: a file changes the keys of the
embedded default scenario (``base = "default"``, the default), so a file with
three keys is the default scenario with those three keys changed; a file that
says ``base = "none"`` starts from an empty open-water world (no land, no
current, no obstacles: every key at its schema default).
"""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from models.errors import ScenarioError, shown
from models.scenario.validation import validate
from models.scenario.world import Scenario

__all__ = ["load_scenario", "default_scenario", "on_base", "DEFAULT_SCENARIO_NAME", "MAX_SCENARIO_BYTES"]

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
        return Scenario(_validated(_parse(text, str(p))), source=str(p), base_dir=p.resolve().parent)
    return Scenario(_validated(_parse(text, "<text>")), source="<text>")


def _validated(raw: dict) -> dict:
    """The file's tables on their base, validated."""
    merged = on_base(raw)
    return validate(merged, own=raw if merged is not raw else None)


def _default_tables() -> dict:
    """The embedded default scenario's tables, as parsed (not yet validated)."""
    text = resources.files("models").joinpath("data", DEFAULT_SCENARIO_NAME).read_text(encoding="utf-8")
    return _parse(text, "<default>")


def default_scenario() -> Scenario:
    """The embedded default: the paper's section 4.3 setting in Gulf St Vincent."""
    return Scenario(validate(_default_tables()), source="<default>")


#: a table whose key here differs from the base's is a different model: it replaces the base's table whole
_SELECTORS = {"current": "kind", "forecast": "kind", "coast": "source", "bathymetry": "source"}


def _network_source(table: dict) -> str:
    return "positions" if "positions" in table else "waypoints_file" if "waypoints_file" in table else "random"


def _replaces(name: str, base: dict, mine: dict) -> bool:
    """Whether the file's table ``mine`` replaces the base's table ``name`` whole
    (another model or source of waypoints) rather than changing its keys."""
    if name == "network":
        return _network_source(mine) != _network_source(base)
    key = _SELECTORS.get(name)
    return key is not None and key in mine and mine[key] != base.get(key)


def on_base(raw: dict) -> dict:
    """The file's tables ``raw`` put onto its base (``base``: "default", the
    embedded default scenario, unless it says "none"): each key the file gives
    replaces the base's; a table of another model (``[current]`` of another
    ``kind``, ``[coast]`` or ``[bathymetry]`` of another ``source``, a
    ``[network]`` from another source of waypoints) and the ``[[obstacles]]``
    list replace the base's whole. Anything but "default" is left to the
    validator (``base = "none"``, or a bad value it names)."""
    if raw.get("base", "default") != "default":
        return raw
    out = _default_tables()
    for name, mine in raw.items():
        base = out.get(name)
        if isinstance(mine, dict) and isinstance(base, dict) and not _replaces(name, base, mine):
            out[name] = {**base, **mine}
        else:
            out[name] = mine
    return out
