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


@numba.njit(cache=True, inline="always", error_model="numpy")
def _weight(r, re, ktype):
    if r >= re or r <= 0.0:
        return 0.0
    if ktype == 0:
        return re / r - 1.0
    return 3.0 * re / (r * r * r)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _inverse_moment(axx, axz, azz, coef, eig_min):
    """(C_xx, C_xz, C_zz) of C = M^-1 for the moment sums (axx, axz, azz) times ``coef``; the
    identity where M's smaller eigenvalue is below ``eig_min`` or M is singular."""
    axx *= coef
    axz *= coef
    azz *= coef
    det = axx * azz - axz * axz
    half = 0.5 * (axx + azz)
    lmin = half - np.sqrt(max(half * half - det, 0.0))
    if lmin >= eig_min and det > 0.0:
        return azz / det, -axz / det, axx / det
    return 1.0, 0.0, 1.0


@numba.njit(cache=True, error_model="numpy")
def weight(r, re, ktype):
    """Kernel value: ``re/r - 1`` (ktype 0) or ``3 re/r^3`` (ktype 1) for 0 < r < re, else 0."""
    return _weight(r, re, ktype)


@numba.njit(cache=True, error_model="numpy")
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


@numba.njit(cache=True, inline="always", error_model="numpy")
def _cell_pairs(i, pos, active, start, order, x0, z0, cell, ncx, ncz, rc2, out, at, fill):
    """The neighbours of i closer than sqrt(rc2) from the 3 x 3 cells around it: counted, and
    written to ``out[at:]`` if ``fill``; returns their number."""
    if not active[i]:
        return 0
    xi = pos[i, 0]
    zi = pos[i, 1]
    cx = min(max(int(np.floor((xi - x0) / cell)), 0), ncx - 1)
    cz = min(max(int(np.floor((zi - z0) / cell)), 0), ncz - 1)
    c = 0
    for dz in range(-1, 2):
        jz = cz + dz
        if jz < 0 or jz >= ncz:
            continue
        for dx in range(-1, 2):
            jx = cx + dx
            if jx < 0 or jx >= ncx:
                continue
            cc = jz * ncx + jx
            for k in range(start[cc], start[cc + 1]):
                j = order[k]
                if j == i or not active[j]:
                    continue
                ddx = pos[j, 0] - xi
                ddz = pos[j, 1] - zi
                if ddx * ddx + ddz * ddz < rc2:
                    if fill:
                        out[at + c] = j
                    c += 1
    return c


@numba.njit(cache=True, error_model="numpy", parallel=True)
def neighbour_list(pos, active, x0, z0, cell, ncx, ncz, rc):
    """All pairs closer than ``rc`` by a cell-list search (cell side >= rc), CSR form: a
    counting pass and a filling pass, each over the particles in parallel.

    Particles with ``active[i] == False`` get no neighbours and are nobody's neighbour.

    Returns
    -------
    indptr : (n+1,) uint32; indices : (nnz,) uint32 — neighbours of each particle in
    increasing order of cell then of index (self excluded). Unsigned, so that the kernels'
    gathers ``pos[indices[k]]`` skip numba's negative-index test (about half the cost of a
    pair loop).
    """
    n = pos.shape[0]
    start, order = cell_sort(pos, x0, z0, cell, ncx, ncz)
    rc2 = rc * rc
    counts = np.zeros(n + 1, np.uint32)
    none = np.empty(0, np.uint32)
    for i in numba.prange(n):
        counts[i + 1] = _cell_pairs(i, pos, active, start, order, x0, z0, cell, ncx, ncz, rc2,
                                    none, 0, False)
    for i in range(n):
        counts[i + 1] += counts[i]
    indices = np.empty(counts[n], np.uint32)
    for i in numba.prange(n):
        _cell_pairs(i, pos, active, start, order, x0, z0, cell, ncx, ncz, rc2, indices,
                    np.int64(counts[i]), True)
    return counts, indices


@numba.njit(cache=True, error_model="numpy", parallel=True)
def sort_rows(indptr, indices):
    """Sort each row of a CSR index array in place (insertion sort, rows in parallel):
    ``indices[indptr[i]:indptr[i+1]]`` increasing (once per Verlet-list build)."""
    for i in numba.prange(indptr.shape[0] - 1):
        a = np.int64(indptr[i])
        b = np.int64(indptr[i + 1])
        for k in range(a + 1, b):
            v = indices[k]
            u = k - 1
            while u >= a and indices[u] > v:
                indices[u + 1] = indices[u]
                u -= 1
            indices[u + 1] = v


@numba.njit(cache=True, error_model="numpy", parallel=True)
def split_neighbour_list(pos, indptr, indices, r1, r2, b1=None, b2=None):
    """The pairs of a neighbour list that are closer than ``r1`` and than ``r2`` at the
    current positions: two CSR sub-lists, each row in the order of the full list (sort the
    full list's rows by index with :func:`sort_rows` to get sorted sub-lists, as
    :func:`ppe_matrix_sorted` needs).

    A kernel of radius re <= r1 gives bit for bit the same result on the first sub-list as on
    the full list: the pairs dropped are those its own test ``r < re`` drops (the test here
    is ``r^2 < r1^2 (1 + 1e-12)``, looser). On the lattice of the MPS step, 2.1 dp keeps 12 of
    the 34 pairs per particle of the 3.1 dp + skin list, 3.1 dp keeps 28.

    Rows in parallel: each row's kept pairs go to its own place in a buffer of the full
    list's layout (``b1``, ``b2``: uint32, at least as long as ``indices``; pass the same
    ones every call: fresh buffers of this size cost as much in page faults as the search),
    then to the compact lists.

    Returns
    -------
    indptr1, indices1, indptr2, indices2 : uint32 arrays.
    """
    n = pos.shape[0]
    c1 = r1 * r1 * (1.0 + 1e-12)
    c2 = r2 * r2 * (1.0 + 1e-12)
    if b1 is None:
        b1 = np.empty(indices.shape[0], np.uint32)
    if b2 is None:
        b2 = np.empty(indices.shape[0], np.uint32)
    ip1 = np.zeros(n + 1, np.uint32)
    ip2 = np.zeros(n + 1, np.uint32)
    for i in numba.prange(n):
        xi = pos[i, 0]
        zi = pos[i, 1]
        q1 = indptr[i]
        q2 = indptr[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = pos[j, 0] - xi
            dz = pos[j, 1] - zi
            d2 = dx * dx + dz * dz
            b1[q1] = j           # written always, kept only if close: no branch to mispredict
            b2[q2] = j
            q1 += d2 < c1
            q2 += d2 < c2
        ip1[i + 1] = q1 - indptr[i]
        ip2[i + 1] = q2 - indptr[i]
    for i in range(n):
        ip1[i + 1] += ip1[i]
        ip2[i + 1] += ip2[i]
    ix1 = np.empty(ip1[n], np.uint32)
    ix2 = np.empty(ip2[n], np.uint32)
    for i in numba.prange(n):
        a = indptr[i]
        for k in range(ip1[i + 1] - ip1[i]):
            ix1[ip1[i] + k] = b1[a + k]
        for k in range(ip2[i + 1] - ip2[i]):
            ix2[ip2[i] + k] = b2[a + k]
    return ip1, ix1, ip2, ix2


@numba.njit(cache=True, error_model="numpy", parallel=True)
def number_density(pos, indptr, indices, re, ktype):
    """Particle number density ``n_i = sum_j w(|r_j - r_i|)`` (Koshizuka & Oka 1996, eq. 4).

    Returns (n,) float; every particle of the list counts (fluid, wall and dummy alike).
    """
    n = pos.shape[0]
    out = np.zeros(n)
    for i in numba.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            s += _weight(np.sqrt(dx * dx + dz * dz), re, ktype)
        out[i] = s
    return out


@numba.njit(cache=True, error_model="numpy", parallel=True)
def neighbour_asymmetry(pos, indptr, indices, re, mask):
    """Length of the weighted mean direction to the neighbours,
    ``|F_i| = |(1/n_i) sum_j w_ij (r_j - r_i)/r_ij|`` (standard weight, radius re).

    Near 0 inside the fluid (neighbours all round), of order 0.3-0.5 on a free surface. Used as
    the auxiliary free-surface test (Khayyer, Gotoh & Shao 2009; docs/references.md, MPS).
    Computed only where ``mask`` is True (0 elsewhere).
    """
    n = pos.shape[0]
    out = np.zeros(n)
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def laplacian_vector(pos, vel, kind, indptr, indices, re, ktype, coef):
    """MPS Laplacian of the velocity on fluid particles,
    ``<lap u>_i = coef * sum_j K(r_ij) (u_j - u_i)`` over fluid and wall neighbours
    (Koshizuka & Oka 1996 eq. 9 with ``coef = 2d/(lambda n0)``; for ktype 1 the higher-order
    kernel with ``coef = 2d / sum_lattice K r^2``). Zero on non-fluid particles.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def divergence(pos, vel, kind, indptr, indices, re, coef):
    """MPS divergence ``<div u>_i = (d/n0) sum_j (u_j - u_i).(r_j - r_i) w_ij / r_ij^2``
    (Koshizuka & Oka 1996 gradient model applied to u), ``coef = d/n0``, over fluid and wall
    neighbours, on fluid and wall particles (zero on dummies)."""
    n = pos.shape[0]
    out = np.zeros(n)
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def divergence_slip(pos, vel, kind, indptr, indices, re, coef):
    """:func:`divergence` with free-slip walls: in a pair of a fluid particle and a wall
    particle w only the part of the relative velocity along the wall normal ``n_w`` counts,
    ``(u_j - u_i) -> ((u_j - u_i).n_w) n_w``; pairs of two fluid or two wall particles as in
    :func:`divergence`. ``n_w`` is the direction of ``sum_k w_wk (r_k - r_w)/r_wk`` over the
    wall and dummy neighbours k of the wall particle within re (into the wall; the sign does
    not matter): they belong to the same rigid lattice as w, so on a flat wall the pairs along
    it cancel exactly and n_w is the lattice normal (diagonal at a corner). Where it is zero
    the pair counts in full.

    Why: fluid sliding along a wall at U over the wall particles (spacing dp, at rest) sees
    the oblique wall pairs ahead of and behind it at distances that change with its offset
    along the wall, so the full divergence oscillates (0.016 U/dp at a quarter-spacing offset
    on the lattice, more off it) at the frequency U/dp although the flow is tangential; the PPE
    turns the compressive half into pressure pulses that push the particle back and up (the
    expansive half is clipped): a drag and lift on the fluid at the wall (solvers/mps/README.md,
    Boundaries). A fluid particle's own neighbour set is not used for the normal: it
    is as asymmetric as the divergence (tilted by the same offset).
    """
    n = pos.shape[0]
    nrm = np.zeros((n, 2))
    for i in numba.prange(n):
        if kind[i] != WALL:
            continue
        nx = 0.0
        nz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != WALL and kind[j] != DUMMY:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dz = pos[j, 1] - pos[i, 1]
            r = np.sqrt(dx * dx + dz * dz)
            w = _weight(r, re, 0)
            if w > 0.0:
                nx += w * dx / r
                nz += w * dz / r
        nn = np.sqrt(nx * nx + nz * nz)
        if nn > 1e-12 * re:
            nrm[i, 0] = nx / nn
            nrm[i, 1] = nz / nn
    out = np.zeros(n)
    for i in numba.prange(n):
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
                ux = vel[j, 0] - vel[i, 0]
                uz = vel[j, 1] - vel[i, 1]
                if kind[i] != kind[j]:          # one fluid, one wall particle
                    wi = j if kind[j] == WALL else i
                    nx = nrm[wi, 0]
                    nz = nrm[wi, 1]
                    if nx != 0.0 or nz != 0.0:
                        un = ux * nx + uz * nz
                        ux = un * nx
                        uz = un * nz
                s += w * (ux * dx + uz * dz) / r2
        out[i] = coef * s
    return out


@numba.njit(cache=True, inline="always", error_model="numpy")
def _lap_pair(pos, j, xi, zi, re, re2, ktype):
    """(in range, Laplacian weight) of the pair of the particle at (xi, zi) with j: the pair
    counts when ``0 < r^2 < re^2``; weight ``re/r - 1`` (ktype 0) or ``3 re / r^3``."""
    dx = pos[j, 0] - xi
    dz = pos[j, 1] - zi
    r2 = dx * dx + dz * dz
    if not (0.0 < r2 < re2):
        return False, 0.0
    r = np.sqrt(r2)
    return True, (re / r - 1.0 if ktype == 0 else 3.0 * re / (r * r2))


@numba.njit(cache=True, error_model="numpy")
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
            ok, w = _lap_pair(pos, j, pos[i, 0], pos[i, 1], re, re2, ktype)
            if not ok:
                continue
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def ppe_matrix_sorted(pos, kind, surface, m, indptr, indices, re, ktype, lap_coef, diag_shift,
                      dirichlet_diag, b_ix=None, b_dat=None):
    """:func:`ppe_matrix` in one pass over the pairs, for a neighbour list whose rows are
    sorted by index (the re_lap sub-list of :func:`split_neighbour_list`): the same matrix
    (pattern, order and off-diagonal values; the diagonal sums its terms in list order). Rows
    in parallel: each is written straight into its own slot (the list's row length + 1) of a
    buffer (``b_ix`` uint32, ``b_dat`` float, at least ``indptr[m] + m`` long; pass the same
    ones every call, fresh ones cost page faults), no counting pass, no sorting; then the rows
    are copied together.

    Returns
    -------
    a_indptr (m+1,) uint32, a_indices (nnz,) uint32, a_data (nnz,) float (view the index
    arrays as int32 for scipy).
    """
    re2 = re * re
    cap = np.int64(indptr[m]) + m
    if b_ix is None:
        b_ix = np.empty(cap, np.uint32)
    if b_dat is None:
        b_dat = np.empty(cap)
    a_indptr = np.zeros(m + 1, np.uint32)
    one = np.uint32(1)
    for i in numba.prange(m):
        q0 = np.uint32(indptr[i] + i)          # the row's slot
        q = q0
        if kind[i] > WALL or surface[i]:
            b_ix[q] = i
            b_dat[q] = dirichlet_diag
            a_indptr[i + 1] = one
            continue
        xi = pos[i, 0]
        zi = pos[i, 1]
        diag = diag_shift
        dpos = q
        placed = False
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] > WALL:
                continue
            ok, w = _lap_pair(pos, j, xi, zi, re, re2, ktype)
            if not ok:
                continue
            diag += lap_coef * w
            if j < m and not surface[j]:
                if not placed and j > i:
                    dpos = q            # the diagonal's slot, in column order
                    q += one
                    placed = True
                b_ix[q] = j
                b_dat[q] = -lap_coef * w
                q += one
        if not placed:
            dpos = q
            q += one
        b_ix[dpos] = i
        b_dat[dpos] = diag
        a_indptr[i + 1] = q - q0
    for i in range(m):
        a_indptr[i + 1] += a_indptr[i]
    nnz = a_indptr[m]
    a_ix = np.empty(nnz, np.uint32)
    a_dat = np.empty(nnz)
    for i in numba.prange(m):
        q0 = indptr[i] + i
        o = a_indptr[i]
        for k in range(a_indptr[i + 1] - o):
            a_ix[o + k] = b_ix[q0 + k]
            a_dat[o + k] = b_dat[q0 + k]
    return a_indptr, a_ix, a_dat


@numba.njit(cache=True, error_model="numpy", parallel=True)
def neighbourhood_minimum(pos, p, kind, indptr, indices, re):
    """``p_hat_i = min(p_i, min_j p_j)`` over fluid/wall neighbours within re (Koshizuka &
    Oka 1996, used to keep the gradient model repulsive)."""
    n = pos.shape[0]
    out = np.zeros(n)
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def pressure_gradient(pos, p, p_hat, kind, indptr, indices, re, coef, maxkind):
    """Pressure gradient on fluid particles (zero elsewhere), the plain MPS form of Koshizuka
    & Oka (1996, eq. 8): ``(d/n0) sum_j (p_j - p_hat_i) e_ij``, ``e_ij = (r_j - r_i) w_ij /
    r_ij^2``, ``coef = d/n0``, over neighbours j with ``kind[j] <= maxkind`` (1: fluid and
    wall; 2: also dummies, which then need a pressure). ``p_hat`` is the neighbourhood minimum,
    or ``p`` itself for the ``(p_j - p_i)`` sum of the corrected gradient.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    for i in numba.prange(n):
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
            dp = p[j] - p_hat[i]
            gx += dp * dx * w / r2
            gz += dp * dz * w / r2
        out[i, 0] = coef * gx
        out[i, 1] = coef * gz
    return out


@numba.njit(cache=True, error_model="numpy", parallel=True)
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
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy")
def all_finite(pos, vel):
    """True if every position and velocity is finite (the fast test before the detailed
    check that names the particle)."""
    for i in range(pos.shape[0]):
        if not (np.isfinite(pos[i, 0]) and np.isfinite(pos[i, 1]) and np.isfinite(vel[i, 0])
                and np.isfinite(vel[i, 1])):
            return False
    return True


@numba.njit(cache=True, error_model="numpy")
def state_ok(pos, vel, p, kind, x0, x1, z0, z1):
    """True if positions, velocities and pressures are finite and every fluid particle lies
    in the box ``[x0, x1] x [z0, z1]`` (the solver's safety check, fast path)."""
    for i in range(pos.shape[0]):
        if not (np.isfinite(pos[i, 0]) and np.isfinite(pos[i, 1]) and np.isfinite(vel[i, 0])
                and np.isfinite(vel[i, 1]) and np.isfinite(p[i])):
            return False
        if kind[i] == FLUID and not (x0 <= pos[i, 0] <= x1 and z0 <= pos[i, 1] <= z1):
            return False
    return True


@numba.njit(cache=True, error_model="numpy")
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


# ---------------------------------------------------------------------------- pressure solve
# An algebraic multigrid hierarchy is passed as a tuple of flat arrays (``hierarchy`` below):
# ``(lev, a_ip, a_ix, a_dat, invd, p_ip, p_ix, p_dat, cinv)``, where row l of the int64 table
# ``lev`` holds, for level l (0 = finest, L-1 = coarsest), ``[n_l, vec_off, a_ptr_off,
# p_ptr_off]``: level l's CSR operator A_l is ``a_ip[a_ptr_off : a_ptr_off + n_l + 1]``
# (absolute positions into a_ix/a_dat, column indices local to the level), its inverse
# diagonal ``invd[vec_off : vec_off + n_l]``; the prolongation P_l (n_l x n_{l+1}) likewise in
# p_* (levels 0..L-2; the restriction is P_l^T); ``cinv`` the (n_{L-1}, n_{L-1})
# pseudo-inverse of the coarsest operator. Index arrays are unsigned (uint32): numba then
# skips the negative-index test on every gather, which halves the cost of these loops. Level
# 0's operator is not stored: the current matrix is passed in its place (the hierarchy is
# reused over many steps while the fine matrix changes slowly).


@numba.njit(cache=True, error_model="numpy")
def _gs(ip, ix, dat, invd, x, b, forward):
    """One Gauss-Seidel sweep ``x_i += (b_i - sum_j a_ij x_j) / a_ii`` over the rows of a
    CSR operator (forward or backward); ``invd`` = 1/a_ii, 0 for a zero diagonal (the row is
    left alone, as in pyamg)."""
    n = x.shape[0]
    for k in range(n):
        i = k if forward else n - 1 - k
        s = 0.0
        for q in range(ip[i], ip[i + 1]):
            s += dat[q] * x[ix[q]]
        x[i] += (b[i] - s) * invd[i]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _spmv_row(ip, ix, dat, x, out, add, i):
    """Row i of :func:`_spmv`."""
    s = 0.0
    for q in range(ip[i], ip[i + 1]):
        s += dat[q] * x[ix[q]]
    if add:
        out[i] += s
    else:
        out[i] = s


@numba.njit(cache=True, error_model="numpy")
def _spmv(ip, ix, dat, x, out, add=False):
    """``out = A x`` (``out += A x`` with ``add``; the prolongation ``x += P x_c``) for CSR
    arrays."""
    for i in range(out.shape[0]):
        _spmv_row(ip, ix, dat, x, out, add, i)


@numba.njit(cache=True, error_model="numpy")
def _restrict(ip, ix, dat, x, b, p_ip, p_ix, p_dat, bc):
    """Coarse right-hand side ``b_c = P^T (b - A x)``, the residual scattered row by row."""
    bc[:] = 0.0
    for i in range(x.shape[0]):
        t = b[i]
        for u in range(ip[i], ip[i + 1]):
            t -= dat[u] * x[ix[u]]
        for q in range(p_ip[i], p_ip[i + 1]):
            bc[p_ix[q]] += p_dat[q] * t


@numba.njit(cache=True, error_model="numpy")
def block_partition(ip, ix, nb):
    """Rows of a CSR matrix in ``nb`` blocks of about equal size along the matrix graph: the
    rows in breadth-first order from a pseudo-peripheral row (the far end of a first search
    from row 0; in a long wave channel, from one end wall), cut into ``nb`` consecutive runs.
    Rows the search does not reach (free-surface identity rows, detached clusters) follow in
    index order. Deterministic: a function of the sparsity pattern only.

    Returns (n,) int64, the block of each row (all 0 for ``nb`` = 1).
    """
    n = ip.shape[0] - 1
    blk = np.zeros(n, np.int64)
    if nb <= 1 or n == 0:
        return blk
    order = np.empty(n, np.int64)
    seen = np.zeros(n, np.bool_)
    start = 0
    for sweep in range(2):
        seen[:] = False
        head = 0
        tail = 0
        seen[start] = True
        order[tail] = start
        tail += 1
        while head < tail:
            i = order[head]
            head += 1
            for q in range(ip[i], ip[i + 1]):
                j = np.int64(ix[q])
                if not seen[j]:
                    seen[j] = True
                    order[tail] = j
                    tail += 1
        if sweep == 0:
            start = order[tail - 1]
    for i in range(n):
        if not seen[i]:
            order[tail] = i
            tail += 1
    for k in range(n):
        blk[order[k]] = k * nb // n
    return blk


@numba.njit(cache=True, error_model="numpy", parallel=True)
def split_blocks(ip, ix, dat, blk, nb):
    """The finest operator cut along a row partition for the block Gauss-Seidel sweep: the
    rows of each block in increasing order (``rows[bptr[c]:bptr[c+1]]``), and the entries of
    row ``rows[k]`` stored at ``[rp[k], rp[k+1])`` in that order (a block's rows lie together
    in memory), those that couple to other blocks first (``[rp[k], rm[k])``), then the
    block's own (``[rm[k], rp[k+1])``), each part in the row's own entry order. Index arrays
    unsigned, as elsewhere (no negative-index test in the sweep's gathers)."""
    n = ip.shape[0] - 1
    one = np.uint64(1)
    bptr = np.zeros(nb + 1, np.uint64)
    for i in range(n):
        bptr[blk[i] + 1] += one
    for c in range(nb):
        bptr[c + 1] += bptr[c]
    rows = np.empty(n, np.uint32)
    fill = bptr[:nb].copy()
    for i in range(n):
        rows[fill[blk[i]]] = i
        fill[blk[i]] += one
    rp = np.zeros(n + 1, np.uint64)
    for k in range(n):
        i = rows[k]
        rp[k + 1] = rp[k] + (ip[i + 1] - ip[i])
    rm = np.empty(n, np.uint64)
    cols = np.empty(rp[n], np.uint32)
    vals = np.empty(rp[n])
    for k in numba.prange(n):
        i = rows[k]
        o = rp[k]
        for q in range(ip[i], ip[i + 1]):
            if blk[ix[q]] != blk[i]:
                cols[o] = ix[q]
                vals[o] = dat[q]
                o += one
        rm[k] = o
        for q in range(ip[i], ip[i + 1]):
            if blk[ix[q]] == blk[i]:
                cols[o] = ix[q]
                vals[o] = dat[q]
                o += one
    return rows, bptr, rp, rm, cols, vals


@numba.njit(cache=True, error_model="numpy")
def _gs_block(rows, lo, hi, rp, rm, cols, vals, invd, x, b, forward, xold):
    """The sweep of :func:`_gs_blocks` over one block, rows ``rows[lo:hi]``."""
    for t in range(hi - lo):
        k = lo + t if forward else hi - np.uint64(1) - t
        i = rows[k]
        s = 0.0
        for q in range(rp[k], rm[k]):
            s += vals[q] * xold[cols[q]]
        for q in range(rm[k], rp[k + 1]):
            s += vals[q] * x[cols[q]]
        x[i] += (b[i] - s) * invd[i]


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _gs_blocks(part, invd, x, b, forward, xold):
    """One block ("hybrid") Gauss-Seidel sweep on the finest level: within each block of
    ``part`` (:func:`split_blocks`) a Gauss-Seidel sweep over its rows, forward or backward;
    the entries that couple to other blocks use the values from before the sweep (Jacobi
    between blocks), so the blocks run in parallel and the result does not depend on the
    number of threads."""
    rows, bptr, rp, rm, cols, vals = part
    nb = bptr.shape[0] - 1
    for i in numba.prange(x.shape[0]):
        xold[i] = x[i]
    for c in numba.prange(nb):
        _gs_block(rows, bptr[c], bptr[c + 1], rp, rm, cols, vals, invd, x, b, forward, xold)


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _spmv_par(ip, ix, dat, x, out, add=False):
    """:func:`_spmv` with the rows in parallel (each row's sum in the same order: the same
    bits whatever the number of threads)."""
    for i in numba.prange(out.shape[0]):
        _spmv_row(ip, ix, dat, x, out, add, i)


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _restrict_chunks(ip, ix, dat, x, b, p_ip, p_ix, p_dat, bc, nch, work):
    """:func:`_restrict` over ``nch`` chunks of rows in parallel, each scattering into its
    own part of ``work`` (nch * len(bc)), summed in chunk order (one chunk: bit for bit
    :func:`_restrict`)."""
    n = x.shape[0]
    nc = bc.shape[0]
    for c in numba.prange(nch):
        acc = work[c * nc:(c + 1) * nc]
        acc[:] = 0.0
        for i in range(c * n // nch, (c + 1) * n // nch):
            t = b[i]
            for u in range(ip[i], ip[i + 1]):
                t -= dat[u] * x[ix[u]]
            for q in range(p_ip[i], p_ip[i + 1]):
                acc[p_ix[q]] += p_dat[q] * t
    bc[:] = 0.0
    for c in range(nch):
        for k in range(nc):
            bc[k] += work[c * nc + k]


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _dot_chunks(x, y, nch):
    """``x . y`` as the sum, in chunk order, of ``nch`` partial sums over consecutive chunks
    (one chunk: the plain sum in index order; the result never depends on the threads)."""
    n = x.shape[0]
    part = np.zeros(nch)
    for c in numba.prange(nch):
        s = 0.0
        for i in range(c * n // nch, (c + 1) * n // nch):
            s += x[i] * y[i]
        part[c] = s
    t = 0.0
    for c in range(nch):
        t += part[c]
    return t


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _axpy_norm_chunks(x, p, r, q, alpha, nch):
    """``x += alpha p``, ``r -= alpha q`` and ``|r|^2`` (chunked as :func:`_dot_chunks`)."""
    n = x.shape[0]
    part = np.zeros(nch)
    for c in numba.prange(nch):
        s = 0.0
        for i in range(c * n // nch, (c + 1) * n // nch):
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
            s += r[i] * r[i]
        part[c] = s
    t = 0.0
    for c in range(nch):
        t += part[c]
    return t


def trivial_part(n):
    """The one-block ``part`` of :func:`amg_vcycle` for n rows: the plain sweep on the
    operator itself (nothing is copied)."""
    return (np.arange(n, dtype=np.uint32), np.array([0, n], np.uint64), np.zeros(1, np.uint64),
            np.zeros(1, np.uint64), np.zeros(0, np.uint32), np.zeros(0))


@numba.njit(cache=True, error_model="numpy", parallel=True)
def amg_vcycle(f_ip, f_ix, f_dat, f_invd, hierarchy, rhs, out, xw, bw, part, work):
    """One V-cycle of the multigrid preconditioner, ``out = M^-1 rhs``, zero initial guess.

    On every level but the coarsest: symmetric Gauss-Seidel (a forward then a backward
    sweep) before and after the coarse-grid correction; the residual is restricted with
    ``P_l^T``, the correction prolongated with P_l; the coarsest level is solved with its
    pseudo-inverse. Pre- and post-smoother are adjoint, so M is symmetric (the cycle of
    pyamg's smoothed-aggregation solver; Vanek, Mandel & Brezina 1996). The finest operator
    is ``(f_ip, f_ix, f_dat)`` (uint32 index arrays) with inverse diagonal ``f_invd``; ``xw``,
    ``bw`` are work vectors of the total length of all levels.

    The finest level runs on the blocks of ``part`` (:func:`split_blocks`; one block,
    :func:`trivial_part`: the plain sweep): block Gauss-Seidel in parallel (its forward and
    backward sweeps are still adjoint, so M stays symmetric), the residual and the
    prolongation by rows in parallel; ``work`` holds nb * n_1 values. The coarser levels are
    small and run on one thread.
    """
    lev, a_ip, a_ix, a_dat, invd, p_ip, p_ix, p_dat, cinv = hierarchy
    nl = lev.shape[0]
    n0 = lev[0, 0]
    nch = part[1].shape[0] - 1
    xw[:] = 0.0
    bw[:n0] = rhs
    xold = np.empty(n0 if nch > 1 else 0)
    for lv in range(nl - 1):
        n = lev[lv, 0]
        vo = lev[lv, 1]
        vc = lev[lv + 1, 1]
        nc = lev[lv + 1, 0]
        po = lev[lv, 3]
        x = xw[vo:vo + n]
        b = bw[vo:vo + n]
        pip = p_ip[po:po + n + 1]
        if lv == 0 and nch == 1:
            _gs(f_ip, f_ix, f_dat, f_invd, x, b, True)
            _gs(f_ip, f_ix, f_dat, f_invd, x, b, False)
            _restrict(f_ip, f_ix, f_dat, x, b, pip, p_ix, p_dat, bw[vc:vc + nc])
        elif lv == 0:
            _gs_blocks(part, f_invd, x, b, True, xold)
            _gs_blocks(part, f_invd, x, b, False, xold)
            _restrict_chunks(f_ip, f_ix, f_dat, x, b, pip, p_ix, p_dat, bw[vc:vc + nc], nch,
                             work)
        else:
            ip = a_ip[lev[lv, 2]:lev[lv, 2] + n + 1]
            dv = invd[vo:vo + n]
            _gs(ip, a_ix, a_dat, dv, x, b, True)
            _gs(ip, a_ix, a_dat, dv, x, b, False)
            _restrict(ip, a_ix, a_dat, x, b, pip, p_ix, p_dat, bw[vc:vc + nc])
    n = lev[nl - 1, 0]
    vo = lev[nl - 1, 1]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += cinv[i, j] * bw[vo + j]
        xw[vo + i] = s
    for lv in range(nl - 2, -1, -1):
        n = lev[lv, 0]
        vo = lev[lv, 1]
        vc = lev[lv + 1, 1]
        nc = lev[lv + 1, 0]
        po = lev[lv, 3]
        x = xw[vo:vo + n]
        b = bw[vo:vo + n]
        if lv == 0 and nch == 1:
            _spmv(p_ip[po:po + n + 1], p_ix, p_dat, xw[vc:vc + nc], x, True)
            _gs(f_ip, f_ix, f_dat, f_invd, x, b, True)
            _gs(f_ip, f_ix, f_dat, f_invd, x, b, False)
        elif lv == 0:
            _spmv_par(p_ip[po:po + n + 1], p_ix, p_dat, xw[vc:vc + nc], x, True)
            _gs_blocks(part, f_invd, x, b, True, xold)
            _gs_blocks(part, f_invd, x, b, False, xold)
        else:
            _spmv(p_ip[po:po + n + 1], p_ix, p_dat, xw[vc:vc + nc], x, True)
            ip = a_ip[lev[lv, 2]:lev[lv, 2] + n + 1]
            dv = invd[vo:vo + n]
            _gs(ip, a_ix, a_dat, dv, x, b, True)
            _gs(ip, a_ix, a_dat, dv, x, b, False)
    out[:] = xw[:n0]


@numba.njit(cache=True, error_model="numpy", parallel=True)
def amg_pcg(a_ip, a_ix, a_dat, b, x0, rtol, maxiter, hierarchy, part):
    """Preconditioned conjugate gradients for the SPD system ``A x = b`` (Hestenes & Stiefel
    1952) with the multigrid V-cycle :func:`amg_vcycle` as preconditioner, from ``x0``;
    ``A`` in CSR form with uint32 index arrays; ``part`` the finest level's blocks
    (:func:`split_blocks` of A, or :func:`trivial_part`). The sums of the dot products are
    taken in as many chunks as there are blocks, so with one block the arithmetic is that of
    a serial CG, and whatever the block count the result does not depend on the number of
    threads.

    Stops when the recursively updated residual satisfies ``|r| <= rtol |b|`` or after
    ``maxiter`` iterations (scipy's criterion).

    Returns
    -------
    x (n,), iterations, true relative residual ``|b - A x| / |b|`` (0 if b = 0, x = 0),
    converged (bool).
    """
    n = b.shape[0]
    nch = part[1].shape[0] - 1
    lev = hierarchy[0]
    last = lev.shape[0] - 1
    ntot = lev[last, 1] + lev[last, 0]
    xw = np.zeros(ntot)
    bw = np.zeros(ntot)
    work = np.zeros(nch * (lev[1, 0] if last > 0 else 1))
    invd = np.empty(n)
    for i in numba.prange(n):
        d = 0.0
        for q in range(a_ip[i], a_ip[i + 1]):
            if a_ix[q] == i:
                d += a_dat[q]
        invd[i] = 1.0 / d if d != 0.0 else 0.0    # a zero diagonal: the sweep skips the row
    bnorm = np.sqrt(_dot_chunks(b, b, nch))
    if bnorm == 0.0:
        return np.zeros(n), 0, 0.0, True
    x = x0.copy()
    r = np.empty(n)
    _spmv_par(a_ip, a_ix, a_dat, x, r)
    for i in numba.prange(n):
        r[i] = b[i] - r[i]
    rr = _dot_chunks(r, r, nch)
    it = 0
    converged = np.sqrt(rr) <= rtol * bnorm
    if not converged:
        z = np.empty(n)
        q = np.empty(n)
        amg_vcycle(a_ip, a_ix, a_dat, invd, hierarchy, r, z, xw, bw, part, work)
        p = z.copy()
        rz = _dot_chunks(r, z, nch)
        while it < maxiter:
            it += 1
            _spmv_par(a_ip, a_ix, a_dat, p, q)
            alpha = rz / _dot_chunks(p, q, nch)
            rr = _axpy_norm_chunks(x, p, r, q, alpha, nch)
            if np.sqrt(rr) <= rtol * bnorm:
                converged = True
                break
            amg_vcycle(a_ip, a_ix, a_dat, invd, hierarchy, r, z, xw, bw, part, work)
            rz_new = _dot_chunks(r, z, nch)
            beta = rz_new / rz
            rz = rz_new
            for i in numba.prange(n):
                p[i] = z[i] + beta * p[i]
    _spmv_par(a_ip, a_ix, a_dat, x, r)
    for i in numba.prange(n):
        r[i] = b[i] - r[i]
    res = _dot_chunks(r, r, nch)
    return x, it, np.sqrt(res) / bnorm, converged


@numba.njit(cache=True, error_model="numpy", parallel=True)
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
    for i in numba.prange(n):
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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def short_range_repulsion(pos, p, p_hat, kind, indptr, indices, rs, coef, p_floor, maxkind):
    """Short-range stabiliser of the corrected pressure gradient, on fluid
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
    for i in numba.prange(n):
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


@numba.njit(cache=True, parallel=True)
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
    for i in numba.prange(n):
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
        out[i, 0], out[i, 1], out[i, 2] = _inverse_moment(axx, axz, azz, coef, eig_min)
    return out


@numba.njit(cache=True, error_model="numpy", parallel=True)
def corrected_gradient(pos, p, kind, indptr, indices, re, coef, maxkind, eig_min, rs, p_floor):
    """The ``'corrected'`` pressure gradient in one pass over the pairs (fast path; the solver's
    reference path calls the four kernels below one after the other, and this one gives bit
    for bit their result): on fluid particles

    ``grad_i = C_i g_i + 2 max(p_i - p_hat_i, p_floor) coef sum_(r<rs) (rs/r - 1)
    r_ij / r_ij^2`` with ``g_i = coef sum_j (p_j - p_i) r_ij w_ij / r_ij^2``
    (:func:`pressure_gradient` with ``p_hat = p``), ``C_i`` the inverse moment matrix
    (:func:`gradient_correction` on every fluid particle, Khayyer & Gotoh 2011), ``p_hat_i``
    the neighbourhood minimum over fluid and wall neighbours (:func:`neighbourhood_minimum`)
    and the short-range term of :func:`short_range_repulsion`. Neighbours with
    ``kind[j] <= maxkind`` (p_hat: fluid and wall). Zero on non-fluid particles.
    """
    n = pos.shape[0]
    out = np.zeros((n, 2))
    re2 = re * re
    rs2 = rs * rs
    for i in numba.prange(n):
        if kind[i] != FLUID:
            continue
        xi = pos[i, 0]
        zi = pos[i, 1]
        pi = p[i]
        v = pi
        gx = 0.0
        gz = 0.0
        axx = 0.0
        axz = 0.0
        azz = 0.0
        hx = 0.0
        hz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = pos[j, 0] - xi
            dz = pos[j, 1] - zi
            r2 = dx * dx + dz * dz
            if kind[j] <= WALL and r2 < re2 and p[j] < v:
                v = p[j]
            if kind[j] > maxkind:
                continue
            r = np.sqrt(r2)
            w = _weight(r, re, 0)
            if w != 0.0:
                dpj = p[j] - pi
                gx += dpj * dx * w / r2
                gz += dpj * dz * w / r2
                axx += w * dx * dx / r2
                axz += w * dx * dz / r2
                azz += w * dz * dz / r2
            if 0.0 < r2 < rs2:
                wr = rs / r - 1.0
                hx += wr * dx / r2
                hz += wr * dz / r2
        gx = coef * gx
        gz = coef * gz
        c0, c1, c2 = _inverse_moment(axx, axz, azz, coef, eig_min)
        s = 2.0 * max(pi - v, p_floor) * coef
        out[i, 0] = (c0 * gx + c1 * gz) + s * hx
        out[i, 1] = (c1 * gx + c2 * gz) + s * hz
    return out


@numba.njit(cache=True, error_model="numpy")
def row_head(pts, pos, p, vel, kind, rows, cols, radius, rho, g, slope, q_fallback):
    """Head and kinetic head at the matching particles: the kernel-weighted means

        q_i = sum_j w_ij (p_j/rho + g z_j - s_i . (r_j - r_i)) / sum_j w_ij,
        ke_i = sum_j w_ij |u_j|^2 / 2 / sum_j w_ij,     w_ij = radius / r_ij - 1,

    s_i = slope[i] = (dq/dx, dq/dz) the head's known gradient at point i (n, 2),
    over the fluid particles j within ``radius`` of point i, taken from the candidate pairs
    (rows[k], cols[k]) (a superset, e.g. the Verlet list). Where no fluid particle is near,
    q_i = q_fallback[i] and ke_i = 0. Twin: ``matching.fluid_head`` (numpy).
    """
    n = pts.shape[0]
    num_q = np.zeros(n)
    num_k = np.zeros(n)
    den = np.zeros(n)
    for k in range(rows.size):
        i = rows[k]
        j = cols[k]
        if kind[j] != FLUID:
            continue
        dx = pos[j, 0] - pts[i, 0]
        dz = pos[j, 1] - pts[i, 1]
        r = np.sqrt(dx * dx + dz * dz)
        if r <= 0.0 or r >= radius:
            continue
        w = radius / max(r, 1e-12 * radius) - 1.0
        num_q[i] += w * (((p[j] / rho + g * pos[j, 1]) - slope[i, 1] * dz) - slope[i, 0] * dx)
        num_k[i] += w * (0.5 * (vel[j, 0] * vel[j, 0] + vel[j, 1] * vel[j, 1]))
        den[i] += w
    q = q_fallback.copy()
    ke = np.zeros(n)
    for i in range(n):
        if den[i] > 0.0:
            q[i] = num_q[i] / den[i]
            ke[i] = num_k[i] / den[i]
    return q, ke
