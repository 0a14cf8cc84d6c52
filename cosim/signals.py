"""A motion law read from a recorded signal: one column of a CSV file against its time column.

A wavemaker driven by a measured record (a flap's stroke, a piston's position) takes the table
``signal = { file = "data/1061.csv", column = "WM_Position [m]", scale = 1.0, t_shift = 0.0,
lowpass = 0.0, ramp = 0.0 }`` (:class:`SignalSettings`; fnbem's wavemaker, and any solver's
that holds the same table). The run's time t reads the record at ``t + t_shift``::

    s(t) = scale * r(t) * f(t + t_shift)

``f`` is the column, low-passed when ``lowpass > 0`` by a Butterworth filter of order 4 run
forwards and backwards (zero phase, an 8th-order magnitude response), then interpolated by a
not-a-knot cubic spline. The spline, not linear interpolation: a wavemaker's boundary condition
needs the velocity s' and its force the acceleration s'', which a cubic spline gives
continuous, where linear interpolation gives a velocity that jumps at every sample and no
acceleration at all. ``r`` is the cosine start-up ramp of :func:`cosim.waves.ramp` over the
first ``ramp`` seconds of the run (1 throughout for ``ramp = 0``).

The file: comma-separated numbers, the time (s, increasing) in the first column. Lines starting
with ``#`` are comments; the column names are the last comment line before the data with as
many comma-separated names as the data has columns, or a first line that is not numbers.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .config import param, resolve_path, settings_class, suggest
from .errors import SettingsError

FILTER_ORDER = 4
"""Order of the Butterworth low-pass (run forwards and backwards)."""


@settings_class
class SignalSettings:
    """A recorded motion: ``scale * ramp(t) * column(t + t_shift)`` (module docstring)."""

    file: str = param("", doc="CSV file of the record, time in its first column (relative "
                      "paths from the case file's directory; recorded absolute); '' for none")
    column: str | int = param(1, doc="the column to read: its name in the file's header, or "
                              "its index (0 is the time column)")
    scale: float = param(1.0, doc="factor on the column's values (units, sign)")
    t_shift: float = param(0.0, doc="the record's time at the run's t = 0: the run at time t "
                           "reads the record at t + t_shift", unit="s")
    lowpass: float = param(0.0, doc="cut-off of the zero-phase low-pass applied to the column "
                           "before interpolation (0: none)", unit="Hz", ge=0.0)
    ramp: float = param(0.0, doc="cosine ramp of the signal from 0 at the run's t = 0 to full "
                        "at t = ramp (0: none)", unit="s", ge=0.0)

    def check(self) -> None:
        if not self.file:
            return
        path = resolve_path(self.file)
        object.__setattr__(self, "file", str(path))  # where it was read, also for the run file
        Signal(self)   # the file, the column, the time and the filter: any problem raises here


class Signal:
    """The motion law of :class:`SignalSettings`: ``signal(t) -> (s, s', s'')``.

    Parameters
    ----------
    settings : SignalSettings with a file; its ``file`` is read as an absolute path or
        relative to the current directory.

    Raises
    ------
    SettingsError
        naming the key (``file``, ``column``, ``lowpass``) for a file that is missing,
        unreadable or not numbers, a column that does not exist, a time column that does not
        increase, or a cut-off at or above the record's Nyquist frequency.
    """

    def __init__(self, settings: SignalSettings) -> None:
        from scipy.interpolate import CubicSpline

        self.settings = s = settings
        path = resolve_path(s.file)
        names, data, lines = read_csv(path)
        j = column_index(s.column, names, data.shape[1], path)
        self.column = names[j] if names else f"column {j}"
        t, f = data[:, 0], data[:, j]
        bad = np.nonzero(np.diff(t) <= 0)[0]
        if bad.size:
            i = int(bad[0])
            raise SettingsError(f"{path}, line {lines[i + 1]}: the time does not increase "
                                f"(t = {t[i + 1]:g} s after {t[i]:g} s)", key="file")
        if t.size < 4:
            raise SettingsError(f"{path} has {t.size} rows of data; a signal needs at least 4",
                                key="file")
        if s.lowpass > 0:
            f = _lowpass(t, f, s.lowpass, path)
        self.record = (float(t[0]), float(t[-1]))
        self._f = CubicSpline(t, f)
        self._df = self._f.derivative(1)
        self._ddf = self._f.derivative(2)

    @property
    def span(self) -> tuple[float, float]:
        """The run's times the record covers, s: its first and last time minus t_shift."""
        return (self.record[0] - self.settings.t_shift, self.record[1] - self.settings.t_shift)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(s, ds/dt, d2s/dt2) at the run's time t (units of the column times scale)."""
        s = self.settings
        tr = t + s.t_shift
        lo, hi = self.record
        tol = 1e-9 * max(1.0, abs(hi))
        if not lo - tol <= tr <= hi + tol:
            raise SettingsError(
                f"the run reached t = {t:.6g} s, which reads {s.file} at {tr:.6g} s, outside "
                f"its record [{lo:g}, {hi:g}] s (t_shift = {s.t_shift:g} s)", key="file")
        tr = min(max(tr, lo), hi)
        f, df, ddf = float(self._f(tr)), float(self._df(tr)), float(self._ddf(tr))
        r, dr, ddr = _ramp(t, s.ramp)
        k = s.scale
        return k * r * f, k * (dr * f + r * df), k * (ddr * f + 2.0 * dr * df + r * ddf)


def _ramp(t: float, duration: float) -> tuple[float, float, float]:
    """``(1 - cos(pi t / duration)) / 2`` for 0 < t < duration (0 before, 1 after) and its
    two derivatives (as :func:`cosim.waves.ramp`)."""
    if duration <= 0.0 or t >= duration:
        return 1.0, 0.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    a = math.pi / duration
    return 0.5 * (1.0 - math.cos(a * t)), 0.5 * a * math.sin(a * t), 0.5 * a * a * math.cos(a * t)


def _lowpass(t: np.ndarray, f: np.ndarray, cutoff: float, path: Path) -> np.ndarray:
    """Zero-phase Butterworth low-pass of f sampled evenly at times t."""
    from scipy.signal import butter, sosfiltfilt

    dt = np.diff(t)
    step = float(np.mean(dt))
    if np.max(np.abs(dt - step)) > 1e-3 * step:
        raise SettingsError(f"lowpass needs an evenly sampled record; the steps of {path} range "
                            f"from {np.min(dt):g} to {np.max(dt):g} s", key="lowpass")
    nyquist = 0.5 / step
    if cutoff >= nyquist:
        raise SettingsError(f"must be below the record's Nyquist frequency {nyquist:g} Hz "
                            f"({path} is sampled every {step:g} s), got {cutoff:g} Hz",
                            key="lowpass")
    sos = butter(FILTER_ORDER, cutoff, fs=1.0 / step, output="sos")
    pad = 3 * (2 * len(sos) + 1)
    if f.size <= pad:
        raise SettingsError(f"{path} has {f.size} rows of data; lowpass needs more than {pad}",
                            key="lowpass")
    return sosfiltfilt(sos, f)


def read_csv(path: Path, needs: str = "a signal needs the time and a value",
             ) -> tuple[list[str], np.ndarray, list[int]]:
    """The column names (empty if the file names none), the (rows, columns) numbers of a CSV
    file (module docstring) and each row's line number; SettingsError with key ``file`` for
    anything unreadable, and for a single column (the message ends with ``needs``, what the
    caller needs of the file)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SettingsError(f"no such file: {path}", key="file") from None
    except IsADirectoryError:
        raise SettingsError(f"{path} is a directory, not a CSV file", key="file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"cannot read {path} ({exc})", key="file") from None
    comments: list[str] = []
    header: list[str] = []
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line:
            continue
        if line.startswith("#"):
            if not rows:
                comments.append(line[1:].strip())
            continue
        fields = [x.strip() for x in line.split(",")]
        try:
            values = [float(x) for x in fields]
        except ValueError:
            if not rows and not header:
                header = fields
                continue
            raise SettingsError(f"{path}, line {number}: not comma-separated numbers: "
                                f"'{line[:60]}'", key="file") from None
        if rows and len(values) != len(rows[0]):
            raise SettingsError(f"{path}, line {number}: {len(values)} values, the rows before "
                                f"have {len(rows[0])}", key="file")
        if not all(math.isfinite(v) for v in values):
            raise SettingsError(f"{path}, line {number}: a value that is not finite",
                                key="file")
        rows.append(values)
        lines.append(number)
    if not rows:
        raise SettingsError(f"{path} holds no rows of numbers", key="file")
    data = np.array(rows)
    if data.shape[1] < 2:
        raise SettingsError(f"{path} has one column; {needs}", key="file")
    if not header:
        named = [c for c in comments if len(c.split(",")) == data.shape[1]]
        header = [x.strip() for x in named[-1].split(",")] if named else []
    if header and len(header) != data.shape[1]:
        raise SettingsError(f"{path}: the header names {len(header)} columns, the data has "
                            f"{data.shape[1]}", key="file")
    return header, data, lines


def column_index(column: str | int, names: list[str], count: int, path: Path) -> int:
    """The index of ``column`` (a name in ``names`` or an index 1 .. count - 1)."""
    listing = ", ".join(f"{i}: '{n}'" for i, n in enumerate(names)) if names else ""
    if isinstance(column, str):
        if column in names[1:]:
            return names.index(column)
        if names and column == names[0]:
            raise SettingsError(f"'{column}' is the time column of {path}; choose a value "
                                f"column ({listing})", key="column")
        if not names:
            raise SettingsError(f"{path} names no columns; give the column's index (1 .. "
                                f"{count - 1})", key="column")
        raise SettingsError(f"no column '{column}' in {path}; its columns are {listing}",
                            key="column", hint=suggest(column, names[1:]))
    if not 1 <= column < count:
        what = f" ({listing})" if listing else ""
        raise SettingsError(f"column {column} is out of range: {path} has value columns 1 .. "
                            f"{count - 1}{what}; 0 is the time", key="column")
    return column
