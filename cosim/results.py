"""Reading a run file: :func:`open_run` gives its series, snapshots and coupling fields as
labelled arrays (values with their time axis, units and description).

Reads a finished run, a killed one and one still being written alike: the file is opened in
SWMR-read mode and every group is cut to its last whole record. Plain dataclasses around
numpy arrays: a time axis, units and a description are all the labels a series has, and
xarray (with pandas) would be two more dependencies for them. Snapshots are read when asked for, one
at a time, so a long particle run does not have to fit in memory.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import h5py
import numpy as np

from .io.hdf5 import UNKNOWN, complete_lengths, open_run_file


@dataclass(frozen=True)
class Series:
    """One recorded quantity against time: ``values[k]`` at ``time[k]``.

    Attributes
    ----------
    name : the dataset's name (e.g. ``"eta"``).
    time : (T,) record times, s.
    values : (T, ...) the values (a gauge array per record gives (T, n_gauges)).
    units : SI units as text ("m", "Pa", "1" for dimensionless; "unknown" if undeclared).
    description : one line.
    """

    name: str
    time: np.ndarray
    values: np.ndarray
    units: str
    description: str

    def __len__(self) -> int:
        return int(self.time.size)

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        return np.asarray(self.values, dtype=dtype)


@dataclass(frozen=True)
class Snapshot:
    """The point data of one record: ``points`` (n, 2) in m and one (n,) array per field."""

    time: float
    points: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.points if name == "points" else self.fields[name]


@dataclass(frozen=True)
class Snapshots(Sequence[Snapshot]):
    """A solver's snapshots, read from the file when indexed.

    Attributes
    ----------
    time : (T,) snapshot times, s.
    info : field name -> (units, description), ``points`` included.
    """

    path: Path
    group: str
    time: np.ndarray
    offset: np.ndarray
    info: dict[str, tuple[str, str]]

    def __len__(self) -> int:
        return int(self.time.size)

    @overload
    def __getitem__(self, k: int) -> Snapshot: ...

    @overload
    def __getitem__(self, k: slice) -> list[Snapshot]: ...

    def __getitem__(self, k: int | slice) -> Snapshot | list[Snapshot]:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        k = range(len(self))[k]
        a, b = int(self.offset[k]), int(self.offset[k + 1])
        with open_run_file(self.path, "r") as f:
            g = f[self.group]
            data = {name: g[name][a:b] for name in self.info}
        points = data.pop("points")
        return Snapshot(float(self.time[k]), points, data)

    def __iter__(self) -> Iterator[Snapshot]:
        for k in range(len(self)):
            yield self[k]


@dataclass(frozen=True)
class SolverOutput:
    """What one solver recorded: ``series`` by name and ``snapshots`` (maybe empty)."""

    series: dict[str, Series]
    snapshots: Snapshots | None

    def __getitem__(self, name: str) -> Series:
        return self.series[name]


@dataclass(frozen=True)
class Run:
    """The contents of a run file.

    Attributes
    ----------
    path : the file.
    status : "running", "finished", "killed", or why the run stopped.
    case : the fully resolved case (the parsed TOML of ``/meta/case_toml``).
    solvers : solver name -> :class:`SolverOutput`.
    coupling : exchange label (``"a.link->b.link"``) -> name -> :class:`Series`: ``points``
        (T, n, 2), the delivered fields (T, n) and the transfers' diagnostics (T,).
    steps : ``time``, ``iterations``, ``residual`` of every coupling step (a Series each;
        ``time`` is the step's end time).
    """

    path: Path
    status: str
    case: dict[str, Any]
    solvers: dict[str, SolverOutput] = field(default_factory=dict)
    coupling: dict[str, dict[str, Series]] = field(default_factory=dict)
    steps: dict[str, Series] = field(default_factory=dict)

    def __getitem__(self, solver: str) -> SolverOutput:
        return self.solvers[solver]


def _info(ds: h5py.Dataset) -> tuple[str, str]:
    units, desc = ds.attrs.get("units", UNKNOWN[0]), ds.attrs.get("description", UNKNOWN[1])
    return (units.decode() if isinstance(units, bytes) else str(units),
            desc.decode() if isinstance(desc, bytes) else str(desc))


def _series_group(g: h5py.Group, lengths: Mapping[str, int]) -> dict[str, Series]:
    n = lengths.get(f"{g.name[1:]}/time", 0)
    time = g["time"][:n]
    return {k: Series(k, time, g[k][:n], *_info(g[k])) for k in g if k != "time"}


def open_run(path: str | Path) -> Run:
    """Read the run file ``path`` (finished, killed, or still being written).

    Raises FileNotFoundError if there is no such file and ValueError if it is not a cosim run
    file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such run file")
    with open_run_file(path, "r") as f:
        if "meta/status" not in f:
            raise ValueError(f"{path} is not a cosim run file (no /meta/status)")
        status = f["meta/status"][()].decode().strip()
        text = f["meta/case_toml"][()]
        text = text.decode() if isinstance(text, bytes) else str(text)
        case = tomllib.loads(text) if text else {}
        lengths = complete_lengths(f)
        run = Run(path, status, case)
        for name in f:
            if name in ("meta", "coupling"):
                continue
            g = f[name]
            series = _series_group(g["series"], lengths) if "series" in g else {}
            snaps = None
            if "snapshots" in g:
                s = g["snapshots"]
                n = lengths.get(f"{name}/snapshots/time", 0)
                snaps = Snapshots(path, s.name, s["time"][:n], s["offset"][: n + 1],
                                  {k: _info(s[k]) for k in s if k not in ("time", "offset")})
            run.solvers[name] = SolverOutput(series, snaps)
        for label in f.get("coupling", {}):
            group = _series_group(f["coupling"][label], lengths)
            if label == "steps":
                time = f["coupling/steps/time"][: lengths.get("coupling/steps/time", 0)]
                group["time"] = Series("time", time, time, *_info(f["coupling/steps/time"]))
                run.steps.update(group)
            else:
                run.coupling[label.replace("|", "/")] = group
    return run
