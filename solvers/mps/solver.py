"""The MPS solver plugin: state, time step, boundaries and output (settings: ``settings.py``).

Semi-implicit fractional step of Koshizuka & Oka (1996), per sub-step dt:

1. explicit part on fluid particles: ``u* = u + dt (nu <lap u> + g - a_tank)``,
   ``r* = r + dt u*``; walls moved to their prescribed positions at t + dt; collisions;
2. number density ``n*`` and free-surface flags at r*;
3. pressure Poisson equation (PPE) for ``p^{n+1}`` on fluid and wall particles
   (``formulation = "plain"``: Koshizuka & Oka source ``gamma rho (n* - n0)/(n0 dt^2)``;
   ``"lownoise"``: mixed divergence/density source with quasi-compressibility, higher-order
   Laplacian, see :class:`Settings`);
4. ``u' = -(dt/rho) <grad p>``; ``u = u* + u'``, ``r = r* + dt u'``;
5. damping zone, safety checks.

See ``solvers/mps/README.md`` for the formulas and references.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.sparse as sp

from cosim import Boundary, Interface, Solver, SolverDiverged
from cosim.signals import Signal
from cosim.solver import Estimate, Extent, Geometry, RecordedInput
from cosim.waves import oscillation, sloshing_frequency

from . import _kernels as K
from . import body as B  # BODY: floating rigid body
from . import polygon as P
from .geometry import (
    GROUP_FIXED,
    GROUP_LEFT_END,
    GROUP_MATCHING,
    GROUP_RIGHT_END,
    GROUP_WAVEMAKER,
    lattice_constants,
    tank,
    tank_counts,
)
from .matching import fluid_head
from .pressure import PressureSolver
from .settings import Settings

# Constants of the scheme
GAMMA_PLAIN = 0.2          # plain: relaxation of the density source (Koshizuka & Oka 1996)
ALPHA = 1e-9               # quasi-compressibility in 1/Pa, PPE term alpha rho p (Ikeda et al. 2001)
SURFACE_DENSITY = 0.97     # free surface if n* < 0.97 n0 (beta, Koshizuka & Oka 1996) and ...
SURFACE_ASYMMETRY = 0.15   # ... neighbour asymmetry > 0.15 (auxiliary test, Khayyer et al. 2009)
CORRECTION_MIN = 0.45      # no gradient correction where M's smaller eigenvalue is below this
COLLISION_DISTANCE = 0.5   # collision model below 0.5 dp (Koshizuka, Nobe & Oka 1998) ...
RESTITUTION = 0.2          # ... with restitution coefficient 0.2
AMG_REUSE = 100            # solves per AMG hierarchy (rebuilt earlier when CG iterations double)
AMG_STRENGTH = 0.05        # strength-of-connection threshold of the AMG aggregation


def density_weight(s: Settings, dt: float, umax: float) -> float:
    """Weight gamma of the mixed source's density term for a sub-step ``dt`` (s) with the
    fastest fluid particle at ``umax`` (m/s).

    The term is a spring of frequency sqrt(gamma)/dt. ``density_time = 0``: gamma =
    gamma_mixed, so the spring stiffens as the sub-step shrinks. ``density_time > 0``: the
    larger of ``(dt/tau)^2``, tau = density_time sqrt(dp/g) (a frequency 1/tau whatever the
    sub-step: still water and waves) and ``gamma_mixed (dt/dt_c)^2``, dt_c = courant dp/umax
    (gamma_mixed at the Courant limit: the frequency follows the flow's umax/dp in an
    impact); at most 1.
    """
    if s.density_time <= 0:
        return s.gamma_mixed
    q = dt / (s.density_time * math.sqrt(s.dp / s.g))
    c = dt * umax / (s.courant * s.dp)
    return min(1.0, max(q * q, s.gamma_mixed * c * c))


class MPSSolver(Solver):
    """2D Moving Particle Semi-implicit solver (Koshizuka & Oka 1996) with a low-noise option.

    Boundaries: ``"matching"`` (only when ``tank.bottom = "matching"``) provides ``p``, ``z``,
    ``x`` and ``ke`` (the kinetic head |u|^2/2 of the fluid near each, m^2/s^2) at the matching
    row's particles in order of x and accepts ``u_x``, ``u_z`` there
    (only u_z moves the row: it moves vertically). With ``tank.sides = "matching"`` the
    boundary is the patch's polyline (right side down, bottom from right to left, left side
    up; :func:`geometry.patch_index`), every point of it moving with both u_x and u_z.
    """

    Settings = Settings
    version = "0.1"

    def __init__(self, settings: Settings, name: str = "mps", reference: bool = False) -> None:
        super().__init__(settings, name)
        s = settings
        # reference=True: the slow reference path (scipy CG with pyamg's V-cycle, strength
        # threshold 0, every kernel on the full Verlet list), kept for the test that the fast
        # path agrees with it
        self.reference = bool(reference)
        # the formulation picks the gradient ('corrected' or 'plain'), the Laplacian kernel
        # (higher-order or standard) and the PPE source (mixed or density)
        self.lownoise = s.formulation == "lownoise"
        self.shift_coef = s.shifting
        dp = s.dp
        self.re_n = s.re_n * dp
        self.re_lap = s.re_lap * dp
        self.ktype_lap = 1 if self.lownoise else 0
        self.n0, lam_n = lattice_constants(self.re_n, 0, dp)
        n0_l, lam_l = lattice_constants(self.re_lap, self.ktype_lap, dp)
        # <lap f> = 2d / (sum_lattice K r^2) sum_j K_ij (f_j - f_i); for K = w this is
        # 2d/(lambda n0) (Koshizuka & Oka 1996); for the HL kernel it makes lap(r^2) = 2d exact
        self.n0_lap = n0_l
        self.lambda_lap = lam_l
        self.lap_coef = 4.0 / (n0_l * lam_l)
        self.grad_coef = 2.0 / self.n0
        self._sway_signal = Signal(s.sway.signal) if s.sway.signal.file else None
        self.timings: dict[str, float] = {}
        self.cpu_timings: dict[str, float] = {}
        self._cpu_tic = 0.0
        self.last_solve = None

    # ------------------------------------------------------------------ before a run
    # Peak RSS per particle (fluid, wall, dummy): the slope between dp 5 and 2.5 mm (34,424 and
    # 127,272 particles) of demo_mps.toml's upper region, initialize + 20 sub-steps: 2.9 kB
    # with skin 0.3, 3.1 kB with skin 1.0 (neighbour lists, PPE matrix, AMG hierarchy).
    BYTES_PER_PARTICLE = 3100.0

    @staticmethod
    def _plunger_box(s: Settings) -> tuple[tuple[float, float, float, float], ...]:
        """The plunger's box as :meth:`initialize` places it (none without a plunger)."""
        t, w = s.tank, s.wavemaker
        if w.kind != "plunger":
            return ()
        return ((0.0, w.plunger_width, t.water_level - w.plunger_draft,
                 t.water_level + t.wall_height),)

    @classmethod
    def geometry(cls, settings: Settings) -> Geometry:
        """The particle layer x in [0, length], z in [-depth, water_level + wall_height]; the
        matching row z = -depth (its particles at the cell centres x = (i + 1/2) dp); gauges,
        probes and the plunger's bottom over its stroke."""
        s, t = settings, settings.tank
        length, depth, top = t.length, t.depth, t.water_level + t.wall_height
        edges = {"x1": ("tank.length", length), "z0": ("tank.depth", depth)}
        domain = Extent("the particle layer", (0.0, length), (-depth, top),
                        {**edges, "z1": ("tank.wall_height", t.wall_height)})
        bounds = {}
        if t.sides == "matching":   # a polyline: no points in order of x; the sides' wet
            # part at rest reaches the still water (above it they stand dry)
            bounds["matching"] = Extent(
                "the matching sides and bottom", (0.0, length), (-depth, t.water_level),
                {**edges, "z1": ("tank.water_level", t.water_level)})
        elif t.bottom == "matching":
            nx = int(round(length / s.dp))
            bounds["matching"] = Extent(
                "the matching row", (0.0, length), (-depth, -depth),
                {**edges, "z1": ("tank.depth", depth)},
                points=tuple((np.arange(nx) + 0.5) * s.dp))
        inside = [Extent("the gauge", (x, x), (-math.inf, math.inf),
                         {"x0": (f"gauges[{i}]", x), "x1": (f"gauges[{i}]", x)})
                  for i, x in enumerate(s.gauges)]
        inside += [Extent("the probe", (x, x), (z, z),
                          {"x0": (f"probes[{i}][0]", x), "x1": (f"probes[{i}][0]", x),
                           "z0": (f"probes[{i}][1]", z), "z1": (f"probes[{i}][1]", z)})
                   for i, (x, z) in enumerate(s.probes)]
        w = s.wavemaker
        if w.kind == "plunger":
            # its bottom sweeps draft -/+ amplitude below the still water; a particle layer
            # must stay between it and the layer's bottom, or the lattice loses the fluid
            # under it at the start and the box runs into the bottom (or the matching row)
            bottom = t.water_level - w.plunger_draft
            inside.append(Extent(
                "the plunger's bottom at its lowest (draft + amplitude)",
                (0.0, w.plunger_width), (bottom - w.amplitude, bottom + w.amplitude),
                {"x1": ("wavemaker.plunger_width", w.plunger_width),
                 "z0": ("wavemaker.plunger_draft", w.plunger_draft)}, clearance=s.dp))
        return Geometry(s.dp, domain, bounds, tuple(inside))

    @classmethod
    def recorded_inputs(cls, settings: Settings) -> tuple[RecordedInput, ...]:
        """The sway's recorded signal, if it has one, and the run's times it covers."""
        sig = settings.sway.signal
        if not sig.file:
            return ()
        return (RecordedInput(f"the sway signal {sig.file}", Signal(sig).span,
                              "sway.signal.file"),)

    @classmethod
    def estimate(cls, settings: Settings) -> Estimate:
        """Particles of the initial lattice (counted on its two axes, not built) times
        :attr:`BYTES_PER_PARTICLE`."""
        s, t, dp = settings, settings.tank, settings.dp
        x1 = t.length if t.water_x1 < 0 else t.water_x1
        _, n = tank_counts(dp, t.length, -t.depth, t.water_level + t.wall_height,
                           (t.water_x0, x1), t.water_level, layers=4, bottom=t.bottom,
                           boxes=cls._plunger_box(s), sides=t.sides)
        if s.body.enabled:   # its wall and dummy layers, less the fluid it displaces
            v = B.placed_vertices(s.body)
            area = abs(P.signed_area(v))
            perimeter = float(np.hypot(*np.diff(np.vstack([v, v[:1]]), axis=0).T).sum())
            sub = P.clip_below(v, t.water_level)
            wet = abs(P.signed_area(sub)) if len(sub) >= 3 else 0.0
            w = s.body.layers * dp   # the ring of layers, corners as a rectangle's
            n += int(round((min(area, perimeter * w - 4 * w * w) - wet) / dp ** 2))
        return Estimate(n, "particles", n * cls.BYTES_PER_PARTICLE)

    # ------------------------------------------------------------------ set-up
    def initialize(self, t0: float) -> None:
        s = self.settings
        t = s.tank
        dp = s.dp
        x1 = t.length if t.water_x1 < 0 else t.water_x1
        boxes = ()
        if s.wavemaker.kind == "plunger":
            boxes = ((0.0, s.wavemaker.plunger_width, t.water_level - s.wavemaker.plunger_draft,
                      t.water_level + t.wall_height),)
        left = GROUP_WAVEMAKER if s.wavemaker.kind in ("piston", "flap") else GROUP_FIXED
        lat = tank(dp, t.length, -t.depth, t.water_level + t.wall_height, (t.water_x0, x1),
                   t.water_level, layers=4, bottom=t.bottom, boxes=boxes, left_group=left,
                   sides=t.sides)
        self.body = None        # BODY: the rigid body, its particles added to the lattice
        if s.body.enabled:
            self.body = B.RigidBody(s.body, s.rho, s.g, dp, t.water_level)
            lat = B.add_to_lattice(lat, self.body, dp)
        self.pos = lat.pos
        self.kind = lat.kind
        self.group = lat.group
        self.column = lat.column
        n = self.pos.shape[0]
        self.vel = np.zeros((n, 2))
        self.p = np.zeros(n)
        self.ref = self.pos.copy()          # reference positions of walls for their motion
        self.m = int(np.count_nonzero(self.kind <= K.WALL))
        self.n_fluid0 = int(np.count_nonzero(self.kind == K.FLUID))
        self.surface = np.zeros(n, dtype=bool)
        self._dummy_parents()
        if self.body is not None:   # BODY
            bi = np.nonzero(self.group == B.GROUP_BODY)[0]
            self.body.attach(bi, self.pos, self.kind[bi] == K.WALL)
            self.body.place(self.pos, self.vel)
        if s.jitter > 0:   # an ensemble member: the fluid off the exact lattice
            fl = self.kind == K.FLUID
            rng = np.random.default_rng(s.seed)
            self.pos[fl] += s.jitter * dp * (rng.random((int(fl.sum()), 2)) - 0.5)
        self.ndens = np.zeros(n)
        self.time = float(t0)
        self.t0 = float(t0)
        self.step_count = 0
        if s.initial.kind == "standing_flat":
            fl = self.kind == K.FLUID
            self.vel[fl] = self._standing_wave_velocity(self.pos[fl])
        if s.sway.start == "lab":   # the fluid at rest in the laboratory as the tank sets off
            self.vel[self.kind == K.FLUID, 0] -= self._tank_start_velocity()
        self.probe_mean = None   # (time, the probes' mean over the last advance): probe_sample
        self.length = t.length
        # matching row: particles, their columns in order of x
        self.match_idx = np.zeros(0, dtype=np.int64)
        self.patch = t.sides == "matching"
        if t.bottom == "matching":
            row = np.nonzero((self.group == GROUP_MATCHING) & (self.kind == K.WALL))[0]
            # the row in order of x; a patch's polyline in its own order (column)
            order = self.column[row] if self.patch else self.pos[row, 0]
            self.match_idx = row[np.argsort(order)]
            self.match_uz = np.zeros(self.match_idx.size)
            self.match_ux = np.zeros(self.match_idx.size)
            # column offsets: every particle of the matching group follows its column's row
            col_of = {int(c): k for k, c in enumerate(self.column[self.match_idx])}
            grp = np.nonzero(self.group == GROUP_MATCHING)[0]
            self.match_members = grp
            self.match_member_col = np.array([col_of[int(c)] for c in self.column[grp]],
                                             dtype=np.int64)
            self.match_dz = np.zeros(self.match_idx.size)   # displacement of each column
            # the row's velocity in the last sub-step, and the head averaged over the
            # sub-steps of the last advance (matching.sample = 'mean'): (time, q, ke)
            self.match_uz_prev = np.zeros(self.match_idx.size)
            self.match_az = np.zeros(self.match_idx.size)
            # the u_z of the previous coupling step, and the row's velocity in this sub-step
            self.match_uz_last = np.zeros(self.match_idx.size)
            self.match_uz_step = None
            self.match_mean = None
            if self.patch:   # the horizontal twins of the above (a patch's sides move in x)
                self.match_dx = np.zeros(self.match_idx.size)
                self.match_ux_prev = np.zeros(self.match_idx.size)
                self.match_ax = np.zeros(self.match_idx.size)
                self.match_ux_last = np.zeros(self.match_idx.size)
                self.match_ux_step = None
                # points above the still water at the start report no head (get_interface)
                self.match_dry = self.pos[self.match_idx, 1] > t.water_level
                if s.initial.kind == "standing_flat":   # the drive as if on before t0
                    u0 = self._standing_wave_velocity(self.pos[self.match_idx])
                    self.match_ux, self.match_uz = u0[:, 0].copy(), u0[:, 1].copy()
                    self.match_ux_prev, self.match_uz_prev = u0[:, 0].copy(), u0[:, 1].copy()
                    self.match_ux_last, self.match_uz_last = u0[:, 0].copy(), u0[:, 1].copy()
        # domain box for the "left the domain" check and the cell grid
        margin = 6 * dp
        ztop = t.water_level + t.wall_height
        self.box = (-margin, t.length + margin, -t.depth - margin - 0.1 * t.depth,
                    ztop + 2.0 * (ztop + t.depth) + 20 * dp)
        self.rc = self.re_lap + s.skin * dp
        self.cell = self.rc
        self.ncx = int(math.ceil((self.box[1] - self.box[0]) / self.cell)) + 1
        self.ncz = int(math.ceil((self.box[3] - self.box[2]) / self.cell)) + 1
        if self.reference:
            self.psolver = PressureSolver(s.cg_rtol, s.cg_maxiter, AMG_REUSE, theta=0.0,
                                          engine="scipy")
        else:
            self.psolver = PressureSolver(s.cg_rtol, s.cg_maxiter, AMG_REUSE,
                                          theta=AMG_STRENGTH, engine="numba",
                                          blocks=s.amg_blocks)
        self._nl = None
        self._nl_pos = None
        self._volume0 = self.n_fluid0 * dp * dp
        self._update_walls(self.time)
        # hydrostatic initial pressure (only the warm start and the output use it)
        fl = self.kind <= K.WALL
        self.p[fl] = np.maximum(s.rho * s.g * (t.water_level - self.pos[fl, 1]), 0.0)
        self._refresh_neighbours(force=True)
        self._split_neighbours()
        self.ndens = K.number_density(self.pos, *self._nl_n, self.re_n, 0)
        self._detect_surface()

    def _dummy_parents(self) -> None:
        from scipy.spatial import cKDTree
        self.dummy_idx = np.nonzero(self.kind == K.DUMMY)[0]
        self.dummy_parent = np.zeros(self.dummy_idx.size, dtype=np.int64)
        walls = np.nonzero(self.kind == K.WALL)[0]
        for g in np.unique(self.group[self.dummy_idx]):
            dsel = self.dummy_idx[self.group[self.dummy_idx] == g]
            wsel = walls[self.group[walls] == g]
            if wsel.size == 0:
                wsel = walls
            _, k = cKDTree(self.pos[wsel]).query(self.pos[dsel])
            self.dummy_parent[np.searchsorted(self.dummy_idx, dsel)] = wsel[k]

    # ------------------------------------------------------------------ helpers
    def _refresh_neighbours(self, force: bool = False) -> None:
        half = 0.5 * self.settings.skin * self.settings.dp
        if (not force and self._nl is not None
                and K.max_displacement2(self.pos, self._nl_pos) < half * half):
            return
        active = self.kind != K.GHOST
        self._nl = K.neighbour_list(self.pos, active, self.box[0], self.box[2], self.cell,
                                    self.ncx, self.ncz, self.rc)
        if not self.reference:
            # rows in order of index (the PPE rows then need no sorting; the reference path
            # keeps the search's cell order)
            K.sort_rows(*self._nl)
        self._nl_pos = self.pos.copy()
        self.rebuilds = getattr(self, "rebuilds", 0) + 1

    def _split_neighbours(self) -> None:
        """Sub-lists of the Verlet list at the current positions: ``_nl_n`` the pairs within
        re_n (number density, divergence, gradient, surface), ``_nl_lap`` those within re_lap
        (PPE matrix); bit for bit the same results as on the full list at a third (re_n) of
        the pairs. On the fast path the rows are in order of index (the reference path's list
        is in the cell order of the search: sums then agree to round-off). Valid until the
        positions change."""
        if self.reference:
            self._nl_n = self._nl_lap = self._nl
            return
        bufs = self._scratch("split", self._nl[1].size, np.uint32, np.uint32)
        ip1, ix1, ip2, ix2 = K.split_neighbour_list(self.pos, *self._nl, self.re_n,
                                                    self.re_lap, *bufs)
        self._nl_n = (ip1, ix1)
        self._nl_lap = (ip2, ix2)

    def _wall_motion(self, t: float):
        """Translation (sx, sz), rotation theta about the pivot, and their rates, of the
        wavemaker group at time t."""
        w = self.settings.wavemaker
        zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if w.kind == "none":
            return zero
        s, v, _ = oscillation(t - self.t0, w.amplitude, w.period, w.ramp_periods * w.period)
        if w.kind == "plunger":
            return (0.0, s, 0.0, 0.0, v, 0.0)
        if w.kind == "piston":
            return (s, 0.0, 0.0, v, 0.0, 0.0)
        return (0.0, 0.0, s, 0.0, 0.0, v)      # flap: angle, positive = top towards +x

    def _update_walls(self, t: float) -> None:
        """Put the moving wall and dummy particles at their prescribed positions at time t and
        give them their velocities."""
        sx, sz, th, vx, vz, om = self._wall_motion(t)
        idx = np.nonzero(self.group == GROUP_WAVEMAKER)[0]
        if idx.size:
            r0 = self.ref[idx]
            if self.settings.wavemaker.kind == "flap":
                px, pz = 0.0, -self.settings.tank.depth
                dx, dz = r0[:, 0] - px, r0[:, 1] - pz
                c, sn = math.cos(th), math.sin(th)
                # rotation clockwise by th (top moves to +x): x' = c dx + s dz, z' = -s dx + c dz
                xr = c * dx + sn * dz
                zr = -sn * dx + c * dz
                self.pos[idx, 0] = px + xr
                self.pos[idx, 1] = pz + zr
                self.vel[idx, 0] = om * zr
                self.vel[idx, 1] = -om * xr
            else:
                self.pos[idx, 0] = r0[:, 0] + sx
                self.pos[idx, 1] = r0[:, 1] + sz
                self.vel[idx, 0] = vx
                self.vel[idx, 1] = vz

    def _move_matching(self, dt: float) -> None:
        """Matching row: move each column (row particle and its dummies) vertically by
        dt u_z; the end walls follow the end columns. A patch (matching sides): every
        matching particle, and the dummies that follow it, by dt (u_x, u_z), the velocity
        given at its rest position; its position is the rest position plus the time integral
        of that velocity (no Lagrangian drift)."""
        if self.match_idx.size == 0:
            return
        if self.patch:
            ux = self.match_ux if self.match_ux_step is None else self.match_ux_step
            self.match_dx += dt * ux
            self.match_ax = (ux - self.match_ux_prev) / dt
            self.match_ux_prev = ux.copy()
            mem = self.match_members
            self.pos[mem, 0] = self.ref[mem, 0] + self.match_dx[self.match_member_col]
        uz = self.match_uz if self.match_uz_step is None else self.match_uz_step
        self.match_dz += dt * uz
        # the row's vertical acceleration over this sub-step (with row_velocity = 'hold' the
        # whole change of a coupling step falls in its first sub-step)
        self.match_az = (uz - self.match_uz_prev) / dt
        self.match_uz_prev = uz.copy()
        mem = self.match_members
        self.pos[mem, 1] = self.ref[mem, 1] + self.match_dz[self.match_member_col]
        self.vel[mem, 0] = ux[self.match_member_col] if self.patch else 0.0
        self.vel[mem, 1] = uz[self.match_member_col]
        for grp, k in ((GROUP_LEFT_END, 0), (GROUP_RIGHT_END, -1)):
            e = np.nonzero(self.group == grp)[0]
            self.pos[e, 1] = self.ref[e, 1] + self.match_dz[k]
            self.vel[e, 0] = 0.0
            self.vel[e, 1] = uz[k]

    def _standing_wave_velocity(self, pos: np.ndarray) -> np.ndarray:
        """(u, w) at the points pos (n, 2) of the standing wave of InitialSettings at t = 0:
        ``u = -(g a k / omega) sin(k x) C``, ``w = (g a k / omega) cos(k x) S``, C and S the
        cosh and sinh of ``k (z + h)`` over ``cosh(k h)``."""
        s, t, w0 = self.settings, self.settings.tank, self.settings.initial
        h = w0.tank_depth or t.depth + t.water_level     # a patch: the wave's tank's
        length = w0.tank_length or t.length
        k = w0.mode * math.pi / length
        c = s.g * w0.amplitude * k / sloshing_frequency(w0.mode, length, h, s.g)
        x, zb = pos[:, 0] + w0.x_offset, pos[:, 1] + h - t.water_level
        ch = math.cosh(k * h)
        return np.column_stack([-c * np.sin(k * x) * np.cosh(k * zb) / ch,
                                c * np.cos(k * x) * np.sinh(k * zb) / ch])

    def _tank_motion(self, t: float) -> tuple[float, float, float]:
        """The tank's sway (X, X', X'') at time t (SwaySettings)."""
        sw = self.settings.sway
        if self._sway_signal is not None:
            return self._sway_signal(t)
        if sw.amplitude == 0.0 or (sw.cycles > 0 and t - self.t0 > sw.cycles * sw.period):
            return 0.0, 0.0, 0.0
        return oscillation(t - self.t0, sw.amplitude, sw.period, sw.ramp_periods * sw.period)

    def _tank_start_velocity(self) -> float:
        """X' just after the start t0: the recorded signal's X'(t0); the sinusoid's
        amplitude * omega without a ramp (cosim.waves.oscillation is at rest at t = t0
        itself and moves at that speed from t0 on), 0 with one."""
        sw = self.settings.sway
        if self._sway_signal is not None:
            return self._sway_signal(self.t0)[1]
        if sw.ramp_periods > 0:
            return 0.0
        return sw.amplitude * 2.0 * math.pi / sw.period

    def _tank_acceleration(self, t: float) -> float:
        return self._tank_motion(t)[2]

    def _scratch(self, key: str, n: int, *dtypes) -> tuple[np.ndarray, ...]:
        """Work arrays of at least n entries, one per dtype, kept from step to step: fresh
        arrays of the neighbour list's size cost as much in page faults as the kernels that
        fill them."""
        bufs = self.__dict__.setdefault("_scratch_bufs", {})
        if key not in bufs or bufs[key][0].size < n:
            bufs[key] = tuple(np.empty(n, dt) for dt in dtypes)
        return bufs[key]

    def _detect_surface(self) -> None:
        n = self.ndens
        low = n < SURFACE_DENSITY * self.n0
        very_low = n < 0.8 * self.n0
        cand = low & ~very_low
        surf = very_low.copy()
        if np.any(cand):
            asym = K.neighbour_asymmetry(self.pos, *self._nl_n, self.re_n, cand)
            surf |= cand & (asym > SURFACE_ASYMMETRY)
        surf &= self.kind <= K.WALL
        self.surface = surf

    # ------------------------------------------------------------------ time stepping
    def _max_fluid_speed(self) -> float:
        v = self.vel[self._fluid()]
        return float(np.sqrt((v ** 2).sum(1).max())) if v.size else 0.0

    def max_stable_dt(self) -> float:
        s = self.settings
        umax = self._max_fluid_speed()
        dt = s.dt_max
        if umax > 0:
            dt = min(dt, s.courant * s.dp / umax)
        if s.nu > 0:
            dt = min(dt, 0.2 * s.dp * s.dp / s.nu)
        return dt

    def advance(self, dt: float) -> None:
        if dt <= 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        saved = self.save_state()
        t_end = self.time + dt
        matching = self.match_idx.size > 0
        mean = matching and self.settings.matching.sample == "mean"
        acc_q = acc_ke = 0.0
        probes = self.settings.probes if self.settings.probe_sample == "mean" else ()
        acc_p, wet = np.zeros(len(probes)), np.zeros(len(probes))
        if matching:   # the row's velocity over this coupling step (matching.row_velocity)
            mode = self.settings.matching.row_velocity
            u_new, u_old, t0 = self.match_uz.copy(), self.match_uz_last.copy(), self.time
            base, slope = self._in_step(mode, u_new, u_old)
            if self.patch:
                ux_new = self.match_ux.copy()
                base_x, slope_x = self._in_step(mode, ux_new, self.match_ux_last.copy())
        try:
            tol = 1e-12 * max(1.0, abs(t_end))   # what counts as the end of the step
            while self.time < t_end - tol:
                # what is left of the step in equal parts no longer than the stable step:
                # min(stable, left) alone would end a Courant-limited step with a sliver
                # (0.01-0.1 of a sub-step at dp 5 mm), whose density term (pressure ~ 1/dt^2)
                # kicks the fluid by ~1/dt and whose solve takes twice the CG iterations. Where
                # the stable step goes into what is left a whole number of times (dt_max
                # dividing the coupling step) the sub-steps are min(stable, left) as before,
                # bit for bit
                left = t_end - self.time
                stable = self.max_stable_dt()
                n = math.ceil(left / stable * (1.0 - 1e-9))
                if n == 1:   # the rest in one (a stable step a hair short: no 1e-12 s sliver)
                    h = min(stable, left) if left - stable < tol else left
                elif n * stable <= left * (1.0 + 1e-9):
                    h = stable
                else:
                    h = left / n
                if matching:
                    frac = (self.time + 0.5 * h - t0) / dt
                    self.match_uz_step = base + slope * frac
                    if self.patch:
                        self.match_ux_step = base_x + slope_x * frac
                self._step(h)
                if mean:   # the row's head averaged over the sub-steps (matching.sample)
                    q, ke = self._matching_head()
                    acc_q = acc_q + h * q
                    acc_ke = acc_ke + h * ke
                for k, (x, z) in enumerate(probes):   # probe_sample = "mean"
                    pk = self.probe_pressure(x, z)   # NaN while no particle is near: dry, 0
                    if pk == pk:
                        acc_p[k] += h * pk
                        wet[k] += h
        except SolverDiverged:
            self.restore_state(saved)   # keep the last good state for the runner to write
            raise
        if mean:
            span = self.time - saved["time"]
            self.match_mean = (self.time, acc_q / span, acc_ke / span)
        if probes:
            span = self.time - saved["time"]   # NaN if dry over the whole step, as 'end'
            self.probe_mean = (self.time, np.where(wet > 0, acc_p / span, np.nan))
        if matching:
            self.match_uz_last = u_new
            if self.patch:
                self.match_ux_last = ux_new

    @staticmethod
    def _in_step(mode: str, u_new: np.ndarray, u_old: np.ndarray):
        """(base, slope) of a matching velocity over a coupling step, u = base + slope s at
        the fraction s of the step (matching.row_velocity), from the value just set and the
        previous step's."""
        return {"hold": (u_new, 0.0 * u_new), "ramp": (u_old, u_new - u_old),
                "extrapolate": (u_new, u_new - u_old)}[mode]

    def _tick(self, key: str, t0: float) -> float:
        """Add the wall time since t0 to stage ``key`` (``timings``), and the process CPU
        time since the last tick to ``cpu_timings`` (on a shared machine the CPU time is the
        steadier figure)."""
        t1 = _time.perf_counter()
        c1 = _time.process_time()
        self.timings[key] = self.timings.get(key, 0.0) + (t1 - t0)
        self.cpu_timings[key] = self.cpu_timings.get(key, 0.0) + (c1 - self._cpu_tic)
        self._cpu_tic = c1
        return t1

    def _step(self, dt: float) -> None:
        s = self.settings
        tic = _time.perf_counter()
        self._cpu_tic = _time.process_time()
        fl = self._fluid()
        t_new = self.time + dt
        if not K.all_finite(self.pos, self.vel):
            self._check()
        # 1. explicit viscosity and gravity, temporary positions
        self._refresh_neighbours()
        tic = self._tick("neighbours", tic)
        acc = np.zeros_like(self.vel)
        if s.nu > 0:
            acc += s.nu * K.laplacian_vector(self.pos, self.vel, self.kind, *self._nl,
                                             self.re_lap, self.ktype_lap, self.lap_coef)
        acc[:, 1] -= s.g
        acc[:, 0] -= self._tank_acceleration(t_new)
        self.vel[fl] += dt * acc[fl]
        self.pos[fl] += dt * self.vel[fl]
        self._update_walls(t_new)
        self._move_matching(dt)
        if self.body is not None:   # BODY: move with v^n (the PPE source sees it)
            self.body.move(dt, self.pos, self.vel)
        if not (np.isfinite(self.pos).all() and np.isfinite(self.vel).all()):
            self._check()
        tic = self._tick("explicit", tic)
        self._refresh_neighbours()
        tic = self._tick("neighbours", tic)
        dv = K.collision(self.pos, self.vel, self.kind, *self._nl, COLLISION_DISTANCE * s.dp,
                         RESTITUTION)
        self.vel += dv
        self.pos += dt * dv
        tic = self._tick("collision", tic)
        # 2. number density and free surface at r* (positions fixed until the correction)
        self._split_neighbours()
        tic = self._tick("neighbours", tic)
        self.ndens = K.number_density(self.pos, *self._nl_n, self.re_n, 0)
        self._detect_surface()
        tic = self._tick("surface", tic)
        # 3. pressure Poisson equation
        m = self.m
        # quasi-compressibility: alpha rho p^{n+1}, or (p^{n+1} - p^n)/c_s^2 (sound_speed)
        comp = 1.0 / (s.sound_speed * s.sound_speed) if s.sound_speed > 0 else ALPHA * s.rho
        args = (self.pos, self.kind, self.surface, m, *self._nl_lap, self.re_lap,
                self.ktype_lap, dt * dt * self.lap_coef, comp,
                dt * dt * self.lap_coef * self.n0_lap)
        if self.reference:
            a_ip, a_ix, a_dat = K.ppe_matrix(*args)
        else:
            bufs = self._scratch("ppe", int(self._nl_lap[0][m]) + m, np.uint32, np.float64)
            a_ip, a_ix, a_dat = K.ppe_matrix_sorted(*args, *bufs)
        a = sp.csr_matrix((a_dat, a_ix.view(np.int32), a_ip.view(np.int32)), shape=(m, m))
        rel = (self.ndens[:m] - self.n0) / self.n0
        # density term: with a sound speed it is weighted by f = D/(D + 1/c_s^2), D the
        # Laplacian's lattice diagonal dt^2 <lap> (1 in still water where c_s dt >> dp, -> 0
        # for c_s dt << dp): once the pressure is carried from step to step, a density error
        # left in place would add gamma rho c_s^2 rel to it every sub-step (a water hammer of
        # 1.6 rho c_s U at dt = 2e-4 s instead of rho c_s U, more the shorter the sub-step).
        # Measuring it from the equation-of-state density of p^n instead (rho rel - p^n/c_s^2)
        # made the still-water column oscillate acoustically (hydrostatic RMS error 27 %).
        gam = GAMMA_PLAIN
        if self.lownoise:
            # the fastest particle matters only with density_time (an O(n) pass otherwise)
            gam = density_weight(s, dt, self._max_fluid_speed() if s.density_time > 0 else 0.0)
        if s.sound_speed > 0:
            lap_diag = dt * dt * self.lap_coef * self.n0_lap
            drel = s.rho * rel
            drel *= lap_diag / (lap_diag + comp)
            dens = gam * drel
        else:
            dens = gam * s.rho * rel     # (this operation order keeps results bit for bit)
        if self.match_idx.size and self.lownoise and s.matching.near_row_density != 1.0:
            dens[self._near_row()] *= s.matching.near_row_density   # where n counts the row
        if self.lownoise:
            divk = K.divergence_slip if s.wall_slip else K.divergence
            div = divk(self.pos, self.vel, self.kind, *self._nl_n, self.re_n,
                       self.grad_coef)[:m]
            b = -s.rho * dt * div + dens
        else:
            b = dens
        if s.sound_speed > 0:
            b += comp * self.p[:m]
        b[self.surface[:m] | (self.kind[:m] > K.WALL)] = 0.0
        tic = self._tick("assemble", tic)
        x0 = self.p[:m].copy()
        x0[self.surface[:m]] = 0.0
        pm, info = self.psolver.solve(a, b, x0)
        self.last_solve = info
        tic = self._tick("solve", tic)
        if not info.converged or not np.all(np.isfinite(pm)):
            raise SolverDiverged(
                f"pressure solve did not converge: relative residual {info.residual:.3g} after "
                f"{info.iterations} CG iterations (tolerance {s.cg_rtol:g}, {m} unknowns, "
                f"{int(self.surface.sum())} free-surface particles)", solver=self.name,
                time=self.time)
        np.maximum(pm, 0.0, out=pm)   # negative pressures set to zero
        self.p[:m] = pm
        self.p[m:] = 0.0
        if self.body is not None:   # BODY: load of p^{n+1}, then v^{n+1}
            self.body.respond(self.p, self.pos, dt, self._tank_acceleration(t_new))
        # 4. pressure-gradient correction
        if self.lownoise:
            self._dummy_pressure()
            # the fast path's fused kernel computes the neighbourhood minimum itself
            phat = None if not self.reference else K.neighbourhood_minimum(
                self.pos, self.p, self.kind, *self._nl_n, self.re_n)
        else:
            phat = K.neighbourhood_minimum(self.pos, self.p, self.kind, *self._nl_n, self.re_n)
        grad = self._gradient(phat)
        du = -(dt / s.rho) * grad[fl]
        self.vel[fl] += du
        self.pos[fl] += dt * du
        if self.shift_coef > 0:
            coef = self.shift_coef
            if s.shifting_scale == "displacement":
                coef *= self._max_fluid_speed() * dt / s.dp
            self.pos += K.shifting(self.pos, self.kind, self._shift_mask(), *self._nl, self.re_n,
                                   coef, s.dp)
        self._damping(dt)
        if self.body is not None and s.body.keep_out:   # BODY: no centre inside the polygon
            self.body.keep_out(self.pos, self.vel, fl)
        tic = self._tick("correction", tic)
        self.time = t_new
        self.step_count += 1
        if not K.state_ok(self.pos, self.vel, self.p, self.kind, *self.box):
            self._check()
        self._tick("checks", tic)

    def _fluid(self):
        """Index of the fluid particles: the slice [0, n_fluid) when they are the first ones
        (the lattice puts them first; a slice is cheaper than a mask), else the mask."""
        fl = self.kind == K.FLUID
        nf = int(np.count_nonzero(fl))
        return slice(0, nf) if fl[:nf].all() else fl

    def _gradient(self, phat: np.ndarray | None) -> np.ndarray:
        """Pressure gradient on the fluid particles. plain: ``(d/n0) sum_j (p_j - p_hat_i)
        e_ij`` over fluid and wall neighbours (Koshizuka & Oka 1996). lownoise ('corrected'):
        the ``(p_j - p_i)`` sum over fluid, wall and dummy neighbours times the inverse moment
        matrix (Khayyer & Gotoh 2011), plus the short-range repulsion below dp with its
        pressure scale at least ``repulsion_floor`` rho g dp; ``phat`` the neighbourhood
        minimum (None: the fused kernel computes it)."""
        s = self.settings
        if not self.lownoise:
            return K.pressure_gradient(self.pos, self.p, phat, self.kind, *self._nl_n, self.re_n,
                                       self.grad_coef, K.WALL)
        floor = s.repulsion_floor * s.rho * s.g * s.dp
        if phat is None:   # the fast path: the three kernels below in one pass, bit for bit
            return K.corrected_gradient(self.pos, self.p, self.kind, *self._nl_n, self.re_n,
                                        self.grad_coef, K.DUMMY, CORRECTION_MIN, s.dp, floor)
        grad = K.pressure_gradient(self.pos, self.p, self.p, self.kind, *self._nl_n, self.re_n,
                                   self.grad_coef, K.DUMMY)
        c = K.gradient_correction(self.pos, self.kind, *self._nl_n, self.re_n, self.grad_coef,
                                  K.DUMMY, CORRECTION_MIN, self.kind == K.FLUID)
        gx = c[:, 0] * grad[:, 0] + c[:, 1] * grad[:, 1]
        grad[:, 1] = c[:, 1] * grad[:, 0] + c[:, 2] * grad[:, 1]
        grad[:, 0] = gx
        grad += K.short_range_repulsion(self.pos, self.p, phat, self.kind, *self._nl_n, s.dp,
                                        self.grad_coef, floor, K.DUMMY)
        return grad

    def _dummy_pressure(self) -> None:
        """Dummy particles take the pressure of their wall particle (the nearest one of the
        initial lattice, same motion group) plus the hydrostatic increment
        ``rho g (z_wall - z_dummy)``, so that the symmetric gradient sees a full, consistent
        neighbourhood at walls."""
        s = self.settings
        d, w = self.dummy_idx, self.dummy_parent
        if d.size:
            self.p[d] = np.maximum(self.p[w] + s.rho * s.g * (self.pos[w, 1] - self.pos[d, 1]),
                                   0.0)

    def _damping(self, dt: float) -> None:
        d = self.settings.damping
        if d.x_end <= d.x_start or d.strength == 0:
            return
        # only the fluid inside the zone (outside it the factor is 1: the same bits)
        fl = np.flatnonzero((self.pos[:, 0] > d.x_start) & (self.kind == K.FLUID))
        x = self.pos[fl, 0]
        xr = np.clip((x - d.x_start) / (d.x_end - d.x_start), 0.0, 1.0)
        f = np.maximum(0.0, 1.0 - dt * d.strength * xr * xr)
        self.vel[fl] *= f[:, None]

    def _check(self) -> None:
        fl = self.kind == K.FLUID
        bad = ~np.isfinite(self.pos).all(1) | ~np.isfinite(self.vel).all(1)
        bad |= ~np.isfinite(self.p)
        if np.any(bad):
            i = int(np.nonzero(bad)[0][0])
            raise SolverDiverged(
                f"NaN/inf in the state: {int(bad.sum())} particles, first #{i} "
                f"(kind {int(self.kind[i])}) at x = {self._ref_xy(i)}", solver=self.name,
                time=self.time)
        x0, x1, z0, z1 = self.box
        out = fl & ((self.pos[:, 0] < x0) | (self.pos[:, 0] > x1) | (self.pos[:, 1] < z0)
                    | (self.pos[:, 1] > z1))
        if np.any(out):
            i = int(np.nonzero(out)[0][0])
            raise SolverDiverged(
                f"{int(out.sum())} fluid particles left the domain x in [{x0:.4g}, {x1:.4g}], "
                f"z in [{z0:.4g}, {z1:.4g}] m; first #{i} at (x, z) = "
                f"({self.pos[i, 0]:.4g}, {self.pos[i, 1]:.4g}) m with velocity "
                f"({self.vel[i, 0]:.3g}, {self.vel[i, 1]:.3g}) m/s", solver=self.name,
                time=self.time)

    def _ref_xy(self, i: int) -> str:
        x, z = self._nl_pos[i] if self._nl_pos is not None else self.ref[i]
        return f"(about {x:.4g}, {z:.4g}) m at the last neighbour search"

    # ------------------------------------------------------------------ interfaces
    def boundaries(self):
        if self.settings.tank.bottom == "matching":
            return {"matching": Boundary("matching", provides=("p", "z", "x", "ke"),
                                         accepts=("u_x", "u_z"))}
        return {}

    def get_interface(self, name: str) -> Interface:
        self._boundary(name)
        idx = self.match_idx
        pts = self.pos[idx].copy()
        nrm = self._patch_normals() if self.patch else np.tile([0.0, -1.0], (idx.size, 1))
        mm = self.match_mean
        if mm is not None and abs(mm[0] - self.time) <= 1e-12 * max(1.0, abs(self.time)):
            q, ke = mm[1].copy(), mm[2].copy()
        else:
            q, ke = self._matching_head()
        if self.patch:   # no head where there was no water at the start
            q[self.match_dry] = np.nan
            ke[self.match_dry] = np.nan
        # reported as a pressure: the coupling's P/rho + g z (with the row's z) gives q back
        p = self.settings.rho * (q - self.settings.g * pts[:, 1])
        return Interface(points=pts, normals=nrm,
                         fields={"p": p, "z": pts[:, 1].copy(), "x": pts[:, 0].copy(),
                                 "ke": ke}, time=self.time)

    def _patch_normals(self) -> np.ndarray:
        """Unit normals out of the fluid at a patch's polyline points: (1, 0) on the right
        side, (0, -1) on the bottom, (-1, 0) on the left side (a corner is its side's)."""
        x = self.ref[self.match_idx, 0]
        nrm = np.tile([0.0, -1.0], (x.size, 1))
        nrm[x > self.length - 0.5 * self.settings.dp] = (1.0, 0.0)
        nrm[x < 0.5 * self.settings.dp] = (-1.0, 0.0)
        return nrm

    def _matching_head(self) -> tuple[np.ndarray, np.ndarray]:
        """The head q = P/rho + g z at the matching particles (m^2/s^2; matching.pressure)
        and the kinetic head ke = |u|^2/2 of the fluid near each, at the current state."""
        s = self.settings
        ms = s.matching
        pts = self.pos[self.match_idx]
        q = self.p[self.match_idx] / s.rho + s.g * pts[:, 1]
        radius = ms.radius * s.dp
        if radius <= self.re_lap and self._nl is not None:
            # the fluid neighbours of the row from the Verlet list (it holds every pair
            # within re_lap); all particles passed, the pairs pick the fluid ones
            pairs = self._matching_pairs()
            fpos, fp, fv = self.pos, self.p, self.vel
            if ms.pressure == "fluid":  # the compiled twin of fluid_head, both heads at once
                slope = self._head_slope()
                if slope is None:
                    slope = np.zeros((pts.shape[0], 2))
                q, ke = K.row_head(pts, fpos, fp, fv, self.kind, pairs[0], pairs[1], radius,
                                   s.rho, s.g, np.ascontiguousarray(slope, dtype=float), q)
                return self._head_to_line(q), ke
        else:
            pairs = None
            fl = np.nonzero((self.kind == K.FLUID)
                            & (self.pos[:, 1] < pts[:, 1].max() + radius))[0]
            fpos, fp, fv = self.pos[fl], self.p[fl], self.vel[fl]
        if ms.pressure in ("fluid", "fit"):
            slope = self._head_slope()
            q = fluid_head(pts, fpos, fp, s.rho, s.g, radius, q, fit=ms.pressure == "fit",
                           slope=slope, pairs=pairs)
        # kinetic head |u|^2/2 of the fluid near each matching particle (the Bernoulli term
        # the seed paper drops; a case adds it with combine ... ke = 1.0)
        ke = fluid_head(pts, fpos, 0.5 * np.sum(fv ** 2, axis=1), 1.0, 0.0, radius,
                        np.zeros(pts.shape[0]), pairs=pairs)
        return self._head_to_line(q), ke

    def _head_slope(self) -> np.ndarray | None:
        """The head's gradient (dq/dx, dq/dz) at each matching particle that
        matching.head_slope = 'acceleration' assumes, (n, 2) 1/s^2: -a, a the particle's
        acceleration (Euler: grad q = -Du/Dt); the row moves vertically only, so there
        dq/dx = 0. None with head_slope = 'none'."""
        if self.settings.matching.head_slope != "acceleration":
            return None
        sx = -self.match_ax if self.patch else np.zeros(self.match_idx.size)
        return np.column_stack([sx, -self.match_az])

    def _head_to_line(self, q: np.ndarray) -> np.ndarray:
        """matching.head_level = 'line': the row's head carried from the row's height
        -depth + zeta to the fixed line z = -depth with dq/dz = -a_row: q + a_row zeta (a
        patch's points to their rest positions: q + a . displacement)."""
        if self.settings.matching.head_level != "line":
            return q
        if self.patch:
            return q + self.match_az * self.match_dz + self.match_ax * self.match_dx
        return q + self.match_az * self.match_dz

    def _shift_mask(self) -> np.ndarray:
        """Particles that particle shifting moves: interior fluid (not flagged free surface,
        n >= beta n0) and, unless `matching.near_row_shifting`, not where the number density
        counts the matching row or its dummies (rigid vertical columns: the exact motion looks
        compressed there, which the shift, like the density term of `near_row_density`,
        would resist)."""
        ok = (self.kind == K.FLUID) & ~self.surface & (self.ndens >= SURFACE_DENSITY * self.n0)
        if self.match_idx.size and not self.settings.matching.near_row_shifting:
            ok[self._near_row()] = False
        return ok

    def _near_row(self) -> np.ndarray:
        """Indices (< m) of the PPE rows whose number density counts a particle of the matching
        group (the row, its dummies): the row itself and the fluid within re_n of it, from the
        re_n sub-list (symmetric) at the current positions."""
        ip, ix = self._nl_n
        mem = self.match_members
        start, stop = ip[mem], ip[mem + 1]
        cnt = (stop - start).astype(np.int64)
        off = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        nb = np.asarray(ix)[np.repeat(start, cnt) + off].astype(np.int64)
        near = np.zeros(self.m, bool)   # a mask, not np.unique: no sort every sub-step
        near[nb[nb < self.m]] = True
        near[mem[mem < self.m]] = True
        return np.flatnonzero(near)

    def _matching_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(row index, particle index) of the fluid particles in the Verlet list of each
        matching particle; cached until the list is rebuilt."""
        key = (getattr(self, "rebuilds", 0), id(self._nl))
        if getattr(self, "_mpairs_key", None) != key:
            ip, ix = self._nl
            start, stop = ip[self.match_idx], ip[self.match_idx + 1]
            cnt = (stop - start).astype(np.int64)
            rows = np.repeat(np.arange(self.match_idx.size), cnt)
            off = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            cols = np.asarray(ix)[np.repeat(start, cnt) + off].astype(np.int64)
            keep = self.kind[cols] == K.FLUID
            self._mpairs = (rows[keep], cols[keep])
            self._mpairs_key = key
        return self._mpairs

    def set_interface(self, name: str, interface: Interface) -> None:
        self._boundary(name)
        n = self.match_idx.size
        if interface.size != n:
            order = "along the polyline" if self.patch else "in order of x"
            raise ValueError(f"matching interface needs {n} values (one per matching particle, "
                             f"{order}), got {interface.size}")
        if self.patch and "u_x" not in interface.fields:
            raise ValueError("a patch's matching interface needs u_x as well as u_z (its "
                             "sides move horizontally)")
        self.match_uz = np.array(interface["u_z"], dtype=float)
        if "u_x" in interface.fields:
            self.match_ux = np.array(interface["u_x"], dtype=float)

    # ------------------------------------------------------------------ state
    _STATE = ("pos", "vel", "p", "kind", "group", "column", "ref", "surface", "ndens")
    _PATCH = ("match_dx", "match_ux_prev", "match_ax", "match_ux_last")   # sides' motion

    def save_state(self):
        st = {k: getattr(self, k).copy() for k in self._STATE}
        st["nl_pos"] = self._nl_pos.copy()
        st.update(self.psolver.state())
        st["time"] = float(self.time)
        st["step_count"] = int(self.step_count)
        if self.body is not None:   # BODY
            st.update(self.body.state())
        if self.match_idx.size:
            st["match_uz"] = self.match_uz.copy()
            st["match_ux"] = self.match_ux.copy()
            st["match_dz"] = self.match_dz.copy()
            st["match_uz_prev"] = self.match_uz_prev.copy()
            st["match_az"] = self.match_az.copy()
            st["match_uz_last"] = self.match_uz_last.copy()
            if self.patch:
                for k in self._PATCH:
                    st[k] = getattr(self, k).copy()
            if self.match_mean is not None:
                st["match_mean_t"] = float(self.match_mean[0])
                st["match_mean_q"] = self.match_mean[1].copy()
                st["match_mean_ke"] = self.match_mean[2].copy()
        return st

    def restore_state(self, state) -> None:
        for k in self._STATE:
            setattr(self, k, np.array(state[k]).copy())
        self.time = float(state["time"])
        self.step_count = int(state["step_count"])
        if self.body is not None:   # BODY
            self.body.set_state(state)
        if self.match_idx.size:
            self.match_uz = np.array(state["match_uz"]).copy()
            self.match_ux = np.array(state["match_ux"]).copy()
            self.match_dz = np.array(state["match_dz"]).copy()
            self.match_uz_prev = np.array(state.get("match_uz_prev", self.match_uz)).copy()
            self.match_az = np.array(state.get("match_az", 0.0 * self.match_uz)).copy()
            self.match_uz_last = np.array(state.get("match_uz_last", self.match_uz)).copy()
            if self.patch:
                for k in self._PATCH:
                    setattr(self, k, np.array(state[k]).copy())
            self.match_mean = None
            if "match_mean_t" in state:
                self.match_mean = (float(state["match_mean_t"]),
                                   np.array(state["match_mean_q"]).copy(),
                                   np.array(state["match_mean_ke"]).copy())
        # the same neighbour list (built from the same positions) and the same preconditioner
        cur = self.pos
        self.pos = np.array(state["nl_pos"]).copy()
        self._refresh_neighbours(force=True)
        self.pos = cur
        self.psolver.set_state(state)

    # ------------------------------------------------------------------ output
    def snapshot(self):
        keep = self.kind != K.GHOST
        return {"points": self.pos[keep].copy(), "p": self.p[keep].copy(),
                "u_x": self.vel[keep, 0].copy(), "u_z": self.vel[keep, 1].copy(),
                "kind": self.kind[keep].astype(float), "free_surface":
                self.surface[keep].astype(float),
                "body": (self.group[keep] == B.GROUP_BODY).astype(float)}   # BODY

    def surface_elevation(self, x: float, half_width: float | None = None) -> float:
        """Free-surface elevation at x: highest fluid particle within +-half_width (default
        dp) of x, plus dp/2 (the top of its cell), minus the still-water level."""
        s = self.settings
        hw = s.dp if half_width is None else half_width
        fl = (self.kind == K.FLUID) & (np.abs(self.pos[:, 0] - x) <= hw)
        if not np.any(fl):
            return float("nan")
        return float(self.pos[fl, 1].max() + 0.5 * s.dp - s.tank.water_level)

    def water_column(self, x: float) -> float:
        """Free-surface elevation at x read as the water over it, as a capacitance probe reads
        the wetted length of its wire: ``dp sum_i max(0, 1 - |x_i - x| / dp)`` over the fluid
        particles (each of area dp^2; the hat weights of a lattice column sum to 1 whatever x),
        plus the bottom z = -depth, minus the still-water level. Spray above the surface and
        air below it do not count as water. Exact on the initial lattice."""
        s = self.settings
        fl = self.kind == K.FLUID
        w = np.maximum(0.0, 1.0 - np.abs(self.pos[fl, 0] - x) / s.dp)
        return float(s.dp * w.sum() - s.tank.depth - s.tank.water_level)

    def probe_pressure(self, x: float, z: float) -> float:
        """Mean pressure of fluid and wall particles within re_n of (x, z) (NaN if none)."""
        sel = self.kind <= K.WALL
        d = np.hypot(self.pos[:, 0] - x, self.pos[:, 1] - z)
        near = sel & (d < self.re_n)
        if not np.any(near):
            return float("nan")
        return float(self.p[near].mean())

    def field_info(self):
        return {
            "p": ("Pa", "particle pressure (on the matching boundary: rho (q - g z) from the "
                  "head q)"),
            "u_x": ("m/s", "horizontal particle velocity"),
            "u_z": ("m/s", "vertical particle velocity"),
            "kind": ("1", "particle kind: 0 fluid, 1 wall, 2 dummy"),
            "free_surface": ("1", "1 on a free-surface particle, 0 elsewhere"),
            "body": ("1", "1 on a particle of the floating body, 0 elsewhere"),
            "x": ("m", "x of the matching particles"),
            "z": ("m", "z of the matching particles"),
            "ke": ("m^2/s^2", "kinetic head |u|^2/2 of the fluid near each matching particle"),
            "p_max": ("Pa", "largest fluid pressure"),
            "n_fluid": ("1", "number of fluid particles"),
            "volume": ("m^2", "fluid area, n_fluid dp^2 (volume per unit width)"),
            "n_surface": ("1", "number of free-surface fluid particles"),
            "kinetic_energy": ("J/m", "kinetic energy of the fluid per unit width"),
            "sub_steps": ("1", "MPS sub-steps since the start"),
            "eta": ("m", "free-surface elevation at the gauges (gauges), from the still-water "
                    "level"),
            "eta_column": ("m", "free-surface elevation at the gauges read as the water "
                           "column over them (water_column; fixed bottom only)"),
            "probe_p": ("Pa", "mean pressure near each probe (probes; probe_sample)"),
            "cg_iterations": ("1", "iterations of the last pressure solve"),
            "body_sway": ("m", "horizontal displacement of the body's centre of gravity"),
            "body_heave": ("m", "vertical displacement of the body's centre of gravity"),
            "body_roll": ("rad", "roll angle of the body (counter-clockwise)"),
            "body_keel": ("m", "z of the body's lowest point"),
            "body_force": ("N/m", "hydrodynamic force (F_x, F_z) on the body, per unit width"),
            "body_moment": ("N", "hydrodynamic moment about the centre of gravity, per unit "
                            "width (N m/m)"),
            "body_fluid_inside": ("1", "fluid particles whose centre is inside the body"),
            "body_fluid_depth": ("m", "deepest such centre below the body's boundary"),
            "body_fluid_returned": ("1", "fluid particles put back out of the body since the "
                                    "start (keep_out)"),
            "body_fluid_return_depth": ("m", "deepest of those below the body's boundary"),
        }

    def series(self):
        fl = self.kind == K.FLUID
        out: dict[str, float | np.ndarray] = {
            "p_max": float(self.p[fl].max()) if np.any(fl) else 0.0,
            "n_fluid": float(np.count_nonzero(fl)),
            "volume": float(np.count_nonzero(fl)) * self.settings.dp ** 2,
            "n_surface": float(np.count_nonzero(self.surface & fl)),
            "kinetic_energy": 0.5 * self.settings.rho * self.settings.dp ** 2
            * float((self.vel[fl] ** 2).sum()),
            # the cost driver: sub-steps so far (dt_max, or the Courant limit of the fastest
            # particle)
            "sub_steps": float(self.step_count),
        }
        if self.settings.gauges:
            out["eta"] = np.array([self.surface_elevation(x) for x in self.settings.gauges])
            if self.settings.tank.bottom == "wall":
                out["eta_column"] = np.array([self.water_column(x)
                                              for x in self.settings.gauges])
        if self.settings.probes:
            held = self.probe_mean
            if held is not None and held[0] == self.time:   # the mean over the last advance
                out["probe_p"] = held[1].copy()
            else:   # 'end', or no advance since (the initial state, a restart)
                out["probe_p"] = np.array([self.probe_pressure(x, z)
                                           for x, z in self.settings.probes])
        if self.body is not None:   # BODY
            out.update(self.body.series(self.pos[fl]))
        if self.last_solve is not None:
            out["cg_iterations"] = float(self.last_solve.iterations)
        return out
