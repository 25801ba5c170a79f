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
instances (``classic_known_values.csv``, ``oplib_known_values.csv``).
"""
from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planners.base import RouteProblem

__all__ = ["load_instance", "load_classic", "load_oplib", "tsplib_distances", "known_value", "KnownValue",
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


def load_classic(path) -> RouteProblem:
    """A Tsiligirides / Chao text file: ``Tmax P`` then ``x y score`` per node.

    Node 1 is the start, node 2 the end; distances are real Euclidean."""
    path = Path(path)
    rows = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    if len(rows) < 3:
        raise ValueError(f"{path}: a classic instance needs a header and at least two nodes")
    tmax = float(rows[0][0])
    pts = np.array([[float(v) for v in r[:3]] for r in rows[1:]])
    xy, score = pts[:, :2], pts[:, 2]
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    return RouteProblem(travel_time=d, time_budget_s=tmax, start=0, end=1, node_prize=score,
                        positions=xy, labels=tuple(range(1, len(xy) + 1)), name=path.stem)


def _split_key(line: str):
    key, sep, value = line.partition(":")
    return key.strip().upper(), value.strip(), bool(sep)


_SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION", "NODE_SCORE_SECTION",
             "DEPOT_SECTION")


def load_oplib(path) -> RouteProblem:
    """An OPLib ``.oplib`` file (TSPLIB header + node scores + depot).

    The route is a closed tour at the depot; node labels are the file's node
    numbers; ``travel_time`` are the TSPLIB distances."""
    path = Path(path)
    header: dict[str, str] = {}
    sections: dict[str, list[list[str]]] = {}
    current = None
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.upper() == "EOF":
            break
        word = line.split()[0].rstrip(":").upper()
        if word in _SECTIONS:
            current = word
            sections[current] = []
            continue
        if line[0].isdigit() or line[0] in "+-.":
            if current is None:
                raise ValueError(f"{path}: data line outside a section: {line!r}")
            sections[current].append(line.split())
            continue
        key, value, _ = _split_key(line)
        header[key] = value
        current = None
    n = int(header["DIMENSION"])
    kind = header.get("EDGE_WEIGHT_TYPE", "EUC_2D").upper()
    positions = None
    labels = None
    if "NODE_COORD_SECTION" in sections:
        rows = sections["NODE_COORD_SECTION"][:n]
        labels = tuple(int(r[0]) for r in rows)
        positions = np.array([[float(v) for v in r[1:]] for r in rows])
    if kind == "EXPLICIT":
        values = [float(v) for r in sections["EDGE_WEIGHT_SECTION"] for v in r]
        D = _explicit_matrix(values, n, header.get("EDGE_WEIGHT_FORMAT", "FULL_MATRIX"))
        if "DISPLAY_DATA_SECTION" in sections and positions is None:
            rows = sections["DISPLAY_DATA_SECTION"][:n]
            labels = tuple(int(r[0]) for r in rows)
            positions = np.array([[float(v) for v in r[1:]] for r in rows])
    else:
        if positions is None:
            raise ValueError(f"{path}: EDGE_WEIGHT_TYPE {kind} needs a NODE_COORD_SECTION")
        D = tsplib_distances(positions, kind)
    if labels is None:
        labels = tuple(range(1, n + 1))
    index = {lab: i for i, lab in enumerate(labels)}
    prize = np.zeros(n)
    for r in sections.get("NODE_SCORE_SECTION", []):
        prize[index[int(r[0])]] = float(r[1])
    depots = [int(r[0]) for r in sections.get("DEPOT_SECTION", []) if int(r[0]) >= 0]
    depot = index[depots[0]] if depots else 0
    return RouteProblem(travel_time=D, time_budget_s=float(header["COST_LIMIT"]), start=depot, end=depot,
                        node_prize=prize, positions=positions, labels=labels,
                        name=path.stem)


def load_instance(path) -> RouteProblem:
    """Read a classic text file or an OPLib ``.oplib`` file (by extension / content)."""
    path = Path(path)
    if path.suffix.lower() == ".oplib":
        return load_oplib(path)
    first = path.read_text().lstrip()[:200].upper()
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
    """The known value of an instance file, from the CSVs next to the data, or None."""
    path = Path(path)
    if path.suffix.lower() == ".oplib":
        c = _find_csv(path, "oplib_known_values.csv")
        if c is None:
            return None
        for r in _rows(c):
            if Path(r["file"]).name == path.name:
                exact = _float_or_none(r.get("exact_optimum_here"))
                return KnownValue(value=float(r["ea4op_route_score_recomputed"]), optimum=exact,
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

