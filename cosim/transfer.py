"""Transfer operators: how one solver's interface fields become another solver's boundary data.

An exchange applies a list of operators in order to the interface the source solver provides.
Each operator maps an :class:`~cosim.interface.Interface` to a new one; the last one must deliver
the fields the destination accepts, on the destination's points. Operators that keep state
(the time integral) save and restore it with the rest of the run, so checkpoints and implicit
iterations see it.

Declared in a case file as ``transfers = [{type = "interpolate", along = "x"}, ...]``.
"""

from __future__ import annotations

import abc
import functools
from typing import Any, ClassVar, Literal

import numpy as np

from .config import build_settings, param, settings_class
from .errors import CouplingError, SettingsError
from .interface import Interface
from .registry import Registry

transfers = Registry("transfer operator")


class Transfer(abc.ABC):
    """A step of an exchange. Subclasses declare ``Settings`` and implement :meth:`apply`."""

    Settings: ClassVar[type]
    type_name: ClassVar[str]

    def __init__(self, settings: Any) -> None:
        self.settings = settings

    @abc.abstractmethod
    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        """Map ``data`` (at time ``t``, s) to a new interface; ``target`` is the destination's
        current interface (its points and normals)."""

    def save_state(self) -> dict[str, Any]:
        return {}

    def restore_state(self, state: dict[str, Any]) -> None:
        pass

    def diagnostics(self) -> dict[str, float]:
        """Scalars recorded in /coupling at every output time (e.g. the mean removed)."""
        return {}


def make_transfer(table: dict[str, Any], key: str) -> Transfer:
    """Build an operator from its case-file table ``{type = "...", ...}``."""
    if not isinstance(table, dict):
        raise SettingsError('expected a table like {type = "interpolate"}', key=key)
    table = dict(table)
    if "type" not in table:
        raise SettingsError(f"missing 'type'; allowed: {', '.join(transfers.names())}", key=key)
    cls = transfers.get(table.pop("type"), key=f"{key}.type")
    return cls(build_settings(cls.Settings, table, key))


def _pick(fields: dict[str, np.ndarray], names: tuple[str, ...], what: str) -> list[str]:
    if not names:
        return list(fields)
    missing = [n for n in names if n not in fields]
    if missing:
        raise CouplingError(
            f"{what}: field(s) {', '.join(missing)} not in the incoming interface, which has "
            f"{', '.join(sorted(fields)) or 'none'}"
        )
    return list(names)


def _coordinate(points: np.ndarray, along: str) -> np.ndarray:
    if along == "x":
        return points[:, 0]
    if along == "z":
        return points[:, 1]
    seg = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


# ---------------------------------------------------------------------------------------------
@settings_class
class InterpolateSettings:
    along: Literal["x", "z", "arclength", "polyline"] = param(
        "x",
        doc="coordinate used to parametrise both point sets (arclength: along each polyline "
        "from its first point; polyline: each target point takes the value at its nearest "
        "point on the source's polyline, for boundaries with vertical parts)",
    )
    fields: tuple[str, ...] = param((), doc="fields to carry (default: all)")
    outside: Literal["constant", "linear", "error"] = param(
        "constant", doc="target points outside the source range: hold the end value, "
        "continue the end segment's slope, or fail"
    )
    tolerance: float = param(
        1e-9, ge=0.0, unit="m", doc="how far outside the source range still counts as inside"
    )
    offset: float = param(
        0.0, unit="m", doc="added to the source's x to put it in the target's frame (e.g. "
        "the window's x0 for a patch whose x is 0 at its left side)"
    )


def _interp_line(xt: np.ndarray, xs: np.ndarray, fs: np.ndarray, outside: str) -> np.ndarray:
    """Piecewise-linear f(xt) from the samples (xs increasing, fs); beyond the ends held
    (``outside = "constant"``) or continued with the end segment's slope ("linear")."""
    out = np.interp(xt, xs, fs)
    if outside == "linear" and xs.size > 1:
        lo, hi = xt < xs[0], xt > xs[-1]
        out[lo] = fs[0] + (xt[lo] - xs[0]) * (fs[1] - fs[0]) / (xs[1] - xs[0])
        out[hi] = fs[-1] + (xt[hi] - xs[-1]) * (fs[-1] - fs[-2]) / (xs[-1] - xs[-2])
    return out


def polyline_weights(src: np.ndarray, pts: np.ndarray, outside: str = "constant"):
    """Where the points ``pts`` (m, 2) fall on the polyline through ``src`` (n >= 2, 2) in its
    order: for each point the segment j of its nearest point on the polyline (the first of
    equally near ones), the parameter tau along it (0 at src[j], 1 at src[j + 1]) and the
    distance beyond the polyline's ends along its end segments (0 inside; m).

    A value on the polyline is then ``(1 - tau) f[j] + tau f[j + 1]``: exact for a field linear
    along each segment. A point whose nearest point is an end of the polyline gets tau clamped
    to that end (``outside = "constant"``) or unclamped (``"linear"``: the end segment's slope
    continued, e.g. up a vertical side above its highest source point).
    """
    a, b = src[:-1], src[1:]
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    len2 = np.where(len2 > 0.0, len2, 1.0)          # a repeated point: a segment of length 0
    rel = pts[:, None, :] - a[None, :, :]           # (m, n - 1, 2)
    tau = np.einsum("mij,ij->mi", rel, ab) / len2
    near = rel - np.clip(tau, 0.0, 1.0)[..., None] * ab
    j = np.argmin(np.einsum("mij,mij->mi", near, near), axis=1)
    t = tau[np.arange(pts.shape[0]), j]
    last = src.shape[0] - 2
    beyond = np.where((j == 0) & (t < 0.0), -t, np.where((j == last) & (t > 1.0), t - 1.0, 0.0))
    beyond = beyond * np.sqrt(len2[j])
    if outside == "linear":
        t = np.where((j == 0) & (t < 0.0), t, np.where((j == last) & (t > 1.0), t,
                                                        np.clip(t, 0.0, 1.0)))
    else:
        t = np.clip(t, 0.0, 1.0)
    return j, t, beyond


@transfers.register("interpolate")
class Interpolate(Transfer):
    """Piecewise-linear interpolation from the source points to the destination's points along a
    coordinate (x for a horizontal matching line; source points sorted by it), or onto the
    source's polyline (``along = "polyline"``: sides and bottom of a window, in the source's
    order). Source points where a carried field is not finite (e.g. a patch's dry side points)
    are left out."""

    Settings = InterpolateSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        names = _pick(data.fields, s.fields, "interpolate")
        keep = np.ones(data.size, dtype=bool)
        for name in names:
            keep &= np.isfinite(data.fields[name])
        need = 2 if s.along == "polyline" else 1
        if keep.sum() < need:
            raise CouplingError(f"interpolate: {int(keep.sum())} source point(s) with finite "
                                f"{', '.join(names)}; at least {need} needed")
        src = data.points[keep] + np.array([s.offset, 0.0])
        if s.along == "polyline":
            j, tau, beyond = polyline_weights(src, target.points, s.outside)
            if s.outside == "error" and beyond.max() > s.tolerance:
                raise CouplingError(
                    f"interpolate: a destination point lies {beyond.max():.6g} m beyond the "
                    "ends of the source's polyline")
            out = {}
            for name in names:
                f = data.fields[name][keep]
                out[name] = (1.0 - tau) * f[j] + tau * f[j + 1]
            return Interface(target.points.copy(), target.normals.copy(), out, t)
        xs = _coordinate(src, s.along)
        xt = _coordinate(target.points, s.along)
        order = np.argsort(xs, kind="stable")
        xs = xs[order]
        if s.outside == "error":
            tol = s.tolerance
            if xt.min() < xs[0] - tol or xt.max() > xs[-1] + tol:
                raise CouplingError(
                    f"interpolate: destination points span [{xt.min():.6g}, {xt.max():.6g}] m, "
                    f"outside the source range [{xs[0]:.6g}, {xs[-1]:.6g}] m"
                )
        out = {
            name: _interp_line(xt, xs, data.fields[name][keep][order], s.outside)
            for name in names
        }
        return Interface(target.points.copy(), target.normals.copy(), out, t)


# ---------------------------------------------------------------------------------------------
@settings_class
class RunningAverageSettings:
    window: int = param(5, ge=1, doc="number of points in the centred window (odd)")
    fields: tuple[str, ...] = param((), doc="fields to smooth (default: all); others pass")
    ends: Literal["shrink", "none"] = param(
        "shrink",
        doc="near the ends: shrink the window symmetrically (keeps linear data exact), "
        "or leave the end points unsmoothed",
    )
    along: Literal["x", "z", "arclength"] = param("x", doc="order of the points")

    def check(self) -> None:
        if self.window % 2 == 0:
            raise SettingsError(f"must be odd, got {self.window}", key="window")


def running_average(values: np.ndarray, window: int, ends: str = "shrink") -> np.ndarray:
    """Centred moving average of ``values`` over ``window`` points.

    Point i averages ``values[i-m : i+m+1]`` with m = window // 2; within m points of an end the
    half-width shrinks to the distance to that end (``ends="shrink"``, so constants and linear
    data pass unchanged and the end values stay where they are) or the point is left as it is
    (``ends="none"``).
    """
    v = np.asarray(values, dtype=float)
    n = v.size
    m = window // 2
    if m == 0 or n == 0:
        return v.copy()
    c = np.concatenate([[0.0], np.cumsum(v)])
    i = np.arange(n)
    half = np.minimum(m, np.minimum(i, n - 1 - i))
    out = (c[i + half + 1] - c[i - half]) / (2 * half + 1)
    if ends == "none":
        edge = (i < m) | (i > n - 1 - m)
        out[edge] = v[edge]
    return out


@transfers.register("running_average")
class RunningAverage(Transfer):
    """Spatial running average (the seed paper's smoothing of the noisy MPS-derived potential)."""

    Settings = RunningAverageSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        order = np.argsort(_coordinate(data.points, s.along), kind="stable")
        out = dict(data.fields)
        for name in _pick(data.fields, s.fields, "running_average"):
            smoothed = np.empty_like(data.fields[name])
            smoothed[order] = running_average(data.fields[name][order], s.window, s.ends)
            out[name] = smoothed
        return data.replace(fields=out, time=t)


# ---------------------------------------------------------------------------------------------
@settings_class
class LowpassSettings:
    cutoff: float = param(doc="shortest wavelength kept whole", unit="m", gt=0)
    fields: tuple[str, ...] = param((), doc="fields to filter (default: all); others pass")
    along: Literal["x", "z", "arclength"] = param("x", doc="coordinate of the points")
    stop: float = param(0.0, doc="0: sharp truncation at cutoff; 0 < stop < cutoff: weights "
                        "fall as cos^2 in wavenumber from 1 at cutoff to 0 at this wavelength "
                        "(a smooth taper: the filter's kernel is then local instead of ringing "
                        "at the cutoff over the whole line)", unit="m", ge=0)

    def check(self) -> None:
        if self.stop >= self.cutoff:
            raise SettingsError(f"stop {self.stop} m must be below cutoff {self.cutoff} m "
                                "(or 0 for a sharp cutoff)", key="stop")


def cosine_lowpass(s: np.ndarray, values: np.ndarray, cutoff: float,
                   stop: float = 0.0) -> np.ndarray:
    """Least-squares projection of ``values(s)`` onto ``cos(n pi (s - a)/(b - a))`` for every n
    whose wavelength ``2 (b - a)/n`` is >= ``cutoff``; [a, b] is the range of s widened by half
    the mean spacing at each end (for cell-centred samples on a uniform grid the basis is then
    the orthogonal DCT-II one and the projection is exact truncation of the cosine series).

    With ``0 < stop < cutoff`` the projection extends to wavelength ``stop`` and the
    coefficient of wavenumber k is weighted by ``cos^2(pi/2 (k - k_c)/(k_s - k_c))`` between
    ``k_c = 2 pi/cutoff`` and ``k_s = 2 pi/stop`` (1 above cutoff, 0 below stop). A sharp
    truncation of a localised bump rings at the cutoff wavelength with a 1/distance decay over
    the whole line; the taper's kernel decays within a few ``1/(k_s - k_c)``.

    Cosines have zero slope at both ends, the natural basis on a line between two walls; the
    mean (n = 0) always passes, so a spatially uniform drift is not touched.
    """
    v = np.asarray(values, dtype=float)
    n = v.size
    if n < 3:
        return v.copy()
    s = np.ascontiguousarray(s, dtype=float)
    return _lowpass_matrix(s.tobytes(), float(cutoff), float(stop)) @ v


@functools.lru_cache(maxsize=16)
def _lowpass_matrix(s_bytes: bytes, cutoff: float, stop: float) -> np.ndarray:
    """The (n, n) matrix of :func:`cosine_lowpass` for the points s (cached: a coupling
    filters on the same points every step; the matching row moves vertically only)."""
    s = np.frombuffer(s_bytes, dtype=float)
    n = s.size
    h = (s.max() - s.min()) / (n - 1)
    a, b = s.min() - 0.5 * h, s.max() + 0.5 * h
    shortest = stop if 0.0 < stop < cutoff else cutoff
    nmax = min(int(np.floor(2.0 * (b - a) / shortest + 1e-9)), n - 1)
    modes = np.arange(nmax + 1)
    basis = np.cos(np.pi * np.outer(s - a, modes) / (b - a))
    project = np.linalg.pinv(basis)  # least-squares coefficients of the modes
    if shortest < cutoff:
        k = np.pi * modes / (b - a)
        kc, ks = 2.0 * np.pi / cutoff, 2.0 * np.pi / stop
        frac = np.clip((k - kc) / (ks - kc), 0.0, 1.0)
        project = (np.cos(0.5 * np.pi * frac) ** 2)[:, None] * project
    out = basis @ project
    out.setflags(write=False)
    return out


@transfers.register("lowpass")
class Lowpass(Transfer):
    """Spatial low-pass filter: cosine-series truncation at a wavelength (see
    :func:`cosine_lowpass`). Removes the particle-scale part of a field (e.g. the MPS-derived
    potential, or the velocity handed back to the particles) that a running average of a few
    points only damps; the hybrid MPS–BEM exchange is unstable at wavelengths of a few dp
    without it (cases/wave_channel/README.md)."""

    Settings = LowpassSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        st = self.settings
        coord = _coordinate(data.points, st.along)
        out = dict(data.fields)
        for name in _pick(data.fields, st.fields, "lowpass"):
            out[name] = cosine_lowpass(coord, data.fields[name], st.cutoff, st.stop)
        return data.replace(fields=out, time=t)


# ---------------------------------------------------------------------------------------------
@settings_class
class CombineSettings:
    out: str = param(doc="name of the new field")
    terms: dict[str, float] = param(doc="field name -> coefficient, e.g. {p = 0.001, z = 9.81}")
    constant: float = param(0.0, doc="added to the sum")

    def check(self) -> None:
        if not self.terms:
            raise SettingsError("needs at least one field", key="terms")


@transfers.register("combine")
class Combine(Transfer):
    """A new field ``out = constant + sum_k c_k f_k`` (e.g. the dynamic pressure head
    ``P/rho + g z`` of the seed paper's eq. 13); the incoming fields are kept."""

    Settings = CombineSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        names = _pick(data.fields, tuple(s.terms), "combine")
        total = np.full(data.size, s.constant)
        for name in names:
            total = total + s.terms[name] * data.fields[name]
        return data.replace(fields={**data.fields, s.out: total}, time=t)


# ---------------------------------------------------------------------------------------------
@settings_class
class RestoreSettings:
    field: str = param(doc="field the restoring term is added to (e.g. the head q, m^2/s^2)")
    strength: tuple[tuple[float, float], ...] = param(
        doc="(x, c) points: the coefficient c(x), piecewise linear in x and held beyond the "
        "first and last points, in units of `field` per unit of `by` (m/s^2 for a head per "
        "metre of height); one point for a uniform c")
    level: float = param(doc="the rest value of `by` (for a matching row: its line, -d), m")
    by: str = param("z", doc="the displacement field (for a matching row: its height z)")

    def check(self) -> None:
        if not self.strength:
            raise SettingsError("needs at least one (x, c) point", key="strength")
        xs = [pt[0] for pt in self.strength]
        if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
            raise SettingsError(f"the x of the points must increase, got {xs}", key="strength")


@transfers.register("restore")
class Restore(Transfer):
    """A restoring term ``field += c(x) (by - level)`` with a coefficient that may vary along x.

    For the hybrid's matching row: a held deformation of the row has no restoring force in the
    exact problem, so a small static bias of the particle head makes it grow (the slow mode,
    cases/wave_channel/README.md); a term c zeta in the head restores it, but at
    the wave's frequency it also lengthens the coupled wave (by 2.5 % at c = 1 m/s^2 for the
    seed paper's case (b), the two-layer model of ``cosim_validation/mps_layer.py``). Where
    the bias is largest (under a plunger) c can be kept high and elsewhere low. Measured from
    the rest level (not from z = 0, as a ``combine`` coefficient on z would), so that a c
    that varies along x adds no head where the row is at rest."""

    Settings = RestoreSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        name, by = _pick(data.fields, (s.field, s.by), "restore")
        pts = np.asarray(s.strength, dtype=float)
        c = np.interp(data.points[:, 0], pts[:, 0], pts[:, 1])
        values = data.fields[name] + c * (data.fields[by] - s.level)
        return data.replace(fields={**data.fields, name: values}, time=t)


# ---------------------------------------------------------------------------------------------
@settings_class
class TimeIntegralSettings:
    field: str = param(doc="integrand")
    out: str = param(doc="name of the integrated field")
    scale: float = param(1.0, doc="factor on the integral (-1 for phi = -int (P/rho + g z) dt)")
    initial: float = param(0.0, doc="value of the integral at the first call")
    start: Literal["initial", "target"] = param(
        "initial", doc="the integral's value at the first call: `initial`, or the "
        "destination's own current `out` at the same points (after an interpolate; e.g. a "
        "window's phi at the start of a wave)")
    method: Literal["trapezoid", "left", "right"] = param(
        "trapezoid", doc="quadrature of each step: trapezoid (2nd order), left or right point"
    )


@transfers.register("time_integral")
class TimeIntegral(Transfer):
    """Running time integral ``out(t) = initial + scale * int_{t0}^{t} f dt'`` of a field.

    Stateful. The integral is advanced from the last *accepted* time: a repeated call at the same
    time (an implicit iteration) recomputes the step instead of adding it twice; a call at a later
    time first accepts the previous call. The state is part of every checkpoint.
    """

    Settings = TimeIntegralSettings

    def __init__(self, settings: Any) -> None:
        super().__init__(settings)
        self._a: tuple[float, np.ndarray, np.ndarray] | None = None  # accepted (t, I, f)
        self._b: tuple[float, np.ndarray, np.ndarray] | None = None  # latest (t, I, f)

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        f = np.array(data.fields[_pick(data.fields, (s.field,), "time_integral")[0]])
        if self._b is None:
            value = np.full(f.shape, s.initial)
            if s.start == "target":
                if s.out not in target.fields or target.size != f.size:
                    raise CouplingError(
                        f"time_integral: start = 'target' needs the destination's '{s.out}' at "
                        f"the {f.size} points of the data (an interpolate before it); the "
                        f"destination has {target.size} points with "
                        f"{', '.join(sorted(target.fields)) or 'no fields'}")
                value = np.array(target.fields[s.out], dtype=float)
            self._a = self._b = (t, value, f)
        else:
            if t > self._b[0]:
                self._a = self._b
            ta, ia, fa = self._a
            if f.shape != fa.shape:
                raise CouplingError(
                    f"time_integral: field '{s.field}' changed size from {fa.size} to {f.size}"
                )
            h = t - ta
            if h < 0:
                raise CouplingError(f"time_integral: time went back from {ta} to {t}")
            if s.method == "trapezoid":
                inc = 0.5 * h * (fa + f)
            elif s.method == "left":
                inc = h * fa
            else:
                inc = h * f
            value = ia + s.scale * inc
            self._b = (t, value, f)
        return data.replace(fields={**data.fields, s.out: self._b[1].copy()}, time=t)

    def save_state(self) -> dict[str, Any]:
        if self._b is None:
            return {}
        (ta, ia, fa), (tb, ib, fb) = self._a, self._b
        return {
            "t_a": ta,
            "I_a": ia.copy(),
            "f_a": fa.copy(),
            "t_b": tb,
            "I_b": ib.copy(),
            "f_b": fb.copy(),
        }

    def restore_state(self, state: dict[str, Any]) -> None:
        if not state:
            self._a = self._b = None
            return
        self._a = (float(state["t_a"]), np.array(state["I_a"]), np.array(state["f_a"]))
        self._b = (float(state["t_b"]), np.array(state["I_b"]), np.array(state["f_b"]))

    def diagnostics(self) -> dict[str, float]:
        if self._b is None:
            return {}
        return {f"{self.settings.out}_mean": float(np.mean(self._b[1]))}


# ---------------------------------------------------------------------------------------------
@settings_class
class RemoveMeanSettings:
    field: str = param(doc="field whose spatial mean is removed")


@transfers.register("remove_mean")
class RemoveMean(Transfer):
    """Subtract the spatial mean of a field (a gauge choice for phi: a uniform drift carries no
    velocity). Off unless declared; the removed mean is recorded in /coupling."""

    Settings = RemoveMeanSettings

    def __init__(self, settings: Any) -> None:
        super().__init__(settings)
        self._removed = 0.0

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        name = self.settings.field
        values = data.fields[_pick(data.fields, (name,), "remove_mean")[0]]
        self._removed = float(np.mean(values))
        return data.replace(fields={**data.fields, name: values - self._removed}, time=t)

    def diagnostics(self) -> dict[str, float]:
        return {f"{self.settings.field}_mean_removed": self._removed}


# ---------------------------------------------------------------------------------------------
@settings_class
class SelectSettings:
    fields: tuple[str, ...] = param(doc="fields to keep", min_len=1)
    rename: dict[str, str] = param({}, doc="old name -> new name, applied after selecting")


@transfers.register("select")
class Select(Transfer):
    """Keep some fields and optionally rename them."""

    Settings = SelectSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        names = _pick(data.fields, s.fields, "select")
        return data.replace(fields={s.rename.get(n, n): data.fields[n] for n in names}, time=t)


@settings_class
class ScaleSettings:
    field: str = param(doc="field to scale")
    factor: float = param(doc="multiplier")
    out: str = param("", doc="name of the result (default: overwrite the field)")


@transfers.register("scale")
class Scale(Transfer):
    """``out = factor * field`` (e.g. a sign change between normal conventions)."""

    Settings = ScaleSettings

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        s = self.settings
        values = data.fields[_pick(data.fields, (s.field,), "scale")[0]]
        return data.replace(fields={**data.fields, (s.out or s.field): s.factor * values}, time=t)


# ---------------------------------------------------------------------------------------------
@settings_class
class RelaxSettings:
    omega: float = param(0.5, gt=0.0, le=1.0, doc="weight of the new data")
    fields: tuple[str, ...] = param((), doc="fields to relax (default: all)")


@transfers.register("relax")
class Relax(Transfer):
    """Under-relaxation in time: ``out = (1 - omega) out_prev + omega in``.

    Stabilises an explicit Dirichlet-Neumann exchange whose loop gain has modulus above one
    (e.g. added-mass effects of a confined particle region): the gain G becomes
    ``1 - omega + omega G``. Costs a lag of about ``dt (1 - omega) / omega``. Stateful: a
    repeated call at the same time (an implicit iteration) relaxes against the same previous
    output.
    """

    Settings = RelaxSettings

    def __init__(self, settings: Any) -> None:
        super().__init__(settings)
        self._prev: dict[str, np.ndarray] | None = None  # output accepted before time _t
        self._last: tuple[float, dict[str, np.ndarray]] | None = None

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        names = _pick(data.fields, self.settings.fields, "relax")
        if self._last is not None and t > self._last[0]:
            self._prev = self._last[1]
        out = dict(data.fields)
        if self._prev is not None:
            w = self.settings.omega
            for k in names:
                if self._prev[k].shape != data.fields[k].shape:
                    raise CouplingError(f"relax: field '{k}' changed size")
                out[k] = (1.0 - w) * self._prev[k] + w * data.fields[k]
        self._last = (t, {k: np.array(out[k]) for k in names})
        return data.replace(fields=out, time=t)

    def save_state(self) -> dict[str, Any]:
        st: dict[str, Any] = {}
        if self._prev is not None:
            st.update({f"prev:{k}": v.copy() for k, v in self._prev.items()})
        if self._last is not None:
            st["t_last"] = self._last[0]
            st.update({f"last:{k}": v.copy() for k, v in self._last[1].items()})
        return st

    def restore_state(self, state: dict[str, Any]) -> None:
        prev = {k[5:]: np.array(v) for k, v in state.items() if k.startswith("prev:")}
        last = {k[5:]: np.array(v) for k, v in state.items() if k.startswith("last:")}
        self._prev = prev or None
        self._last = (float(state["t_last"]), last) if "t_last" in state else None
