"""The run file: one HDF5 file per run.

Layout (every time axis is a dataset ``time`` beside the data it indexes)::

    /meta                     attrs: program, version, start_time, ranks (JSON);
                              datasets case_toml (the fully resolved case as TOML text) and
                              status ("running" until the run ends: finished / diverged / failed)
    /<solver>/snapshots/      time (T,), offset (T+1,), points (P, 2), <field> (P,)  — ragged:
                              snapshot k is rows offset[k]:offset[k+1]
    /<solver>/series/         time (T,), <name> (T, ...)
    /coupling/steps/          time (S,), iterations (S,), residual (S,)      — every step
    /coupling/<exchange>/     time (T,), points (T, n, 2), <field> (T, n), <diagnostic> (T,)

Every dataset has the attributes ``units`` (SI as text; "unknown" where no solver declares
the name, "" for the two text datasets in /meta) and ``description`` (one line), from the
solvers' :meth:`~cosim.Solver.field_info` (see :func:`run_file_info`).

A run writes the file through a child process (:mod:`cosim.io.writer`), so that a kill of the
run's process leaves a closed, clean file; this module is what that child runs. The file is
open only while a record is written (open, append, close): between records, which
is nearly all of a run, it is a closed, clean HDF5 file that any tool opens, so a killed run
keeps every record written before the kill. A record opens the file directly in SWMR-write mode
(HDF5's single-writer/multiple-reader), so even a kill in the middle of a write leaves a file
that SWMR readers (``h5py.File(path, "r", swmr=True)``, every reader in cosim) can read up to
the last complete record. (Opening "r+" and then switching SWMR on leaves a window: a kill in it
flags the file "open for write" but not SWMR, and then no reader at all opens it.)

Datasets are created at the first record (t0) and only grow afterwards. SWMR allows no new
objects, so a record that needs one (the first, or a field that appears later) builds it in a
copy of the file, which then replaces the file in one rename: a kill there leaves the old file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

_STATUS_LEN = 1024


def _retry(open_once, what: str, attempts: int):
    """Call open_once until it succeeds, retrying briefly on a transient failure (e.g. a
    reader between two metadata writes)."""
    import time

    last: Exception | None = None
    for k in range(attempts):
        try:
            return open_once()
        except (OSError, RuntimeError) as exc:
            last = exc
            time.sleep(0.01 * (k + 1))
    raise OSError(f"cannot open the run file {what} after {attempts} attempts: {last}")


def open_run_file(path: str | Path, mode: str, attempts: int = 20) -> h5py.File:
    """Open a run file without HDF5's file locks, retrying briefly on a transient failure.

    No locks, so that a reader watching the file during a run (h5py, ParaView, ``cosim plot``)
    never makes the run's next record fail; SWMR keeps such readers consistent.
    """
    kwargs = {"swmr": True} if mode == "r" else {}
    return _retry(lambda: h5py.File(path, mode, libver="latest", locking=False, **kwargs),
                  f"{path} ({mode})", attempts)


def open_run_file_swmr_writer(path: str | Path, attempts: int = 20) -> h5py.File:
    """Open an existing run file for appending, in SWMR-write mode from the first byte written.

    A kill at any moment then leaves a file that SWMR readers open. The file must hold every
    object the writer will touch (SWMR-write mode creates none).
    """
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_LATEST, h5py.h5f.LIBVER_LATEST)
    fapl.set_file_locking(False, True)
    flags = h5py.h5f.ACC_RDWR | h5py.h5f.ACC_SWMR_WRITE
    return _retry(lambda: h5py.File(h5py.h5f.open(os.fsencode(path), flags, fapl=fapl)),
                  f"{path} for SWMR writing", attempts)


def _grow(ds: h5py.Dataset, value: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize(n + 1, axis=0)
    ds[n] = value


def _append_rows(ds: h5py.Dataset, rows: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize(n + rows.shape[0], axis=0)
    ds[n:] = rows


Info = Mapping[str, Mapping[str, tuple[str, str]]]
"""Units and one-line descriptions of a run file's datasets: group path (``"<solver>/series"``,
``"<solver>/snapshots"``, ``"coupling/<exchange>"``) -> dataset name -> (units, description)."""

UNKNOWN = ("unknown", "")
"""(units, description) of a dataset no solver declares."""

_FRAMEWORK: dict[str, tuple[str, str]] = {
    "time": ("s", "simulated time of each record"),
    "offset": ("1", "first row of each snapshot: snapshot k is rows offset[k]:offset[k+1]"),
}
_STEPS: dict[str, tuple[str, str]] = {
    "time": ("s", "time at the end of each coupling step"),
    "iterations": ("1", "coupling iterations of the step (1 for an explicit scheme)"),
    "residual": ("mixed", "RMS change of the fed-back interface data in the step's last "
                 "iteration, in those data's units (0 for an explicit scheme)"),
}
_META: dict[str, tuple[str, str]] = {
    "case_toml": ("", "the fully resolved case file (TOML text, defaults included)"),
    "status": ("", "running, finished, killed, or why the run stopped (text)"),
}


def describe(ds: h5py.Dataset, info: tuple[str, str]) -> None:
    """Set a dataset's ``units`` and ``description`` attributes."""
    ds.attrs["units"], ds.attrs["description"] = info


def _info_of(info: Info, group: str, name: str) -> tuple[str, str]:
    if name == "points":
        where = "snapshot point" if group.endswith("/snapshots") else "interface point"
        return ("m", f"{where} positions (x, z)")
    declared = info.get(group, {}).get(name)
    return declared or _FRAMEWORK.get(name, UNKNOWN)


def run_file_info(coupling: Any) -> dict[str, dict[str, tuple[str, str]]]:
    """The :data:`Info` of a coupling's run file, from its solvers' ``field_info``.

    An exchange's fields take the units of the target solver's field of that name (else the
    source's); a transfer's diagnostic ``<field>_mean`` / ``<field>_mean_removed`` those of
    the field."""
    out: dict[str, dict[str, tuple[str, str]]] = {}
    for name, solver in coupling.solvers.items():
        declared = dict(solver.field_info())
        out[f"{name}/series"] = out[f"{name}/snapshots"] = declared
    for ex in coupling.exchanges:
        src = dict(coupling.solvers[ex.source[0]].field_info())
        fields = {k: (units, f"{k} delivered to {'.'.join(ex.target)}: {desc}")
                  for k, (units, desc) in {**src, **coupling.solvers[ex.target[0]].field_info()}
                  .items()}
        group = dict(fields)
        for k, (units, _) in fields.items():
            group[f"{k}_mean"] = (units, f"spatial mean of {k} on the interface")
            group[f"{k}_mean_removed"] = (units, f"spatial mean of {k} taken off before "
                                          "delivery (remove_mean)")
        out[f"coupling/{ex.name.replace('/', '|')}"] = group
    return out


class RunFileWriter:
    """Writes records into the run file, in the process that holds it (see
    :class:`cosim.io.writer.RunWriter` for the writer a run uses).

    Parameters
    ----------
    path : the .h5 file to create (or, with ``resume``, to continue).
    case_toml : the fully resolved case as TOML text.
    ranks : solver -> rank, stored in /meta.
    start_time : ISO time stamp of the run's start.
    resume : dataset lengths returned by :meth:`counts` at a checkpoint: the file is cut back
        to them and continued (restart equivalence).
    xdmf : rewrite the ParaView sidecar after every record.
    info : units and descriptions of the datasets (:data:`Info`); a dataset it does not name
        gets ``units = "unknown"`` and an empty description.
    """

    def __init__(self, path: str | Path, case_toml: str, ranks: Mapping[str, int],
                 start_time: str, resume: Mapping[str, int] | None = None,
                 xdmf: bool = True, info: Info | None = None) -> None:
        self.path = Path(path)
        self.xdmf = xdmf
        self.info: Info = dict(info or {})
        self._steps: list[tuple[float, int, float]] = []
        if resume is None:
            from .. import __version__

            # built under another name and renamed: a kill here leaves no half-made file
            tmp = self.path.with_name(self.path.name + ".create.tmp")
            with open_run_file(tmp, "w") as f:
                meta = f.create_group("meta")
                meta.attrs["program"] = "cosim"
                meta.attrs["version"] = __version__
                meta.attrs["start_time"] = start_time
                meta.attrs["ranks"] = json.dumps(dict(ranks))
                describe(meta.create_dataset("case_toml", data=case_toml), _META["case_toml"])
                # a fixed-size dataset: attributes cannot be rewritten safely under SWMR
                status = meta.create_dataset("status",
                                             data=np.bytes_("running".ljust(_STATUS_LEN)))
                describe(status, _META["status"])
            os.replace(tmp, self.path)
            self._started = False
        else:
            if not self.path.exists():
                raise FileNotFoundError(f"cannot continue {self.path}: the file does not exist")
            rewrite_truncated(self.path, resume)
            self._started = True

    def _open(self) -> h5py.File:
        return open_run_file_swmr_writer(self.path)

    def _add_structure(self, groups: list[tuple[str, str, dict[str, np.ndarray]]]) -> None:
        """Create the datasets a record needs, in a copy of the file that then replaces it."""
        import shutil

        tmp = self.path.with_name(self.path.name + ".record.tmp")
        shutil.copyfile(self.path, tmp)
        with open_run_file(tmp, "r+") as f:
            for kind, path, values in groups:
                (_prepare_snapshot if kind == "snapshot" else _prepare_series)(f, path, values)
                g = f[path]
                for name in g:
                    if "units" not in g[name].attrs:
                        describe(g[name], _info_of(self.info, path, name))
            steps = f.require_group("coupling").require_group("steps")
            for key, dtype in (("time", float), ("iterations", np.int32), ("residual", float)):
                if key not in steps:
                    describe(steps.create_dataset(key, shape=(0,), maxshape=(None,), dtype=dtype,
                                                  chunks=(1024,)), _STEPS[key])
        os.replace(tmp, self.path)

    # -- bookkeeping for checkpoints ----------------------------------------------------------
    def counts(self) -> dict[str, int]:
        """Length of every growable dataset, by path (stored in checkpoints)."""
        out: dict[str, int] = {}

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
                out[name] = int(obj.shape[0])

        with open_run_file(self.path, "r") as f:
            f.visititems(visit)
        return out

    # -- records ------------------------------------------------------------------------------
    def record(self, t: float, solvers: Mapping[str, Mapping[str, Any]],
               coupling: Mapping[str, Mapping[str, Any]], replay: bool = False) -> None:
        """Append one output record at time t (and the step reports since the last one).

        solvers : name -> {"snapshot": {...}, "series": {...}} (either may be empty).
        coupling : exchange label -> {"points": (n,2), "fields": {...}, "diagnostics": {...}}.
        replay : the record may be in the file already, in part (it was being written by a
            writer that was killed, and the file was repaired since): a group whose last time
            is t already, and step reports up to the file's last one, are left out.

        A field or probe that appears only in a later record gets a dataset then, holding NaN
        for the earlier records; one that is missing from a record gets NaN there.
        """
        groups: list[tuple[str, str, dict[str, np.ndarray]]] = []  # (kind, path, values)
        for name, rec in solvers.items():
            snap = rec.get("snapshot") or {}
            if snap:
                groups.append(("snapshot", f"{name}/snapshots",
                               {k: np.asarray(v) for k, v in snap.items()}))
            series = rec.get("series") or {}
            if series:
                groups.append(("series", f"{name}/series",
                               {k: np.asarray(v) for k, v in series.items()}))
        for label, rec in coupling.items():
            values = {"points": np.asarray(rec["points"], dtype=float)}
            for part in ("fields", "diagnostics"):
                for k, v in rec.get(part, {}).items():
                    values[k] = np.asarray(v, dtype=float)
            groups.append(("series", f"coupling/{label.replace('/', '|')}", values))
        if replay and self.path.exists():
            with open_run_file(self.path, "r") as f:
                groups = [g for g in groups
                          if not (f"{g[1]}/time" in f and f[f"{g[1]}/time"].shape[0]
                                  and f[f"{g[1]}/time"][-1] >= t)]
            self._drop_written_steps()
        f = self._open() if self._started else None
        if f is not None and not all(_has_structure(f, kind, path, values)
                                     for kind, path, values in groups):
            f.close()
            f = None
        if f is None:
            self._add_structure(groups)
            self._started = True
            f = self._open()
        with f:
            for kind, path, values in groups:
                (_append_snapshot if kind == "snapshot" else _append_series)(f[path], t, values)
            self._append_steps(f)
            f.flush()
            if self.xdmf:
                from .xdmf import write_xdmf

                write_xdmf(f)

    def record_step(self, t: float, iterations: int, residual: float) -> None:
        """Per-step coupling report, written with the next record."""
        self._steps.append((t, iterations, residual))

    def flush_steps(self, replay: bool = False) -> None:
        """Write the step reports kept since the last record now (before a checkpoint that
        is not at a record). replay: as in :meth:`record`."""
        if replay:
            self._drop_written_steps()
        if self._steps and self._started:
            with self._open() as f:
                self._append_steps(f)

    def _drop_written_steps(self) -> None:
        """Leave out the step reports the file holds already (up to its last one)."""
        if not self._steps or not self.path.exists():
            return
        with open_run_file(self.path, "r") as f:
            done = f["coupling/steps/time"] if "coupling/steps/time" in f else None
            if done is not None and done.shape[0]:
                last = float(done[-1])
                self._steps = [s for s in self._steps if s[0] > last]

    def _append_steps(self, f: h5py.File) -> None:
        if self._steps:
            steps = f["coupling/steps"]
            rows = np.array(self._steps)
            _append_rows(steps["time"], rows[:, 0])
            _append_rows(steps["iterations"], rows[:, 1].astype(np.int32))
            _append_rows(steps["residual"], rows[:, 2])
            self._steps.clear()

    def set_status(self, status: str) -> None:
        """Final status in /meta/status ("running", "finished", "SolverDiverged: ...", ...)."""
        with self._open() as f:
            f["meta/status"][()] = np.bytes_(status[:_STATUS_LEN].ljust(_STATUS_LEN))

    def close(self) -> None:
        """Nothing stays open between records; kept for symmetry with other writers."""


def rewrite_truncated(path: Path, counts: Mapping[str, int]) -> None:
    """Copy the run file, each growable dataset cut to the length in ``counts`` (a
    checkpoint's, or the last complete record's), and put the copy in its place. A killed
    SWMR writer leaves the file marked as open for writing, so it is read (which SWMR allows)
    rather than reopened for writing."""
    tmp = path.with_name(path.name + ".rewrite.tmp")
    with open_run_file(path, "r") as src, open_run_file(tmp, "w") as dst:
        for name, n in counts.items():
            if name not in src:
                raise ValueError(f"the run file {path} has no dataset {name}; it is "
                                 "not the file this checkpoint belongs to")
            if src[name].shape[0] < n:
                raise ValueError(f"the run file {path} is shorter than the checkpoint "
                                 f"({name}: {src[name].shape[0]} < {n})")

        def copy(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Group):
                g = dst.require_group(name)
                g.attrs.update(obj.attrs)
                return
            if name in counts:
                n = counts[name]
                ds = dst.create_dataset(name, shape=(n, *obj.shape[1:]), dtype=obj.dtype,
                                        maxshape=obj.maxshape, chunks=obj.chunks)
                if n:
                    ds[:] = obj[:n]
            else:
                dst.create_dataset(name, data=obj[()])
            dst[name].attrs.update(obj.attrs)

        dst.attrs.update(src.attrs)
        src.visititems(copy)
    os.replace(tmp, path)


def complete_lengths(f: h5py.File) -> dict[str, int]:
    """Length of every growable dataset up to the last record complete in its group.

    A kill inside a record can leave a group's datasets at different lengths (``time`` is
    grown first, then the others one by one; a snapshot's ``offset`` may point past the rows
    written). Series and exchanges are cut to their shortest dataset; snapshots to the last
    one whose rows every field holds."""
    groups: dict[str, dict[str, h5py.Dataset]] = {}

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
            groups.setdefault(name.rpartition("/")[0], {})[name.rpartition("/")[2]] = obj

    f.visititems(visit)
    out: dict[str, int] = {}
    for group, dsets in groups.items():
        prefix = f"{group}/" if group else ""
        if "offset" in dsets and "time" in dsets:          # ragged snapshots
            offset = dsets["offset"][:]
            rows = min((d.shape[0] for k, d in dsets.items() if k not in ("time", "offset")),
                       default=int(offset[-1]))
            n = min(dsets["time"].shape[0], offset.size - 1)
            while n > 0 and offset[n] > rows:
                n -= 1
            for k in dsets:
                out[prefix + k] = {"time": n, "offset": n + 1}.get(k, int(offset[n]))
        else:
            n = min(d.shape[0] for d in dsets.values())
            for k in dsets:
                out[prefix + k] = n
    return out


def repair_run_file(path: str | Path) -> dict[str, Any] | None:
    """Make the run file of a killed run (SIGKILL, power loss) clean again, or return None if
    it is clean already.

    Such a file stays flagged "open for write"; SWMR readers (every cosim command) open it,
    plain HDF5 readers such as ParaView refuse it. It is copied, each group cut to its last
    complete record (an incomplete one is dropped), the copy replaces it (one rename), the
    status "running" becomes "killed (repaired)", and the ParaView sidecar is rewritten.
    Returns the status, the records dropped per dataset and the last time kept per group.

    Not for the file of a run that is still going: such a file is flagged only while a
    record is written, so it is tested four times over 3 s and left alone if it is ever clean.
    """
    import time

    path = Path(path)
    for k in range(4):   # a live run flags the file only while it writes a record
        try:
            h5py.File(path, "r", locking=False).close()
            return None
        except OSError as exc:
            if "already open for write" not in str(exc):
                raise
        time.sleep(0.5 * k)
    with open_run_file(path, "r") as f:
        if "meta/status" not in f:
            raise ValueError(f"{path} is not a cosim run file (no /meta/status)")
        counts = complete_lengths(f)
        dropped = {k: f[k].shape[0] - n for k, n in counts.items() if f[k].shape[0] > n}
        status = f["meta/status"][()].decode().strip()
    rewrite_truncated(path, counts)
    last: dict[str, float] = {}
    with open_run_file(path, "r+") as f:
        if status == "running":
            status = "killed (repaired)"
            f["meta/status"][()] = np.bytes_(status.ljust(_STATUS_LEN))
        for name, n in counts.items():
            if name.endswith("/time") and n and not name.startswith("coupling/steps"):
                last[name.rpartition("/")[0]] = float(f[name][n - 1])
        has_snapshots = any(name.endswith("snapshots/offset") for name in counts)
    if has_snapshots:
        from .xdmf import write_xdmf

        write_xdmf(path)
    return {"status": status, "dropped": dropped, "last_time": last}


def _dtype(v: np.ndarray) -> Any:
    return v.dtype if v.dtype.kind in "iub" else np.float64


def _fill(dtype: Any) -> Any:
    return np.nan if np.dtype(dtype).kind == "f" else 0


def _has_structure(f: h5py.File, kind: str, path: str,
                   values: Mapping[str, np.ndarray]) -> bool:
    if path not in f:
        return False
    g = f[path]
    if kind == "snapshot":   # fields of the points' length (checked in _prepare_snapshot)
        pts = values["points"]
        if pts.ndim != 2 or pts.shape[1] != 2:
            return False
        n = pts.shape[0]
        return all(k in g and v.shape == (n,) for k, v in values.items() if k != "points")
    # a value whose shape changed is refused by _prepare_series, before anything is written
    return all(k in g and g[k].shape[1:] == v.shape for k, v in values.items())


def _prepare_series(f: h5py.File, path: str, values: Mapping[str, np.ndarray]) -> None:
    g = f.require_group(path)
    if "time" not in g:
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=float, chunks=(256,))
    n = g["time"].shape[0]
    for k, v in values.items():
        if k not in g:
            dt = _dtype(v)
            g.create_dataset(k, shape=(n, *v.shape), maxshape=(None, *v.shape), dtype=dt,
                             chunks=(64, *v.shape), fillvalue=_fill(dt))
        elif g[k].shape[1:] != v.shape:
            raise ValueError(f"'{g.name}/{k}' changed its shape from {g[k].shape[1:]} to "
                             f"{v.shape}")


def _append_series(g: h5py.Group, t: float, values: Mapping[str, np.ndarray]) -> None:
    n = g["time"].shape[0]
    _grow(g["time"], t)
    for k in g:
        if k == "time":
            continue
        ds = g[k]
        ds.resize(n + 1, axis=0)
        if k in values:
            ds[n] = values[k]


def _prepare_snapshot(f: h5py.File, path: str, snap: Mapping[str, np.ndarray]) -> None:
    pts = snap["points"]
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"snapshot points of '{path}' must have shape (n, 2), got {pts.shape}")
    g = f.require_group(path)
    chunk = max(1024, min(pts.shape[0], 65536))
    if "time" not in g:
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=float, chunks=(256,))
        g.create_dataset("offset", data=np.zeros(1, dtype=np.int64), maxshape=(None,),
                         chunks=(256,))
        g.create_dataset("points", shape=(0, 2), maxshape=(None, 2), dtype=float,
                         chunks=(chunk, 2))
    rows = int(g["offset"][-1])
    for k, v in snap.items():
        if k == "points":
            continue
        if v.shape != (pts.shape[0],):
            raise ValueError(f"snapshot field '{k}' of '{path}' has shape {v.shape}, "
                             f"expected ({pts.shape[0]},)")
        if k not in g:
            dt = _dtype(v)
            g.create_dataset(k, shape=(rows,), maxshape=(None,), dtype=dt, chunks=(chunk,),
                             fillvalue=_fill(dt))


def _append_snapshot(g: h5py.Group, t: float, snap: Mapping[str, np.ndarray]) -> None:
    pts = np.asarray(snap["points"], dtype=float)
    rows = int(g["offset"][-1])
    n = pts.shape[0]
    _grow(g["time"], t)
    _grow(g["offset"], rows + n)
    _append_rows(g["points"], pts)
    for k in g:
        if k in ("time", "offset", "points"):
            continue
        ds = g[k]
        ds.resize(rows + n, axis=0)
        if k in snap:
            ds[rows:] = snap[k]


def read_status(path: str | Path) -> str:
    """The status a run file records ("running" if the run was killed)."""
    with open_run_file(path, "r") as f:
        return f["meta/status"][()].decode().strip()


def read_snapshots(path: str | Path, solver: str) -> list[tuple[float, dict[str, np.ndarray]]]:
    """All snapshots of one solver as (time, {"points": ..., field: ...}) pairs."""
    out = []
    with open_run_file(path, "r") as f:
        s = f[f"{solver}/snapshots"]
        times = s["time"][:]
        off = s["offset"][:]
        names = [k for k in s if k not in ("time", "offset")]
        data = {k: s[k][:] for k in names}
        for i, t in enumerate(times):
            out.append((float(t), {k: v[off[i] : off[i + 1]] for k, v in data.items()}))
    return out


def file_exists_and_opens(path: str | os.PathLike) -> bool:
    try:
        with open_run_file(path, "r", attempts=1):
            return True
    except OSError:
        return False
