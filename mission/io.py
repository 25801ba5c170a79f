"""Writing results safely: a temporary file in the same folder, then a rename.

A reader never sees a half-written file, and an interrupted write never
destroys the previous version. A temporary file carries the writing
process's id in its name (``.NAME.synchron-tmp-PID-XXXXXXXX.SUFFIX``); one
left behind by a process that was killed (SIGKILL, power loss) is removed by
the next write of the same file and by :func:`check_output_dir`, so a rerun
leaves no debris.

Only a regular file is ever replaced: a target that is a folder, a device
(``/dev/null``, ``/dev/full``), a FIFO or a socket is refused (a symbolic link
is followed: the file it points to is written, the link kept). Every failure
to write (no space left, a name too long, no permission, a read-only file
system) raises :class:`OutputError` naming the file (the command line's exit
2), and leaves the previous version and no temporary file behind.

:func:`check_output_dir` and :func:`check_output_file` check an output folder
and the files that will be written in it before any long work, with the same
rules, by writing (and removing) a temporary file of the same name pattern
where each file will go.
"""
from __future__ import annotations

import json
import os
import re
import stat
import tempfile
from pathlib import Path

from models.errors import InputError
from planners.problems import to_jsonable

__all__ = ["atomic_write_text", "atomic_write_json", "atomic_savefig", "atomic_write_with", "to_jsonable",
           "atomic_write_bytes", "check_output_dir", "check_output_file", "remove_stale_temporaries", "OutputError"]

_TMP_TAG = "synchron-tmp"
_TMP_RE = re.compile(r"^\.(?P<name>.+)\." + _TMP_TAG + r"-(?P<pid>\d+)-[A-Za-z0-9_]+(\.[A-Za-z0-9]+)?$")


class OutputError(InputError):
    """An output folder that cannot be used; ``option`` names where it came from (``--out``)."""

    def __init__(self, option: str, message: str):
        super().__init__(f"{option}: {message}" if option else message)
        self.option = option
        self.detail = message


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process, or cannot tell: leave its files alone
        return True
    return True


def remove_stale_temporaries(folder, name: str | None = None) -> list[Path]:
    """Remove the temporary files in ``folder`` (of the target ``name`` only,
    if given) left by processes that no longer run; returns what was removed."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        m = _TMP_RE.match(e.name)
        if not m or (name is not None and m.group("name") != name) or _alive(int(m.group("pid"))):
            continue
        try:
            os.unlink(e.path)
            removed.append(Path(e.path))
        except OSError:
            pass
    return removed


_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"))


def _not_regular(path: Path) -> str | None:
    """What ``path`` is when it exists as anything but a regular file (None:
    a regular file, or nothing there: a missing or unusable folder is for the
    write to report)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _target(path: Path) -> Path:
    """The file a write to ``path`` replaces: ``path``, or what its symbolic link points to."""
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def _refuse_special(shown: Path, path: Path, option: str = "") -> None:
    """OutputError when the file ``path`` (``shown`` in the message, a link to it) is not a regular file."""
    what = _not_regular(path)
    if what is not None:
        name = f"{shown} (a link to {path})" if path != shown else str(shown)
        raise OutputError(option, f"{name} is {what}; only a regular file is replaced")


def _atomic(path, suffix: str, write) -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``, give it
    normal permissions (mkstemp makes it 0600) and rename it over ``path``;
    on any failure the temporary file is removed and ``path`` is untouched.
    A target that is not a regular file, and every operating-system error of
    the write, raise :class:`OutputError` naming ``path``."""
    shown = Path(path)
    tmp = None
    try:
        path = _target(shown)
        _refuse_special(shown, path)
        problem = _folder_problem(path.parent)
        if problem:
            raise OutputError("", f"cannot write {shown}: {problem}")
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(path.parent, path.name)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{_TMP_TAG}-{os.getpid()}-", suffix=suffix, dir=path.parent)
        os.close(fd)
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        _refuse_special(shown, path)  # made meanwhile?
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OutputError("", f"cannot write {shown}: {_reason(exc)}") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return shown


def atomic_write_with(path, write, suffix: str = ".tmp") -> Path:
    """Call ``write(tmp_path)`` (a writer that wants a file name, e.g. a
    matplotlib animation writer) on a temporary file ending in ``suffix`` next
    to ``path``, then rename it over ``path``; nothing is left on failure."""
    return _atomic(path, suffix, write)


def atomic_write_text(path, text: str) -> Path:
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())

    return _atomic(path, ".tmp", write)


def atomic_write_bytes(path, data: bytes) -> Path:
    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    return _atomic(path, ".tmp", write)


def atomic_write_json(path, obj, indent: int = 2) -> Path:
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=indent) + "\n")


def atomic_savefig(fig, path, dpi: int = 120) -> Path:
    """Save a matplotlib figure as PNG through a temporary file."""
    return _atomic(path, ".png", lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png"))


def _folder_problem(p: Path) -> str | None:
    """Why the folder ``p`` cannot be made (it or an ancestor is a file), or None."""
    if p.exists() and not p.is_dir():
        return f"{p} exists and is not a folder"
    for parent in p.parents:
        if parent.exists():
            return None if parent.is_dir() else f"{p} lies below {parent}, which is a file"
    return None


def _make_folder(p: Path, option: str, what: str) -> None:
    """Create the folder ``p`` (and its parents) and write and remove a
    temporary file in it; OutputError naming ``option`` and ``what`` otherwise."""
    try:
        problem = _folder_problem(p)
        if problem is None:
            p.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=f".probe.{_TMP_TAG}-{os.getpid()}-", dir=p)
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        problem = _reason(exc)
    if problem is not None:
        raise OutputError(option, f"cannot write {what}: {problem}")


def _named(path, option: str, what: str) -> Path:
    """``path`` as a Path; OutputError naming ``option`` when it is empty."""
    text = "" if path is None else str(path)
    if not text.strip():
        raise OutputError(option, f"must name {what}, got an empty path")
    return Path(text)


def check_output_file(path, option: str = "--out") -> Path:
    """Make sure a file can be written at ``path`` before any long work: it
    must not exist as anything but a regular file we may write, its folder is
    created if needed, and a temporary file of the name the write will use is
    made and removed there (so that a name too long for it fails here).
    Raises :class:`OutputError` naming ``option`` and the file otherwise;
    returns ``path`` (a Path)."""
    p = _named(path, option, "a file")
    try:
        target = _target(p)
    except OSError as exc:
        raise OutputError(option, f"cannot write {p}: {_reason(exc)}") from None
    _refuse_special(p, target, option)
    _make_folder(target.parent, option, str(p))
    try:
        if target.exists() and not os.access(target, os.W_OK):
            raise OutputError(option, f"{p} is read-only")
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.{_TMP_TAG}-{os.getpid()}-", suffix=".tmp",
                                     dir=target.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(option, f"cannot write {p}: {_reason(exc)}") from None
    return p


def check_output_dir(path, option: str = "--out", files=()) -> Path:
    """Make sure the folder ``path`` can take output files, before any long
    work: it is created (with its parents) if needed and a probe file is
    written and removed in it; stale temporary files of killed runs are
    removed; each of ``files`` (names in the folder) is checked by
    :func:`check_output_file`. Raises :class:`OutputError` naming ``option``
    when the path is empty, is (or lies below) a file, or cannot be created
    or written, or when one of ``files`` cannot be written."""
    p = _named(path, option, "a folder")
    try:
        problem = _folder_problem(p)
    except OSError as exc:
        problem = f"cannot create the folder {p}: {_reason(exc)}"
    if problem:
        raise OutputError(option, problem)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(option, f"cannot create the folder {p}: {_reason(exc)}") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=f".probe.{_TMP_TAG}-{os.getpid()}-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(option, f"cannot write into the folder {p}: {_reason(exc)}") from None
    remove_stale_temporaries(p)
    for name in files:
        check_output_file(p / name, option)
    return p
