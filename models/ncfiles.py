"""The files of one gridded ocean field, opened together (for :mod:`models.netcdf`).

- :class:`NetcdfFiles`: what a scenario names: the data files (one path, or a
  list of paths and glob patterns) and an optional separate **grid file**
  (ROMS/CROCO ``croco_grd.nc``-like: coordinates, ``angle``, ``mask_*``,
  ``h``). A plain path or list works wherever a :class:`NetcdfFiles` does.
- :class:`Catalogue`: the open datasets and where each variable is. A grid
  file's variables are attached to every data file they fit: every dimension
  the two files share must have the same size, and the grid's coordinates must
  lie on dimensions of the data file (matched by name); its variables then
  replace the data file's of the same name (the grid file is the authority on
  where the nodes are). A catalogue may also stand for one member of an
  ensemble dimension (:meth:`Catalogue.for_member`): every variable read
  through :meth:`Catalogue.array` is then that member's.
- Attribute and unit helpers shared by the readers: :func:`attr`,
  :func:`convert_factor` (UDUNITS through ``cf_units``), :func:`one_line`.

Bad input raises :class:`models.errors.ScenarioError` naming the scenario key.
"""
from __future__ import annotations

import glob
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from models.errors import InputError, ScenarioError
from models.ncgrid import is_lat, is_lon

__all__ = ["NetcdfFiles", "Catalogue", "expand_paths", "sibling_key", "attr", "convert_factor", "one_line",
           "plain_errors"]


@dataclass(frozen=True)
class NetcdfFiles:
    """The files of one field: ``paths`` (a path, or a list of paths and glob
    patterns, as the scenario's ``path`` key) and ``grid`` (a separate grid
    file's path, or None)."""

    paths: object
    grid: object = None


def sibling_key(key: str, name: str) -> str:
    """The scenario key ``name`` of the table of ``key``
    (``sibling_key("current.path", "grid")`` is ``current.grid``)."""
    table, _, _ = key.rpartition(".")
    return f"{table}.{name}" if table else name


def expand_paths(path, key) -> list[Path]:
    """The data files named by ``path`` (a :class:`NetcdfFiles`, one path, or a
    list of paths and glob patterns; each pattern's files sorted by name).
    Raises when one is missing."""
    if isinstance(path, NetcdfFiles):
        path = path.paths
    items = [path] if isinstance(path, (str, Path)) else list(path)
    if not items:
        raise ScenarioError(key, "no file given")
    out = []
    for item in items:
        text = str(item)
        if glob.has_magic(text):
            files = [p for p in sorted(Path(p) for p in glob.glob(text)) if p.is_file()]
            if not files:
                raise ScenarioError(key, f"no file matches {text}")
            out.extend(files)
        else:
            out.append(_existing_file(Path(text), key))
    return list(dict.fromkeys(out))


def _existing_file(p: Path, key) -> Path:
    if not p.exists():
        raise ScenarioError(key, f"file not found: {p}")
    if not p.is_file():
        raise ScenarioError(key, f"not a file: {p}")
    return p


def _open(path: Path, key):
    import xarray as xr

    try:
        return xr.open_dataset(path, mask_and_scale=True, decode_times=False, decode_timedelta=False)
    except Exception as exc:  # noqa: BLE001 - any reader failure is bad input
        text = str(exc)
        if "did not find a match in any of xarray's currently installed IO backends" in text:
            text = "not a NetCDF (classic or HDF5) file"
        raise ScenarioError(key, f"cannot read {path} as NetCDF: {one_line(text)}") from None


def one_line(text, limit: int = 160) -> str:
    """``text`` on one line, cut to ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[:limit - 3] + "..."


def attr(da, name) -> str:
    """The attribute ``name`` of ``da``, stripped and lower-case ('' if absent)."""
    return str(da.attrs.get(name, "")).strip().lower()


@lru_cache(maxsize=256)
def convert_factor(units: str, to: str):
    """Factor from ``units`` (a UDUNITS string) to ``to``, or None when it is
    not a unit UDUNITS knows or not convertible."""
    import cf_units

    try:
        u = cf_units.Unit(units)
    except (ValueError, TypeError):
        return None
    if u.is_time_reference() or not u.is_convertible(to):
        return None
    return float(u.convert(1.0, to))


# --------------------------------------------------------------------------- grid files


def _attach_grid(ds, grid, path: Path, grid_path: Path, key):
    """``ds`` with the grid file's variables (replacing its own of the same
    names); raises naming ``key`` when the two files do not fit."""
    for d, n in grid.sizes.items():
        if d in ds.sizes and ds.sizes[d] != n:
            raise ScenarioError(key, f"{grid_path.name} does not fit {path.name}: dimension '{d}' has {n} nodes in "
                                     f"the grid file and {ds.sizes[d]} in the data file (the two must share "
                                     "dimensions by name and size)")
    coords = [n for n, v in grid.variables.items() if v.ndim == 2 and (is_lat(grid[n]) or is_lon(grid[n]))]
    fitting = [n for n in coords if set(grid[n].dims) <= set(ds.sizes)]
    if not fitting:
        have = ", ".join(f"{d} {n}" for d, n in grid.sizes.items()) or "none"
        raise ScenarioError(key, f"{grid_path.name} does not fit {path.name}: none of its 2-D latitude/longitude "
                                 f"arrays ({', '.join(coords) or 'none found'}) lies on the data file's dimensions "
                                 f"({', '.join(map(str, ds.sizes))}); the grid file's dimensions are {have}")
    names = [n for n in grid.variables if n not in grid.dims]
    ds = ds.drop_vars([n for n in names if n in ds.variables])
    ds = ds.assign_coords({n: grid[n].variable for n in names if n in coords})
    return ds.assign({n: grid[n].variable for n in names if n not in coords})


# --------------------------------------------------------------------------- the catalogue


class Catalogue:
    """The open datasets of one field's files and where each variable is.

    ``files``, ``datasets``: the data files (a grid file's variables attached);
    ``grid``: the grid file's path or None; ``member``: ``(dim, index)`` of
    the ensemble member this catalogue reads, or None; ``notes``: what the
    reading found worth saying (``{topic: line}``, in order)."""

    def __init__(self, files, datasets, grid=None, member=None, notes=None, grid_names=()):
        self.files = files
        self.datasets = datasets
        self.grid = grid
        self.member = member
        self.notes = {} if notes is None else notes
        self.grid_names = frozenset(grid_names)

    @classmethod
    def open(cls, spec, key, stack) -> "Catalogue":
        """Open the files of ``spec`` (a :class:`NetcdfFiles` or paths) inside
        the ``ExitStack`` ``stack``."""
        files = expand_paths(spec, key)
        datasets = [stack.enter_context(_open(p, key)) for p in files]
        grid = spec.grid if isinstance(spec, NetcdfFiles) and spec.grid else None
        if grid is None:
            return cls(files, datasets)
        gkey = sibling_key(key, "grid")
        grid = _existing_file(Path(grid), gkey)
        gds = stack.enter_context(_open(grid, gkey))
        datasets = [_attach_grid(ds, gds, p, grid, gkey) for p, ds in zip(files, datasets)]
        names = [str(n) for n in gds.variables if n not in gds.dims]
        cat = cls(files, datasets, grid, grid_names=names)
        shown_names = ", ".join(names[:8]) + (f" (+{len(names) - 8} more)" if len(names) > 8 else "")
        cat.note("grid", f"grid: {grid.name}: {shown_names} (used with the data files' variables)")
        return cat

    def for_member(self, dim: str, index: int) -> "Catalogue":
        """The same files, reading member ``index`` of the dimension ``dim``."""
        return Catalogue(self.files, self.datasets, self.grid, (dim, int(index)), self.notes, self.grid_names)

    def origin(self, path: Path, name: str) -> Path:
        """The file the variable ``name`` of data file ``path`` came from (the grid file's, if it is its)."""
        return self.grid if self.grid is not None and name in self.grid_names else path

    def note(self, topic: str, line: str) -> None:
        """Keep ``line`` as what the reading says about ``topic`` (the first one wins)."""
        self.notes.setdefault(topic, line)

    def array(self, ds, name):
        """``ds[name]``, this catalogue's member of it when it has the ensemble dimension."""
        da = ds[name]
        if self.member is not None and self.member[0] in da.dims:
            da = da.isel({self.member[0]: self.member[1]})
        return da

    @property
    def label(self) -> str:
        names = [p.name for p in self.files]
        return names[0] if len(names) == 1 else f"{names[0]} (+{len(names) - 1} more)"

    def data_vars(self) -> dict:
        """Every data variable: name -> the first DataArray of that name."""
        out = {}
        for ds in self.datasets:
            for n, v in ds.data_vars.items():
                out.setdefault(str(n), v)
        return out

    def has(self, name) -> bool:
        return any(name in ds.variables for ds in self.datasets)

    def pieces(self, name) -> list:
        """(file, dataset) of every file holding the variable ``name``."""
        return [(p, ds) for p, ds in zip(self.files, self.datasets) if name in ds.variables]

    def listing(self) -> str:
        parts = []
        for n, v in self.data_vars().items():
            sn = v.attrs.get("standard_name")
            parts.append(f"{n}{f' ({sn})' if sn else ''}")
        return ", ".join(parts) or "no data variables"


class plain_errors:
    """Turns any unexpected failure while reading a file's contents into a
    one-line ScenarioError naming the file (a malformed file is bad input)."""

    def __init__(self, cat, key):
        self.cat, self.key = cat, key

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if exc is None or isinstance(exc, (InputError, MemoryError, KeyboardInterrupt)) or \
                not isinstance(exc, Exception):
            return False
        raise ScenarioError(self.key, f"{self.cat.label}: cannot use the file's contents "
                                      f"({type(exc).__name__}: {one_line(exc, 120)})") from exc
