"""Compiled kernels of the 2D MPS solver (Koshizuka & Oka 1996) and its low-noise variants.

Every function takes arrays and scalars only (no settings, no logging, no I/O). A numpy twin of
each lives in :mod:`solvers.mps._reference`; ``tests/unit/test_mps_kernels.py`` checks that the
two agree.

Conventions
-----------
- ``pos`` (n, 2) positions (x, z), m; ``vel`` (n, 2) velocities, m/s.
- ``kind`` (n,) int8: 0 fluid, 1 wall (takes part in the pressure equation), 2 dummy (completes
  the number density only), 3 ghost (ignored: a particle removed from the computation).
- Neighbour lists are CSR: the neighbours of i are ``indices[indptr[i]:indptr[i+1]]`` (self
  excluded, symmetric), built with a cut-off ``rc`` >= every kernel radius (Verlet skin).
  Every kernel recomputes the distance and applies its own radius.
- Weight kinds ``ktype``: 0 = standard ``w(r) = re/r - 1`` (Koshizuka & Oka 1996);
  1 = higher-order Laplacian kernel ``3 re / r^3`` of Khayyer & Gotoh (2010, Appl. Ocean Res.
  32:124), i.e. ``d^2w/dr^2 - (1/r) dw/dr`` for the standard weight in 2D.
"""

from __future__ import annotations

import numba
import numpy as np

FLUID = 0
WALL = 1
DUMMY = 2
GHOST = 3


@numba.njit(cache=True, inline="always")
def _weight(r, re, ktype):
    if r >= re or r <= 0.0:
        return 0.0
    if ktype == 0:
        return re / r - 1.0
    return 3.0 * re / (r * r * r)


@numba.njit(cache=True)
def weight(r, re, ktype):
    """Kernel value: ``re/r - 1`` (ktype 0) or ``3 re/r^3`` (ktype 1) for 0 < r < re, else 0."""
    return _weight(r, re, ktype)


@numba.njit(cache=True)
def cell_sort(pos, x0, z0, cell, ncx, ncz):
    """Counting sort of particles into square cells of side ``cell``.

    Cell of particle i: ``(floor((x - x0)/cell), floor((z - z0)/cell))`` clipped to the grid.

    Returns
    -------
    start : (ncx*ncz + 1,) int64, particles of cell c are ``order[start[c]:start[c+1]]``.
    order : (n,) int64.
    """
    n = pos.shape[0]
    ncell = ncx * ncz
    cid = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = int(np.floor((pos[i, 0] - x0) / cell))
        cz = int(np.floor((pos[i, 1] - z0) / cell))
        cx = min(max(cx, 0), ncx - 1)
        cz = min(max(cz, 0), ncz - 1)
        c = cz * ncx + cx
        cid[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cid[i]
        order[fill[c]] = i
        fill[c] += 1
    return count, order


@numba.njit(cache=True)
def neighbour_list(pos, active, x0, z0, cell, ncx, ncz, rc):
    """All pairs closer than ``rc`` by a cell-list search (cell side >= rc), CSR form.

    Particles with ``active[i] == False`` get no neighbours and are nobody's neighbour.

    Returns
    -------
    indptr : (n+1,) int64; indices : (nnz,) int64 — neighbours of each particle in increasing
    order of cell then of index (self excluded).
    """
    n = pos.shape[0]
    start, order = cell_sort(pos, x0, z0, cell, ncx, ncz)
    rc2 = rc * rc
    counts = np.zeros(n + 1, np.int64)
    for sweep in range(2):
        if sweep == 1:
            for i in range(n):
                counts[i + 1] += counts[i]
            indices = np.empty(counts[n], np.int64)
            fill = counts[:-1].copy()
        else:
            indices = np.empty(0, np.int64)
            fill = counts[:-1].copy()
        for i in range(n):
            if not active[i]:
                continue
            xi = pos[i, 0]
            zi = pos[i, 1]
            cx = min(max(int(np.floor((xi - x0) / cell)), 0), ncx - 1)
            cz = min(max(int(np.floor((zi - z0) / cell)), 0), ncz - 1)
            for dz in range(-1, 2):
                jz = cz + dz
                if jz < 0 or jz >= ncz:
                    continue
                for dx in range(-1, 2):
                    jx = cx + dx
                    if jx < 0 or jx >= ncx:
                        continue
                    c = jz * ncx + jx
                    for k in range(start[c], start[c + 1]):
                        j = order[k]
                        if j == i or not active[j]:
                            continue
                        ddx = pos[j, 0] - xi
                        ddz = pos[j, 1] - zi
                        if ddx * ddx + ddz * ddz < rc2:
                            if sweep == 0:
                                counts[i + 1] += 1
                            else:
                                indices[fill[i]] = j
                                fill[i] += 1
    return counts, indices


@numba.njit(cache=True)
def number_density(pos, indptr, indices, re, ktype):
    """Particle number density ``n_i = sum_j w(|r_j - r_i|)`` (Koshizuka & Oka 1996, eq. 4).

    Returns (n,) float; every particle of the list counts (fluid, wall and dummy alike).
    """
    n = pos.shape[0]
    out = np.zeros(n)
    for i in range(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            s += _weight(np.sqrt(dx * dx + dz * dz), re, ktype)
        out[i] = s
    return out


@numba.njit(cache=True)
def neighbour_asymmetry(pos, indptr, indices, re, mask):
    """Length of the weighted mean direction to the neighbours,
    ``|F_i| = |(1/n_i) sum_j w_ij (r_j - r_i)/r_ij|`` (standard weight, radius re).

    Near 0 inside the fluid (neighbours all round), of order 0.3-0.5 on a free surface. Used as
    the auxiliary free-surface test (REFERENCES.md 1.3; cf. Khayyer, Gotoh & Shao 2009).
    Computed only where ``mask`` is True (0 elsewhere).
    """
    n = pos.shape[0]
    out = np.zeros(n)
    for i in range(n):
        if not mask[i]:
            continue
        fx = 0.0
        fz = 0.0
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r = np.sqrt(dx * dx + dz * dz)
            w = _weight(r, re, 0)
            if w > 0.0:
                fx += w * dx / r
                fz += w * dz / r
                s += w
        out[i] = np.sqrt(fx * fx + fz * fz) / s if s > 0.0 else 1.0
    return out


@numba.njit(cache=True)
def laplacian_vector(pos, vel, kind, indptr, indices, re, ktype, coef):
    """MPS Laplacian of the velocity on fluid particles,
    ``<lap u>_i = coef * sum_j K(r_ij) (u_j - u_i)`` over fluid and wall neighbours
    (Koshizuka & Oka 1996 eq. 9 with ``coef = 2d/(lambda n0)``; for ktype 1 the higher-order
    kernel with ``coef = 2d / sum_lattice K r^2``). Zero on non-fluid particles.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        if kind[i] != FLUID:
            continue
        sx = 0.0
        sz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > WALL:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            w = _weight(np.sqrt(dx * dx + dz * dz), re, ktype)
            sx += w * (vel[j, 0] - vel[i, 0])
            sz += w * (vel[j, 1] - vel[i, 1])
        out[i, 0] = coef * sx
        out[i, 1] = coef * sz
    return out


@numba.njit(cache=True)
def divergence(pos, vel, kind, indptr, indices, re, coef):
    """MPS divergence ``<div u>_i = (d/n0) sum_j (u_j - u_i).(r_j - r_i) w_ij / r_ij^2``
    (Koshizuka & Oka 1996 gradient model applied to u), ``coef = d/n0``, over fluid and wall
    neighbours, on fluid and wall particles (zero on dummies)."""
    n = pos.shape[0]
    out = np.zeros(n)
    for i in range(n):
        if kind[i] > WALL:
            continue
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > WALL:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            w = _weight(np.sqrt(r2), re, 0)
            if w > 0.0:
                s += w * ((vel[j, 0] - vel[i, 0]) * dx + (vel[j, 1] - vel[i, 1]) * dz) / r2
        out[i] = coef * s
    return out


@numba.njit(cache=True)
def ppe_matrix(pos, kind, surface, m, indptr, indices, re, ktype, lap_coef, diag_shift,
               dirichlet_diag):
    """Assemble the pressure Poisson matrix in CSR form over the first ``m`` particles
    (fluid and wall; the particle order puts them first, so row = particle index; a row whose
    particle is neither fluid nor wall, e.g. a ghost, is an identity row).

    Discretises ``-dt^2 <lap p>_i + alpha rho p_i`` (the caller folds dt^2 into ``lap_coef``
    and ``alpha rho`` into ``diag_shift``):
    ``A_ii = lap_coef sum_j K_ij + diag_shift``, ``A_ij = -lap_coef K_ij`` for fluid/wall
    neighbours j that are not free-surface particles. Free-surface rows are ``dirichlet_diag``
    times the identity (p = 0), and their columns are dropped, so A is symmetric positive
    definite. Koshizuka & Oka (1996) eq. 13; quasi-compressibility of Ikeda et al. (2001).

    Returns
    -------
    a_indptr (m+1,) int32, a_indices (nnz,) int32, a_data (nnz,): the CSR matrix with sorted
    rows and the diagonal stored in every row (a pair counts when 0 < r^2 < re^2).
    """
    re2 = re * re
    a_indptr = np.zeros(m + 1, np.int32)
    for i in range(m):
        c = 1
        if kind[i] <= WALL and not surface[i]:
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if j < m and kind[j] <= WALL and not surface[j]:
                    dx = pos[j, 0] - pos[i, 0]
                    dz = pos[j, 1] - pos[i, 1]
                    r2 = dx * dx + dz * dz
                    if 0.0 < r2 < re2:
                        c += 1
        a_indptr[i + 1] = a_indptr[i] + c
    nnz = a_indptr[m]
    a_indices = np.empty(nnz, np.int32)
    a_data = np.empty(nnz)
    for i in range(m):
        p0 = a_indptr[i]
        if kind[i] > WALL or surface[i]:
            a_indices[p0] = i
            a_data[p0] = dirichlet_diag
            continue
        q = p0 + 1
        diag = diag_shift
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > WALL:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            if not (0.0 < r2 < re2):
                continue
            r = np.sqrt(r2)
            w = re / r - 1.0 if ktype == 0 else 3.0 * re / (r * r2)
            diag += lap_coef * w
            if j < m and not surface[j]:
                a_indices[q] = j
                a_data[q] = -lap_coef * w
                q += 1
        a_indices[p0] = i
        a_data[p0] = diag
        # insertion sort of the row by column index (rows are short)
        for u in range(p0 + 1, q):
            cj = a_indices[u]
            cv = a_data[u]
            v = u - 1
            while v >= p0 and a_indices[v] > cj:
                a_indices[v + 1] = a_indices[v]
                a_data[v + 1] = a_data[v]
                v -= 1
            a_indices[v + 1] = cj
            a_data[v + 1] = cv
    return a_indptr, a_indices, a_data


@numba.njit(cache=True)
def neighbourhood_minimum(pos, p, kind, indptr, indices, re):
    """``p_hat_i = min(p_i, min_j p_j)`` over fluid/wall neighbours within re (Koshizuka &
    Oka 1996, used to keep the gradient model repulsive)."""
    n = pos.shape[0]
    out = np.zeros(n)
    for i in range(n):
        v = p[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > WALL:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            if dx * dx + dz * dz < re * re and p[j] < v:
                v = p[j]
        out[i] = v
    return out


@numba.njit(cache=True)
def pressure_gradient(pos, p, p_hat, kind, indptr, indices, re, coef, mode, maxkind):
    """Pressure gradient on fluid particles (zero elsewhere); neighbours j with
    ``kind[j] <= maxkind`` (1: fluid and wall; 2: also dummies, which then need a pressure).
    ``coef = d/n0``; ``e = (r_j - r_i) w_ij / r_ij^2``.

    mode 0, plain (Koshizuka & Oka 1996 eq. 8): ``(d/n0) sum_j (p_j - p_hat_i) e``.
    mode 1, momentum-conserving pair form (the antisymmetric pair force of CMPS, Khayyer &
    Gotoh 2008, Coastal Eng. J. 50:179, without neighbourhood minima):
    ``(d/n0) sum_j (p_i + p_j) e``; equal and opposite pair forces, exact for a linear field on
    a full neighbourhood only (the dummies must take part).
    mode 2, offset pair form: ``(d/n0) sum_j (p_i + p_j - 2 p_hat_i) e``; as mode 0 plus
    ``2 (p_i - p_hat_i) sum_j e``, which vanishes on a full neighbourhood; every pair term is
    repulsive and scales with the local pressure difference, not the absolute pressure.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        if kind[i] != FLUID:
            continue
        gx = 0.0
        gz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > maxkind:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            w = _weight(np.sqrt(r2), re, 0)
            if w == 0.0:
                continue
            if mode == 1:
                dp = p[i] + p[j]
            elif mode == 2:
                dp = p[i] + p[j] - 2.0 * p_hat[i]
            else:
                dp = p[j] - p_hat[i]
            gx += dp * dx * w / r2
            gz += dp * dz * w / r2
        out[i, 0] = coef * gx
        out[i, 1] = coef * gz
    return out


@numba.njit(cache=True)
def collision(pos, vel, kind, indptr, indices, dist, restitution):
    """Velocity change of the collision model (Koshizuka, Nobe & Oka 1998): a fluid particle i
    approaching a neighbour j closer than ``dist`` loses the approaching part of its relative
    normal velocity, ``du_i = -(1+e)/2 (v_n) e_ij`` for a fluid neighbour (equal masses) and
    ``-(1+e) v_n e_ij`` against a wall/dummy particle (infinite mass), with
    ``v_n = (u_i - u_j).e_ij > 0``, ``e_ij = (r_j - r_i)/r_ij``. Pairs are visited from the
    old velocities (Jacobi form: independent of the particle order).

    Returns (n, 2) velocity changes (zero for non-fluid particles).
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    d2 = dist * dist
    for i in range(n):
        if kind[i] != FLUID:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] == GHOST:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            if r2 >= d2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            ex = dx / r
            ez = dz / r
            vn = (vel[i, 0] - vel[j, 0]) * ex + (vel[i, 1] - vel[j, 1]) * ez
            if vn <= 0.0:
                continue
            f = 0.5 * (1.0 + restitution) if kind[j] == FLUID else (1.0 + restitution)
            out[i, 0] -= f * vn * ex
            out[i, 1] -= f * vn * ez
    return out


@numba.njit(cache=True)
def max_displacement2(pos, ref):
    """Largest squared displacement ``max_i |pos_i - ref_i|^2`` (Verlet-list rebuild test)."""
    m = 0.0
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - ref[i, 0]
        dz = pos[i, 1] - ref[i, 1]
        v = dx * dx + dz * dz
        if v > m:
            m = v
    return m


@numba.njit(cache=True)
def shifting(pos, kind, mask, indptr, indices, re, coef, dp):
    """Particle shifting (after Xu, Stansby & Laurence 2009, JCP 228:6703; Khayyer, Gotoh &
    Shimizu 2017, JCP 332:236): a displacement away from crowded neighbours,
    ``dr_i = -coef dp sum_j (dp / r_ij)^2 (r_j - r_i)/r_ij`` over neighbours within re (every
    kind but ghosts), for particles with ``mask[i]`` (the caller excludes the free surface).
    Zero for a particle at the centre of a perfect lattice.

    Returns (n, 2) displacements, m.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    re2 = re * re
    for i in range(n):
        if not mask[i]:
            continue
        sx = 0.0
        sz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] == GHOST:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            if not (0.0 < r2 < re2):
                continue
            r = np.sqrt(r2)
            f = dp * dp / r2 / r
            sx += f * dx
            sz += f * dz
        out[i, 0] = -coef * dp * sx
        out[i, 1] = -coef * dp * sz
    return out


@numba.njit(cache=True)
def short_range_repulsion(pos, p, p_hat, kind, indptr, indices, rs, coef, p_floor, maxkind):
    """Short-range stabiliser of the pressure gradient (gradient ``"stabilised"``), on fluid
    particles (zero elsewhere):
    ``(d/n0) 2 max(p_i - p_hat_i, p_floor) sum_j (rs/r_ij - 1) (r_j - r_i)/r_ij^2`` over
    neighbours with ``kind[j] <= maxkind`` closer than ``rs`` (= dp: zero on the undisturbed
    lattice, so the hydrostatic balance is untouched).

    It replaces the offset ``2 (p_i - p_hat_i) sum_j e_ij`` over the whole radius re, which is
    a central repulsion between lattice neighbours: on a square lattice its transverse
    (negative) stiffness beats the diagonals' longitudinal one, and the columns slide (still
    water grew spurious velocities with e-folding ~ sqrt(dp / 2g)). Acting only below dp, the
    repulsion keeps particles from clustering (the pure ``p_j - p_i`` form blew up at once)
    without that lattice instability; ``p_floor`` keeps it on the free surface (p = 0 there).
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    rs2 = rs * rs
    for i in range(n):
        if kind[i] != FLUID:
            continue
        gx = 0.0
        gz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > maxkind:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            if not (0.0 < r2 < rs2):
                continue
            w = rs / np.sqrt(r2) - 1.0
            gx += w * dx / r2
            gz += w * dz / r2
        s = 2.0 * max(p[i] - p_hat[i], p_floor) * coef
        out[i, 0] = s * gx
        out[i, 1] = s * gz
    return out


@numba.njit(cache=True)
def surface_normal(pos, kind, indptr, indices, re, mask):
    """Outward unit normal of a free-surface particle, ``-F_i / |F_i|`` with
    ``F_i = sum_j w_ij (r_j - r_i)/r_ij`` over non-ghost neighbours within re (the direction of
    :func:`neighbour_asymmetry`); computed where ``mask`` (zero elsewhere or if F = 0)."""
    n = pos.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        if not mask[i]:
            continue
        fx = 0.0
        fz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] == GHOST:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r = np.sqrt(dx * dx + dz * dz)
            w = _weight(r, re, 0)
            if w > 0.0:
                fx += w * dx / r
                fz += w * dz / r
        f = np.sqrt(fx * fx + fz * fz)
        if f > 0.0:
            out[i, 0] = -fx / f
            out[i, 1] = -fz / f
    return out


@numba.njit(cache=True)
def gradient_correction(pos, kind, indptr, indices, re, coef, maxkind, eig_min, mask):
    """Inverse of the MPS gradient's moment matrix, the correction of Khayyer & Gotoh (2011,
    J. Comput. Phys. 230:3093), on the particles with ``mask`` (fluid ones):
    ``M_i = (d/n0) sum_j w_ij (r_ij x r_ij) / r_ij^2`` over neighbours with
    ``kind[j] <= maxkind`` within re (``coef = d/n0``; M = I on the full square lattice), and
    ``grad_i = M_i^{-1} (d/n0) sum_j (p_j - p_i) r_ij w_ij / r_ij^2`` is exact for a linear
    field on any neighbourhood (e.g. the free surface's half support).

    Where the smaller eigenvalue of M_i is below ``eig_min`` (few or collinear neighbours:
    spray, thin jets) or off the mask the correction is the identity.

    Returns (n, 3): the entries (C_xx, C_xz, C_zz) of the symmetric C_i = M_i^{-1}.
    """
    n = pos.shape[0]
    out = np.zeros((n, 3))
    for i in range(n):
        out[i, 0] = 1.0
        out[i, 2] = 1.0
        if not mask[i]:
            continue
        axx = 0.0
        axz = 0.0
        azz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > maxkind:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r2 = dx * dx + dz * dz
            w = _weight(np.sqrt(r2), re, 0)
            if w == 0.0:
                continue
            axx += w * dx * dx / r2
            axz += w * dx * dz / r2
            azz += w * dz * dz / r2
        axx *= coef
        axz *= coef
        azz *= coef
        det = axx * azz - axz * axz
        half = 0.5 * (axx + azz)
        lmin = half - np.sqrt(max(half * half - det, 0.0))
        if lmin >= eig_min and det > 0.0:
            out[i, 0] = azz / det
            out[i, 1] = -axz / det
            out[i, 2] = axx / det
    return out
