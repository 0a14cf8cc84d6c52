"""The numba kernels of the MPS solver agree with their numpy twins, and the lattice constants
agree with REFERENCES.md 1.1."""

import numpy as np
import pytest

from solvers.mps import _kernels as K
from solvers.mps import _reference as R
from solvers.mps.geometry import lattice_constants, tank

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


@pytest.mark.parametrize("mode,maxkind", [(0, 1), (1, 2), (2, 2)])
def test_pressure_gradient(cloud, mode, maxkind):
    c = cloud
    phat = R.neighbourhood_minimum(c["pos"], c["p"], c["kind"], *c["nl"], 2.1 * DP)
    args = (c["pos"], c["p"], phat, c["kind"], *c["nl"], 2.1 * DP, 0.3, mode, maxkind)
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
    """Both gradient models give grad p = (0, -rho g) for a hydrostatic field inside a lattice."""
    lat = tank(DP, 0.2, -0.2, 0.0, (0.0, 0.2), 0.0, layers=4)
    pos = lat.pos
    kind = np.zeros(len(pos), np.int8)
    p = 1000 * 9.81 * (0.5 - pos[:, 1])
    ip, ix = K.neighbour_list(pos, kind == 0, -0.1, -0.3, 0.034, 20, 20, 0.034)
    n0, _ = lattice_constants(2.1 * DP, 0, DP)
    for mode in (0, 1, 2):
        phat = K.neighbourhood_minimum(pos, p, kind, ip, ix, 2.1 * DP)
        g = K.pressure_gradient(pos, p, phat, kind, ip, ix, 2.1 * DP, 2 / n0, mode, 2)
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


def test_surface_normal(cloud):
    c = cloud
    mask = np.zeros(len(c["pos"]), bool)
    mask[::3] = True
    args = (c["pos"], c["kind"], *c["nl"], 2.1 * DP, mask)
    a = K.surface_normal(*args)
    np.testing.assert_allclose(a, R.surface_normal(*args), rtol=1e-10, atol=1e-12)
    nz = np.hypot(a[:, 0], a[:, 1])
    assert np.allclose(nz[mask & (nz > 0)], 1.0) and np.all(nz[~mask] == 0)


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
    g = K.pressure_gradient(pos, p, p, kind, ip, ix, 2.1 * DP, 2 / n0, 0, 2)
    assert abs(g[top, 1].mean() + 9810.0) > 0.3 * 9810.0          # plain sum: far off
    c = K.gradient_correction(pos, kind, ip, ix, 2.1 * DP, 2 / n0, 2, 0.3, kind == 0)
    gx = c[:, 0] * g[:, 0] + c[:, 1] * g[:, 1]
    gz = c[:, 1] * g[:, 0] + c[:, 2] * g[:, 1]
    np.testing.assert_allclose(gz[top], -9810.0, rtol=1e-10)
    np.testing.assert_allclose(gx[top], 500.0, rtol=1e-9)
