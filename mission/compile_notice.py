"""The first run's notice: numba compiles synchron's kernels once (about a
minute), then later runs load them from its on-disk cache.

Two ways to say so, each at most once per process and only when numba
really compiles:

- :func:`announce_if_cold` looks, before the work starts, whether numba's
  cache holds the kernels every path evaluation or route search compiles
  (:data:`ENTRY_KERNELS`, reading the cache's index files: no compilation,
  a few milliseconds once numba is imported) and prints the notice when one
  is missing;
- :func:`watch` listens for numba's own ``numba:compile`` event (fired for
  a real compilation, never for a load from the cache) and prints the notice
  at the first one, should a kernel compile that the look-up did not expect.

The notice goes to standard error (``--json`` output stays clean) when that
is a terminal, like a progress display; ``SYNCHRON_COMPILE_NOTICE=1`` prints
it anyway (a log), ``=0`` never.
"""
from __future__ import annotations

import importlib
import os
import sys

__all__ = ["NOTICE", "ENTRY_KERNELS", "uncached_kernels", "announce_if_cold", "watch", "wanted",
           "notice_setting_from_env", "start_watching", "first_run_notice"]

NOTICE = "synchron: compiling the evaluation kernels, once, about a minute (numba keeps them for later runs)"

#: The kernels every path evaluation (any world: the warm-ups are lazy, :mod:`planners.path._compiled_evaluation`)
#: or every route search (:func:`planners.route.moves.local_search`) compiles, by module. A cache without
#: them is a first run; the kernels of a world's other features or of one planner (firefly's, the ants')
#: are announced by :func:`watch` should they compile.
ENTRY_KERNELS = {
    "path": {"models._compiled_physics": ("path_terms", "piece_sums", "_field_eval", "_arrivals", "_refine_fill")},
    "route": {"planners.route.moves": ("_two_opt", "_insert_nodes", "_replace_nodes"),
              "planners.route.data": ("route_score",)},
}

_SAID: list[bool] = []


def uncached_kernels(kinds=("path", "route")) -> list[str]:
    """The :data:`ENTRY_KERNELS` (``module.name``) of ``kinds`` that numba's
    cache (as ``NUMBA_CACHE_DIR`` or the source tree's ``__pycache__`` places
    it) holds no compiled version of for this source: a first call compiles them."""
    missing = []
    for kind in kinds:
        for name, kernels in ENTRY_KERNELS[kind].items():
            module = importlib.import_module(name)
            missing += [f"{name}.{k}" for k in kernels if not _cached_index(getattr(module, k))]
    return missing


def _cached_index(dispatcher) -> bool:
    """Whether numba's cache index for ``dispatcher`` holds a version compiled from the current source."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except (AttributeError, OSError):  # numba's internals moved, or an unreadable cache: assume it compiles
        return False


def wanted() -> bool:
    """Whether the notice is printed: ``SYNCHRON_COMPILE_NOTICE`` (1 / 0), else when standard error is a terminal."""
    setting = notice_setting_from_env(os.environ.get("SYNCHRON_COMPILE_NOTICE"))
    return sys.stderr.isatty() if setting is None else setting


def notice_setting_from_env(value: str | None) -> bool | None:
    """``SYNCHRON_COMPILE_NOTICE`` read: True (1), False (0) or None (unset); ValueError naming it otherwise."""
    if value is None or not value.strip():
        return None
    if value.strip() not in ("0", "1"):
        raise ValueError(f"SYNCHRON_COMPILE_NOTICE: expected 0 or 1, got {value!r}")
    return value.strip() == "1"


def _say() -> None:
    if not _SAID:
        _SAID.append(True)
        print(NOTICE, file=sys.stderr, flush=True)


def announce_if_cold(kinds=("path", "route")) -> bool:
    """Print :data:`NOTICE` (once) when a kernel of ``kinds`` is not in numba's cache; True when it printed now."""
    if _SAID or not uncached_kernels(kinds):
        return False
    _say()
    return True


def _on_compile(action) -> None:
    """Call ``action()`` at the start of each of numba's real compilations in this process."""
    from numba.core import event

    class _Compile(event.Listener):
        def on_start(self, ev) -> None:
            action()

        def on_end(self, ev) -> None:
            pass

    event.register("numba:compile", _Compile())


def watch() -> None:
    """Print :data:`NOTICE` (once) at numba's first real compilation in this process."""
    if not getattr(watch, "_installed", False):
        _on_compile(_say)
        watch._installed = True


def _resume_collection_at_first_compile() -> None:
    """A real compilation allocates much short-lived garbage: the collector the command line paused for the
    start-up (:mod:`models._startup`) resumes at numba's first compilation of the process, if not before."""
    from models._startup import collection_paused, resume_collection

    if collection_paused() and not getattr(_resume_collection_at_first_compile, "_installed", False):
        _on_compile(resume_collection)
        _resume_collection_at_first_compile._installed = True


def start_watching() -> None:
    """What a command calls first: :func:`watch` when the notice is :func:`wanted`, so that a compilation
    while the input is read and the world built (the coast's kernels) is announced; and the collector's
    resumption at a first compilation."""
    _resume_collection_at_first_compile()
    if wanted():
        watch()


def first_run_notice(kinds=("path", "route")) -> None:
    """What a command calls once its input is checked, before its work: :func:`announce_if_cold`
    for the kernels of ``kinds`` (``"path"``, ``"route"``), when the notice is :func:`wanted`."""
    if wanted():
        announce_if_cold(kinds)
