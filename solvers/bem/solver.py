"""The lower region of the hybrid as a solver plugin: a precomputed Dirichlet-to-Neumann map.

Region [0, L] x [-h, -d] (still water z = 0, matching line z = -d, bottom z = -h), Laplace's
equation for phi, phi given on the matching line (top side, Dirichlet), dphi/dn = 0 on the bottom
and the end walls (Sueyoshi, Kihara & Kashiwagi 2007, section 2). The geometry
never changes and the region is quasi-static, so :meth:`BEMSolver.initialize` assembles the
influence matrices, LU-factorises once and precomputes the linear map

    phi(top nodes) -> (u_x, u_z)(top nodes),

u_z = dphi/dn from the BEM solution (the top's outward normal is +z) and u_x = dphi/dx from the
Dirichlet data (three-point, second order). One coupling step is one (n, n) matrix-vector
product plus a three-point stencil.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from cosim import Boundary, CouplingError, Interface, SettingsError, Solver, SolverDiverged
from cosim.config import param, settings_class
from cosim.solver import Estimate, Extent, Geometry

from . import kernel
from .geometry import build_mesh, rectangle_sides

MATCHING = "matching"


@settings_class
class BEMSettings:
    """Settings of the lower-region BEM (``[solvers.<name>]`` with ``type = "bem"``)."""

    length: float = param(5.0, doc="tank length L (x from 0 to L)", unit="m", gt=0)
    depth: float = param(0.5, doc="water depth h (bottom at z = -h)", unit="m", gt=0)
    matching_depth: float = param(0.15, doc="depth d of the matching line z = -d", unit="m",
                                  gt=0)
    spacing: float = param(0.02, doc="target node spacing where n_x / n_z are 0", unit="m",
                           gt=0)
    n_x: int = param(0, doc="elements on the top (matching) side and on the bottom; "
                     "0 = from spacing", ge=0)
    n_z: int = param(0, doc="elements on each end wall; 0 = from spacing", ge=0)
    grading: float = param(1.0, doc="middle-to-end element length ratio on every side "
                           "(>= 1, 1 = uniform; > 1 clusters nodes at the corners)", ge=1.0)
    backend: Literal["numba", "numpy"] = param("numba", doc="assembly kernel")
    corner: Literal["continuity", "extrapolate"] = param(
        "extrapolate", doc="Dirichlet-Neumann corner rows: phi continuity plus either the BIE "
        "at the corner ('continuity') or q extrapolated along the top ('extrapolate', ~10x "
        "smaller corner error; see solvers/bem/README.md)")

    def check(self) -> None:
        h, d = self.depth, self.matching_depth
        if not h > d:
            raise SettingsError(
                f"side 'left' and side 'right' (the end walls) would have height depth - "
                f"matching_depth = {h - d:.6g} m; the matching line z = -{d:g} m must lie above "
                f"the bottom z = -{h:g} m", key="matching_depth")
        for name, size, n in (("matching", self.length, self.n_x),
                              ("left", h - d, self.n_z)):
            if n == 0 and self.spacing > size:
                raise SettingsError(
                    f"side '{name}' ({size:.6g} m long) would get a single element: spacing "
                    f"{self.spacing:g} m is longer than the side", key="spacing")
        if self.n_x == 1 or self.n_z == 1:
            raise SettingsError("each side needs at least 2 elements",
                                key="n_x" if self.n_x == 1 else "n_z")

    def sides(self):
        return rectangle_sides(self.length, self.depth, self.matching_depth,
                               n_x=self.n_x or None, n_z=self.n_z or None, spacing=self.spacing,
                               grading=self.grading)


class BEMSolver(Solver):
    """Linear lower region: phi on the matching line in, velocity on the matching line out.

    Boundary ``"matching"`` (z = -d): accepts ``phi``; provides ``phi``, ``u_x``, ``u_z``
    (global components) and ``u_n`` (= u_z, along the outward normal (0, 1) of the BEM region)
    and ``u_t`` (= u_x, along +x). Points: the top nodes ordered by increasing x, corners
    included.
    """

    Settings = BEMSettings
    version = "1"

    def __init__(self, settings: BEMSettings, name: str = "") -> None:
        super().__init__(settings, name)
        self.mesh = None
        self._phi = None
        self._u = None

    # --- before a run ------------------------------------------------------------------
    # Dense (N, N) float64 matrices held at the peak of initialize (G, H, the system, its LU,
    # the two right-hand-side maps, a temporary): peak RSS slope between spacing 5 and 2.5 mm
    # (2,144 and 4,284 nodes) of cases/bem_lower/case.toml's region, 56 B per N^2.
    DENSE_MATRICES = 7

    @classmethod
    def geometry(cls, settings: BEMSettings) -> Geometry:
        """The region [0, length] x [-depth, -matching_depth] and its top side, the matching
        line (its nodes as the mesh places them; the mesh alone is cheap)."""
        s = settings
        mesh = build_mesh(s.sides(), key_prefix="")
        top = mesh.side_nodes(MATCHING)[::-1]
        ends = mesh.nodes[mesh.elements]
        shortest = float(np.hypot(*(ends[:, 1] - ends[:, 0]).T).min())
        edges = {"x1": ("length", s.length), "z1": ("matching_depth", s.matching_depth)}
        domain = Extent("the lower region", (0.0, s.length), (-s.depth, -s.matching_depth),
                        {**edges, "z0": ("depth", s.depth)})
        line = Extent("the matching line", (0.0, s.length),
                      (-s.matching_depth, -s.matching_depth),
                      {**edges, "z0": ("matching_depth", s.matching_depth)},
                      points=tuple(mesh.nodes[top, 0]))
        return Geometry(shortest, domain, {MATCHING: line})

    @classmethod
    def estimate(cls, settings: BEMSettings) -> Estimate:
        """Elements of the mesh; :attr:`DENSE_MATRICES` dense (N, N) matrices of N nodes."""
        mesh = build_mesh(settings.sides(), key_prefix="")
        n = len(mesh.nodes)
        return Estimate(len(mesh.elements), "elements", cls.DENSE_MATRICES * 8.0 * n * n)

    # --- lifecycle ---------------------------------------------------------------------
    def initialize(self, t0: float) -> None:
        s = self.settings
        self.time = float(t0)
        mesh = build_mesh(s.sides(), key_prefix="")
        self.mesh = mesh
        G, H = kernel.influence_matrices(mesh.nodes, mesh.elements, backend=s.backend)
        self.bvp = kernel.MixedBVP(mesh.nodes, mesh.elements, mesh.dirichlet, G=G, H=H,
                                   corner=s.corner)
        top = mesh.side_nodes(MATCHING)[::-1]          # increasing x
        self.top = top
        # unknowns for unit phi at each top node: q on the top, phi on the other sides
        X = self.bvp.dirichlet_to_unknowns(top)        # (N, n_top)
        self._to_boundary = X
        self._map_z = np.ascontiguousarray(X[top])     # q = dphi/dn = dphi/dz on the top
        # u_x = dphi/dx from the Dirichlet data: the three-point stencil along the top side
        # (s runs towards -x there), re-indexed to positions in `top`
        index, weights = kernel.tangential_stencil(mesh.nodes, mesh.elements)
        position = np.full(len(mesh.nodes), -1)
        position[top] = np.arange(len(top))
        self._ux_index = position[index[top]]
        if np.any(self._ux_index < 0):
            raise RuntimeError("tangential stencil on the matching line leaves the side")
        self._ux_weights = -weights[top]
        self._points = mesh.nodes[top].copy()
        self._normals = np.tile([0.0, 1.0], (len(top), 1))
        self._phi = np.zeros(len(top))
        self._u = np.zeros(2 * len(top))

    def _velocity(self, phi: np.ndarray) -> np.ndarray:
        """(u_x, u_z) on the top nodes stacked, (2 n,): one dense product and a stencil."""
        ux = np.einsum("kj,kj->k", self._ux_weights, phi[self._ux_index])
        return np.concatenate([ux, self._map_z @ phi])

    def advance(self, dt: float) -> None:
        u = self._velocity(self._phi)
        if not np.all(np.isfinite(u)):
            raise SolverDiverged("non-finite velocity on the matching line (phi had NaN/inf)",
                                 solver=self.name, time=self.time)
        self._u = u
        self.time += dt

    def apply(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u_x, u_z) on the top nodes for the potential ``phi`` there (no state change)."""
        u = self._velocity(np.asarray(phi, dtype=float))
        n = len(self.top)
        return u[:n], u[n:]

    # --- interfaces --------------------------------------------------------------------
    def boundaries(self):
        return {MATCHING: Boundary(MATCHING, provides=("phi", "u_x", "u_z", "u_n", "u_t"),
                                   accepts=("phi",))}

    def get_interface(self, name: str) -> Interface:
        self._boundary(name)
        n = len(self.top)
        ux, uz = self._u[:n], self._u[n:]
        return Interface(self._points.copy(), self._normals.copy(),
                         {"phi": self._phi.copy(), "u_x": ux.copy(), "u_z": uz.copy(),
                          "u_n": uz.copy(), "u_t": ux.copy()}, self.time)

    def set_interface(self, name: str, interface: Interface) -> None:
        self._boundary(name)
        phi = interface["phi"]
        if phi.shape != self._phi.shape:
            raise CouplingError(
                f"solver '{self.name}', boundary '{name}': got phi at {phi.shape[0]} points, "
                f"the matching line has {self._phi.shape[0]} nodes (interpolate to "
                "get_interface(...).points first)")
        if not np.all(np.isfinite(phi)):
            bad = int(np.flatnonzero(~np.isfinite(phi))[0])
            raise SolverDiverged(f"phi on the matching line is not finite at x = "
                                 f"{self._points[bad, 0]:.6g} m", solver=self.name,
                                 time=self.time)
        self._phi = np.array(phi, dtype=float)

    # --- state -------------------------------------------------------------------------
    def save_state(self):
        return {"time": self.time, "phi": self._phi.copy(), "u": self._u.copy()}

    def restore_state(self, state) -> None:
        self.time = float(state["time"])
        self._phi = np.array(state["phi"], dtype=float)
        self._u = np.array(state["u"], dtype=float)

    def max_stable_dt(self) -> float:
        return math.inf

    # --- output ------------------------------------------------------------------------
    def boundary_solution(self) -> tuple[np.ndarray, np.ndarray]:
        """phi and q = dphi/dn (outward) at every boundary node for the last phi set."""
        x = self._to_boundary @ self._phi
        phi = np.where(self.mesh.dirichlet, 0.0, x)
        q = np.where(self.mesh.dirichlet, x, 0.0)
        phi[self.top] = self._phi
        return phi, q

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """phi, u_x, u_z at interior points (P, 2) for the last phi set.

        Points must lie strictly inside [0, L] x [-h, -d]; within about one element length of
        the boundary the representation loses accuracy (as any BEM's)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        s = self.settings
        inside = ((pts[:, 0] > 0) & (pts[:, 0] < s.length) & (pts[:, 1] > -s.depth)
                  & (pts[:, 1] < -s.matching_depth))
        if not inside.all():
            bad = pts[np.flatnonzero(~inside)[0]]
            raise ValueError(f"point ({bad[0]:.6g}, {bad[1]:.6g}) is not strictly inside the "
                             f"lower region [0, {s.length:g}] x [-{s.depth:g}, "
                             f"-{s.matching_depth:g}] m")
        phi, q = self.boundary_solution()
        return kernel.evaluate_field(pts, self.mesh.nodes, self.mesh.elements, phi, q,
                                     backend=self.settings.backend)

    def snapshot(self):
        phi, q = self.boundary_solution()
        return {"points": self.mesh.nodes.copy(), "phi": phi, "dphi_dn": q}

    def field_info(self):
        return {"phi": ("m^2/s", "velocity potential"),
                "dphi_dn": ("m/s", "normal derivative of the potential (outward normal)"),
                "u_x": ("m/s", "horizontal velocity on the matching boundary"),
                "u_z": ("m/s", "vertical velocity on the matching boundary"),
                "u_n": ("m/s", "normal velocity on the matching boundary (outward)"),
                "u_t": ("m/s", "tangential velocity on the matching boundary"),
                "phi_mean": ("m^2/s", "mean of the potential on the matching boundary"),
                "matching_flux": ("m^2/s", "volume flux per unit width through the matching "
                                  "boundary, integral of u_z dx")}

    def series(self):
        n = len(self.top)
        uz = self._u[n:]
        x = self._points[:, 0]
        flux = float(np.sum(0.5 * (uz[1:] + uz[:-1]) * np.diff(x)))
        return {"phi_mean": float(np.mean(self._phi)), "matching_flux": flux}
