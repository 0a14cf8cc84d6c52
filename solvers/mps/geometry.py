"""Initial particle lattices: a rectangular tank of fluid, wall and dummy particles, optional
rectangular wall bodies (e.g. the plunger box) and an optional matching row as the bottom,
optionally with matching columns as the end walls (a particle patch).

Square lattice of spacing dp. Walls sit half a spacing outside the fluid: a wall at x = 0 has
its wall-particle row at x = -dp/2 and the first fluid column at x = +dp/2, so a fluid particle
stands for the cell [x - dp/2, x + dp/2]. With ``bottom = "matching"`` the matching row is the
row z = bottom_z itself (the seed paper's row "starting on z = -d") and the fluid starts one
spacing above it. With ``sides = "matching"`` too the end walls are the matching columns x = 0
and x = length themselves, and the fluid columns stand at x = dp, ..., length - dp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._kernels import DUMMY, FLUID, WALL

GROUP_FLUID = -1
GROUP_FIXED = 0
GROUP_WAVEMAKER = 1
GROUP_MATCHING = 2
GROUP_LEFT_END = 3
GROUP_RIGHT_END = 4


@dataclass
class Lattice:
    """Particles of the initial state, fluid first, then walls, then dummies.

    pos (n, 2) m; kind (n,) int8; group (n,) int16 (which prescribed motion moves a wall or
    dummy particle; -1 for fluid); column (n,) int64 (for matching-row and their dummy
    particles: the index of their column in order of x; with matching sides, for every particle
    of the matching group: the index, along the matching polyline, of the matching particle it
    moves with; -1 otherwise).
    """

    pos: np.ndarray
    kind: np.ndarray
    group: np.ndarray
    column: np.ndarray

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kind == FLUID))


def _axes(dp: float, length: float, bottom_z: float, top_z: float, layers: int, bottom: str,
          sides: str):
    """Lattice indices and coordinates along each axis, and which of them lie in the fluid box:
    (nx, ix, xs, in_x, kz, zs, in_z). Walls half a spacing outside the fluid; a matching row
    (column) on z = bottom_z (x = 0, x = length), the fluid one spacing inside it."""
    nx = int(round(length / dp))
    if sides == "matching":
        ix = np.arange(-(layers - 1), nx + layers)
        xs = ix * dp
        in_x = (ix >= 1) & (ix <= nx - 1)
    else:
        ix = np.arange(-layers, nx + layers)
        xs = (ix + 0.5) * dp
        in_x = (ix >= 0) & (ix <= nx - 1)
    if bottom == "wall":
        kz = np.arange(-layers, int(np.ceil((top_z - bottom_z) / dp)))
        zs = bottom_z + (kz + 0.5) * dp
        in_z = kz >= 0
    else:
        kz = np.arange(-(layers - 1), int(np.ceil((top_z - bottom_z) / dp)) + 1)
        zs = bottom_z + kz * dp
        in_z = kz >= 1
    return nx, ix, xs, in_x, kz, zs, in_z


def patch_index(ix: np.ndarray, kz: np.ndarray, nx: int, kmax: int) -> np.ndarray:
    """Index along the matching polyline of a patch (``sides = "matching"``) of the matching
    particle at lattice node (ix, kz) or, for a node outside it, of the one it moves with (the
    nearest: the node clamped to ix in [0, nx], kz in [0, kmax]). The polyline runs as
    fnbem's window: the right side from its top (kz = kmax) down to the corner (ix = nx,
    kz = 0), the bottom from ix = nx - 1 to 1, the left side from the corner (0, 0) up; each
    corner belongs to its side."""
    i = np.clip(ix, 0, nx)
    k = np.clip(kz, 0, kmax)
    return np.where(i == nx, kmax - k,
                    np.where(i == 0, kmax + nx + k, kmax + nx - i)).astype(np.int64)


def tank(dp: float, length: float, bottom_z: float, top_z: float, fluid_x: tuple[float, float],
         fluid_top: float, layers: int = 4, bottom: str = "wall",
         boxes: tuple[tuple[float, float, float, float], ...] = (),
         box_group: int = GROUP_WAVEMAKER, left_group: int = GROUP_FIXED,
         sides: str = "wall") -> Lattice:
    """Rectangular tank x in [0, length], bottom at z = bottom_z, walls up to top_z.

    Parameters
    ----------
    dp : particle spacing, m.
    fluid_x : (x0, x1) horizontal extent of the initial water, m; fluid_top : its surface, m.
    layers : wall + dummy layers (1 wall layer, ``layers - 1`` dummy layers).
    bottom : "wall" (fixed bottom) or "matching" (a row of matching particles on z = bottom_z
        with ``layers - 1`` dummy rows below it; the end walls then move with the row).
    sides : "wall" or, with ``bottom = "matching"``, "matching": the end walls are columns of
        matching particles on x = 0 and x = length up to top_z, ``layers - 1`` dummy columns
        outside each; every particle of the matching group is in group GROUP_MATCHING, its
        ``column`` the polyline index of :func:`patch_index`.
    boxes : rectangles (x0, x1, z0, z1) of solid wall bodies inside the tank (fluid removed
        there); their outer particle layer is wall, the next ``layers - 1`` are dummy.
    box_group, left_group : motion group of the boxes and of the left end wall.
    """
    nx, ix, xs, _, kz, zs, _ = _axes(dp, length, bottom_z, top_z, layers, bottom, sides)
    X, Z = np.meshgrid(xs, zs)
    IX, KZ = np.meshgrid(ix, kz)
    X, Z, IX, KZ = X.ravel(), Z.ravel(), IX.ravel(), KZ.ravel()
    # Chebyshev layer index outside the fluid box [0, nx) x [0, inf) in lattice units
    # ([1, nx - 1] between matching columns: the columns themselves are layer 1)
    if sides == "matching":
        out_x = np.maximum(np.maximum(1 - IX, IX - (nx - 1)), 0)
    else:
        out_x = np.maximum(np.maximum(-IX, IX - (nx - 1)), 0)
    if bottom == "wall":
        out_z = np.maximum(-KZ, 0)
        inside = (out_x == 0) & (out_z == 0)
    else:
        out_z = np.maximum(1 - KZ, 0)   # row kz = 0 is layer 1 (the matching row)
        inside = (out_x == 0) & (KZ >= 1)
    layer = np.maximum(out_x, out_z)
    kind = np.full(X.shape, -1, dtype=np.int8)
    group = np.full(X.shape, GROUP_FLUID, dtype=np.int16)
    column = np.full(X.shape, -1, dtype=np.int64)
    eps = 1e-6 * dp
    fluid = inside & (X > fluid_x[0]) & (X < fluid_x[1]) & (Z <= fluid_top - 0.5 * dp + eps)
    kind[fluid] = FLUID
    solid = ~inside & (layer <= layers)
    kind[solid & (layer == 1)] = WALL
    kind[solid & (layer > 1)] = DUMMY
    group[solid] = GROUP_FIXED
    side = solid & (out_x > 0)
    if sides == "matching":
        group[solid] = GROUP_MATCHING
        column[solid] = patch_index(IX[solid], KZ[solid], nx, int(kz[-1]))
    elif bottom == "matching":
        row = solid & (out_x == 0)
        group[row] = GROUP_MATCHING
        column[row] = IX[row]
        group[side & (IX < 0)] = GROUP_LEFT_END
        group[side & (IX >= nx)] = GROUP_RIGHT_END
    else:
        group[side & (IX < 0) & (KZ >= 0)] = left_group
    for (bx0, bx1, bz0, bz1) in boxes:
        inb = (X > bx0) & (X < bx1) & (Z > bz0) & (Z < bz1)
        depth = np.minimum.reduce([X - bx0, bx1 - X, Z - bz0, bz1 - Z])
        blayer = np.ceil(depth / dp - 1e-9).astype(int)
        kind[inb & fluid] = -1
        bl = inb & (blayer <= layers) & inside
        kind[bl & (blayer == 1)] = WALL
        kind[bl & (blayer > 1)] = DUMMY
        group[bl] = box_group
    keep = kind >= 0
    pos = np.column_stack([X, Z])[keep]
    kind, group, column = kind[keep], group[keep], column[keep]
    order = np.lexsort((np.arange(kind.size), kind))   # fluid, wall, dummy; stable
    return Lattice(pos=pos[order].copy(), kind=kind[order].copy(), group=group[order].copy(),
                   column=column[order].copy())


def tank_counts(dp: float, length: float, bottom_z: float, top_z: float,
                fluid_x: tuple[float, float], fluid_top: float, layers: int = 4,
                bottom: str = "wall",
                boxes: tuple[tuple[float, float, float, float], ...] = (),
                sides: str = "wall") -> tuple[int, int]:
    """(fluid, total) particle counts of :func:`tank` with the same arguments, without building
    the lattice: every rule of :func:`tank` is a product of a rule on the column and one on the
    row, so each is counted on the two axes (memory of order nx + nz, not nx nz)."""
    _, ix, xs, in_x, kz, zs, in_z = _axes(dp, length, bottom_z, top_z, layers, bottom, sides)
    eps = 1e-6 * dp
    fx = in_x & (xs > fluid_x[0]) & (xs < fluid_x[1])
    fz = in_z & (zs <= fluid_top - 0.5 * dp + eps)
    count = lambda a, b: int(np.count_nonzero(a)) * int(np.count_nonzero(b))
    fluid = count(fx, fz)
    solid = ix.size * kz.size - count(in_x, in_z)   # every node outside the fluid box
    for (bx0, bx1, bz0, bz1) in boxes:
        bx, bz = (xs > bx0) & (xs < bx1), (zs > bz0) & (zs < bz1)
        fluid -= count(fx & bx, fz & bz)
        # layer of a box node: ceil(min(distance to the box's edges) / dp), the smaller of
        # the column's and the row's
        cx = np.ceil(np.minimum(xs - bx0, bx1 - xs) / dp - 1e-9)
        cz = np.ceil(np.minimum(zs - bz0, bz1 - zs) / dp - 1e-9)
        bx, bz = bx & in_x, bz & in_z
        solid += count(bx, bz) - count(bx & (cx > layers), bz & (cz > layers))
    return fluid, fluid + solid


def lattice_constants(re: float, ktype: int = 0, dp: float = 1.0) -> tuple[float, float]:
    """``n0 = sum_j K(r_j)`` and ``sum_j K(r_j) r_j^2`` over a full square lattice of spacing dp
    around one particle (Koshizuka & Oka 1996: n0 and ``lambda = sum K r^2 / sum K`` must come
    from the lattice, not from the continuum). Returns (n0, lambda)."""
    from ._reference import weight

    m = int(np.ceil(re / dp)) + 1
    g = np.arange(-m, m + 1) * dp
    X, Z = np.meshgrid(g, g)
    r = np.hypot(X, Z).ravel()
    w = weight(r, re, ktype)
    n0 = float(w.sum())
    lam = float((w * r**2).sum() / n0)
    return n0, lam
