"""MPS solver plugin: settings, safety stops, state round trip, matching interface."""

import numpy as np
import pytest

import cosim
from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings
from tests.conftest import run_cosim

SMALL = {"dp": 0.025, "tank": {"length": 0.25, "depth": 0.2, "wall_height": 0.05}}


def make(extra=None, t0=0.0):
    tab = {**SMALL, **(extra or {})}
    m = MPSSolver(build_settings(Settings, tab), name="upper")
    m.initialize(t0)
    return m


def test_plugin_contract():
    assert issubclass(MPSSolver, cosim.Solver)
    assert MPSSolver.Settings is Settings
    with pytest.raises(cosim.SettingsError, match="formulation"):
        build_settings(Settings, {"formulation": "fancy"})
    with pytest.raises(cosim.SettingsError, match="did you mean 'dp'"):
        build_settings(Settings, {"dpp": 0.01})
    with pytest.raises(cosim.SettingsError, match="water_x1"):
        build_settings(Settings, {"tank": {"length": 1.0, "water_x1": 2.0}})


def test_density_weight_slow_in_still_water_and_gamma_mixed_at_the_courant_limit():
    from solvers.mps.solver import density_weight

    s = build_settings(Settings, {"dp": 0.01, "density_time": 0.4})
    tau = 0.4 * np.sqrt(0.01 / 9.81)
    # still water: (dt/tau)^2 whatever gamma_mixed, the same frequency 1/tau at every dt
    for dt in (1e-3, 2.5e-4):
        assert density_weight(s, dt, 0.005) == pytest.approx((dt / tau) ** 2, rel=1e-12)
    # fast flow at the Courant limit: gamma_mixed, as without density_time
    for u in (3.0, 10.0):
        dt_c = s.courant * s.dp / u
        assert density_weight(s, dt_c, u) == pytest.approx(s.gamma_mixed, rel=1e-12)
    assert density_weight(s, 0.1, 0.0) == 1.0   # capped
    plain = build_settings(Settings, {"dp": 0.01, "gamma_mixed": 0.01})
    assert density_weight(plain, 1e-3, 5.0) == density_weight(plain, 1e-4, 0.0) == 0.01


# scheme choices that are constants of the solver, not settings (solvers/mps/solver.py)
NOT_SETTINGS = ("gradient", "correction_min", "correction_on", "repulsion", "surface_gradient",
                "laplacian", "source", "beta", "asymmetry", "gamma", "density_kick",
                "density_gradient", "alpha", "clip_negative", "collision_distance",
                "restitution", "amg_reuse", "amg_strength")


@pytest.mark.parametrize("key", NOT_SETTINGS)
def test_scheme_constants_are_rejected_as_unknown_keys(key):
    with pytest.raises(cosim.SettingsError, match=f"key '{key}': unknown key"):
        build_settings(Settings, {key: 1})


def test_a_case_setting_a_scheme_constant_stops_with_one_line(write_case):
    case = write_case("[case]\nt_end = 0.01\ndt = 0.01\n[solvers.tank]\ntype = \"mps\"\n"
                      "dp = 0.025\ngradient = \"symmetric\"\n[solvers.tank.tank]\n"
                      "length = 0.25\ndepth = 0.2\nwall_height = 0.05\n")
    r = run_cosim("check", str(case))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert str(case) in r.stderr and "solvers.tank.gradient" in r.stderr, r.stderr


def test_settings_live_in_their_own_module():
    import solvers.mps.settings

    assert Settings is solvers.mps.settings.Settings
    assert MPSSolver.Settings is Settings


def test_nan_stops_with_what_and_where():
    m = make()
    m.advance(0.005)
    t = m.time
    fl = np.nonzero(m.kind == 0)[0]
    m.vel[fl[7]] = np.nan
    with pytest.raises(cosim.SolverDiverged, match=r"NaN.*first #7"):
        m.advance(0.005)
    assert m.time == t   # the state of the last good time is kept


def test_particle_leaving_domain_stops():
    m = make()
    fl = np.nonzero(m.kind == 0)[0]
    m.pos[fl[3]] = (5.0, 0.0)
    with pytest.raises(cosim.SolverDiverged, match=r"left the domain.*#3 at \(x, z\) = \(5"):
        m.advance(0.002)


def test_nonconverged_pressure_solve_stops():
    # dp 12.5 mm: enough unknowns for a multigrid hierarchy of more than one level (a single
    # level is solved exactly by its pseudo-inverse, in one iteration)
    m = make({"cg_maxiter": 1, "cg_rtol": 1e-14, "dp": 0.0125})
    with pytest.raises(cosim.SolverDiverged, match="pressure solve did not converge"):
        m.advance(0.002)


def test_save_restore_is_bit_for_bit():
    m = make({"formulation": "plain"})
    m.advance(0.01)
    st = m.save_state()
    m.advance(0.01)
    a = m.pos.copy(), m.p.copy()
    m.restore_state(st)
    m.advance(0.01)
    np.testing.assert_array_equal(m.pos, a[0])
    np.testing.assert_array_equal(m.p, a[1])


@pytest.mark.parametrize("formulation", ["lownoise", "plain"])
def test_restart_in_a_new_solver_is_bit_for_bit(formulation):
    """A state copied (as a checkpoint file would) and restored into a fresh solver rebuilds
    the AMG hierarchy from the saved matrix and continues exactly like the original, and the
    saved matrix is read-only (handed out without a copy)."""
    tab = {"formulation": formulation, "dp": 0.0125}
    m = make(tab)
    m.advance(0.01)
    st = m.save_state()
    assert not st["amg_data"].flags.writeable
    with pytest.raises(ValueError):
        st["amg_data"][0] = 1.0
    disk = {k: np.array(v) for k, v in st.items()}    # what a checkpoint file gives back
    m.advance(0.02)
    fresh = make(tab)
    fresh.restore_state(disk)
    r0 = fresh.psolver.rebuilds
    fresh.advance(0.02)
    assert fresh.psolver.rebuilds >= r0 >= 1
    np.testing.assert_array_equal(fresh.pos, m.pos)
    np.testing.assert_array_equal(fresh.vel, m.vel)
    np.testing.assert_array_equal(fresh.p, m.p)


def test_matching_boundary_moves_row_and_reports_pressure():
    m = make({"tank": {"length": 0.25, "depth": 0.2125, "wall_height": 0.05, "bottom": "matching"}})
    assert set(m.boundaries()) == {"matching"}
    itf = m.get_interface("matching")
    n = itf.size
    x = itf["x"]
    assert np.all(np.diff(x) > 0) and n == 10
    np.testing.assert_allclose(itf["z"], -0.2125)
    np.testing.assert_allclose(itf.normals, np.tile([0.0, -1.0], (n, 1)))
    uz = 0.01 * np.ones(n)
    m.set_interface("matching", cosim.Interface(itf.points, itf.normals,
                                                {"u_x": np.zeros(n), "u_z": uz}))
    m.advance(0.02)
    out = m.get_interface("matching")
    np.testing.assert_allclose(out["z"], -0.2125 + 0.02 * 0.01, atol=1e-12)
    np.testing.assert_allclose(out["x"], x)
    # the pressure at the row is close to hydrostatic rho g d (d = 0.2125 m, still water)
    assert np.median(out["p"]) == pytest.approx(1000 * 9.81 * 0.2125, rel=0.15)
    with pytest.raises(ValueError, match="needs 10 values"):
        m.set_interface("matching", cosim.Interface(np.zeros((3, 2)), np.zeros((3, 2)),
                                                    {"u_z": np.zeros(3)}))


@pytest.mark.parametrize("case", ["hydrostatic/case.toml", "dam_break/case_martin_moyce.toml",
                                  "dam_break/case_buchner.toml", "sloshing/small_amplitude.toml",
                                  "sloshing/bouscasse_series5.toml"])
def test_case_files_hold_valid_settings(case):
    from pathlib import Path

    from cosim.config import read_toml
    data = read_toml(Path(__file__).resolve().parents[2] / "cases" / case)
    for table in data["solvers"].values():
        table = dict(table)
        assert table.pop("type") == "mps"
        build_settings(Settings, table)


@pytest.mark.parametrize("formulation", ["lownoise", "plain"])
def test_fast_path_matches_reference_path(formulation):
    """A 0.1 s dam break (dp = 20 mm, 100 steps) on the fast path (split neighbour lists,
    numba CG with the AMG cycle, strength threshold 0.05) against the reference path
    (full lists, scipy CG with pyamg's cycle, threshold 0). Both stop the CG at the same
    relative residual cg_rtol, so they may differ by what that tolerance leaves open: we
    measure that as the change of the reference run when cg_rtol is halved (about 1e-7 dp in
    position, 3e-7..8e-7 of the largest pressure) and allow 20 times that, and at most 1e-5 dp
    and 1e-4 of the largest pressure (a wrong pair list or preconditioner bug moves them by
    1e-2 and more)."""
    tab = {"dp": 0.02, "formulation": formulation,
           "tank": {"length": 0.6, "depth": 0.3, "water_x1": 0.2, "wall_height": 0.1}}

    def run(reference, rtol=1e-6):
        m = MPSSolver(build_settings(Settings, {**tab, "cg_rtol": rtol}), reference=reference)
        m.initialize(0.0)
        m.advance(0.1)
        return m

    ref, fast, half = run(True), run(False), run(True, 0.5e-6)
    assert ref.step_count == fast.step_count == 100
    assert fast.psolver.engine == "numba" and ref.psolver.engine == "scipy"
    pmax = np.abs(ref.p).max()
    fl = ref.kind == 0
    assert np.abs(ref.vel[fl]).max() > 1.0            # the column is collapsing
    dx = np.abs(fast.pos - ref.pos).max() / 0.02
    dp = np.abs(fast.p - ref.p).max() / pmax
    dx_tol = np.abs(half.pos - ref.pos).max() / 0.02
    dp_tol = np.abs(half.p - ref.p).max() / pmax
    assert 0 < dx_tol < 1e-6 and 0 < dp_tol < 5e-6
    assert dx <= min(20 * dx_tol, 1e-5), (dx, dx_tol)
    assert dp <= min(20 * dp_tol, 1e-4), (dp, dp_tol)


def test_sizes_the_lattice_would_round_are_refused():
    # the lattice fills whole cells of side dp; 0.15 m of water at dp = 20 mm would silently
    # become 0.14 m (the surface 10 mm low)
    with pytest.raises(cosim.SettingsError, match="7.5 particle spacings") as e:
        build_settings(Settings, {"dp": 0.02, "tank": {"length": 1.0, "depth": 0.15}})
    assert e.value.key == "tank.water_level"
    # above a matching row on z = -depth the fluid starts one spacing up: 30 spacings of
    # 5 mm leave the surface 2.5 mm low, 30.5 fill up to z = 0
    with pytest.raises(cosim.SettingsError, match="whole number plus a half"):
        build_settings(Settings, {"dp": 0.005, "tank": {"length": 1.0, "depth": 0.15,
                                                         "bottom": "matching"}})
    build_settings(Settings, {"dp": 0.005, "tank": {"length": 1.0, "depth": 0.1525,
                                                     "bottom": "matching"}})
    with pytest.raises(cosim.SettingsError, match="tank length") as e:
        build_settings(Settings, {"dp": 0.02, "tank": {"length": 1.01, "depth": 0.2}})
    assert e.value.key == "tank.length"


def test_every_mps_case_file_holds_valid_settings():
    from pathlib import Path

    from cosim.config import read_toml
    root = Path(__file__).resolve().parents[2] / "cases"
    n = 0
    for path in sorted(root.rglob("*.toml")):
        for table in read_toml(path).get("solvers", {}).values():
            if table.get("type") == "mps":
                table = {k: v for k, v in table.items() if k not in ("type", "rank")}
                build_settings(Settings, table)
                n += 1
    assert n >= 10


def _record_sub_steps(m) -> list:
    """The sizes of the sub-steps ``m`` takes from now on, in a list that fills as it goes."""
    sizes = []
    step = m._step

    def spy(h):
        sizes.append(h)
        step(h)

    m._step = spy
    return sizes


def test_a_step_longer_than_the_stable_one_is_split_in_equal_sub_steps():
    # 2.5 stable steps -> three sub-steps of 5/6 ms, not 1 + 1 + 0.5 ms: a short last sub-step
    # kicks the fluid through the density term (its pressure goes as 1/dt^2)
    m = make({"dt_max": 0.001})
    sizes = _record_sub_steps(m)
    m.advance(0.0025)
    assert len(sizes) == 3
    np.testing.assert_allclose(sizes, 0.0025 / 3, rtol=1e-12)
    assert m.time == pytest.approx(0.0025, abs=1e-15)
    sizes.clear()
    m.advance(0.001)   # exactly one stable step: one sub-step
    assert sizes == [pytest.approx(0.001, rel=1e-12)]


def test_a_stable_step_a_hair_short_of_the_step_leaves_no_sliver():
    m = make({"dt_max": 0.002})
    sizes = _record_sub_steps(m)
    m.max_stable_dt = lambda: 0.002 * (1.0 - 9e-10)   # 1.8e-12 s short: above the end test
    m.advance(0.002)
    assert sizes == [pytest.approx(0.002, rel=1e-15)]


def test_shifting_scaled_by_the_displacement_is_the_spacing_one_times_max_u_dt_over_dp():
    """`shifting_scale = "displacement"` (Xu et al. 2009) multiplies the same shift by the
    sub-step's largest fluid displacement over dp, so it vanishes in still water."""
    fl = make().kind == 0
    rng = np.random.default_rng(3)
    jitter = rng.uniform(-0.1, 0.1, (int(fl.sum()), 2)) * 0.025    # off the lattice
    moved = {}
    for name, extra in (("off", {}), ("spacing", {"shifting": 0.01}),
                        ("displacement", {"shifting": 0.01, "shifting_scale": "displacement"})):
        m = make(extra)
        m.pos[fl] += jitter
        m.advance(1e-3)                                 # one sub-step (dt_max)
        moved[name] = m.pos[fl].copy()
        umax = float(np.sqrt((m.vel[fl] ** 2).sum(1)).max())
    d_spacing = moved["spacing"] - moved["off"]
    d_disp = moved["displacement"] - moved["off"]
    assert np.abs(d_spacing).max() > 1e-6          # the jittered lattice is shifted
    np.testing.assert_allclose(d_disp, d_spacing * umax * 1e-3 / 0.025, rtol=1e-6, atol=1e-13)


def test_probe_series_is_the_mean_over_the_sub_steps_of_an_advance():
    # the SMALL tank's still water settles, so the probe's pressure changes from sub-step to
    # sub-step; 'mean' is the sub-step-weighted mean of what 'end' sees after each sub-step
    probe = {"probes": [[0.05, -0.17], [0.35, 0.3]], "dt_max": 0.001}   # the second is dry
    seen = []
    m = make({**probe, "probe_sample": "end"})
    step = m._step

    def spy(h):
        step(h)
        seen.append((h, m.probe_pressure(0.05, -0.17)))

    m._step = spy
    m.advance(0.0025)
    end = m.series()["probe_p"]
    mean = make({**probe, "probe_sample": "mean"})
    mean.advance(0.0025)
    got = mean.series()["probe_p"]
    h, p = np.array(seen).T
    assert len(h) == 3 and np.ptp(p) > 0
    assert got[0] == pytest.approx((h * p).sum() / h.sum(), rel=1e-12)
    assert end[0] == p[-1]
    assert np.isnan(got[1]) and np.isnan(end[1])


def test_jitter_moves_only_the_fluid_and_is_reproducible_by_seed():
    exact = make()
    a, b, c = (make({"jitter": 1e-3, "seed": k}) for k in (1, 1, 2))
    fl = exact.kind == 0
    d = a.pos - exact.pos
    assert np.all(d[~fl] == 0.0)                                  # walls and dummies stay
    assert 0 < np.abs(d[fl]).max() <= 0.5e-3 * SMALL["dp"]
    np.testing.assert_array_equal(a.pos, b.pos)                   # same seed, same member
    assert np.any(a.pos != c.pos)
