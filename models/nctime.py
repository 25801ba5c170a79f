"""Time axes of gridded ocean files, and the mission's time 0 in them (for :mod:`models.netcdf`).

- A time axis (:func:`time_axis`) is **dated** when its units say
  ``UNIT since DATE`` (any CF calendar: NOLEAP, 360_day...) or a
  ``time_origin``-like attribute gives the date of its 0; it is **relative**
  when its units are a plain length of time (``"second"``, ``"hours"``,
  CROCO's "seconds since initialization") with no date anywhere.
- The scenario's ``start_time`` (:func:`parse_start_time`) is an ISO 8601
  date (the instant that is mission time 0; for a relative axis: the date of
  its time 0, which puts it on the calendar) or an **offset** from the
  series' first time such as ``"6 h"``, ``"-30 min"``, ``"1.5 days"``. Empty:
  mission time 0 is the first time.
- Several files of one variable (:func:`join`) are ordered by their times;
  a time that two files hold is kept once (the first file's, in the order
  given), a gap of more than 1.5 time steps (the median step) is named in a
  warning. Dated and relative files cannot be joined without a date.

Times inside are float seconds. Bad input raises
:class:`models.errors.ScenarioError` naming the scenario key.
"""
from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone

import numpy as np

from models.errors import ScenarioError, shown
from models.ncfiles import attr, convert_factor, one_line
from models.ncgrid import candidates

__all__ = ["Axis", "StartTime", "Series", "time_axis", "parse_start_time", "join", "mission_seconds", "warn_gaps",
           "describe", "duration_text", "GAP_STEPS"]

TIME_NAMES = ("time", "t", "ocean_time", "mt", "time_counter", "valid_time", "scrum_time")
_ORIGIN_ATTRS = ("time_origin", "origin", "reference_date", "base_date", "ref_date")
_MONTHS = {m: i + 1 for i, m in enumerate(("jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct",
                                           "nov", "dec"))}
_NOT_FIXED = ("month", "months", "year", "years", "yr", "common_year", "a")
_UNIT_ALIASES = {"sec": "s", "secs": "s", "mins": "min", "hrs": "h", "hr": "h", "days": "d"}
_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
_OFFSET = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z_]+)\s*$")

#: a gap between two times longer than this many (median) time steps is warned about
GAP_STEPS = 1.5


@dataclass(frozen=True)
class Axis:
    """One file's time axis: ``dim``; ``values`` (s, file order) since ``ref``
    (a date cftime reads), or model seconds when ``ref`` is None (relative);
    ``calendar``; ``units`` as the file writes them."""

    dim: str
    values: np.ndarray
    ref: str | None
    calendar: str
    units: str


@dataclass(frozen=True)
class StartTime:
    """The scenario's ``start_time``: a ``date`` (naive UTC) or an
    ``offset_s`` (s) from the series' first time; ``text`` as given."""

    text: str
    date: datetime | None = None
    offset_s: float | None = None


@dataclass
class Series:
    """A variable's times over its files: ``t`` (sorted s since ``ref``, or
    model seconds when ``ref`` is None), ``pick`` (indices into the files'
    concatenated times, in sorted order), ``files`` (the file name of each
    kept time), ``dropped`` (times two files held), ``gaps`` (indices i with
    a gap between t[i] and t[i + 1])."""

    t: np.ndarray
    pick: np.ndarray
    ref: str | None
    calendar: str
    units: str
    files: list = field(default_factory=list)
    dropped: int = 0
    gaps: list = field(default_factory=list)

    @property
    def relative(self) -> bool:
        return self.ref is None

    def when(self, seconds: float) -> str:
        """A time of the series as text (a date, or a model time)."""
        if self.ref is None:
            return duration_text(seconds)
        import cftime

        d = cftime.num2date(float(seconds), f"seconds since {self.ref}", calendar=self.calendar)
        return d.strftime("%Y-%m-%dT%H:%M:%S" if d.second else "%Y-%m-%dT%H:%M")


# --------------------------------------------------------------------------- one file's axis


def time_axis(ds, da, key) -> Axis | None:
    """The time axis of ``da`` in ``ds`` (a 1-D coordinate along one of its
    dims that is a time by name, axis, standard name or ``since`` units), or
    None without one."""
    for c in candidates(ds, da):
        if c.ndim != 1 or c.dims[0] not in da.dims:
            continue
        units = str(c.attrs.get("units", "")).strip()
        is_time = (attr(c, "standard_name") == "time" or attr(c, "axis") == "t"
                   or attr(c, "cartesian_axis") == "t" or str(c.name).lower() in TIME_NAMES
                   or " since " in units.lower())
        if not is_time:
            continue
        m = re.match(r"\s*(\w+)\s+since\s+(.+)$", units, re.IGNORECASE)
        word, ref = (m.group(1), m.group(2).strip()) if m else (units, None)
        if not word:
            raise ScenarioError(key, f"time axis '{c.name}' has no units; expected e.g. 'hours since 2024-01-01'")
        factor = _time_factor(word, c.name, key)
        if c.size == 0:
            raise ScenarioError(key, f"time axis '{c.name}' is empty (no times)")
        vals = np.asarray(c.values, float) * factor
        if not np.all(np.isfinite(vals)):
            raise ScenarioError(key, f"time axis '{c.name}' has missing values")
        calendar = str(c.attrs.get("calendar", "standard")).strip().lower() or "standard"
        if ref is None:
            ref = _origin_attribute(ds, c, key)
        _check_calendar(ref, calendar, c.name, key)
        return Axis(c.dims[0], vals, ref, calendar, units)
    return None


def _time_factor(word, name, key) -> float:
    if word.lower() in _NOT_FIXED:
        raise ScenarioError(key, f"time axis '{name}': '{word}' is not a fixed length of time; "
                                 "use seconds, minutes, hours or days")
    f = convert_factor(word, "s")
    if f is None or not f > 0:
        raise ScenarioError(key, f"time axis '{name}' has units '{word}'; expected a time such as 'seconds' or "
                                 "'days since 2024-01-01'")
    return f


def _origin_attribute(ds, c, key):
    for attrs in (c.attrs, ds.attrs):
        for a in _ORIGIN_ATTRS:
            if a in attrs and str(attrs[a]).strip():
                return _normalise_date(str(attrs[a]).strip())
    return None


def _normalise_date(text) -> str:
    """A reference date as cftime reads it (NEMO writes '1950-JAN-01 00:00:00')."""
    def month(m):
        return f"{_MONTHS[m.group(0).lower()]:02d}"
    return re.sub(r"(?i)\b(jan|feb|mar|apr|may|jun|jul|aug|sep|oct|nov|dec)\b", month, text)


def _check_calendar(ref, calendar, name, key):
    if ref is None:
        return
    import cftime

    try:
        cftime.num2date(0.0, f"seconds since {ref}", calendar=calendar)
    except Exception as exc:  # noqa: BLE001
        raise ScenarioError(key, f"time axis '{name}': cannot read the reference date '{ref}' "
                                 f"(calendar {calendar}): {one_line(exc, 80)}") from None


# --------------------------------------------------------------------------- start_time


def parse_start_time(value, key) -> StartTime | None:
    """``start_time`` as a :class:`StartTime`: None or '' (None), an ISO 8601
    date and time (a string, ``datetime`` or ``numpy.datetime64``; UTC), or an
    offset from the first time (a string such as "6 h", "-30 min", "90 s",
    "1.5 days", or a ``timedelta``)."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    if isinstance(value, timedelta):
        return StartTime(str(value), offset_s=value.total_seconds())
    if isinstance(value, (datetime, np.datetime64)):
        return StartTime(str(value), date=_as_datetime(value, key))
    text = str(value).strip()
    if _NUMBER.match(text):
        raise ScenarioError(key, f"'{shown(text)}' needs a unit for an offset (e.g. \"{text} s\") or must be an ISO "
                                 "8601 date and time such as 2026-03-01T00:00")
    m = _OFFSET.match(text)
    if m:
        unit = _UNIT_ALIASES.get(m.group(2).lower(), m.group(2))
        f = None if unit.lower() in _NOT_FIXED else convert_factor(unit, "s")
        if f is None or not f > 0:
            raise ScenarioError(key, f"'{shown(text)}': '{m.group(2)}' is not a unit of time (use s, min, h or days)")
        offset = float(m.group(1)) * f
        if not math.isfinite(offset) or abs(offset) > 1e12:
            raise ScenarioError(key, f"'{shown(text)}' is not a usable offset")
        return StartTime(text, offset_s=offset)
    return StartTime(text, date=_as_datetime(text, key))


def _as_datetime(t0, key) -> datetime:
    if isinstance(t0, datetime):
        dt = t0
    else:
        try:
            text = str(t0).strip()
            if text.endswith("Z"):
                text = text[:-1]
            dt = np.datetime64(text, "us").astype(datetime)
        except Exception:  # noqa: BLE001
            raise ScenarioError(key, f"must be an ISO 8601 time such as 2026-03-01T00:00 or an offset from the "
                                     f"file's first time such as \"6 h\", got {shown(repr(t0))}") from None
        if not isinstance(dt, datetime):
            raise ScenarioError(key, f"{shown(repr(t0))} is outside the dates this reader handles")
    if dt.tzinfo is not None:
        dt = dt.astimezone(timezone.utc).replace(tzinfo=None)
    return dt


# --------------------------------------------------------------------------- several files


def join(pieces, start: StartTime | None, name: str, key) -> Series:
    """The times of variable ``name`` over its files: ``pieces`` is a list of
    ``(path, Axis)``, one per file. A relative axis takes ``start``'s date as
    its reference date when ``start`` has one."""
    date = None if start is None or start.date is None else start.date.strftime("%Y-%m-%d %H:%M:%S.%f")
    refs = [a.ref or date for _, a in pieces]
    dated = [r is not None for r in refs]
    if any(dated) and not all(dated):
        rel = pieces[dated.index(False)][0]
        dat = pieces[dated.index(True)][0]
        raise ScenarioError(key, f"{rel.name}: the time axis of '{name}' has no reference date while "
                                 f"{dat.name}'s is dated; give start_time as the date of the relative file's time 0")
    first = pieces[0][1]
    ref, calendar = refs[0], first.calendar
    t_all = np.concatenate([a.values + (0.0 if ref is None else _ref_offset(r, ref, calendar))
                            for (_, a), r in zip(pieces, refs)])
    names = np.concatenate([[p.name] * a.values.size for p, a in pieces])
    pick = np.argsort(t_all, kind="stable")
    ts = t_all[pick]
    dropped = 0
    if len(pieces) > 1:
        keep = np.concatenate([[True], np.diff(ts) > 0])
        dropped = int((~keep).sum())
        pick, ts = pick[keep], ts[keep]
    elif ts.size > 1 and np.any(np.diff(ts) <= 0):
        raise ScenarioError(key, f"variable '{name}': the time axis has repeated times")
    return Series(ts, pick, ref, calendar, first.units, list(names[pick]), dropped, _gaps(ts))


def _ref_offset(ref, base, calendar) -> float:
    """Seconds from the reference date ``base`` to ``ref``."""
    if ref == base:
        return 0.0
    import cftime

    when = cftime.num2date(0.0, f"seconds since {ref}", calendar=calendar)
    return float(cftime.date2num(when, f"seconds since {base}", calendar=calendar))


def _gaps(ts) -> list:
    if ts.size < 3:
        return []
    d = np.diff(ts)
    step = float(np.median(d))
    return [int(i) for i in np.flatnonzero(d > GAP_STEPS * step)]


def warn_gaps(series: Series | None, key) -> None:
    """Warn about the series' gaps longer than :data:`GAP_STEPS` time steps, naming the files each side."""
    if series is None or not series.gaps:
        return
    ts = series.t
    step = float(np.median(np.diff(ts)))
    prefix = "model time " if series.relative else ""
    shown_gaps = [f"{duration_text(ts[i + 1] - ts[i])} between {prefix}{series.when(ts[i])} ({series.files[i]}) and "
                  f"{prefix}{series.when(ts[i + 1])} ({series.files[i + 1]})" for i in series.gaps[:3]]
    more = f" and {len(series.gaps) - 3} more" if len(series.gaps) > 3 else ""
    warnings.warn(f"{key}: the times have {'a gap' if len(series.gaps) == 1 else f'{len(series.gaps)} gaps'} "
                  f"longer than their step of {duration_text(step)}: {'; '.join(shown_gaps)}{more}; the current is "
                  "interpolated linearly across", stacklevel=4)


# --------------------------------------------------------------------------- mission time


def mission_seconds(series: Series | None, start: StartTime | None, key) -> np.ndarray:
    """The series' times as seconds since the mission start; ``[0]`` without
    a time axis (a steady field). Warns when the start lies outside them."""
    if series is None:
        return np.array([0.0])
    if start is None or start.date is None:
        offset = 0.0 if start is None else float(start.offset_s)
        t = series.t - series.t[0] - offset
    else:
        import cftime

        try:
            t0 = float(cftime.date2num(start.date, f"seconds since {series.ref}", calendar=series.calendar))
        except Exception as exc:  # noqa: BLE001
            raise ScenarioError(key, f"cannot place the start time {start.text!r} on the file's time axis: "
                                     f"{one_line(exc, 80)}") from None
        t = series.t - t0
    label = "the start time" if start is None else f"the start time {start.text!r}"
    if t[-1] < 0:
        warnings.warn(f"{key}: {label} is {duration_text(-t[-1])} after the file's last time; the last snapshot "
                      "holds", stacklevel=4)
    elif t[0] > 0:
        warnings.warn(f"{key}: {label} is {duration_text(t[0])} before the file's first time; the first snapshot "
                      "holds until then", stacklevel=4)
    return t


def describe(series: Series | None, start: StartTime | None, files: int) -> list[str]:
    """What the reading did with the times: one or two lines for ``synchron field``."""
    if series is None:
        return ["time: no time axis: a steady field"]
    ts = series.t
    span = f"{ts.size} time{'s' if ts.size != 1 else ''}{', model time' if series.relative else ''} " \
        f"{series.when(ts[0])}" + (f"..{series.when(ts[-1])}" if ts.size > 1 else "")
    if start is None:
        zero = "its first time"
    elif start.date is None:
        zero = f"its first time {'+' if start.offset_s >= 0 else '-'} {duration_text(abs(start.offset_s))}"
    else:
        zero = f"{start.text} (start_time)"
    kind = (f"relative (units '{series.units}', no reference date)" if series.relative
            else f"'{series.units}', {series.calendar} calendar")
    lines = [f"time: {kind}, {span}; mission time 0 = {zero}"]
    if files > 1 or series.dropped or series.gaps:
        extra = [f"{series.dropped} time{'s' if series.dropped != 1 else ''} two files held dropped"] \
            if series.dropped else []
        extra += [f"{len(series.gaps)} gap{'s' if len(series.gaps) != 1 else ''} longer than "
                  f"{GAP_STEPS:g} steps"] if series.gaps else []
        lines.append(f"series: {files} file{'s' if files != 1 else ''} ordered by their times"
                     + (f" ({', '.join(extra)})" if extra else ""))
    return lines


def duration_text(seconds: float) -> str:
    """A length of time as text (s, h, days or years)."""
    seconds = float(seconds)
    if abs(seconds) >= 2 * 86400 * 365:
        return f"{seconds / (86400 * 365.25):.1f} years"
    if abs(seconds) >= 2 * 86400:
        return f"{seconds / 86400:.1f} days"
    if abs(seconds) >= 3600 or seconds == 0:
        return f"{seconds / 3600:.2f} h"
    return f"{seconds:g} s"
