"""FNBEMSolver: the fully nonlinear 2D BEM numerical wave tank (Grilli-type).

Potential flow, Laplace's equation for phi in the moving fluid domain, solved at every stage by
the shared BEM kernel on the whole boundary. Free-surface nodes move with the fluid
(mixed Eulerian-Lagrangian update, Longuet-Higgins & Cokelet 1976; Grilli, Skourup &
Svendsen 1989)::

    Dx/Dt = grad phi,        Dphi/Dt = -g z + |grad phi|^2 / 2        (p = 0 on the surface)

integrated by the classical fourth-order Runge-Kutta scheme (four boundary-value problems per
step). An absorbing beach adds ``-nu(x) phi`` and ``-nu(x) z`` to the two equations. The
wavemaker (piston, flap or plunger box) and the end walls are Neumann boundaries with the
body's normal velocity.

With a window (``[window]``) the rectangle [x0, x1] x [-d, free surface] is cut out of the
fluid: its sides and bottom are the Dirichlet boundary ``window`` (phi from set_interface),
and the free-surface end nodes on its sides move vertically only (semi-Lagrangian), by the
kinematic condition of a node at fixed x::

    d eta/dt = w - u eta_x

with eta_x the free surface's one-sided three-point difference at the end; their phi is the
window's at the sides' top nodes (the same points).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from cosim import Boundary as CBoundary
from cosim import Interface, SettingsError, Solver, SolverDiverged
from cosim.signals import Signal
from cosim.solver import Estimate, Extent, Geometry, RecordedInput

from . import _bem, _kernels, initial
from .bvp import (
    LinearSolver,
    SolveFailed,
    dirichlet_corners,
    segment_velocity,
    solve,
    surface_velocity,
)
from .geometry import ROTATE, TRANSLATE, WINDOW_SEGMENTS, Boundary, Tank, d2_dt2, d_dt
from .monitors import gauge, kinetic_energy, potential_moment, segment_force, volume
from .settings import Settings


@dataclass
class Stage:
    """The solved boundary-value problem at one (t, free surface)."""

    t: float
    bnd: Boundary
    phi: np.ndarray  # (N,) on the boundary
    q: np.ndarray  # (N,) outward normal derivative
    vel: np.ndarray  # (2, n_fs) free-surface velocity, left to right
    G: np.ndarray
    H: np.ndarray


def lhc_smooth(f: np.ndarray) -> np.ndarray:
    """Five-point smoothing of Longuet-Higgins & Cokelet (1976) on interior nodes::

        f_j <- (-f_{j-2} + 4 f_{j-1} + 10 f_j + 4 f_{j+1} - f_{j+2}) / 16

    It leaves polynomials up to cubic unchanged (on even spacing) and removes the sawtooth
    mode; the two nodes at each end are left alone."""
    out = f.copy()
    out[2:-2] = (-f[:-4] + 4 * f[1:-3] + 10 * f[2:-2] + 4 * f[3:-1] - f[4:]) / 16.0
    return out


def along_side(zg: np.ndarray, fg: np.ndarray, zc: np.ndarray) -> np.ndarray:
    """Values fg given at heights zg on a vertical side at heights zc: linear interpolation
    between the given points, linear extrapolation above the highest and below the lowest
    (a node at a given height takes its value exactly)."""
    o = np.argsort(zg)
    zg, fg = zg[o], fg[o]
    out = np.interp(zc, zg, fg)
    above, below = zc > zg[-1], zc < zg[0]
    if above.any():
        out[above] = fg[-1] + (fg[-1] - fg[-2]) / (zg[-1] - zg[-2]) * (zc[above] - zg[-1])
    if below.any():
        out[below] = fg[0] + (fg[1] - fg[0]) / (zg[1] - zg[0]) * (zc[below] - zg[0])
    return out


class FNBEMSolver(Solver):
    """Fully nonlinear BEM wave tank; also the upper region of a hybrid (bottom='matching').

    Boundaries: ``matching`` (only with ``bottom = "matching"``) provides phi, u_x, u_z at its
    nodes and accepts u_z (global vertical velocity; dphi/dn = -u_z for the outward normal
    (0, -1)). ``window`` (only with a ``[window]``) provides phi, u_n, u_t, u_x, u_z at its
    nodes and accepts phi there (:meth:`get_interface`).
    """

    Settings = Settings
    version = "0.1"

    def __init__(self, settings: Settings, name: str = "") -> None:
        super().__init__(settings, name)
        self.tank = Tank(settings)
        self.lin = LinearSolver(settings.linear_solver)
        self.x = self.z = self.phi = None
        self.steps = 0
        self._stage: Stage | None = None
        # matching line: dphi/dn last set (_matching_qn) and in effect at self.time (_q0)
        self._matching_qn = (np.zeros(settings.mesh.bottom + 1)
                             if settings.bottom == "matching" else None)
        self._matching_q0 = None if self._matching_qn is None else self._matching_qn.copy()
        # window: phi last set and in effect at self.time, and the volume that has left the
        # fluid through it since the start
        w = settings.window
        n_window = 2 * (w.sides + 1) + w.bottom + 1 if w.on else 0
        self._window_phi = np.zeros(n_window) if w.on else None
        self._window_phi0 = None if self._window_phi is None else self._window_phi.copy()
        self._window_z = self._window_z0 = None  # heights of the points phi was given at
        self._outflow = 0.0
        self._step = (0.0, 1.0)  # (start, length) of the advance being taken
        self._in_advance = False
        self.refs = {}

    # --- before a run ----------------------------------------------------------------------
    # Dense (N, N) float64 matrices at the peak of a step (G, H, the system, its LU, phi_t's
    # solve): peak RSS slope between demo.toml's upper mesh times 8 and 12 (2,110 and 3,162
    # nodes), 41 B per N^2.
    DENSE_MATRICES = 5

    @classmethod
    def geometry(cls, settings: Settings) -> Geometry:
        """The tank x in [0, length] above z = -depth (or above the matching line z =
        -matching_depth, whose nodes are spaced evenly), the window, its gauges and the
        plunger's bottom."""
        s, m = settings, settings.mesh
        hb = s.bottom_depth
        key = "matching_depth" if s.bottom == "matching" else "depth"
        edges = {"x1": ("length", s.length), "z0": (key, hb)}
        domain = Extent("the tank", (0.0, s.length), (-hb, math.inf), edges)
        bounds = {}
        if s.bottom == "matching":
            bounds["matching"] = Extent("the matching line", (0.0, s.length), (-hb, -hb),
                                        {**edges, "z1": (key, hb)},
                                        points=tuple(np.linspace(0.0, s.length, m.bottom + 1)))
        w = s.window
        if w.on:
            bounds["window"] = Extent("the window", (w.x0, w.x1), (-w.depth, 0.0),
                                      {"x0": ("window.x0", w.x0), "x1": ("window.x1", w.x1),
                                       "z0": ("window.depth", w.depth)})
        inside = [Extent("the gauge", (x, x), (-math.inf, math.inf),
                         {"x0": (f"output.gauges[{i}]", x), "x1": (f"output.gauges[{i}]", x)})
                  for i, x in enumerate(s.output.gauges)]
        wm = s.wavemaker
        if wm.kind == "plunger":
            inside.append(Extent(
                "the plunger's bottom at its lowest (draft + amplitude)", (0.0, wm.width),
                (-wm.draft - wm.amplitude, -wm.draft + wm.amplitude),
                {"x1": ("wavemaker.width", wm.width), "z0": ("wavemaker.draft", wm.draft)}))
        shortest = min(s.length / m.free_surface, s.length / m.bottom,
                       hb / m.walls / m.wall_grading)
        if w.on:
            shortest = min(shortest, (w.x1 - w.x0) / w.bottom, w.depth / w.sides)
        return Geometry(shortest, domain, bounds, tuple(inside))

    @classmethod
    def estimate(cls, settings: Settings) -> Estimate:
        """Elements of the boundary at rest; :attr:`DENSE_MATRICES` dense (N, N) matrices."""
        tank = Tank(settings)
        x = tank.rest_surface_x(0.0)
        z = np.zeros_like(x)
        tank.snap_ends(0.0, x, z)
        bnd = tank.boundary(0.0, x, z)
        n = bnd.nodes.shape[0]
        return Estimate(len(bnd.elements), "elements", cls.DENSE_MATRICES * 8.0 * n * n)

    @classmethod
    def recorded_inputs(cls, settings: Settings) -> tuple[RecordedInput, ...]:
        """The wavemaker's recorded signal, if it has one, and the run's times it covers."""
        sig = settings.wavemaker.signal
        if not sig.file or settings.wavemaker.kind == "none":
            return ()
        return (RecordedInput(f"the wavemaker signal {sig.file}", Signal(sig).span,
                              "wavemaker.signal.file"),)

    # --- lifecycle -------------------------------------------------------------------------
    def initialize(self, t0: float) -> None:
        x = self.tank.rest_surface_x(t0)
        z, phi = self._initial_surface(x)
        self.tank.snap_ends(t0, x, z)
        self.x, self.z, self.phi = x, z, phi
        self.time = float(t0)
        self.steps = 0
        self._outflow = 0.0
        if self._window_phi is not None:
            bnd = self.tank.boundary(t0, x, z)
            self._window_z = bnd.nodes[bnd.window_nodes, 1].copy()
            self._window_z0 = self._window_z.copy()
            if self.settings.initial.kind == "standing":   # phi = 0 at the crest
                nodes = bnd.nodes[bnd.window_nodes]
                self._window_phi = self._standing_flat_phi(nodes[:, 0], nodes[:, 1])
                self._window_phi0 = self._window_phi.copy()
        self._stage = None
        st = self._current()
        still = self.tank.boundary(t0, x, np.zeros_like(z), self._matching_qn)
        self.refs = {
            "volume0": volume(st.bnd),
            "moment_rest": potential_moment(still),
            "spacing0": float(np.mean(self._spacings(x, np.zeros_like(x), dx_only=True))),
        }
        self.refs["energy0"] = self._energy(st)[2]

    def _initial_surface(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """eta and phi at the start on the free-surface nodes x (solvers.fnbem.initial)."""
        s, ini = self.settings, self.settings.initial
        if ini.kind == "standing":
            if ini.phase == "flat":
                return np.zeros_like(x), self._standing_flat_phi(x, np.zeros_like(x))
            k = ini.mode * math.pi / s.length
            return ini.amplitude * np.cos(k * x), np.zeros_like(x)
        if ini.kind == "solitary":
            return initial.solitary(x, ini.height, ini.x0, s.depth, s.gravity)
        if ini.kind == "file":
            try:
                return initial.from_file(Path(ini.file), x)
            except SettingsError as exc:
                raise exc.with_prefix("initial") from None
        return np.zeros_like(x), np.zeros_like(x)

    def _standing_flat_phi(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """phi (m^2/s) of the linear standing wave at the points (x, z) at its flat phase,
        ``(g a / omega) cos(k x) cosh(k (z + h)) / cosh(k h)`` (``initial.phase = "flat"``;
        0 at the crest)."""
        s, ini = self.settings, self.settings.initial
        if ini.phase != "flat":
            return np.zeros_like(x)
        k = ini.mode * math.pi / s.length
        omega = math.sqrt(s.gravity * k * math.tanh(k * s.depth))
        return (s.gravity * ini.amplitude / omega * np.cos(k * x)
                * np.cosh(k * (z + s.depth)) / math.cosh(k * s.depth))

    def finalize(self) -> None:
        self._stage = None

    # --- physics ---------------------------------------------------------------------------
    def _nu(self, x: np.ndarray) -> np.ndarray:
        b = self.settings.beach
        if b.x_end <= b.x_start or b.strength == 0.0:
            return np.zeros_like(x)
        r = np.clip((x - b.x_start) / (b.x_end - b.x_start), 0.0, 1.0)
        return b.strength * r * r

    def _solve_stage(self, t: float, x, z, phi_fs, fresh: bool) -> Stage:
        bnd = self.tank.boundary(t, x, z, self._matching_at(t))
        phi_d = np.zeros(bnd.nodes.shape[0])
        phi_d[bnd.fs_nodes] = phi_fs
        if self._window_phi is not None:
            self._window_data(bnd, phi_d, self._window_on(bnd, t))
        # intermediate RK stages (not fresh) need no G, H afterwards: build A over H
        phi, q, G, H = solve(bnd, phi_d, bnd.qn, self.lin, fresh=fresh, keep=fresh)
        vel = surface_velocity(bnd, phi, q)
        return Stage(t, bnd, phi, q, vel, G, H)

    def _matching_at(self, t: float) -> np.ndarray | None:
        """dphi/dn on the matching line at time t: the value last set ('hold'), or, inside an
        advance from T0 over DT, linear from the value at T0 to the value set, which belongs
        to T0 + DT ('linear')."""
        if self._matching_qn is None or self.settings.matching_in_time == "hold":
            return self._matching_qn
        if not self._in_advance:
            return self._matching_q0
        t0, dt = self._step
        r = min(max((t - t0) / dt, 0.0), 1.0)
        return self._matching_q0 + r * (self._matching_qn - self._matching_q0)

    def _window_data(self, bnd: Boundary, phi_d: np.ndarray, window_phi: np.ndarray) -> None:
        """Window phi into phi_d (boundary order). The free-surface end nodes on the window's
        sides take the phi of the sides' top nodes, the same points: the window's data own
        the corner, so that phi is continuous there."""
        phi_d[bnd.window_nodes] = window_phi
        fs = bnd.fs_nodes
        k = self.tank.n_left
        phi_d[fs[k]] = phi_d[bnd.segment("window_right").start]
        phi_d[fs[k - 1]] = phi_d[bnd.segment("window_left").stop - 1]

    def _window_sides(self) -> tuple[slice, slice, slice]:
        """Slices of the window's nodes (boundary order): right side, bottom, left side."""
        w = self.settings.window
        n = w.sides + 1
        return slice(0, n), slice(n, n + w.bottom + 1), slice(n + w.bottom + 1, None)

    def _window_map(self, zg: np.ndarray, fg: np.ndarray, zc: np.ndarray) -> np.ndarray:
        """Window values fg given at the points of heights zg onto nodes of heights zc
        (boundary order): on each side linear in z between the given points and linear
        extrapolation beyond them (a side's nodes move with its top, the free surface);
        the bottom's nodes do not move."""
        out = fg.copy()
        for sl in self._window_sides()[::2]:
            out[sl] = along_side(zg[sl], fg[sl], zc[sl])
        return out

    def _window_on(self, bnd: Boundary, t: float, rate: bool = False) -> np.ndarray:
        """Window phi at time t on the nodes of bnd: held, or linear over an advance (as
        :meth:`_matching_at`) between the phi in effect at its start and the phi set, each
        taken from the points it was given at onto the nodes. ``rate``: its time
        derivative instead (0 while it is held)."""
        zc = bnd.nodes[bnd.window_nodes, 1]
        hold = self.settings.window.in_time == "hold"
        if rate:
            if hold or not self._in_advance:
                return np.zeros_like(zc)
            f0 = self._window_map(self._window_z0, self._window_phi0, zc)
            f1 = self._window_map(self._window_z, self._window_phi, zc)
            return (f1 - f0) / self._step[1]
        if hold:
            return self._window_map(self._window_z, self._window_phi, zc)
        f0 = self._window_map(self._window_z0, self._window_phi0, zc)
        if not self._in_advance:
            return f0
        t0, dt = self._step
        r = min(max((t - t0) / dt, 0.0), 1.0)
        f1 = self._window_map(self._window_z, self._window_phi, zc)
        return f0 + r * (f1 - f0)

    def _window_top(self, t: float, x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
        """phi of the window's top nodes at t with the free surface (x, z): (left, right)."""
        bnd = self.tank.boundary(t, x, z)
        phi = self._window_on(bnd, t)
        return float(phi[-1]), float(phi[0])

    def _rates(self, st: Stage, x, z, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u, w = st.vel
        nu = self._nu(x)
        g = self.settings.gravity
        dz = w
        if nu.any():
            # relax z towards the nu-weighted mean level: int nu (z - z_nu) dx = 0, so the beach
            # takes energy out but no volume (a moving plunger shifts the mean level)
            wts = nu * np.gradient(x)
            z_nu = float(np.sum(wts * z) / np.sum(wts))
            dz = w - nu * (z - z_nu)
        dphi = -g * z + 0.5 * (u * u + w * w) - nu * phi
        if self._window_phi is None:
            return u, dz, dphi
        # the end nodes on the window's sides move vertically only (semi-Lagrangian)
        dx, dz = u.copy(), dz.copy()
        k = self.tank.n_left
        left, right = slice(k - 3, k), slice(k, k + 3)
        for j, eta_x in ((k - 1, d_dt(x[left], z[left])[-1]), (k, d_dt(x[right], z[right])[0])):
            dx[j] = 0.0
            w_rel = w[j] - u[j] * eta_x
            dz[j] = w_rel + (dz[j] - w[j])  # the beach's relaxation term, if any, kept
            dphi[j] = 0.0  # the window's phi (see _window_data)
        return dx, dz, dphi

    def _flux(self, st: Stage) -> float:
        """Volume flux out of the fluid through the window, ``int dphi/dn ds``, m^2/s (q
        linear on each element)."""
        total = 0.0
        for name in WINDOW_SEGMENTS:
            i = st.bnd.segment(name).index
            L = np.hypot(*np.diff(st.bnd.nodes[i], axis=0).T)
            total += float(np.sum(L * 0.5 * (st.q[i][:-1] + st.q[i][1:])))
        return total

    def _spacings(self, x: np.ndarray, z: np.ndarray, dx_only: bool = False) -> np.ndarray:
        """Node spacings within each free-surface piece (the gap over a window left out)."""
        out = []
        for p in self.tank.pieces():
            out.append(np.diff(x[p]) if dx_only else np.hypot(np.diff(x[p]), np.diff(z[p])))
        return out[0] if len(out) == 1 else np.concatenate(out)

    def _current(self) -> Stage:
        if self._stage is None:
            try:
                self._stage = self._solve_stage(self.time, self.x, self.z, self.phi, True)
            except SolveFailed as exc:
                raise SolverDiverged(str(exc), solver=self.name, time=self.time) from None
        return self._stage

    def advance(self, dt: float) -> None:
        """Move the free surface (x, z, phi) from self.time to self.time + dt: one RK4 step
        (``time_step = "fixed"``) or as many equal RK4 steps as keep each within
        max_stable_dt (``"courant"``).

        On an invalid new state (NaN, crossing or crowding nodes, breaking) the state stays at
        the last good step and SolverDiverged says when and where."""
        n = 1
        if self.settings.time_step == "courant":
            n = max(1, math.ceil(dt / self.max_stable_dt() - 1e-9))
        self._step = (self.time, dt)
        self._in_advance = True
        try:
            t_start = self.time
            for k in range(n):
                t_end = t_start + dt * (k + 1) / n
                self._rk4(t_end - self.time)
        finally:
            self._in_advance = False
        if self._matching_qn is not None:
            self._matching_q0 = self._matching_qn.copy()
        if self._window_phi is not None:
            self._window_phi0 = self._window_phi.copy()
            self._window_z0 = self._window_z.copy()

    def _rk4(self, dt: float) -> None:
        t0 = self.time
        y0 = (self.x, self.z, self.phi)
        stages = []
        try:
            stages.append(self._current())
            k1 = self._rates(stages[-1], *y0)
            y = [a + 0.5 * dt * k for a, k in zip(y0, k1, strict=True)]
            stages.append(self._solve_stage(t0 + 0.5 * dt, *y, False))
            k2 = self._rates(stages[-1], *y)
            y = [a + 0.5 * dt * k for a, k in zip(y0, k2, strict=True)]
            stages.append(self._solve_stage(t0 + 0.5 * dt, *y, False))
            k3 = self._rates(stages[-1], *y)
            y = [a + dt * k for a, k in zip(y0, k3, strict=True)]
            stages.append(self._solve_stage(t0 + dt, *y, False))
            k4 = self._rates(stages[-1], *y)
        except SolveFailed as exc:
            raise SolverDiverged(f"{exc} during the step from t = {t0:.6g} s", solver=self.name,
                                 time=t0) from None
        x, z, phi = (a + dt / 6.0 * (p + 2 * q + 2 * r + s)
                     for a, p, q, r, s in zip(y0, k1, k2, k3, k4, strict=True))
        t1 = t0 + dt
        self._check(t1, x, z, phi)
        self.tank.snap_ends(t1, x, z)
        if self._window_phi is not None:
            k = self.tank.n_left
            phi[k - 1], phi[k] = self._window_top(t1, x, z)
        self.steps += 1
        s = self.settings
        # largest over smallest spacing, within each piece beside a window
        ratio = max(np.max(np.diff(x[p])) / np.min(np.diff(x[p])) for p in self.tank.pieces())
        if (s.regrid_interval and self.steps % s.regrid_interval == 0) or (
                s.regrid_ratio and ratio > s.regrid_ratio):
            x, z, phi = self._regrid(x, z, phi)
        if s.smoothing_interval and self.steps % s.smoothing_interval == 0:
            z, phi = self._piecewise(lhc_smooth, z), self._piecewise(lhc_smooth, phi)
        self._check_spacing(t1, x, z)
        if self._window_phi is not None:
            # the window's volume flux with the RK4 weights of the step
            f = [self._flux(st) for st in stages]
            self._outflow += dt / 6.0 * (f[0] + 2.0 * f[1] + 2.0 * f[2] + f[3])
        self.x, self.z, self.phi = x, z, phi
        self.time = t1
        self._stage = None

    def _fail(self, t: float, what: str) -> None:
        raise SolverDiverged(f"{what}; the state is kept at the last good time t = "
                             f"{self.time:.6g} s", solver=self.name, time=t)

    def _check(self, t, x, z, phi) -> None:
        bad = ~(np.isfinite(x) & np.isfinite(z) & np.isfinite(phi))
        if bad.any():
            j = int(np.argmax(bad))
            self._fail(t, f"non-finite free surface at node {j} (x = {self.x[j]:.4g} m)")
        dx = np.diff(x)
        if np.any(dx <= 0):
            j = int(np.argmax(dx <= 0))
            self._fail(t, f"free-surface nodes crossed between x = {x[j]:.4g} m and "
                       f"{x[j + 1]:.4g} m (overturning wave or node crossing)")
        slope = np.abs(np.diff(z)) / dx
        if self._window_phi is not None:
            k = self.tank.n_left
            slope[k - 1] = 0.0  # over the window: no surface there
            zb = -self.settings.window.depth
            for j in (k - 1, k):
                if z[j] <= zb:
                    self._fail(t, f"the free surface at the window's side (x = {x[j]:.4g} m) "
                               f"came down to the window's bottom z = {zb:.4g} m")
        if np.max(slope) > self.settings.max_slope:
            j = int(np.argmax(slope))
            self._fail(t, f"wave breaking: surface slope {slope[j]:.3g} > max_slope "
                       f"{self.settings.max_slope:g} at x = {0.5 * (x[j] + x[j + 1]):.4g} m, "
                       f"which potential flow cannot continue")
        zb = self.tank.wetted_bottom_z(t)
        if z[0] <= zb:
            self._fail(t, f"the free surface at the wavemaker (x = {x[0]:.4g} m) came down to its "
                       f"lower edge z = {zb:.4g} m: the face would leave the water")
        if np.min(z) <= -self.tank.hb:
            j = int(np.argmin(z))
            self._fail(t, f"the free surface touched the bottom at x = {x[j]:.4g} m")

    def _check_spacing(self, t, x, z) -> None:
        sp = self._spacings(x, z)
        lim = self.settings.min_spacing * self.refs["spacing0"]
        if np.min(sp) < lim:
            j = int(np.argmin(sp))
            if self._window_phi is not None and j >= self.tank.n_left - 1:
                j += 1  # index into x past the gap
            self._fail(t, f"free-surface nodes crowding at x = {x[j]:.4g} m (spacing "
                       f"{sp[j]:.3g} m < {lim:.3g} m; enable regridding)")

    def _regrid(self, x, z, phi):
        """Redistribute free-surface nodes evenly in x between the end nodes (cubic splines of
        z(x) and phi(x); the ends stay), each piece beside a window on its own."""
        out = []
        for p in self.tank.pieces():
            xp = x[p]
            xn = np.linspace(xp[0], xp[-1], xp.size)
            out.append((xn, CubicSpline(xp, z[p])(xn), CubicSpline(xp, phi[p])(xn)))
        if len(out) == 1:
            return out[0]
        return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))

    def _piecewise(self, f, a: np.ndarray) -> np.ndarray:
        """f applied to each free-surface piece of a."""
        parts = [f(a[p]) for p in self.tank.pieces()]
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def max_stable_dt(self) -> float:
        """``courant * min(2.8 / omega_max, ds_min / |u|_max)``: RK4 is stable for oscillations
        with |omega dt| < 2 sqrt 2, and the fastest free-surface oscillation of the mesh is
        the shortest wave it carries, omega_max^2 = g pi / ds_min (wavelength 2 ds_min, deep
        water); the second bound keeps nodes from overtaking each other within a step."""
        st = self._current()
        sp = float(np.min(self._spacings(self.x, self.z)))
        omega_max = math.sqrt(self.settings.gravity * math.pi / sp)
        umax = float(np.max(np.hypot(*st.vel)))
        limit = 2.8 / omega_max
        if umax > 0:
            limit = min(limit, sp / umax)
        return self.settings.courant * limit

    # --- monitors --------------------------------------------------------------------------
    def _energy(self, st: Stage) -> tuple[float, float, float]:
        s = self.settings
        ek = kinetic_energy(st.bnd, st.phi, st.q, s.density)
        ep = s.density * s.gravity * (potential_moment(st.bnd) - self.refs["moment_rest"])
        return ek, ep, ek + ep

    def _body_motion(self, bnd: Boundary, seg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Velocity V, acceleration A (both (n, 2)) of the face's nodes and dn/dt (2,)."""
        i = seg.index
        if seg.motion == ROTATE:
            om, al = seg.velocity[0], seg.acceleration[0]
            r = bnd.nodes[i] - seg.hinge[None, :]
            perp = np.column_stack((r[:, 1], -r[:, 0]))  # d(position)/d(angle)
            V = om * perp
            A = al * perp - om * om * r
            dn = om * np.array([seg.normal[1], -seg.normal[0]])
            return V, A, dn
        n = i.size
        return (np.tile(seg.velocity, (n, 1)), np.tile(seg.acceleration, (n, 1)), np.zeros(2))

    def _phi_t(self, st: Stage) -> np.ndarray:
        """phi_t on the boundary from a second problem on the same geometry (Grilli): phi_t
        = -g z - |u|^2/2 - nu phi on the surface (Dirichlet), 0 normal derivative on fixed
        walls and the matching line (its u_z is held over a step), and on a moving flat face
        (from d/dt of q = V.n following a body point, with phi_nn = -phi_ss on a flat face)::

            dphi_t/dn = A.n + (V - grad phi).dn/dt + (V.n) phi_ss - (V.tau) dq/ds

        V, A: velocity and acceleration of the body point; dn/dt = 0 for a translating
        face, the rotated normal times the angular rate for a flap."""
        bnd = st.bnd
        s = self.settings
        idx = bnd.fs_nodes
        u, w = st.vel
        pt_d = np.zeros(bnd.nodes.shape[0])
        zf = bnd.nodes[idx, 1]
        nu = self._nu(bnd.nodes[idx, 0])
        pt_d[idx] = -s.gravity * zf - 0.5 * (u * u + w * w) - nu * st.phi[idx]
        qt = np.zeros_like(pt_d)
        for seg in bnd.segments:
            if seg.motion not in (TRANSLATE, ROTATE):
                continue
            i = seg.index
            n = seg.normal
            tau = np.array([-n[1], n[0]])
            V, A, dn = self._body_motion(bnd, seg)
            grad = segment_velocity(bnd, seg, st.phi, st.q).T
            sarc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(bnd.nodes[i], axis=0).T))))
            phi_ss = d2_dt2(sarc, st.phi[i])
            dq_ds = d_dt(sarc, st.q[i])
            qt[i] = (A @ n + (V - grad) @ dn + (V @ n) * phi_ss - (V @ tau) * dq_ds)
        if self._window_phi is not None:
            # phi_t on the window: the rate of the phi in effect (0 while it is held)
            self._window_data(bnd, pt_d, self._window_on(bnd, st.t, rate=True))
        A, rhs = _kernels.mixed_system(st.G, st.H, bnd.dirichlet, pt_d, qt, bnd.pairs)
        dirichlet_corners(bnd, A, rhs, pt_d)
        x = self.lin.side_solve(A, rhs)
        return np.where(bnd.dirichlet, pt_d, x)

    def wavemaker_load(self) -> tuple[np.ndarray, float]:
        """Force (F_x, F_z) of the water on the wavemaker (N/m) and the power the wavemaker
        puts into the water, ``-int p V.n ds`` (W/m), with p = -rho (phi_t + |u|^2/2 + g z)
        on its wetted faces."""
        st = self._current()
        segs = [sg for sg in st.bnd.segments if sg.name.startswith("wavemaker")]
        if not segs:
            return np.zeros(2), 0.0
        pt = self._phi_t(st)
        s = self.settings
        F = np.zeros(2)
        power = 0.0
        for seg in segs:
            vel = segment_velocity(st.bnd, seg, st.phi, st.q)
            i = seg.index
            p = np.zeros(st.bnd.nodes.shape[0])
            p[i] = -s.density * (pt[i] + 0.5 * (vel[0] ** 2 + vel[1] ** 2)
                                 + s.gravity * st.bnd.nodes[i, 1])
            F += segment_force(st.bnd, seg, p)
            vn = self._body_motion(st.bnd, seg)[0] @ seg.normal
            L = np.hypot(*np.diff(st.bnd.nodes[i], axis=0).T)
            pv = p[i] * vn
            power -= float(np.sum(L * 0.5 * (pv[:-1] + pv[1:])))
        return F, power

    def wavemaker_force(self) -> np.ndarray:
        """Force (F_x, F_z) of the water on the wavemaker, N/m (see :meth:`wavemaker_load`)."""
        return self.wavemaker_load()[0]

    def line_values(self, xs=None, depth: float | None = None):
        """phi, u_x, u_z at points (x, -depth) of a horizontal line (interior evaluation of
        Green's representation with the kernel's exact gradients)."""
        out = self.settings.output
        xs = np.asarray(out.line_x if xs is None else xs, dtype=float)
        depth = out.line_depth if depth is None else depth
        st = self._current()
        if xs.size == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        if self.settings.bottom == "matching" and abs(depth - self.tank.hb) < 1e-12:
            seg = st.bnd.segment("matching")
            i = seg.index
            vel = segment_velocity(st.bnd, seg, st.phi, st.q)
            xb = st.bnd.nodes[i, 0]
            return (np.interp(xs, xb, st.phi[i]), np.interp(xs, xb, vel[0]),
                    np.interp(xs, xb, vel[1]))
        pts = np.column_stack((xs, np.full(xs.size, -depth)))
        G, H, Gx, Gz, Hx, Hz = _bem.field_rows(pts, st.bnd.nodes, st.bnd.elements)
        return (G @ st.q - H @ st.phi, Gx @ st.q - Hx @ st.phi, Gz @ st.q - Hz @ st.phi)

    def snapshot(self) -> dict[str, np.ndarray]:
        st = self._current()
        return {"points": st.bnd.nodes.copy(), "phi": st.phi.copy(), "dphi_dn": st.q.copy(),
                "free_surface": st.bnd.free.astype(float)}

    def field_info(self) -> dict[str, tuple[str, str]]:
        return {
            "phi": ("m^2/s", "velocity potential on the boundary"),
            "dphi_dn": ("m/s", "normal derivative of the potential on the boundary (outward)"),
            "free_surface": ("1", "1 on a free-surface node, 0 elsewhere"),
            "u_x": ("m/s", "horizontal velocity on the matching boundary"),
            "u_z": ("m/s", "vertical velocity on the matching boundary"),
            "volume": ("m^2", "fluid area (volume per unit width)"),
            "volume_change": ("m^2", "fluid area minus the initial one"),
            "energy_kinetic": ("J/m", "kinetic energy per unit width"),
            "energy_potential": ("J/m", "potential energy per unit width, from the rest state"),
            "energy": ("J/m", "kinetic plus potential energy per unit width"),
            "wavemaker_displacement": ("m", "horizontal displacement of the wavemaker"),
            "eta": ("m", "free-surface elevation at the gauges (output.gauges)"),
            "wavemaker_force": ("N/m", "force (F_x, F_z) of the water on the wavemaker, per "
                                "unit width"),
            "wavemaker_power": ("W/m", "power the wavemaker puts into the water, per unit "
                                "width"),
            "line_phi": ("m^2/s", "potential on the line z = -output.line_depth at "
                         "output.line_x"),
            "line_u_x": ("m/s", "horizontal velocity on the sampling line"),
            "line_u_z": ("m/s", "vertical velocity on the sampling line"),
            "window_flux": ("m^2/s", "volume flux out of the fluid into the window, per unit "
                            "width"),
            "window_outflow": ("m^2", "volume that has left the fluid through the window since "
                               "the start (time integral of window_flux)"),
            "volume_balance": ("m^2", "volume_change plus window_outflow: the volume error"),
        }

    def series(self) -> dict[str, float | np.ndarray]:
        s = self.settings
        st = self._current()
        ek, ep, e = self._energy(st)
        out: dict[str, float | np.ndarray] = {
            "volume": volume(st.bnd),
            "volume_change": volume(st.bnd) - self.refs["volume0"],
            "energy_kinetic": ek, "energy_potential": ep, "energy": e,
            "wavemaker_displacement": self.tank.motion(self.time)[0],
        }
        if s.output.gauges:
            out["eta"] = gauge(self.x, self.z, s.output.gauges)
        if s.output.wavemaker_force and s.wavemaker.kind != "none":
            out["wavemaker_force"], out["wavemaker_power"] = self.wavemaker_load()
        if s.output.line_x:
            phi, ux, uz = self.line_values()
            out["line_phi"], out["line_u_x"], out["line_u_z"] = phi, ux, uz
        if self._window_phi is not None:
            out["window_flux"] = self._flux(st)
            out["window_outflow"] = self._outflow
            out["volume_balance"] = out["volume_change"] + self._outflow
        return out

    # --- interfaces ------------------------------------------------------------------------
    def boundaries(self):
        out = {}
        if self.settings.bottom == "matching":
            out["matching"] = CBoundary("matching", provides=("phi", "u_x", "u_z"),
                                        accepts=("u_z",))
        if self._window_phi is not None:
            out["window"] = CBoundary("window", provides=("phi", "u_n", "u_t", "u_x", "u_z"),
                                      accepts=("phi",))
        return out

    def get_interface(self, name: str) -> Interface:
        """The boundary's nodes, outward normals and fields at self.time.

        ``matching``: phi, u_x (= dphi/ds along it), u_z. ``window``: its nodes in boundary
        order (the right side from the free surface down, the bottom from x1 to x0, the left
        side up to the free surface; both nodes of each corner), the normals out of the
        fluid (into the window), phi (the phi in effect; at the two top nodes the free
        surface's), u_n = dphi/dn along the normal, u_t = dphi/ds along the tangent
        (-n_z, n_x) (the boundary's direction), u_x, u_z."""
        self._boundary(name)
        st = self._current()
        if name == "window":
            return self._window_interface(st)
        seg = st.bnd.segment("matching")
        i = seg.index
        vel = segment_velocity(st.bnd, seg, st.phi, st.q)
        pts = st.bnd.nodes[i].copy()
        normals = np.tile([0.0, -1.0], (i.size, 1))
        return Interface(pts, normals, {"phi": st.phi[i].copy(), "u_x": vel[0], "u_z": -st.q[i]},
                         time=self.time)

    def _window_interface(self, st: Stage) -> Interface:
        pts, normals, fields = [], [], {k: [] for k in ("phi", "u_n", "u_t", "u_x", "u_z")}
        for name in WINDOW_SEGMENTS:
            seg = st.bnd.segment(name)
            i = seg.index
            vel = segment_velocity(st.bnd, seg, st.phi, st.q)
            n = seg.normal
            pts.append(st.bnd.nodes[i])
            normals.append(np.tile(n, (i.size, 1)))
            fields["phi"].append(st.phi[i])
            fields["u_n"].append(st.q[i])
            fields["u_t"].append(-n[1] * vel[0] + n[0] * vel[1])
            fields["u_x"].append(vel[0])
            fields["u_z"].append(vel[1])
        return Interface(np.vstack(pts), np.vstack(normals),
                         {k: np.concatenate(v) for k, v in fields.items()}, time=self.time)

    def set_interface(self, name: str, interface: Interface) -> None:
        """``matching``: u_z at its nodes. ``window``: phi at its nodes (the order of
        :meth:`get_interface`) at the interface's points, held over the next advance or,
        with ``window.in_time = "linear"``, reached linearly at its end. A side's nodes move
        with its top (the free surface's end node): at every stage the phi given is taken
        from the given points' heights onto the nodes' (:meth:`_window_map`), so the caller
        gives phi where it evaluated it, e.g. on the sides up to the end of the step's
        surface."""
        self._boundary(name)
        if name == "window":
            phi = interface["phi"]
            n = self._window_phi.size
            if phi.shape != (n,):
                raise ValueError(f"solver '{self.name}': boundary 'window' expects phi at its "
                                 f"{n} nodes, got {phi.shape[0]} values")
            self._window_phi = np.asarray(phi, dtype=float).copy()
            self._window_z = interface.points[:, 1].copy()
            if self.settings.window.in_time == "hold":
                self._window_phi0 = self._window_phi.copy()
                self._window_z0 = self._window_z.copy()
            self._stage = None
            return
        uz = interface["u_z"]
        n = self.settings.mesh.bottom + 1
        if uz.shape != (n,):
            raise ValueError(f"solver '{self.name}': boundary 'matching' expects u_z at its {n} "
                             f"nodes, got {uz.shape[0]} values")
        self._matching_qn = -np.asarray(uz, dtype=float).copy()
        if self.settings.matching_in_time == "hold":
            self._matching_q0 = self._matching_qn.copy()
        self._stage = None

    # --- state -----------------------------------------------------------------------------
    def save_state(self):
        st = {"time": self.time, "steps": self.steps, "x": self.x.copy(), "z": self.z.copy(),
              "phi": self.phi.copy()}
        if self._matching_qn is not None:
            st["matching_qn"] = self._matching_qn.copy()
            st["matching_q0"] = self._matching_q0.copy()
        if self._window_phi is not None:
            st["window_phi"] = self._window_phi.copy()
            st["window_phi0"] = self._window_phi0.copy()
            st["window_z"] = self._window_z.copy()
            st["window_z0"] = self._window_z0.copy()
            st["window_outflow"] = self._outflow
        for k, v in self.refs.items():
            st["ref_" + k] = v
        if self.lin.lu_nodes is not None:
            st["lu_nodes"] = self.lin.lu_nodes.copy()
            st["lu_stale"] = int(self.lin.stale)
        return st

    def restore_state(self, state) -> None:
        self.time = float(state["time"])
        self.steps = int(state["steps"])
        self.x = np.array(state["x"], dtype=float)
        self.z = np.array(state["z"], dtype=float)
        self.phi = np.array(state["phi"], dtype=float)
        if "matching_qn" in state:
            self._matching_qn = np.array(state["matching_qn"], dtype=float)
            self._matching_q0 = np.array(state["matching_q0"], dtype=float)
        if "window_phi" in state:
            self._window_phi = np.array(state["window_phi"], dtype=float)
            self._window_phi0 = np.array(state["window_phi0"], dtype=float)
            self._window_z = np.array(state["window_z"], dtype=float)
            self._window_z0 = np.array(state["window_z0"], dtype=float)
            self._outflow = float(state["window_outflow"])
        self.refs = {k[4:]: float(v) for k, v in state.items() if k.startswith("ref_")}
        self._stage = None
        self.lin.lu = None
        if "lu_nodes" in state:
            # rebuild the preconditioner the saved run had, so that it continues bit for bit
            topo = self.tank.boundary(self.time, self.x, self.z, self._matching_q0)
            nodes = np.array(state["lu_nodes"], dtype=float)
            G, H = _bem.influence_matrices(nodes, topo.elements)
            zero = np.zeros(nodes.shape[0])
            A, rhs = _kernels.mixed_system(G, H, topo.dirichlet, zero, zero, topo.pairs)
            dirichlet_corners(replace(topo, nodes=nodes), A, rhs, zero)
            self.lin.factor(A, nodes)
            self.lin.stale = bool(state["lu_stale"])


__all__ = ["FNBEMSolver"]
