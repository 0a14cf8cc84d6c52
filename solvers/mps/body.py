"""A freely floating rigid 2D body in the MPS solver: sway x, heave z, roll theta.

The body is a polygon (vertices in the body frame) filled near its boundary with a square
lattice of particles that move with it: the outer layer are wall particles (they take part in
the pressure equation, like the tank walls), the next ``layers - 1`` are dummies
(:func:`solvers.mps.polygon.particle_lattice`).

Kinematics. A body-frame point q is at ``r = X_G + R(theta) (q - q_G)`` in the tank, X_G the
centre of gravity, q_G its body-frame coordinates, theta the roll angle, positive
counter-clockwise (from +x towards +z, i.e. the right side going up), and moves with
``v + omega e_y x (r - X_G) = v + omega (-(r - X_G)_z, (r - X_G)_x)``.

Hydrodynamic load. The boundary is cut into pieces no longer than dp/8; each piece k (midpoint
s_k, outward normal n_k, length ds_k) takes the pressure of its nearest wall particle j,
extrapolated hydrostatically from the particle to the piece,
``p_k = max(0, p_j + rho g (z_j - z_k + c dp))`` (p_k = 0 where p_j = 0: a dry particle), so
that a wall layer half a spacing inside the boundary does not bias the buoyancy by rho g dp/2
per unit area; ``c = pressure_offset`` (default 1/2) makes up for the MPS pressure being zero
on the top fluid row, half a spacing below the free surface (measured: a fixed box of draft
3 dp carried 0.84 of its Archimedes force with c = 0, which is (D - dp/2)/D).
``F = -sum_k p_k n_k ds_k``, ``M = -sum_k (s_k - X_G) x n_k p_k ds_k`` (per unit length).

Coupling. Each MPS sub-step (``MPSSolver._step``): the body particles move with the body's
velocity ``v^n`` to ``X^{n+1} = X^n + dt v^n`` (before the pressure equation, whose source
sees their velocity), the pressure equation is solved, then the body is accelerated by the load
of the new pressure, ``v^{n+1} = v^n + dt a^n`` (symplectic Euler). An explicit exchange is
unstable when the body is lighter than the fluid it accelerates (the added mass m_a): the load
at step n answers the acceleration of step n-1 with ``-m_a a^{n-1}``, so
``a^n = (F0 - m_a a^{n-1}) / M`` is multiplied by ``-m_a/M`` per step (the added-mass
instability of partitioned schemes; Causin, Gerbeau & Nobile 2005, CMAME 194:4506). We add a
coupling mass ``M_c`` on both sides (the "artificial added mass" stabilisation):

    ``(M + M_c) a^n = F^n + M_c a^{n-1}``

Its fixed point is the true dynamics ``(M + m_a) a = F0``; the error of a step is multiplied by
``(M_c - m_a) / (M + M_c)``, which is below 1 in magnitude for any ``M_c > (m_a - M)/2``; with
``M_c ~ m_a`` it is near 0. The default M_c is an impulsive (high-frequency, p = 0 on the
free surface) added mass from the waterline beam B and draft D, by flat plates in a half plane:
heave ``rho pi B^2 / 8`` (a plate of width B), sway ``rho pi D^2 / 2`` (a plate of depth D),
roll ``rho pi B^4 / 256`` (a plate of width B turning about its centre). What it costs: a lag
of a few sub-steps (~ms) in the response to a change of load. Measured
(``tests/verification/test_mps_body_deck.py``): a 16 kg/m box whose heave added mass is
~36 kg/m, plain explicit exchange: the load per output jumps between 1.1 and 2.4 Mg and the box
hardly moves; with the default coupling mass the load stays within 0.97..1.04 Mg.
"""

from __future__ import annotations

import math

import numpy as np

from cosim import SettingsError
from cosim.config import param, settings_class

from . import polygon as P

GROUP_BODY = 5


@settings_class
class BodySettings:
    """A rigid floating body (empty polygon: none). 2D: masses and forces per unit length."""

    polygon: tuple[tuple[float, float], ...] = param(
        (), doc="vertices (x, z) in the body frame, in order around the body (closed "
        "implicitly; either orientation); empty: no body", unit="m")
    position: tuple[float, ...] = param(
        (0.0, 0.0), doc="(x, z) in the tank of the body frame's origin at the start (for a "
        "polygon drawn about its waterline centre: the waterline centre)", unit="m")
    angle: float = param(0.0, doc="initial roll angle about the centre of gravity, positive "
                         "counter-clockwise (right side up)", unit="rad", gt=-1.5, lt=1.5)
    velocity: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), doc="initial velocity of the centre of gravity (u_x, u_z) in m/s and "
        "roll rate in rad/s (free decays from the lattice-aligned rest position without "
        "moving the body off the fluid lattice)")
    mass: float = param(0.0, doc="mass per unit length; 0: rho times the area under the "
                        "still-water level at the start (the Archimedes mass)", unit="kg/m",
                        ge=0)
    cog: tuple[float, ...] = param((), doc="centre of gravity (x, z) in the body frame; "
                                   "empty: the polygon's centroid", unit="m")
    inertia: float = param(0.0, doc="moment of inertia about the centre of gravity per unit "
                           "length; 0: that of a homogeneous body of this mass", unit="kg m",
                           ge=0)
    free_sway: bool = param(True, doc="sway (x) free; false: fixed")
    free_heave: bool = param(True, doc="heave (z) free; false: fixed")
    free_roll: bool = param(True, doc="roll free; false: fixed")
    spring_sway: float = param(0.0, doc="linear spring in sway towards the initial x of the "
                               "centre of gravity (force per unit length per metre)",
                               unit="N/m^2", ge=0)
    damper_sway: float = param(0.0, doc="linear damper in sway", unit="N s/m^2", ge=0)
    coupling_mass: tuple[float, ...] = param(
        (), doc="stabilising coupling mass (sway kg/m, heave kg/m, roll kg m) of the "
        "fluid-body exchange (see solvers/mps/body.py); empty: the impulsive added mass of "
        "the waterline beam and draft; (0, 0, 0): plain explicit exchange (unstable for "
        "light bodies)", ge=0)
    extrapolate: bool = param(True, doc="extrapolate the wall particles' pressure "
                              "hydrostatically to the body surface for the load")
    pressure_offset: float = param(
        0.5, doc="add pressure_offset rho g dp to the load on wetted pieces: the MPS pressure "
        "is zero on the top fluid row, half a spacing below the free surface its particles "
        "stand for (solvers/mps/README.md, Limits), so every wetted pressure is "
        "rho g dp/2 short; set 0 once the zero-pressure surface is moved up", ge=0, le=2)
    layers: int = param(4, doc="particle layers inside the boundary (1 wall + dummies); "
                        "3 or more cover the Laplacian's radius 3.1 dp", ge=1, le=8)
    keep_out: bool = param(True, doc="a fluid particle whose centre ends a step inside the "
                           "polygon is put back on the boundary (dp/1000 outside) and its "
                           "inward velocity relative to the body removed; counted (since the "
                           "start) in the outputs body_fluid_returned / body_fluid_return_depth")

    @property
    def enabled(self) -> bool:
        return len(self.polygon) > 0

    def vertices(self) -> np.ndarray:
        """Body-frame vertices, counter-clockwise (raises PolygonError)."""
        return P.normalise(self.polygon)

    def check(self) -> None:
        if not self.enabled:
            return
        try:
            v = self.vertices()
        except P.PolygonError as exc:
            raise SettingsError(f"body polygon: {exc}", key="polygon") from None
        if len(self.position) != 2:
            raise SettingsError(f"position must be (x, z), got {self.position}", key="position")
        if self.cog:
            if len(self.cog) != 2:
                raise SettingsError(f"cog must be (x, z), got {self.cog}", key="cog")
            if not P.contains(v, np.array([self.cog]))[0]:
                raise SettingsError(f"the centre of gravity {tuple(self.cog)} lies outside the "
                                    f"polygon (body frame)", key="cog")
        if len(self.velocity) != 3:
            raise SettingsError(f"velocity must be (u_x, u_z, omega), got {self.velocity}",
                                key="velocity")
        if self.coupling_mass and len(self.coupling_mass) != 3:
            raise SettingsError("coupling_mass needs three values (sway, heave, roll) or none",
                                key="coupling_mass")


def placed_vertices(b: BodySettings) -> np.ndarray:
    """Vertices in the tank at the start."""
    v = b.vertices()
    qg = np.asarray(b.cog, dtype=float) if b.cog else P.area_properties(v)[1]
    xg = np.asarray(b.position, dtype=float) + qg
    return xg + (v - qg) @ _rot(b.angle).T


def check_in_tank(s) -> None:
    """Cross-checks of the body against the tank (called from ``Settings.check``): inside the
    tank with room for the particle layers, clear of the plunger, able to float."""
    b = s.body
    if not b.enabled:
        return
    t = s.tank
    v = placed_vertices(b)
    lo, hi = v.min(0), v.max(0)
    gap = s.dp
    if lo[0] < gap or hi[0] > t.length - gap:
        side = "left" if lo[0] < gap else "right"
        raise SettingsError(f"the body spans x in [{lo[0]:.4g}, {hi[0]:.4g}] m: it is through "
                            f"the {side} end wall of the tank x in [0, {t.length}] m (keep "
                            f"a spacing dp clear)", key="body.position")
    if lo[1] < -t.depth + gap:
        raise SettingsError(f"the body's keel z = {lo[1]:.4g} m is at or below the bottom "
                            f"z = {-t.depth} m (too deep a draft or position)",
                            key="body.position")
    if hi[1] > t.water_level + t.wall_height:
        raise SettingsError(f"the body's top z = {hi[1]:.4g} m is above the walls (z = "
                            f"{t.water_level + t.wall_height} m): raise tank.wall_height",
                            key="body.position")
    w = s.wavemaker
    if w.kind == "plunger" and lo[0] < w.plunger_width + 2 * gap:
        raise SettingsError(f"the body (x >= {lo[0]:.4g} m) overlaps the plunger "
                            f"(x <= {w.plunger_width} m)", key="body.position")
    sub = P.clip_below(v, t.water_level)
    a_sub = P.signed_area(sub) if len(sub) >= 3 else 0.0
    if b.mass == 0 and a_sub <= 0:
        raise SettingsError("mass = 0 asks for the Archimedes mass, but the body is not in the "
                            "water at the start", key="body.mass")
    a = P.signed_area(b.vertices())
    if b.free_heave and b.mass > s.rho * a:
        raise SettingsError(f"the body (mass {b.mass:.4g} kg/m) is heavier than the water it "
                            f"can displace ({s.rho * a:.4g} kg/m): it would sink",
                            key="body.mass")


def _rot(th: float) -> np.ndarray:
    c, sn = math.cos(th), math.sin(th)
    return np.array([[c, -sn], [sn, c]])


class RigidBody:
    """State and dynamics of the body; positions/velocities of its particles in the solver's
    arrays at ``idx``.

    Parameters
    ----------
    b : BodySettings. rho, g, dp : of the solver. water_level : still water z (Archimedes mass).
    """

    def __init__(self, b: BodySettings, rho: float, g: float, dp: float,
                 water_level: float) -> None:
        self.b = b
        self.rho, self.g, self.dp = rho, g, dp
        v = b.vertices()
        area, centroid, j_area = P.area_properties(v)
        self.qg = np.asarray(b.cog, dtype=float) if b.cog else centroid
        self.verts_rel = v - self.qg
        self.xg0 = np.asarray(b.position, dtype=float) + self.qg
        placed = self.xg0 + self.verts_rel @ _rot(b.angle).T
        sub = P.clip_below(placed, water_level)
        self.area = area
        self.submerged_area0 = P.signed_area(sub) if len(sub) >= 3 else 0.0
        self.mass = b.mass if b.mass > 0 else rho * self.submerged_area0
        d2 = float(np.sum((centroid - self.qg) ** 2))
        self.inertia = b.inertia if b.inertia > 0 else self.mass * (j_area / area + d2)
        self.free = np.array([b.free_sway, b.free_heave, b.free_roll])
        # waterline beam and draft of the initial position (default coupling mass)
        self.beam, self.draft = self._waterline(placed, water_level)
        if b.coupling_mass:
            self.mc = np.array(b.coupling_mass, dtype=float)
        else:
            bw, dr = self.beam, self.draft
            self.mc = rho * np.array([math.pi * dr * dr / 2, math.pi * bw * bw / 8,
                                      math.pi * bw ** 4 / 256])
        self.minv = np.array([self.mass, self.mass, self.inertia])
        self.idx = np.zeros(0, dtype=np.int64)
        # state
        self.xg = self.xg0.copy()
        self.theta = float(b.angle)
        v0 = np.where(self.free, np.asarray(b.velocity, dtype=float), 0.0)
        self.v = v0[:2].copy()
        self.omega = float(v0[2])
        self.acc = np.zeros(3)
        self.force = np.zeros(2)     # hydrodynamic force of the last step, N/m
        self.moment = 0.0            # hydrodynamic moment about X_G, N m/m
        self.returned = 0            # keep_out: particles put back since the start (cumulative)
        self.return_depth = 0.0      # ... and the deepest of them below the boundary, m

    @staticmethod
    def _waterline(v: np.ndarray, zw: float) -> tuple[float, float]:
        sub = P.clip_below(v, zw)
        if len(sub) < 3:
            return float(np.ptp(v[:, 0])), 0.0
        on = np.abs(sub[:, 1] - zw) < 1e-9 * max(1.0, abs(zw))
        beam = float(np.ptp(sub[on, 0])) if on.sum() >= 2 else float(np.ptp(sub[:, 0]))
        return beam, float(zw - sub[:, 1].min())

    # ------------------------------------------------------------------ particles
    def particles(self, dp: float) -> tuple[np.ndarray, np.ndarray]:
        """Tank positions (k, 2) and layers (k,) of the body particles at the start."""
        q, layer = P.particle_lattice(self.verts_rel + self.qg, dp, self.b.layers)
        self.q_rel0 = q - self.qg
        return self.xg0 + self.q_rel0 @ _rot(self.theta).T, layer

    def attach(self, idx: np.ndarray, pos: np.ndarray, is_wall: np.ndarray) -> None:
        """Remember the solver indices of the body particles (``idx``, their body-frame
        coordinates from ``pos`` at the start) and build the load's boundary pieces."""
        self.idx = np.asarray(idx, dtype=np.int64)
        self.q_rel = (pos[self.idx] - self.xg) @ _rot(self.theta)    # R^T (r - X_G)
        s, n, ds = P.boundary_samples(self.verts_rel, self.dp / 8)
        walls = self.idx[is_wall]
        from scipy.spatial import cKDTree
        _, k = cKDTree(self.q_rel[is_wall]).query(s)
        self.s_rel, self.n_rel, self.ds, self.owner = s, n, ds, walls[k]

    def place(self, pos: np.ndarray, vel: np.ndarray) -> None:
        """Put the body particles at the body's position and give them its velocity."""
        rel = self.q_rel @ _rot(self.theta).T
        pos[self.idx] = self.xg + rel
        vel[self.idx, 0] = self.v[0] - self.omega * rel[:, 1]
        vel[self.idx, 1] = self.v[1] + self.omega * rel[:, 0]

    # ------------------------------------------------------------------ dynamics
    def move(self, dt: float, pos: np.ndarray, vel: np.ndarray) -> None:
        """Advance the position by dt with the current velocity (first half of the step)."""
        self.xg = self.xg + dt * self.v
        self.theta += dt * self.omega
        self.place(pos, vel)

    def load(self, p: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, float]:
        """Hydrodynamic force (2,) N/m and moment about X_G, N m/m, from the particle
        pressures (see the module docstring)."""
        r = _rot(self.theta)
        s = self.xg + self.s_rel @ r.T
        n = self.n_rel @ r.T
        pj = p[self.owner]
        rg = self.rho * self.g
        dz = pos[self.owner, 1] - s[:, 1] if self.b.extrapolate else 0.0
        pk = np.where(pj > 0, np.maximum(pj + rg * (dz + self.b.pressure_offset * self.dp),
                                         0.0), 0.0)
        f = -(pk * self.ds)[:, None] * n
        arm = s - self.xg
        m = float(np.sum(arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0]))
        return f.sum(0), m

    def respond(self, p: np.ndarray, pos: np.ndarray, dt: float, a_frame: float = 0.0) -> None:
        """Accelerate the body by the load of the new pressure, gravity, spring and damper
        (second half of the step), with the coupling mass (module docstring). ``a_frame``: the
        tank's horizontal acceleration when the solver works in a swaying tank's frame (the
        body then feels ``-M a_frame`` like the fluid)."""
        f, m = self.load(p, pos)
        self.force, self.moment = f, m
        fx = (f[0] - self.b.spring_sway * (self.xg[0] - self.xg0[0])
              - self.b.damper_sway * self.v[0] - self.mass * a_frame)
        fz = f[1] - self.mass * self.g
        total = np.array([fx, fz, m])
        a = (total + self.mc * self.acc) / (self.minv + self.mc)
        a[~self.free] = 0.0
        self.acc = a
        self.v = self.v + dt * a[:2]
        self.omega += dt * a[2]

    def keep_out(self, pos: np.ndarray, vel: np.ndarray, fluid) -> int:
        """Put fluid particles (index ``fluid`` into pos/vel) whose centre lies inside the
        polygon back on its nearest boundary point, dp/1000 outside, and remove the inward
        normal component of their velocity relative to the body's velocity there. Returns how
        many were moved (also added to ``returned``; the deepest to ``return_depth``)."""
        v = self.vertices_now()
        ins = self._inside(v, pos[fluid])
        if ins.size == 0:
            return 0
        idx = np.arange(len(pos))[fluid][ins]
        q, n = P.closest_boundary(v, pos[idx])
        depth = np.hypot(*(pos[idx] - q).T)
        pos[idx] = q + (1e-3 * self.dp) * n
        arm = q - self.xg
        vb = np.column_stack([self.v[0] - self.omega * arm[:, 1],
                              self.v[1] + self.omega * arm[:, 0]])
        un = np.sum((vel[idx] - vb) * n, axis=1)
        vel[idx] -= np.minimum(un, 0.0)[:, None] * n
        self.returned += int(idx.size)
        self.return_depth = max(self.return_depth, float(depth.max()))
        return int(idx.size)

    # ------------------------------------------------------------------ state and output
    def state(self) -> dict:
        return {"body_xg": self.xg.copy(), "body_theta": self.theta, "body_v": self.v.copy(),
                "body_omega": self.omega, "body_acc": self.acc.copy(),
                "body_force": self.force.copy(), "body_moment": self.moment,
                "body_returned": float(self.returned), "body_return_depth": self.return_depth}

    def set_state(self, st: dict) -> None:
        self.xg = np.array(st["body_xg"], dtype=float).copy()
        self.theta = float(st["body_theta"])
        self.v = np.array(st["body_v"], dtype=float).copy()
        self.omega = float(st["body_omega"])
        self.acc = np.array(st["body_acc"], dtype=float).copy()
        self.force = np.array(st["body_force"], dtype=float).copy()
        self.moment = float(st["body_moment"])
        self.returned = int(st.get("body_returned", 0))
        self.return_depth = float(st.get("body_return_depth", 0.0))

    def vertices_now(self) -> np.ndarray:
        return self.xg + self.verts_rel @ _rot(self.theta).T

    def fluid_inside(self, pos_fluid: np.ndarray) -> tuple[int, float]:
        """Number of fluid particles whose centre lies inside the body's polygon, and the
        largest depth of such a centre below the boundary (m; 0 if none). The wall particles
        stand dp/2 inside the boundary: a centre less than about dp/2 inside is a particle
        pressed against the wall layer, deeper is one that went through it."""
        v = self.vertices_now()
        ins = self._inside(v, pos_fluid)
        if ins.size == 0:
            return 0, 0.0
        return int(ins.size), float(P.distance(v, pos_fluid[ins]).max())

    @staticmethod
    def _inside(v: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Indices of the points (m, 2) strictly inside the polygon v: candidates from the
        strip of the polygon's x range first (few), then its z range, then the polygon test."""
        lo, hi = v.min(0), v.max(0)
        x = pts[:, 0]
        cand = np.flatnonzero((x >= lo[0]) & (x <= hi[0]))
        z = pts[cand, 1]
        cand = cand[(z >= lo[1]) & (z <= hi[1])]
        return cand[P.contains(v, pts[cand])] if cand.size else cand

    def series(self, pos_fluid: np.ndarray) -> dict:
        v = self.vertices_now()
        n_in, depth = self.fluid_inside(pos_fluid)
        return {"body_sway": float(self.xg[0] - self.xg0[0]),
                "body_heave": float(self.xg[1] - self.xg0[1]),
                "body_roll": self.theta,
                "body_keel": float(v[:, 1].min()),
                "body_force": self.force.copy(), "body_moment": self.moment,
                "body_fluid_inside": float(n_in), "body_fluid_depth": depth,
                "body_fluid_returned": float(self.returned),
                "body_fluid_return_depth": self.return_depth}


def add_to_lattice(lat, body: RigidBody, dp: float):
    """The tank lattice with the body's particles added (group GROUP_BODY) and the fluid
    particles removed whose centre is inside the body or less than dp/2 outside it; particles
    re-sorted fluid, wall, dummy (stable). Returns a new Lattice."""
    from ._kernels import DUMMY, FLUID, WALL
    from .geometry import Lattice

    v = body.vertices_now()
    fl = lat.kind == FLUID
    sd = P.signed_distance(v, lat.pos)
    drop = fl & (sd > -0.5 * dp + 1e-6 * dp)
    bpos, layer = body.particles(dp)
    keep = ~drop
    pos = np.vstack([lat.pos[keep], bpos])
    kind = np.concatenate([lat.kind[keep], np.where(layer == 1, WALL, DUMMY).astype(np.int8)])
    group = np.concatenate([lat.group[keep], np.full(len(bpos), GROUP_BODY, np.int16)])
    column = np.concatenate([lat.column[keep], np.full(len(bpos), -1, np.int64)])
    order = np.lexsort((np.arange(kind.size), kind))
    return Lattice(pos=pos[order].copy(), kind=kind[order].copy(), group=group[order].copy(),
                   column=column[order].copy())
