"""The result store: an append-only JSON-lines file, one row per finished run.

Rows are appended as runs finish (one ``write`` of a whole line, then
``fsync``), so an interrupted sweep (Ctrl-C, ``kill -9``, a power cut) loses
at most the line being written. Opening the store repairs it:

- a half-written last line (no trailing newline) is cut off;
- a line that is not valid JSON, or lacks the key fields, is dropped (the
  file is rewritten atomically without it; the old file is kept next to it
  as ``*.corrupt``);
- when a key occurs twice, the later row wins (the file is compacted).

Rows of earlier versions name their status as those versions did: they are
read with today's names (``exact`` is ``valid``, ``approximate``
``violating``; :data:`planners.problems.LEGACY_STATUS`).

A row with status ``error`` is not final: the next sweep runs its job again
and the new row supersedes it (an error is often circumstantial: a planner
not installed yet, a worker that died). Every other status is final.

The key of a row is ``(suite, case, planner, run, seed)``; ``planner`` is
:data:`REFERENCE` for a case's cached reference. One sweep at a time may
write a store: it is locked (``fcntl.flock``) while open.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from mission.io import (
    OutputError,
    atomic_write_bytes,
    atomic_write_text,
    check_output_file,
)
from planners.base import to_jsonable
from planners.problems import LEGACY_STATUS

__all__ = ["Store", "StoreLocked", "REFERENCE", "KEY_FIELDS", "STORE_FILES", "row_key", "repair", "is_final"]

#: a report folder's store and its lock file
STORE_FILES = ("store.jsonl", "store.jsonl.lock")

#: the planner field of a reference row
REFERENCE = "@reference"
KEY_FIELDS = ("suite", "case", "planner", "run", "seed")


class StoreLocked(RuntimeError):
    """Another process has the store open for writing."""


def row_key(row: dict) -> tuple:
    """The store key of a row (or of a job's description)."""
    return (str(row["suite"]), str(row["case"]), str(row["planner"]), int(row["run"]), int(row["seed"]))


def is_final(row: dict | None) -> bool:
    """Is a stored row final (not to be re-run)? Every status but ``error`` is."""
    return row is not None and row.get("status") != "error"


def _parse_lines(data: bytes):
    """(rows, bad_count, superseded_count) of the complete lines of ``data``;
    for a repeated key the later row wins (at the place of the first)."""
    by_key: dict[tuple, dict] = {}
    bad = dup = 0
    for raw in data.split(b"\n"):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw)
            key = row_key(row)
        except (ValueError, KeyError, TypeError):
            bad += 1
            continue
        if key in by_key:
            dup += 1
        if row.get("status") in LEGACY_STATUS:
            row["status"] = LEGACY_STATUS[row["status"]]
        by_key[key] = row
    return list(by_key.values()), bad, dup


def repair(path) -> dict:
    """Repair the store file in place; returns what was done
    (``{"truncated_bytes", "bad_lines", "duplicates"}``; duplicates are
    superseded rows, compacted away)."""
    path = Path(path)
    report = {"truncated_bytes": 0, "bad_lines": 0, "duplicates": 0}
    if not path.exists():
        return report
    data = path.read_bytes()
    cut = data.rfind(b"\n") + 1  # 0 when there is no complete line
    if cut < len(data):
        report["truncated_bytes"] = len(data) - cut
        with open(path, "r+b") as fh:
            fh.truncate(cut)
            fh.flush()
            os.fsync(fh.fileno())
        data = data[:cut]
    rows, bad, dup = _parse_lines(data)
    report["bad_lines"], report["duplicates"] = bad, dup
    if bad:  # keep the damaged file for inspection
        atomic_write_bytes(path.with_name(path.name + ".corrupt"), data)
    if bad or dup:
        atomic_write_text(path, "".join(_dump(r) for r in rows))
    return report


def _dump(row: dict) -> str:
    return json.dumps(to_jsonable(row), separators=(",", ":"), allow_nan=False) + "\n"


class Store:
    """An open, repaired, locked result store.

    ``rows`` holds one row per key, in file order; ``key in store`` is true
    when the key has a final row; ``append`` writes a row unless its key
    already has a final row (it returns whether it wrote).
    """

    def __init__(self, path, *, fsync: bool = True):
        self.path = Path(path)
        for p in (self.path, self._lock_path):  # regular files only (a folder, a FIFO: OutputError)
            check_output_file(p, "")
        self.fsync = fsync
        self._lock_fh = self._lock()
        try:
            self.repaired = repair(self.path)
            rows, _, _ = _parse_lines(self.path.read_bytes() if self.path.exists() else b"")
            self._by_key: dict[tuple, dict] = {row_key(r): r for r in rows}
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except BaseException:
            self._unlock()
            raise

    # ------------------------------------------------------------------ locking
    @property
    def _lock_path(self) -> Path:
        return self.path.with_name(self.path.name + ".lock")

    def _lock(self):
        import fcntl

        fh = open(self._lock_path, "a")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise StoreLocked(f"{self.path} is being written by another sweep (lock held)") from None
        return fh

    def _unlock(self):
        if self._lock_fh is not None:
            self._lock_fh.close()  # closing releases the flock
            self._lock_fh = None

    # ------------------------------------------------------------------ access
    @property
    def rows(self) -> list[dict]:
        return list(self._by_key.values())

    def __contains__(self, key) -> bool:
        return is_final(self._by_key.get(tuple(key)))

    def __len__(self) -> int:
        return len(self._by_key)

    def get(self, key) -> dict | None:
        return self._by_key.get(tuple(key))

    def append(self, row: dict) -> bool:
        """Append one row (atomically, as one line); False if its key has a final row."""
        key = row_key(row)
        if key in self:
            return False
        line = _dump(row).encode()
        try:
            n = os.write(self._fd, line)
            while n < len(line):  # a short write (rare): finish the line
                n += os.write(self._fd, line[n:])
            if self.fsync:
                os.fsync(self._fd)
        except OSError as exc:  # no space left...: the next open cuts the half-written line
            raise OutputError("", f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._by_key[key] = json.loads(line)
        return True

    def reload(self) -> list[dict]:
        """Re-read the rows from the file (the authority: an interrupt between
        a write and the in-memory update cannot make the two disagree)."""
        rows, _, _ = _parse_lines(self.path.read_bytes() if self.path.exists() else b"")
        self._by_key = {row_key(r): r for r in rows}
        return self.rows

    def close(self) -> None:
        if getattr(self, "_fd", None) is not None:
            os.close(self._fd)
            self._fd = None
        self._unlock()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
