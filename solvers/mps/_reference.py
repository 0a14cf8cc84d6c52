"""Numpy reference twins of the compiled kernels in :mod:`solvers.mps._kernels`.

Short, vectorised over pair lists, slow; used only by the tests to check the kernels. Same
arguments and results as the kernel of the same name.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

FLUID, WALL, DUMMY, GHOST = 0, 1, 2, 3


def weight(r, re, ktype):
    r = np.asarray(r, dtype=float)
    ok = (r > 0) & (r < re)
    rs = np.where(ok, r, 1.0)
    val = re / rs - 1.0 if ktype == 0 else 3.0 * re / rs**3
    return np.where(ok, val, 0.0)


def neighbour_list(pos, active, x0, z0, cell, ncx, ncz, rc):
    """Brute force O(n^2): same pairs, sorted by index within each row."""
    d = pos[None, :, :] - pos[:, None, :]
    r2 = (d**2).sum(-1)
    ok = (r2 < rc * rc) & active[None, :] & active[:, None]
    np.fill_diagonal(ok, False)
    counts = ok.sum(1)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    indices = np.nonzero(ok)[1]
    return indptr, indices


def row_sort_permutation(indptr, indices):
    i = np.repeat(np.arange(len(indptr) - 1), np.diff(np.asarray(indptr, dtype=np.int64)))
    return np.lexsort((np.asarray(indices, dtype=np.int64), i)).astype(np.uint32)


def split_neighbour_list(pos, indptr, indices, r1, r2):
    i, j, d, r = _pairs(pos, indptr, indices)
    out = []
    for rr in (r1, r2):
        ok = r * r < rr * rr * (1.0 + 1e-12)
        ip = np.concatenate([[0], np.cumsum(np.bincount(i[ok], minlength=pos.shape[0]))])
        out += [ip.astype(np.uint32), j[ok].astype(np.uint32)]
    return tuple(out)


def _pairs(pos, indptr, indices):
    i = np.repeat(np.arange(pos.shape[0]), np.diff(np.asarray(indptr, dtype=np.int64)))
    j = np.asarray(indices, dtype=np.int64)
    d = pos[j] - pos[i]
    r = np.sqrt((d**2).sum(1))
    return i, j, d, r


def number_density(pos, indptr, indices, re, ktype):
    i, j, d, r = _pairs(pos, indptr, indices)
    return np.bincount(i, weight(r, re, ktype), minlength=pos.shape[0])


def neighbour_asymmetry(pos, indptr, indices, re, mask):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    w = weight(r, re, 0)
    rs = np.where(r > 0, r, 1.0)
    fx = np.bincount(i, w * d[:, 0] / rs, minlength=n)
    fz = np.bincount(i, w * d[:, 1] / rs, minlength=n)
    s = np.bincount(i, w, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(s > 0, np.hypot(fx, fz) / np.where(s > 0, s, 1.0), 1.0)
    return np.where(mask, out, 0.0)


def laplacian_vector(pos, vel, kind, indptr, indices, re, ktype, coef):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    w = weight(r, re, ktype) * (kind[j] <= WALL) * (kind[i] == FLUID)
    out = np.zeros((n, 2))
    for c in range(2):
        out[:, c] = coef * np.bincount(i, w * (vel[j, c] - vel[i, c]), minlength=n)
    return out


def divergence(pos, vel, kind, indptr, indices, re, coef):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    w = weight(r, re, 0) * (kind[j] <= WALL) * (kind[i] <= WALL)
    r2 = np.where(r > 0, r * r, 1.0)
    du = vel[j] - vel[i]
    return coef * np.bincount(i, w * (du * d).sum(1) / r2, minlength=n)


def divergence_slip(pos, vel, kind, indptr, indices, re, coef):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    rs = np.where(r > 0, r, 1.0)
    wn = weight(r, re, 0) * ((kind[j] == WALL) | (kind[j] == DUMMY)) * (kind[i] == WALL)
    nrm = np.stack([np.bincount(i, wn * d[:, 0] / rs, minlength=n),
                    np.bincount(i, wn * d[:, 1] / rs, minlength=n)], 1)
    nn = np.hypot(nrm[:, 0], nrm[:, 1])
    nrm = np.where((nn > 1e-12 * re)[:, None], nrm / np.where(nn > 0, nn, 1.0)[:, None], 0.0)
    w = weight(r, re, 0) * (kind[j] <= WALL) * (kind[i] <= WALL)
    du = vel[j] - vel[i]
    wall = np.where(kind[j] == WALL, j, i)
    nw = nrm[wall]
    mixed = (kind[i] != kind[j]) & (np.abs(nw).sum(1) > 0)
    un = (du * nw).sum(1)
    du = np.where(mixed[:, None], un[:, None] * nw, du)
    return coef * np.bincount(i, w * (du * d).sum(1) / rs**2, minlength=n)


def ppe_matrix(pos, kind, surface, m, indptr, indices, re, ktype, lap_coef, diag_shift,
               dirichlet_diag):
    """Returns the same CSR triplet (indptr, indices, data)."""
    i, j, d, r = _pairs(pos, indptr, indices)
    active = (kind <= WALL) & ~surface
    w = weight(r, re, ktype) * (kind[j] <= WALL) * (i < m)
    w = np.where(active[i], w, 0.0)
    diag = np.bincount(i, lap_coef * w, minlength=pos.shape[0])[:m] + diag_shift
    diag = np.where(active[:m], diag, dirichlet_diag)
    off = (w != 0) & (j < m) & active[np.minimum(j, len(active) - 1)]
    a = sp.coo_matrix((-lap_coef * w[off], (i[off], j[off])), shape=(m, m)).tocsr()
    a = (a + sp.diags(diag)).tocsr()
    a.sort_indices()
    return a.indptr.astype(np.int32), a.indices.astype(np.int32), a.data


def ppe_matrix_sorted(pos, kind, surface, m, indptr, indices, re, ktype, lap_coef,
                      diag_shift, dirichlet_diag):
    ip, ix, dat = ppe_matrix(pos, kind, surface, m, indptr, indices, re, ktype, lap_coef,
                             diag_shift, dirichlet_diag)
    return ip.astype(np.uint32), ix.astype(np.uint32), dat


def neighbourhood_minimum(pos, p, kind, indptr, indices, re):
    i, j, d, r = _pairs(pos, indptr, indices)
    ok = (kind[j] <= WALL) & (r < re)
    out = p.astype(float).copy()
    np.minimum.at(out, i[ok], p[j[ok]])
    return out


def pressure_gradient(pos, p, p_hat, kind, indptr, indices, re, coef, maxkind):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    w = weight(r, re, 0) * (kind[j] <= maxkind) * (kind[i] == FLUID)
    dp = p[j] - p_hat[i]
    r2 = np.where(r > 0, r * r, 1.0)
    out = np.zeros((n, 2))
    for c in range(2):
        out[:, c] = coef * np.bincount(i, dp * d[:, c] * w / r2, minlength=n)
    return out


def collision(pos, vel, kind, indptr, indices, dist, restitution):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    rs = np.where(r > 0, r, 1.0)
    e = d / rs[:, None]
    vn = ((vel[i] - vel[j]) * e).sum(1)
    ok = (kind[i] == FLUID) & (kind[j] != GHOST) & (r < dist) & (r > 0) & (vn > 0)
    f = np.where(kind[j] == FLUID, 0.5 * (1 + restitution), 1 + restitution)
    amt = np.where(ok, f * vn, 0.0)
    out = np.zeros((n, 2))
    for c in range(2):
        out[:, c] = -np.bincount(i, amt * e[:, c], minlength=n)
    return out


def shifting(pos, kind, mask, indptr, indices, re, coef, dp):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    ok = mask[i] & (kind[j] != GHOST) & (r > 0) & (r < re)
    rs = np.where(ok, r, 1.0)
    f = np.where(ok, dp * dp / rs**3, 0.0)
    out = np.zeros((n, 2))
    for c in range(2):
        out[:, c] = -coef * dp * np.bincount(i, f * d[:, c], minlength=n)
    return out


def short_range_repulsion(pos, p, p_hat, kind, indptr, indices, rs, coef, p_floor, maxkind):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    ok = (kind[i] == FLUID) & (kind[j] <= maxkind) & (r > 0) & (r < rs)
    rr = np.where(ok, r, 1.0)
    f = np.where(ok, (rs / rr - 1.0) / rr**2, 0.0)
    s = 2.0 * np.maximum(p - p_hat, p_floor) * coef
    out = np.zeros((n, 2))
    for c in range(2):
        out[:, c] = np.bincount(i, f * d[:, c], minlength=n)
    out *= s[:, None]
    out[kind != FLUID] = 0.0
    return out


def _level_matrices(hierarchy):
    """scipy matrices (A_l for l >= 1, P_l) and vector slices of a packed hierarchy."""
    lev, a_ip, a_ix, a_dat, invd, p_ip, p_ix, p_dat, cinv = hierarchy
    nl = lev.shape[0]
    a_mats, p_mats = [None], []
    for k in range(nl):
        n, vo, ao, po = (int(v) for v in lev[k])
        if k > 0:
            ip = a_ip[ao:ao + n + 1].astype(np.int64)
            a_mats.append(sp.csr_matrix((a_dat[ip[0]:ip[-1]], a_ix[ip[0]:ip[-1]], ip - ip[0]),
                                        shape=(n, n)))
        if k < nl - 1:
            nc = int(lev[k + 1, 0])
            ip = p_ip[po:po + n + 1].astype(np.int64)
            p_mats.append(sp.csr_matrix((p_dat[ip[0]:ip[-1]], p_ix[ip[0]:ip[-1]], ip - ip[0]),
                                        shape=(n, nc)))
    return a_mats, p_mats, cinv


def _sym_gs(a, x, b):
    """Forward then backward Gauss-Seidel sweep in matrix form:
    ``(D + L) x' = b - U x``, then ``(D + U) x'' = b - L x'``."""
    lo = sp.tril(a, 0, format="csr")
    up = sp.triu(a, 1, format="csr")
    x = sp.linalg.spsolve_triangular(lo, b - up @ x, lower=True)
    lo1 = sp.tril(a, -1, format="csr")
    up0 = sp.triu(a, 0, format="csr")
    return sp.linalg.spsolve_triangular(up0, b - lo1 @ x, lower=False)


def amg_vcycle(f_ip, f_ix, f_dat, f_invd, hierarchy, rhs, out, xw, bw):
    """Recursive V-cycle with scipy matrices; writes ``out`` like the kernel."""
    import scipy.sparse.linalg  # noqa: F401  (sp.linalg)
    a_mats, p_mats, cinv = _level_matrices(hierarchy)
    n0 = rhs.shape[0]
    a_mats[0] = sp.csr_matrix((f_dat, f_ix.astype(np.int64), f_ip.astype(np.int64)),
                              shape=(n0, n0))

    def cycle(k, b):
        if k == len(a_mats) - 1:
            return cinv @ b
        a = a_mats[k]
        x = _sym_gs(a, np.zeros_like(b), b)
        x = x + p_mats[k] @ cycle(k + 1, p_mats[k].T @ (b - a @ x))
        return _sym_gs(a, x, b)

    out[:] = cycle(0, np.asarray(rhs, dtype=float))


def amg_pcg(a_ip, a_ix, a_dat, b, x0, rtol, maxiter, hierarchy):
    """scipy's CG with the twin V-cycle as preconditioner."""
    import scipy.sparse.linalg as spla
    n = b.shape[0]
    a = sp.csr_matrix((a_dat, a_ix.astype(np.int64), a_ip.astype(np.int64)), shape=(n, n))
    bnorm = np.linalg.norm(b)
    if bnorm == 0.0:
        return np.zeros(n), 0, 0.0, True

    def prec(r):
        z = np.empty(n)
        amg_vcycle(a_ip, a_ix, a_dat, None, hierarchy, r, z, None, None)
        return z

    count = [0]

    def cb(_xk):
        count[0] += 1

    x, info = spla.cg(a, b, x0=x0, rtol=rtol, atol=0.0, maxiter=maxiter,
                      M=spla.LinearOperator((n, n), matvec=prec), callback=cb)
    return x, count[0], float(np.linalg.norm(b - a @ x) / bnorm), info == 0


def all_finite(pos, vel):
    return bool(np.isfinite(pos).all() and np.isfinite(vel).all())


def state_ok(pos, vel, p, kind, x0, x1, z0, z1):
    fl = kind == FLUID
    inside = ((pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= z0) & (pos[:, 1] <= z1))
    return bool(all_finite(pos, vel) and np.isfinite(p).all() and inside[fl].all())


def gradient_correction(pos, kind, indptr, indices, re, coef, maxkind, eig_min, mask):
    n = pos.shape[0]
    i, j, d, r = _pairs(pos, indptr, indices)
    w = weight(r, re, 0) * (kind[j] <= maxkind)
    rs2 = np.where(r > 0, r * r, 1.0)
    axx = coef * np.bincount(i, w * d[:, 0] ** 2 / rs2, minlength=n)
    axz = coef * np.bincount(i, w * d[:, 0] * d[:, 1] / rs2, minlength=n)
    azz = coef * np.bincount(i, w * d[:, 1] ** 2 / rs2, minlength=n)
    det = axx * azz - axz**2
    half = 0.5 * (axx + azz)
    lmin = half - np.sqrt(np.maximum(half * half - det, 0.0))
    ok = (lmin >= eig_min) & (det > 0) & mask
    ds = np.where(ok, det, 1.0)
    return np.column_stack([np.where(ok, azz / ds, 1.0), np.where(ok, -axz / ds, 0.0),
                            np.where(ok, axx / ds, 1.0)])


def corrected_gradient(pos, p, kind, indptr, indices, re, coef, maxkind, eig_min, rs, p_floor):
    """The composition of the separate twins (as the solver's reference path does it)."""
    phat = neighbourhood_minimum(pos, p, kind, indptr, indices, re)
    g = pressure_gradient(pos, p, p, kind, indptr, indices, re, coef, maxkind)
    c = gradient_correction(pos, kind, indptr, indices, re, coef, maxkind, eig_min,
                            kind == FLUID)
    out = np.column_stack([c[:, 0] * g[:, 0] + c[:, 1] * g[:, 1],
                           c[:, 1] * g[:, 0] + c[:, 2] * g[:, 1]])
    out += short_range_repulsion(pos, p, phat, kind, indptr, indices, rs, coef, p_floor,
                                 maxkind)
    out[kind != FLUID] = 0.0
    return out
