"""The numba kernels of the MPS solver agree with their numpy twins, and the lattice constants
agree with docs/references.md (MPS, operators on a square lattice)."""

import numpy as np
import pytest

from solvers.mps import _kernels as K
from solvers.mps import _reference as R
from solvers.mps.geometry import lattice_constants, tank

# the module's fixture is built once: its tests run on one worker
pytestmark = pytest.mark.xdist_group("mps_kernels")

DP = 0.01


@pytest.fixture(scope="module")
def cloud():
    lat = tank(DP, 0.2, -0.1, 0.03, (0.0, 0.12), 0.0, layers=4)
    rng = np.random.default_rng(5)
    pos = lat.pos + rng.normal(scale=0.08 * DP, size=lat.pos.shape)
    vel = rng.normal(size=pos.shape)
    p = np.abs(rng.normal(size=len(pos))) * 100
    kind = lat.kind.copy()
    kind[3] = K.GHOST
    active = kind != K.GHOST
    rc = 3.4 * DP
    box = (-0.1, -0.2, rc)
    ncx, ncz = int(0.5 / rc) + 1, int(0.4 / rc) + 1
    indptr, indices = K.neighbour_list(pos, active, box[0], box[1], rc, ncx, ncz, rc)
    surface = rng.random(len(pos)) < 0.1
    m = int(np.count_nonzero(kind <= K.WALL))
    return dict(pos=pos, vel=vel, p=p, kind=kind, active=active, nl=(indptr, indices),
                surface=surface, m=m, rc=rc, box=box, ncx=ncx, ncz=ncz)


def test_lattice_constants_match_table():
    table = {2.1: (6.540, 1.388), 2.4: (9.775, 1.771), 3.1: (18.976, 2.449), 4.0: (35.609, 3.707)}
    for re, (n0, lam) in table.items():
        a, b = lattice_constants(re * DP, 0, DP)
        assert a == pytest.approx(n0, abs=6e-4)
        assert b / DP**2 == pytest.approx(lam, abs=6e-4)


def test_neighbour_list_equals_brute_force(cloud):
    c = cloud
    ip, ix = c["nl"]
    rp, rx = R.neighbour_list(c["pos"], c["active"], 0, 0, 0, 0, 0, c["rc"])
    np.testing.assert_array_equal(ip, rp)
    for i in range(len(ip) - 1):
        np.testing.assert_array_equal(np.sort(ix[ip[i]:ip[i + 1]]), rx[rp[i]:rp[i + 1]])
    assert ip[-1] > 20 * len(ip) // 2   # a real neighbourhood, not an empty list


@pytest.mark.parametrize("ktype", [0, 1])
def test_number_density(cloud, ktype):
    c = cloud
    a = K.number_density(c["pos"], *c["nl"], 2.1 * DP, ktype)
    b = R.number_density(c["pos"], *c["nl"], 2.1 * DP, ktype)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert a.max() > 5


def test_asymmetry(cloud):
    c = cloud
    mask = np.arange(len(c["pos"])) % 3 != 0
    np.testing.assert_allclose(K.neighbour_asymmetry(c["pos"], *c["nl"], 2.1 * DP, mask),
                               R.neighbour_asymmetry(c["pos"], *c["nl"], 2.1 * DP, mask),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("ktype", [0, 1])
def test_laplacian(cloud, ktype):
    c = cloud
    args = (c["pos"], c["vel"], c["kind"], *c["nl"], 3.1 * DP, ktype, 123.0)
    np.testing.assert_allclose(K.laplacian_vector(*args), R.laplacian_vector(*args),
                               rtol=1e-10, atol=1e-9)


def test_divergence(cloud):
    c = cloud
    args = (c["pos"], c["vel"], c["kind"], *c["nl"], 2.1 * DP, 0.3)
    np.testing.assert_allclose(K.divergence(*args), R.divergence(*args), rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(K.divergence_slip(*args), R.divergence_slip(*args), rtol=1e-10,
                               atol=1e-8)


@pytest.mark.parametrize("offset", [0.0, 0.25, 0.4])
def test_divergence_slip_of_a_tangential_flow_is_zero(offset):
    """Fluid sliding at U over a flat wall at rest, shifted along it by offset dp: the full
    divergence of the first row changes with the offset (zero at offsets 0 and 0.5 by symmetry,
    0.016 U/dp at 0.25); with free slip it is zero (to round-off); a velocity towards the wall
    is still seen in full."""
    lat = tank(DP, 0.2, -0.1, 0.03, (0.0, 0.2), 0.0, layers=4)
    pos = lat.pos.copy()
    fl = lat.kind == K.FLUID
    pos[fl, 0] += offset * DP
    vel = np.zeros_like(pos)
    vel[fl, 0] = 3.0
    rc = 3.4 * DP
    ip, ix = K.neighbour_list(pos, lat.kind != K.GHOST, -0.1, -0.2, rc, int(0.5 / rc) + 1,
                              int(0.4 / rc) + 1, rc)
    n0, _ = lattice_constants(2.1 * DP, 0, DP)
    args = (pos, vel, lat.kind, ip, ix, 2.1 * DP, 2.0 / n0)
    bottom = fl & (pos[:, 1] < -0.1 + DP) & (pos[:, 0] > 0.05) & (pos[:, 0] < 0.15)
    assert bottom.sum() >= 8
    full = K.divergence(*args)[bottom]
    slip = K.divergence_slip(*args)[bottom]
    if offset > 0:
        assert np.abs(full).min() > 0.005 * 3.0 / DP   # the spurious divergence it removes
    assert np.abs(slip).max() < 1e-9 * 3.0 / DP
    vel[fl, 1] = -0.5                                 # towards the bottom: kept
    d_full, d_slip = K.divergence(*args)[bottom], K.divergence_slip(*args)[bottom]
    vel[fl, 0] = 0.0
    d_normal = K.divergence(*args)[bottom]
    np.testing.assert_allclose(d_slip, d_normal, rtol=1e-9, atol=1e-9)
    assert np.abs(d_normal).min() > 0.1 * 0.5 / DP
    assert offset == 0 or np.abs(d_full - d_normal).min() > 0.005 * 3.0 / DP


@pytest.mark.parametrize("ktype", [0, 1])
def test_ppe_matrix(cloud, ktype):
    c = cloud
    args = (c["pos"], c["kind"], c["surface"], c["m"], *c["nl"], 3.1 * DP, ktype, 2.5, 1e-3, 7.0)
    a = K.ppe_matrix(*args)
    b = R.ppe_matrix(*args)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_allclose(a[2], b[2], rtol=1e-12)
    import scipy.sparse as sp
    A = sp.csr_matrix((a[2], a[1], a[0]))
    assert abs(A - A.T).max() < 1e-12 * abs(A).max()


def test_neighbourhood_minimum(cloud):
    c = cloud
    args = (c["pos"], c["p"], c["kind"], *c["nl"], 2.1 * DP)
    np.testing.assert_array_equal(K.neighbourhood_minimum(*args), R.neighbourhood_minimum(*args))


@pytest.mark.parametrize("maxkind", [1, 2])
def test_pressure_gradient(cloud, maxkind):
    c = cloud
    phat = R.neighbourhood_minimum(c["pos"], c["p"], c["kind"], *c["nl"], 2.1 * DP)
    args = (c["pos"], c["p"], phat, c["kind"], *c["nl"], 2.1 * DP, 0.3, maxkind)
    np.testing.assert_allclose(K.pressure_gradient(*args), R.pressure_gradient(*args),
                               rtol=1e-10, atol=1e-6)


def test_collision(cloud):
    c = cloud
    pos = c["pos"].copy()
    pos[10] = pos[11] + np.array([0.3 * DP, 0.0])   # force a close, approaching pair
    vel = c["vel"].copy()
    vel[10] = (-1.0, 0.0)
    vel[11] = (1.0, 0.0)
    ip, ix = K.neighbour_list(pos, c["active"], c["box"][0], c["box"][1], c["rc"], c["ncx"],
                              c["ncz"], c["rc"])
    args = (pos, vel, c["kind"], ip, ix, 0.5 * DP, 0.2)
    a = K.collision(*args)
    np.testing.assert_allclose(a, R.collision(*args), rtol=1e-10, atol=1e-12)
    assert np.abs(a).sum() > 0


def test_gradient_of_linear_field_is_exact_on_lattice():
    """The gradient sum gives grad p = (0, -rho g) for a hydrostatic field inside a lattice,
    from the neighbourhood minimum (plain) and from p_i (the corrected gradient's sum)."""
    lat = tank(DP, 0.2, -0.2, 0.0, (0.0, 0.2), 0.0, layers=4)
    pos = lat.pos
    kind = np.zeros(len(pos), np.int8)
    p = 1000 * 9.81 * (0.5 - pos[:, 1])
    ip, ix = K.neighbour_list(pos, kind == 0, -0.1, -0.3, 0.034, 20, 20, 0.034)
    n0, _ = lattice_constants(2.1 * DP, 0, DP)
    for phat in (K.neighbourhood_minimum(pos, p, kind, ip, ix, 2.1 * DP), p):
        g = K.pressure_gradient(pos, p, phat, kind, ip, ix, 2.1 * DP, 2 / n0, 2)
        mid = (np.abs(pos[:, 0] - 0.1) < 0.05) & (np.abs(pos[:, 1] + 0.1) < 0.05)
        np.testing.assert_allclose(g[mid, 1], -9810.0, rtol=1e-10)
        np.testing.assert_allclose(g[mid, 0], 0.0, atol=1e-8)


def test_shifting(cloud):
    c = cloud
    mask = c["kind"] == K.FLUID
    args = (c["pos"], c["kind"], mask, *c["nl"], 2.1 * DP, 0.01, DP)
    a = K.shifting(*args)
    np.testing.assert_allclose(a, R.shifting(*args), rtol=1e-10, atol=1e-15)
    assert np.abs(a[mask]).max() > 0 and np.abs(a[~mask]).max() == 0


def test_short_range_repulsion(cloud):
    c = cloud
    pos = c["pos"].copy()
    pos[10] = pos[11] + np.array([0.6 * DP, 0.1 * DP])   # a pair closer than dp
    ip, ix = K.neighbour_list(pos, c["active"], c["box"][0], c["box"][1], c["rc"], c["ncx"],
                              c["ncz"], c["rc"])
    phat = R.neighbourhood_minimum(pos, c["p"], c["kind"], ip, ix, 2.1 * DP)
    args = (pos, c["p"], phat, c["kind"], ip, ix, DP, 0.3, 50.0, 2)
    a = K.short_range_repulsion(*args)
    np.testing.assert_allclose(a, R.short_range_repulsion(*args), rtol=1e-10, atol=1e-9)
    assert np.abs(a[10]).sum() > 0


@pytest.fixture(scope="module")
def ppe_system(cloud):
    """A PPE matrix of the perturbed cloud, its packed AMG hierarchy and a right-hand side."""
    import pyamg
    import scipy.sparse as sp

    from solvers.mps.pressure import pack_hierarchy
    c = cloud
    ip, ix, dat = K.ppe_matrix(c["pos"], c["kind"], c["surface"], c["m"], *c["nl"], 3.1 * DP,
                               1, 2.5, 1e-3, 7.0)
    a = sp.csr_matrix((dat, ix, ip))
    np.random.seed(1)  # noqa: NPY002 (pyamg's set-up draws from the legacy generator)
    ml = pyamg.smoothed_aggregation_solver(a, symmetry="symmetric", max_coarse=10,
                                           strength=("symmetric", {"theta": 0.05}))
    assert len(ml.levels) >= 3    # the cycle visits an intermediate level
    h = pack_hierarchy(ml)
    b = np.random.default_rng(2).normal(size=a.shape[0])
    return a, h, b


def test_amg_vcycle(ppe_system):
    a, h, b = ppe_system
    u = (a.indptr.view(np.uint32), a.indices.view(np.uint32), a.data)
    ntot = int(h[0][-1, 1] + h[0][-1, 0])
    x1 = np.empty_like(b)
    x2 = np.empty_like(b)
    one = K.trivial_part(b.size)
    K.amg_vcycle(*u, 1.0 / a.diagonal(), h, b, x1, np.zeros(ntot), np.zeros(ntot), one,
                 np.zeros(h[0][1, 0]))
    R.amg_vcycle(*u, None, h, b, x2, None, None)
    np.testing.assert_allclose(x1, x2, rtol=1e-10, atol=1e-12 * np.abs(x2).max())
    # symmetric preconditioner: y.M x = x.M y
    y = np.random.default_rng(3).normal(size=b.size)
    my = np.empty_like(b)
    K.amg_vcycle(*u, 1.0 / a.diagonal(), h, y, my, np.zeros(ntot), np.zeros(ntot), one,
                 np.zeros(h[0][1, 0]))
    assert abs(y @ x1 - b @ my) < 1e-10 * abs(y @ x1)


def _grid_laplacian(nx, nz):
    """5-point Laplacian of an nx x nz grid (plus a small diagonal shift: SPD), CSR."""
    import scipy.sparse as sp
    lx = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(nx, nx))
    lz = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(nz, nz))
    a = sp.kron(sp.eye(nz), lx) + sp.kron(lz, sp.eye(nx)) + 1e-3 * sp.eye(nx * nz)
    return sp.csr_matrix(a)


def test_block_partition_cuts_a_long_grid_across():
    a = _grid_laplacian(120, 8)
    blk = K.block_partition(a.indptr, a.indices, 2)
    assert np.bincount(blk).tolist() == [480, 480]
    coo = a.tocoo()
    cross = int((blk[coo.row] != blk[coo.col]).sum())
    # one cut across the 8 rows (a breadth-first front is a diagonal: a few more than 2 x 8)
    assert 0 < cross <= 4 * 8
    assert np.all(K.block_partition(a.indptr, a.indices, 1) == 0)


def test_block_gauss_seidel_preconditioner(ppe_system):
    """Two blocks: still a symmetric preconditioner, the same solution, and the same bits on
    one thread and on two."""
    import numba
    a, h, b = ppe_system
    u = (a.indptr.view(np.uint32), a.indices.view(np.uint32), a.data)
    blk = K.block_partition(*u[:2], 2)
    part = K.split_blocks(*u, blk, 2)
    ntot = int(h[0][-1, 1] + h[0][-1, 0])
    work = np.zeros(2 * h[0][1, 0])
    invd = 1.0 / a.diagonal()
    x, y = b, np.random.default_rng(3).normal(size=b.size)
    mx, my = np.empty_like(b), np.empty_like(b)
    K.amg_vcycle(*u, invd, h, x, mx, np.zeros(ntot), np.zeros(ntot), part, work)
    K.amg_vcycle(*u, invd, h, y, my, np.zeros(ntot), np.zeros(ntot), part, work)
    assert abs(y @ mx - x @ my) < 1e-10 * abs(y @ mx)
    one = K.trivial_part(b.size)
    mx1 = np.empty_like(b)
    K.amg_vcycle(*u, invd, h, x, mx1, np.zeros(ntot), np.zeros(ntot), one, work)
    assert not np.array_equal(mx, mx1)     # the blocks do change the cycle
    x0 = np.zeros_like(b)
    x2, it2, res2, ok2 = K.amg_pcg(*u, b, x0, 1e-8, 200, h, part)
    x1, it1, res1, ok1 = K.amg_pcg(*u, b, x0, 1e-8, 200, h, one)
    assert ok1 and ok2 and res2 < 1e-8 and abs(it2 - it1) <= 2
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-6 * np.abs(x1).max())
    if numba.config.NUMBA_NUM_THREADS >= 2:
        was = numba.get_num_threads()
        try:
            runs = []
            for threads in (1, 2):
                numba.set_num_threads(threads)
                runs.append(K.amg_pcg(*u, b, x0, 1e-8, 200, h, part))
        finally:
            numba.set_num_threads(was)
        assert runs[0][1] == runs[1][1] and np.array_equal(runs[0][0], runs[1][0])


def test_amg_pcg(ppe_system):
    import scipy.sparse.linalg as spla
    a, h, b = ppe_system
    u = (a.indptr.view(np.uint32), a.indices.view(np.uint32), a.data)
    x0 = np.zeros_like(b)
    one = K.trivial_part(b.size)
    x1, it1, res1, ok1 = K.amg_pcg(*u, b, x0, 1e-8, 200, h, one)
    x2, it2, res2, ok2 = R.amg_pcg(*u, b, x0, 1e-8, 200, h)
    assert ok1 and ok2 and res1 < 1e-8 and abs(it1 - it2) <= 1 and it1 > 2
    exact = spla.spsolve(a.tocsc(), b)
    np.testing.assert_allclose(x1, exact, rtol=0, atol=1e-6 * np.abs(exact).max())
    np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-7 * np.abs(exact).max())
    # a solve that cannot reach the tolerance reports it
    _, it, res, ok = K.amg_pcg(*u, b, x0, 1e-14, 1, h, one)
    assert not ok and it == 1 and res > 1e-14


def test_split_neighbour_list_gives_the_same_kernels_bit_for_bit(cloud):
    """The sub-lists within re_n and re_lap: equal to their twin, and every kernel of radius
    <= the sub-list's gives exactly the full list's result on them (the solver's fast path
    relies on this)."""
    c = cloud
    pos, kind, nl = c["pos"], c["kind"], c["nl"]
    rows = nl[1].copy()
    K.sort_rows(nl[0], rows)
    np.testing.assert_array_equal(rows, nl[1][R.row_sort_permutation(*nl)])
    full = nl
    nl = (nl[0], rows)               # rows sorted by index, as the solver's fast path has
    ip1, ix1, ip2, ix2 = K.split_neighbour_list(pos, *nl, 2.1 * DP, 3.1 * DP)
    ref = R.split_neighbour_list(pos, *nl, 2.1 * DP, 3.1 * DP)
    for a, b in zip((ip1, ix1, ip2, ix2), ref, strict=True):
        np.testing.assert_array_equal(a, b)
    assert 0 < ix1.size < ix2.size < nl[1].size
    s1, s2 = (ip1, ix1), (ip2, ix2)
    eq = np.testing.assert_array_equal
    re = 2.1 * DP
    eq(K.number_density(pos, *s1, re, 0), K.number_density(pos, *nl, re, 0))
    mask = np.ones(len(pos), bool)
    eq(K.neighbour_asymmetry(pos, *s1, re, mask), K.neighbour_asymmetry(pos, *nl, re, mask))
    eq(K.divergence(pos, c["vel"], kind, *s1, re, 0.3), K.divergence(pos, c["vel"], kind, *nl,
                                                                      re, 0.3))
    ph = K.neighbourhood_minimum(pos, c["p"], kind, *s1, re)
    eq(ph, K.neighbourhood_minimum(pos, c["p"], kind, *nl, re))
    eq(K.pressure_gradient(pos, c["p"], ph, kind, *s1, re, 0.3, 2),
       K.pressure_gradient(pos, c["p"], ph, kind, *nl, re, 0.3, 2))
    eq(K.short_range_repulsion(pos, c["p"], ph, kind, *s1, DP, 0.3, 5.0, 2),
       K.short_range_repulsion(pos, c["p"], ph, kind, *nl, DP, 0.3, 5.0, 2))
    eq(K.gradient_correction(pos, kind, *s1, re, 0.3, 2, 0.45, mask),
       K.gradient_correction(pos, kind, *nl, re, 0.3, 2, 0.45, mask))
    for ktype in (0, 1):
        a = K.ppe_matrix(pos, kind, c["surface"], c["m"], *s2, 3.1 * DP, ktype, 2.5, 1e-3, 7.0)
        b = K.ppe_matrix(pos, kind, c["surface"], c["m"], *nl, 3.1 * DP, ktype, 2.5, 1e-3, 7.0)
        for u, v in zip(a, b, strict=True):
            eq(u, v)
        # the original list order: the same pattern; the diagonal sums in another order
        o = K.ppe_matrix(pos, kind, c["surface"], c["m"], *full, 3.1 * DP, ktype, 2.5, 1e-3,
                         7.0)
        eq(a[0], o[0])
        eq(a[1], o[1])
        np.testing.assert_allclose(a[2], o[2], rtol=1e-14, atol=0)
        # the one-pass kernel for sorted rows: the same matrix, and its twin
        f = K.ppe_matrix_sorted(pos, kind, c["surface"], c["m"], *s2, 3.1 * DP, ktype, 2.5,
                                1e-3, 7.0)
        r = R.ppe_matrix_sorted(pos, kind, c["surface"], c["m"], *s2, 3.1 * DP, ktype, 2.5,
                                1e-3, 7.0)
        assert f[0].dtype == f[1].dtype == np.uint32
        eq(f[0], a[0])
        eq(f[1], a[1])
        eq(f[2], a[2])
        eq(f[0], r[0])
        eq(f[1], r[1])
        np.testing.assert_allclose(f[2], r[2], rtol=1e-13, atol=0)


def test_state_checks(cloud):
    c = cloud
    pos, vel, p, kind = c["pos"].copy(), c["vel"].copy(), c["p"].copy(), c["kind"]
    box = (-0.05, 0.25, -0.15, 0.1)
    fl = np.nonzero(kind == K.FLUID)[0]
    cases = []
    for what in ("ok", "nan_pos", "inf_vel", "nan_p", "out", "wall_out"):
        q, v, pp = pos.copy(), vel.copy(), p.copy()
        if what == "nan_pos":
            q[5, 1] = np.nan
        elif what == "inf_vel":
            v[7, 0] = np.inf
        elif what == "nan_p":
            pp[9] = np.nan
        elif what == "out":
            q[fl[4], 0] = 0.3
        elif what == "wall_out":
            q[np.nonzero(kind == K.WALL)[0][0], 0] = 0.3     # only fluid must stay inside
        cases.append((what, K.state_ok(q, v, pp, kind, *box), R.state_ok(q, v, pp, kind, *box),
                      K.all_finite(q, v), R.all_finite(q, v)))
    got = {w: (a, b, f1, f2) for w, a, b, f1, f2 in cases}
    assert got["ok"] == (True, True, True, True) and got["wall_out"][:2] == (True, True)
    for w in ("nan_pos", "inf_vel", "nan_p", "out"):
        assert got[w][0] is False and got[w][1] is False
    assert got["nan_pos"][2:] == (False, False) and got["nan_p"][2:] == (True, True)


def test_gradient_correction(cloud):
    c = cloud
    mask = c["kind"] == K.FLUID
    mask[::4] = False
    for eig_min in (0.0, 0.45):
        args = (c["pos"], c["kind"], *c["nl"], 2.1 * DP, 0.3, 2, eig_min, mask)
        a = K.gradient_correction(*args)
        np.testing.assert_allclose(a, R.gradient_correction(*args), rtol=1e-10, atol=1e-12)
    assert np.all(a[~mask] == [1.0, 0.0, 1.0])


def test_corrected_gradient_is_exact_at_a_free_surface():
    """On the top row (half support) the plain sum gives about half the normal gradient of a
    linear field and a displaced top particle a spurious sideways one; times the inverse moment
    matrix (Khayyer & Gotoh 2011) both are exact, for any linear field."""
    lat = tank(DP, 0.2, -0.2, 0.0, (0.0, 0.2), 0.0, layers=4)
    kind = np.zeros(len(lat.pos), np.int8)
    pos = lat.pos[lat.kind == 0].copy()
    kind = kind[: len(pos)]
    top = np.nonzero((np.abs(pos[:, 1] + 0.5 * DP) < 1e-9) & (np.abs(pos[:, 0] - 0.1) < 3 * DP))
    i = top[0][0]
    pos[i, 0] += 0.2 * DP          # a displaced top-row particle
    p = 1000 * 9.81 * (0.3 - pos[:, 1]) + 500.0 * pos[:, 0]
    ip, ix = K.neighbour_list(pos, kind == 0, -0.1, -0.3, 0.034, 20, 20, 0.034)
    n0, _ = lattice_constants(2.1 * DP, 0, DP)
    g = K.pressure_gradient(pos, p, p, kind, ip, ix, 2.1 * DP, 2 / n0, 2)
    assert abs(g[top, 1].mean() + 9810.0) > 0.3 * 9810.0          # plain sum: far off
    c = K.gradient_correction(pos, kind, ip, ix, 2.1 * DP, 2 / n0, 2, 0.3, kind == 0)
    gx = c[:, 0] * g[:, 0] + c[:, 1] * g[:, 1]
    gz = c[:, 1] * g[:, 0] + c[:, 2] * g[:, 1]
    np.testing.assert_allclose(gz[top], -9810.0, rtol=1e-10)
    np.testing.assert_allclose(gx[top], 500.0, rtol=1e-9)


def test_corrected_gradient_fused_is_the_separate_kernels_bit_for_bit(cloud):
    """The one-pass 'corrected' gradient equals, bit for bit, the four kernels the reference
    path calls (minimum, gradient, correction, repulsion), and its twin."""
    c = cloud
    pos = c["pos"].copy()
    pos[10] = pos[11] + np.array([0.6 * DP, 0.1 * DP])   # a pair inside the repulsion radius
    ip, ix = K.neighbour_list(pos, c["active"], c["box"][0], c["box"][1], c["rc"], c["ncx"],
                              c["ncz"], c["rc"])
    p, kind = c["p"], c["kind"]
    re, coef, maxkind, eig, floor = 2.1 * DP, 0.3, 2, 0.45, 40.0
    mask = kind == K.FLUID
    fused = K.corrected_gradient(pos, p, kind, ip, ix, re, coef, maxkind, eig, DP, floor)
    phat = K.neighbourhood_minimum(pos, p, kind, ip, ix, re)
    g = K.pressure_gradient(pos, p, p, kind, ip, ix, re, coef, maxkind)
    cc = K.gradient_correction(pos, kind, ip, ix, re, coef, maxkind, eig, mask)
    gx = cc[:, 0] * g[:, 0] + cc[:, 1] * g[:, 1]
    g[:, 1] = cc[:, 1] * g[:, 0] + cc[:, 2] * g[:, 1]
    g[:, 0] = gx
    g += K.short_range_repulsion(pos, p, phat, kind, ip, ix, DP, coef, floor, maxkind)
    np.testing.assert_array_equal(fused, g)
    np.testing.assert_allclose(fused, R.corrected_gradient(pos, p, kind, ip, ix, re, coef,
                                                           maxkind, eig, DP, floor),
                               rtol=1e-10, atol=1e-9 * np.abs(fused).max())
    assert np.abs(fused[10]).sum() > 0 and np.abs(fused[kind != K.FLUID]).max() == 0


def test_parallel_kernels_give_the_same_bits_on_one_and_two_threads(cloud):
    """The particle loops run in parallel (numba prange; each particle writes only its own
    output; the neighbour list counts, then fills each row's own segment): the result must not
    depend on the thread count, bit for bit. The list's split and the PPE matrix (serial)
    come along to compare everything downstream of the list."""
    import numba

    c = cloud
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba was started with one thread")

    def run():
        ip, ix = K.neighbour_list(c["pos"], c["active"], c["box"][0], c["box"][1], c["rc"],
                                  c["ncx"], c["ncz"], c["rc"])
        ip1, ix1, ip2, ix2 = K.split_neighbour_list(c["pos"], ip, ix, 2.1 * DP, 3.1 * DP)
        K.sort_rows(ip2, ix2)
        mat = K.ppe_matrix_sorted(c["pos"], c["kind"], c["surface"], c["m"], ip2, ix2,
                                  3.1 * DP, 1, 0.7, 1e-3, 1.0)
        nd = K.number_density(c["pos"], ip1, ix1, 2.1 * DP, 0)
        grad = K.corrected_gradient(c["pos"], c["p"], c["kind"], ip1, ix1, 2.1 * DP, 0.3,
                                    K.DUMMY, 0.45, DP, 10.0)
        return (ip, ix, ip1, ix1, ip2, ix2, *mat, nd, grad)

    saved = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = run()
        numba.set_num_threads(2)
        two = run()
    finally:
        numba.set_num_threads(saved)
    assert one[8].size > 10 * c["m"]          # a real matrix (its values)
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a, b)
