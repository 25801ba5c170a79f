"""Readers for the orienteering benchmark instances in ``data/orienteering/``.

Two formats, both returned as a :class:`~planners.base.RouteProblem` whose
``travel_time`` is the instance's distance (the unit of its budget), whose
``node_prize`` holds the node scores and whose ``edge_weight`` is zero:

- classic Tsiligirides / Chao text files: line 1 ``Tmax P``, then one node per
  line ``x y score``; node 1 is the start, node 2 the end; real-valued
  Euclidean distances without rounding (the only rule that reproduces the
  known optima).
- OPLib ``.oplib`` files (Kobeaga, Merino & Lozano): a TSPLIB header
  (``KEY : value`` or ``KEY: value``), ``NODE_COORD_SECTION`` or
  ``EDGE_WEIGHT_SECTION`` (+ optional ``DISPLAY_DATA_SECTION``),
  ``NODE_SCORE_SECTION``, ``DEPOT_SECTION``; a closed tour from and back to
  the depot within ``COST_LIMIT``. Distances follow the TSPLIB 95 rules
  (:func:`tsplib_distances`).

:func:`known_value` looks an instance up in the CSV files shipped next to the
instances (``classic_known_values.csv``, ``oplib_known_values.csv`` and, for
the graphs of 417-724 nodes, ``oplib_large_known_values.csv``).
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models.errors import InputError
from planners.base import RouteProblem

__all__ = ["load_instance", "load_classic", "load_oplib", "InstanceError", "tsplib_distances", "known_value", "KnownValue",
           "DATA_ROOT", "data_roots", "classic_instances", "oplib_instances"]

_REPO = Path(__file__).resolve().parents[2]


def data_roots() -> list[Path]:
    """Where the orienteering benchmark data may be, in order of preference:
    ``$SYNCHRON_DATA``, ``../shared/data/orienteering`` next to the
    repository, and the subset shipped with the tests (``tests/data/orienteering``)."""
    roots = []
    env = os.environ.get("SYNCHRON_DATA")
    if env:
        roots.append(Path(env).expanduser())
    roots.append(_REPO.parent / "shared" / "data" / "orienteering")
    roots.append(_REPO / "tests" / "data" / "orienteering")
    return roots


def _first_root() -> Path:
    for r in data_roots():
        for d in (r, r / "orienteering"):
            if (d / "classic").is_dir() or (d / "oplib").is_dir():
                return d
    return data_roots()[0]


#: the benchmark data folder used by default (see :func:`data_roots`)
DATA_ROOT = _first_root()


# =========================================================================== distances (TSPLIB 95)


def _nint(x):
    return np.floor(np.asarray(x, float) + 0.5)


def _geo_radians(v):
    """TSPLIB GEO: DDD.MM (degrees.minutes) -> radians, with PI = 3.141592 and
    the degrees truncated (as in concorde / LKH)."""
    deg = np.trunc(v)
    minutes = v - deg
    return 3.141592 * (deg + 5.0 * minutes / 3.0) / 180.0


def tsplib_distances(coords: np.ndarray, kind: str) -> np.ndarray:
    """(n, n) integer-valued distances of the TSPLIB ``EDGE_WEIGHT_TYPE`` ``kind``.

    EUC_2D / EUC_3D: nint(Euclidean); CEIL_2D: ceil(Euclidean); MAN_2D / MAX_2D:
    nint(Manhattan / max norm); ATT: the pseudo-Euclidean rule
    (r = sqrt((dx^2 + dy^2) / 10), t = nint(r), d = t + 1 if t < r else t);
    GEO: great circle on the TSPLIB sphere (RRR = 6378.388 km),
    d = (int)(RRR * acos(0.5 ((1 + q1) q2 - (1 - q1) q3)) + 1). The diagonal is 0.
    """
    c = np.asarray(coords, float)
    kind = kind.upper()
    if kind in ("EUC_2D", "EUC_3D", "CEIL_2D", "ATT", "MAN_2D", "MAN_3D", "MAX_2D", "MAX_3D"):
        dim = 3 if kind.endswith("3D") else 2
        diff = c[:, None, :dim] - c[None, :, :dim]
        if kind.startswith("MAN"):
            d = _nint(np.abs(diff).sum(-1))
        elif kind.startswith("MAX"):
            d = _nint(np.abs(diff).max(-1))
        elif kind == "ATT":
            r = np.sqrt((diff ** 2).sum(-1) / 10.0)
            t = _nint(r)
            d = np.where(t < r, t + 1.0, t)
        else:
            e = np.sqrt((diff ** 2).sum(-1))
            d = np.ceil(e) if kind == "CEIL_2D" else _nint(e)
    elif kind == "GEO":
        lat = _geo_radians(c[:, 0])
        lon = _geo_radians(c[:, 1])
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        d = np.trunc(6378.388 * np.arccos(arg) + 1.0)
    else:
        raise ValueError(f"EDGE_WEIGHT_TYPE {kind} is not supported")
    np.fill_diagonal(d, 0.0)
    return d


def _explicit_matrix(values: list[float], n: int, fmt: str) -> np.ndarray:
    """Fill an (n, n) symmetric matrix from a TSPLIB ``EDGE_WEIGHT_FORMAT``."""
    fmt = fmt.upper()
    v = np.asarray(values, float)
    M = np.zeros((n, n))
    if fmt == "FULL_MATRIX":
        if v.size != n * n:
            raise ValueError(f"FULL_MATRIX needs {n * n} values, got {v.size}")
        return v.reshape(n, n)
    # row-wise triangles; the *_COL formats are the transposed triangles of the other side
    transposed = {"UPPER_COL": "LOWER_ROW", "LOWER_COL": "UPPER_ROW",
                  "UPPER_DIAG_COL": "LOWER_DIAG_ROW", "LOWER_DIAG_COL": "UPPER_DIAG_ROW"}
    row_fmt = transposed.get(fmt, fmt)
    if row_fmt == "UPPER_ROW":
        idx = [(i, j) for i in range(n) for j in range(i + 1, n)]
    elif row_fmt == "LOWER_ROW":
        idx = [(i, j) for i in range(n) for j in range(i)]
    elif row_fmt == "UPPER_DIAG_ROW":
        idx = [(i, j) for i in range(n) for j in range(i, n)]
    elif row_fmt == "LOWER_DIAG_ROW":
        idx = [(i, j) for i in range(n) for j in range(i + 1)]
    else:
        raise ValueError(f"EDGE_WEIGHT_FORMAT {fmt} is not supported")
    if v.size != len(idx):
        raise ValueError(f"{fmt} needs {len(idx)} values for {n} nodes, got {v.size}")
    ii, jj = np.array(idx).T
    if row_fmt != fmt:  # a *_COL format: the same numbers fill the transposed triangle
        ii, jj = jj, ii
    M[ii, jj] = v
    M[jj, ii] = v
    return M


# =========================================================================== readers

#: peak memory per entry of the (n, n) distance matrix while an instance is
#: read and its RouteProblem built (coordinate differences, distances, copies), bytes
_BYTES_PER_MATRIX_ENTRY = 64
#: reading a file of S bytes takes about this many times S (lines, tokens)
_BYTES_PER_FILE_BYTE = 12


class InstanceError(InputError):
    """A malformed instance file; ``key`` names the header key or section at
    fault (``COST_LIMIT``, ``NODE_SCORE_SECTION``, ``line 3``)."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.detail = message


def _shown(text: str, n: int = 60) -> str:
    text = str(text)
    return repr(text if len(text) <= n else text[:n - 3] + "...")


def _read_text(path: Path) -> str:
    from models.limits import MemoryLimitError, check_memory

    if not path.is_file():
        raise InstanceError("", f"not a file: {path}")
    try:
        check_memory("", "reading the instance file", path.stat().st_size * _BYTES_PER_FILE_BYTE)
    except MemoryLimitError as exc:
        raise InstanceError("", exc.detail) from None
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise InstanceError("", "not a text file (it is not UTF-8)") from None


def _check_matrix_memory(n: int, key: str) -> None:
    from models.limits import MemoryLimitError, check_memory

    try:
        check_memory(key, f"the {n} x {n} distance matrix", float(n) * n * _BYTES_PER_MATRIX_ENTRY)
    except MemoryLimitError as exc:
        raise InstanceError(key, exc.detail) from None


def _number(token: str, where: str, what: str = "value") -> float:
    try:
        v = float(token)
    except ValueError:
        raise InstanceError(where, f"{what} {_shown(token)} is not a number") from None
    if not math.isfinite(v):
        raise InstanceError(where, f"{what} {_shown(token)} is not finite")
    return v


def _node_id(token: str, where: str) -> int:
    try:
        return int(token)
    except ValueError:
        raise InstanceError(where, f"node id {_shown(token)} is not an integer") from None


def load_classic(path) -> RouteProblem:
    """A Tsiligirides / Chao text file: ``Tmax P`` then ``x y score`` per node.

    Node 1 is the start, node 2 the end; distances are real Euclidean.
    Malformed files raise :class:`InstanceError` naming the line."""
    path = Path(path)
    lines = [(k, ln.split()) for k, ln in enumerate(_read_text(path).splitlines(), 1) if ln.strip()]
    if len(lines) < 3:
        raise InstanceError("", "a classic instance needs a header line 'Tmax P' and at least two node lines "
                                "'x y score'")
    k, head = lines[0]
    if len(head) > 2:
        raise InstanceError(f"line {k}", f"the header is 'Tmax P' (2 numbers), got {len(head)} fields")
    tmax = _number(head[0], f"line {k}", "Tmax")
    if tmax < 0:
        raise InstanceError(f"line {k}", f"Tmax must not be negative, got {tmax:g}")
    _check_matrix_memory(len(lines) - 1, "")
    pts = np.empty((len(lines) - 1, 3))
    for row, (k, fields) in enumerate(lines[1:]):
        if len(fields) != 3:
            raise InstanceError(f"line {k}", f"a node line is 'x y score' (3 numbers), got {len(fields)} fields")
        pts[row] = [_number(t, f"line {k}") for t in fields]
    xy, score = pts[:, :2], pts[:, 2]
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    if not np.isfinite(d).all():
        raise InstanceError("", "the coordinates are too large: distances overflow")
    return RouteProblem(travel_time=d, time_budget_s=tmax, start=0, end=1, node_prize=score,
                        positions=xy, labels=tuple(range(1, len(xy) + 1)), name=path.stem)


def _split_key(line: str):
    key, sep, value = line.partition(":")
    return key.strip().upper(), value.strip(), bool(sep)


_SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION", "NODE_SCORE_SECTION",
             "DEPOT_SECTION")
_WEIGHT_TYPES = ("EXPLICIT", "EUC_2D", "EUC_3D", "CEIL_2D", "ATT", "MAN_2D", "MAN_3D", "MAX_2D", "MAX_3D", "GEO")


def _oplib_parts(text: str):
    """(header {KEY: value}, sections {NAME: [(line number, tokens)]})."""
    header: dict[str, str] = {}
    sections: dict[str, list] = {}
    current = None
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if line.upper() == "EOF":
            break
        word = line.split()[0].rstrip(":").upper()
        if word in _SECTIONS:
            if word in sections:
                raise InstanceError(word, f"appears twice (line {k})")
            current = word
            sections[current] = []
            continue
        if line[0].isdigit() or line[0] in "+-.":
            if current is None:
                raise InstanceError(f"line {k}", f"data outside a section: {_shown(line)}")
            sections[current].append((k, line.split()))
            continue
        key, value, sep = _split_key(line)
        if not sep:
            raise InstanceError(f"line {k}", f"neither 'KEY : value' nor a section name: {_shown(line)}")
        if key in header:
            raise InstanceError(key, f"given twice (line {k})")
        header[key] = value
        current = None
    return header, sections


def _node_rows(rows, n: int, section: str, dim: int | None):
    """Node ids and coordinates of a NODE_COORD / DISPLAY_DATA section: exactly
    n rows ``id x y [z]`` with distinct ids and finite coordinates."""
    if len(rows) != n:
        raise InstanceError(section, f"{len(rows)} nodes for DIMENSION {n}" +
                            (" (is the file truncated?)" if len(rows) < n else ""))
    widths = (dim + 1,) if dim else (3, 4)
    for k, t in rows:
        if len(t) not in widths or len(t) != len(rows[0][1]):
            want = f"'id x y{' z' if dim == 3 else ''}'" if dim else "'id x y' or 'id x y z' on every line"
            raise InstanceError(section, f"line {k}: a node is {want}, got {len(t)} fields")
    ids = [_node_id(t[0], f"{section}, line {k}") for k, t in rows]
    coords = np.array([[_number(v, f"{section}, line {k}", "coordinate") for v in t[1:]] for k, t in rows])
    _unique_ids(ids, rows, section)
    return tuple(ids), coords


def _unique_ids(ids, rows, section: str) -> None:
    seen = set()
    for i, (k, _) in zip(ids, rows):
        if i in seen:
            raise InstanceError(section, f"line {k}: node {i} is listed twice")
        seen.add(i)


def load_oplib(path) -> RouteProblem:
    """An OPLib ``.oplib`` file (TSPLIB header + node scores + depot).

    The route is a closed tour at the depot; node labels are the file's node
    numbers; ``travel_time`` are the TSPLIB distances. A malformed file raises
    :class:`InstanceError` naming the key or section (``COST_LIMIT``,
    ``NODE_SCORE_SECTION``...)."""
    path = Path(path)
    header, sections = _oplib_parts(_read_text(path))
    n, budget, kind = _oplib_header(header)
    D, labels, positions = _oplib_distances(header, sections, n, kind)
    index = {lab: i for i, lab in enumerate(labels)}
    prize = _oplib_scores(sections, index, n)
    depot = _oplib_depot(sections, index, n)
    return RouteProblem(travel_time=D, time_budget_s=budget, start=depot, end=depot,
                        node_prize=prize, positions=positions, labels=labels,
                        name=path.stem)


def _oplib_header(header: dict) -> tuple[int, float, str]:
    """(nodes, the tour's length budget, the EDGE_WEIGHT_TYPE) of an OPLib header."""
    if "DIMENSION" not in header:
        raise InstanceError("DIMENSION", "missing (the number of nodes)")
    try:
        n = int(header["DIMENSION"])
    except ValueError:
        raise InstanceError("DIMENSION", f"must be an integer, got {_shown(header['DIMENSION'])}") from None
    if n < 2:
        raise InstanceError("DIMENSION", f"an instance needs at least 2 nodes, got {n}")
    if "COST_LIMIT" not in header:
        raise InstanceError("COST_LIMIT", "missing (the tour's length budget)")
    budget = _number(header["COST_LIMIT"], "COST_LIMIT", "the budget")
    if budget < 0:
        raise InstanceError("COST_LIMIT", f"must not be negative, got {budget:g}")
    kind = header.get("EDGE_WEIGHT_TYPE", "EUC_2D").upper()
    if kind not in _WEIGHT_TYPES:
        raise InstanceError("EDGE_WEIGHT_TYPE", f"{_shown(kind)} is not supported; supported: "
                                                f"{', '.join(_WEIGHT_TYPES)}")
    _check_matrix_memory(n, "DIMENSION")
    return n, budget, kind


def _oplib_distances(header: dict, sections: dict, n: int, kind: str):
    """(the (n, n) distances, the node labels, the positions or None): from
    the explicit EDGE_WEIGHT_SECTION or the TSPLIB distance of the coordinates."""
    positions = None
    labels = None
    if "NODE_COORD_SECTION" in sections:
        dim = 3 if kind.endswith("3D") else (2 if kind != "EXPLICIT" else None)
        labels, positions = _node_rows(sections["NODE_COORD_SECTION"], n, "NODE_COORD_SECTION", dim)
    if kind == "EXPLICIT":
        if "EDGE_WEIGHT_SECTION" not in sections:
            raise InstanceError("EDGE_WEIGHT_SECTION", "missing (EDGE_WEIGHT_TYPE is EXPLICIT)")
        values = [_number(v, f"EDGE_WEIGHT_SECTION, line {k}", "weight")
                  for k, r in sections["EDGE_WEIGHT_SECTION"] for v in r]
        try:
            D = _explicit_matrix(values, n, header.get("EDGE_WEIGHT_FORMAT", "FULL_MATRIX"))
        except ValueError as exc:
            raise InstanceError("EDGE_WEIGHT_SECTION", str(exc)) from None
        if (D < 0).any():
            raise InstanceError("EDGE_WEIGHT_SECTION", "contains negative weights")
        if "DISPLAY_DATA_SECTION" in sections and positions is None:
            labels, positions = _node_rows(sections["DISPLAY_DATA_SECTION"], n, "DISPLAY_DATA_SECTION", None)
    else:
        if positions is None:
            raise InstanceError("NODE_COORD_SECTION", f"missing (EDGE_WEIGHT_TYPE {kind} needs coordinates)")
        with np.errstate(over="ignore", invalid="ignore"):
            D = tsplib_distances(positions, kind)
        if not np.isfinite(D).all():
            raise InstanceError("NODE_COORD_SECTION", "the coordinates are too large: distances overflow")
    return D, (tuple(range(1, n + 1)) if labels is None else labels), positions


def _oplib_node(token: str, where: str, index: dict, n: int) -> int:
    """The 0-based index of the node a file names (``index``: label -> index)."""
    i = _node_id(token, where)
    if i not in index:
        raise InstanceError(where, f"node {i} is not one of the {n} nodes")
    return index[i]


def _oplib_scores(sections: dict, index: dict, n: int) -> np.ndarray:
    """The (n,) node scores of the NODE_SCORE_SECTION (every node once)."""
    if "NODE_SCORE_SECTION" not in sections:
        raise InstanceError("NODE_SCORE_SECTION", "missing (the node scores)")
    prize = np.zeros(n)
    listed = set()
    for k, r in sections["NODE_SCORE_SECTION"]:
        where = f"NODE_SCORE_SECTION, line {k}"
        if len(r) != 2:
            raise InstanceError(where, f"a score is 'id score', got {len(r)} fields")
        i = _oplib_node(r[0], where, index, n)
        if i in listed:
            raise InstanceError(where, f"node {r[0]} is listed twice")
        listed.add(i)
        prize[i] = _number(r[1], where, "score")
    if len(listed) != n:
        raise InstanceError("NODE_SCORE_SECTION", f"{len(listed)} scores for DIMENSION {n} (is the file truncated?)")
    return prize


def _oplib_depot(sections: dict, index: dict, n: int) -> int:
    """The depot's index: the one node of the DEPOT_SECTION (ended by -1)."""
    if "DEPOT_SECTION" not in sections:
        raise InstanceError("DEPOT_SECTION", "missing (the depot; is the file truncated?)")
    depot_ids = [t for _, r in sections["DEPOT_SECTION"] for t in r]
    if "-1" not in depot_ids:
        raise InstanceError("DEPOT_SECTION", "must end with -1 (is the file truncated?)")
    depot_ids = depot_ids[:depot_ids.index("-1")]
    if len(depot_ids) != 1:
        raise InstanceError("DEPOT_SECTION", f"one depot expected, got {len(depot_ids)}")
    return _oplib_node(depot_ids[0], "DEPOT_SECTION", index, n)


def load_instance(path) -> RouteProblem:
    """Read a classic text file or an OPLib ``.oplib`` file (by extension / content).

    A malformed file raises :class:`InstanceError` (a ValueError) naming the
    key, section or line at fault."""
    path = Path(path)
    if path.suffix.lower() == ".oplib":
        return load_oplib(path)
    first = _read_text(path).lstrip()[:200].upper()
    if first.startswith(("NAME", "TYPE", "DIMENSION", "COMMENT")):
        return load_oplib(path)
    return load_classic(path)


# =========================================================================== known values


@dataclass(frozen=True)
class KnownValue:
    """The published / proven value of a benchmark instance.

    value : the reference score to compare with: the known optimum for classic
        instances, the EA4OP score for OPLib instances.
    optimum : the proven optimum when one is known, else None.
    kind : a short description (``optimal``, ``best published heuristic``, ``ea4op``).
    row : the CSV row as read.
    """

    value: float
    optimum: float | None
    kind: str
    row: dict = field(default_factory=dict, compare=False, repr=False)


#: The OPLib known values: (CSV file, the column holding the EA4OP route's score recomputed from its
#: route); the large graphs (417-724 nodes) have their own file.
OPLIB_KNOWN_VALUES = (("oplib_known_values.csv", "ea4op_route_score_recomputed"),
                      ("oplib_large_known_values.csv", "score_recomputed_from_route"))


def _float_or_none(s):
    s = (s or "").strip()
    return float(s) if s else None


def _find_csv(path: Path, name: str) -> Path | None:
    for d in [path.parent, *path.parents]:
        c = d / name
        if c.is_file():
            return c
    c = DATA_ROOT / name
    return c if c.is_file() else None


def _rows(csv_path: Path) -> list[dict]:
    with open(csv_path, newline="") as fh:
        return list(csv.DictReader(fh))


def known_value(path) -> KnownValue | None:
    """The known value of an instance file, from the CSVs next to the data, or
    None (also when such a CSV is unreadable or lacks the expected columns)."""
    try:
        return _known_value(Path(path))
    except (OSError, UnicodeDecodeError, KeyError, ValueError, TypeError, csv.Error):
        return None


def _known_value(path: Path) -> KnownValue | None:
    if path.suffix.lower() == ".oplib":
        for name, column in OPLIB_KNOWN_VALUES:
            c = _find_csv(path, name)
            for r in _rows(c) if c is not None else ():
                if Path(r["file"]).name == path.name:
                    exact = _float_or_none(r.get("exact_optimum_here"))
                    return KnownValue(value=float(r[column]), optimum=exact,
                                      kind="ea4op" + (" (optimum proven)" if exact is not None else ""), row=r)
        return None
    c = _find_csv(path, "classic_known_values.csv")
    if c is None:
        return None
    for r in _rows(c):
        if Path(r["instance_file"]).name == path.name:
            v = float(r["known_value"])
            proven = r.get("value_type", "").lower().startswith("optimal")
            return KnownValue(value=v, optimum=v if proven else None, kind=r.get("value_type", ""), row=r)
    return None


def classic_instances(root=None) -> list[Path]:
    """Every classic instance file, sorted (set 1, set 2, Chao 64)."""
    root = Path(root or DATA_ROOT)
    return sorted((root / "classic").rglob("*.txt"))


def oplib_instances(root=None) -> list[Path]:
    """Every OPLib instance file, sorted by (generation, size, name)."""
    root = Path(root or DATA_ROOT)
    files = list((root / "oplib").rglob("*.oplib"))

    def key(p: Path):
        digits = "".join(ch for ch in p.stem.split("-")[0] if ch.isdigit())
        return (p.parent.name, int(digits or 0), p.name)

    return sorted(files, key=key)

