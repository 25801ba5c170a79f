"""Where the MOOS-IvP binaries are, building them once with the shared script when needed.

The binaries (MOOSDB, pAntler, pLogger, uPokeDB, uTimerScript, pHelmIvP,
uSimMarineV22, pMarinePIDV22, pNodeReporter) come, in this order of
preference, from

1. ``$SYNCHRON_MOOS_BIN`` (a folder holding them), or
2. the shared build script ``tools/build-moos-ivp.sh`` of the folder beside
   the repository (``../shared/tools/`` seen from the repository root, or
   ``$SYNCHRON_MOOS_BUILD`` naming the script), which builds them headless from
   the vendored source once per machine (cached by the source's hash under
   ``~/.cache/synchron-moos-ivp``) and prints their folder, or
3. the ``PATH`` (a MOOS-IvP installation).

:func:`find_binaries` raises :class:`MoosUnavailable` with the reason when
none of these works; :func:`missing_tools` names what a build would need.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

__all__ = ["APPS", "MoosUnavailable", "find_binaries", "build_script", "script_cache", "missing_tools"]

#: the applications a flight needs
APPS = ("MOOSDB", "pAntler", "pLogger", "uPokeDB", "uTimerScript", "pHelmIvP", "uSimMarineV22",
        "pMarinePIDV22", "pNodeReporter")

_REPO = Path(__file__).resolve().parents[2]


class MoosUnavailable(RuntimeError):
    """The MOOS-IvP binaries cannot be found or built (the message says why)."""


def _complete(folder) -> bool:
    return folder is not None and all(os.access(Path(folder) / a, os.X_OK) for a in APPS)


def build_script() -> Path | None:
    """The shared build script: ``$SYNCHRON_MOOS_BUILD`` or
    ``../shared/tools/build-moos-ivp.sh`` beside the repository (None when
    neither exists)."""
    env = os.environ.get("SYNCHRON_MOOS_BUILD")
    for p in ([Path(env)] if env else []) + [_REPO.parent / "shared" / "tools" / "build-moos-ivp.sh"]:
        if p.is_file():
            return p
    return None


def script_cache(script: Path) -> Path | None:
    """Where the build script keeps the binaries it built (without running
    it): ``${SYNCHRON_MOOS_CACHE:-~/.cache/synchron-moos-ivp}/<the first 12
    hex digits of the vendored tarball's sha256>/moos-ivp/bin``, as the script
    computes it; None without the tarball (``../vendor/moos-ivp-src.tar.xz``
    beside the script)."""
    tarball = script.resolve().parent.parent / "vendor" / "moos-ivp-src.tar.xz"
    if not tarball.is_file():
        return None
    key = hashlib.sha256(tarball.read_bytes()).hexdigest()[:12]
    cache = Path(os.environ.get("SYNCHRON_MOOS_CACHE") or Path.home() / ".cache" / "synchron-moos-ivp")
    return cache / key / "moos-ivp" / "bin"


def missing_tools() -> list[str]:
    """The build tools (cmake, g++, make) that are not on the PATH."""
    return [t for t in ("cmake", "g++", "make") if shutil.which(t) is None]


def find_binaries(*, build: bool = True, timeout_s: float = 3600.0) -> Path:
    """The folder holding every application of :data:`APPS` (see the module
    docstring; the script's cache is looked in first, :func:`script_cache`).
    ``build``: run the shared build script when the binaries are not there yet
    (minutes, once per machine). Raises :class:`MoosUnavailable`."""
    env = os.environ.get("SYNCHRON_MOOS_BIN")
    if env:
        if _complete(env):
            return Path(env)
        raise MoosUnavailable(f"SYNCHRON_MOOS_BIN={env} does not hold all of {', '.join(APPS)}")
    script = build_script()
    if script is not None:
        cached = script_cache(script)
        if _complete(cached):
            return cached
        if not build:
            raise MoosUnavailable(f"the MOOS-IvP binaries are not built yet: run {script}")
        return _run_build(script, timeout_s)
    on_path = shutil.which("pHelmIvP")
    if on_path and _complete(Path(on_path).parent):
        return Path(on_path).parent
    raise MoosUnavailable("no MOOS-IvP binaries: set SYNCHRON_MOOS_BIN, or put the shared build script at "
                          f"{_REPO.parent / 'shared' / 'tools' / 'build-moos-ivp.sh'}, or install MOOS-IvP on the PATH")


def _run_build(script: Path, timeout_s: float) -> Path:
    """Run the build script (instant when its cache is complete) and return the folder it prints."""
    try:
        done = subprocess.run(["bash", str(script)], capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise MoosUnavailable(f"{script} did not finish within {timeout_s:.0f} s") from None
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        tail = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise MoosUnavailable(f"{script} failed (exit {done.returncode}): {tail}")
    folder = Path(lines[-1])
    if not _complete(folder):
        raise MoosUnavailable(f"{script} printed {folder}, which does not hold all of {', '.join(APPS)}")
    return folder
