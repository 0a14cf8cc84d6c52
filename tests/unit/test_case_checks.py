"""Cross-checks of a case's solvers before a run (cosim.checks): matching lines, lengths and
exchange points that must agree, gauges, probes and wavemakers inside their domain, ranks, and
the particle and element counts with a memory estimate that stops a run too big to fit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.case import load_case
from cosim.checks import AGREE, BASE_BYTES, check_case, memory_available, preflight
from cosim.errors import SettingsError
from tests.conftest import ROOT, ode_case, run_cosim

CASES = sorted((ROOT / "cases").rglob("*.toml"))
DEMO_MPS = (ROOT / "cases/wave_channel/demo_mps.toml").read_text()   # MPS dp 20 mm + BEM
CASE_B = (ROOT / "cases/wave_channel/case_b.toml").read_text()       # with a restore term
DEMO = (ROOT / "cases/wave_channel/demo.toml").read_text()           # FNBEM + BEM, no interp.
LOWER = '[solvers.lower]\ntype = "bem"\n'


def edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


def errors_of(text: str, tmp_path: Path) -> list[str]:
    path = tmp_path / "case.toml"
    path.write_text(text, encoding="utf-8")
    return [str(e) for e in check_case(load_case(path)).errors]


@pytest.mark.parametrize("path", CASES, ids=lambda p: str(p.relative_to(ROOT / "cases")))
def test_every_shipped_case_passes_and_has_a_size(path):
    report = check_case(load_case(path))
    assert report.errors == [] and report.warnings == []
    for name, (kind, est) in report.sizes.items():
        assert kind != "ode" and est is not None and est.count > 0 and est.bytes > 0, name


BROKEN = {
    "matching depths": (
        DEMO_MPS, "matching_depth = 0.15", "matching_depth = 0.30",
        "solvers.upper.tank.depth 0.15 m and solvers.lower.matching_depth 0.3 m must agree "
        "(the exchange upper.matching -> lower.matching joins"),
    "lengths": (
        DEMO_MPS, LOWER + "length = 5.0", LOWER + "length = 3.0",
        "solvers.upper.tank.length 5 m and solvers.lower.length 3 m must agree"),
    "fnbem and bem matching depths": (
        DEMO, "matching_depth = 0.15\n# n_x", "matching_depth = 0.2\n# n_x",
        "solvers.upper.matching_depth 0.15 m and solvers.lower.matching_depth 0.2 m must "
        "agree"),
    "gauge outside the tank": (
        DEMO_MPS, "gauges = [1.0, 2.0, 3.0]", "gauges = [1.0, 2.0, 6.0]",
        "solvers.upper.gauges[2] 6 m puts the gauge at x = 6 m, outside the particle layer x "
        "in [0, 5] m (solvers.upper.tank.length 5 m)"),
    "probe below the particle layer": (
        DEMO_MPS, "gauges = [1.0, 2.0, 3.0]", "probes = [[1.0, -0.3]]",
        "solvers.upper.probes[0][1] -0.3 m puts the probe at z = -0.3 m, outside the particle "
        "layer z in [-0.15, 0.15] m"),
    "plunger deeper than the particle layer": (
        DEMO_MPS, "plunger_draft = 0.08", "plunger_draft = 0.14",
        "solvers.upper.wavemaker.plunger_draft 0.14 m puts the plunger's bottom at its lowest "
        "(draft + amplitude) at z = -0.17 m, outside the particle layer z in [-0.15, 0.15] m"),
    "plunger within a particle layer of the matching row": (
        DEMO_MPS, "plunger_draft = 0.08", "plunger_draft = 0.11",
        "solvers.upper.wavemaker.plunger_draft 0.11 m puts the plunger's bottom at its lowest "
        "(draft + amplitude) at z = -0.14 m, less than 0.02 m above the particle layer's "
        "bottom z = -0.15 m (solvers.upper.tank.depth 0.15 m)"),
    "rank gap": (
        DEMO_MPS, LOWER, LOWER + "rank = 5\n",
        "solvers.lower.rank = 5 asks for 6 processes, but rank(s) 1, 2, 3, 4 would have no "
        "solver (ranks in use: 0, 5)"),
    "restore level off the matching row": (
        CASE_B, "level = -0.1525", "level = -0.15",
        "exchange[0].transfers[1].level -0.15 m and solvers.upper.tank.depth 0.1525 m must "
        "agree"),
    "interpolation that may not extrapolate": (
        DEMO_MPS, '{ type = "interpolate", along = "x", fields = ["phi"] }',
        '{ type = "interpolate", along = "x", fields = ["phi"], outside = "error" }',
        "exchange[0].transfers[3]: outside = 'error', but lower.matching spans x in [0, 5] m "
        "and upper.matching only [0.01, 4.99] m"),
}


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_a_physically_wrong_case_is_an_error_naming_both_keys(kind, tmp_path):
    text, old, new, words = BROKEN[kind]
    assert errors_of(text, tmp_path) == []
    errors = errors_of(edit(text, old, new), tmp_path)
    assert len(errors) == 1, errors
    assert errors[0].startswith(f"{tmp_path / 'case.toml'}: "), errors[0]
    assert words in errors[0], errors[0]


def test_no_interpolation_needs_the_same_points_on_both_sides(tmp_path):
    plain = edit(DEMO, 'transfers = [{ type = "interpolate", along = "x", fields = ["phi"] }]',
                 "transfers = []")
    assert errors_of(plain, tmp_path) == []   # 75 elements on both sides: the same nodes
    fewer = errors_of(edit(plain, "n_x = 75", "n_x = 70"), tmp_path)
    assert len(fewer) == 1 and "exchange[0] (upper.matching -> lower.matching) has no " \
        "interpolate transfer, so it hands the 76 points of upper.matching to the 71 points " \
        "of lower.matching" in fewer[0], fewer
    graded = errors_of(edit(plain, "n_x = 75", "n_x = 75\ngrading = 2.0"), tmp_path)
    assert len(graded) == 1 and "are up to 0.21 m apart in x" in graded[0], graded


def test_a_much_coarser_side_of_an_exchange_is_a_warning(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(edit(DEMO_MPS, "spacing = 0.02", "spacing = 0.1"), encoding="utf-8")
    report = check_case(load_case(path))
    assert report.errors == []
    assert report.warnings == [
        f"{path}: lower.matching spaces its points 0.1 m apart, 5.0 times upper.matching's "
        "0.02 m (the exchange upper.matching -> lower.matching): what it hands over is "
        "resolved at 0.1 m"]
    r = run_cosim("check", str(path))
    assert r.returncode == 0 and "cosim: warning: " + report.warnings[0] in r.stderr, r.stderr
    path.write_text(edit(DEMO_MPS, "spacing = 0.02", "spacing = 0.03"), encoding="utf-8")
    assert check_case(load_case(path)).warnings == []   # 1.5 times: no warning


@pytest.mark.parametrize("off, bad", [(0.9, False), (1.1, True)])
def test_matching_depths_agree_to_a_fraction_of_the_resolution(off, bad, tmp_path):
    # tolerance: AGREE times the finer resolution, the 20 mm particle spacing here (the BEM's
    # elements are 20 mm long too)
    d = 0.15 + off * AGREE * 0.02
    errors = errors_of(edit(DEMO_MPS, "matching_depth = 0.15", f"matching_depth = {d!r}"),
                       tmp_path)
    assert bool(errors) is bad, errors


def test_ranks_say_how_many_processes_and_a_serial_run_ignores_them(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(ode_case(), encoding="utf-8")   # solver b on rank 1
    report = check_case(load_case(path))
    assert not report.errors and report.processes == 2
    r = run_cosim("check", str(path))
    assert r.returncode == 0, r.stderr
    assert "ranks: needs 2 processes (mpirun -n 2 cosim run ...)" in r.stdout
    assert "ignores the ranks" in r.stdout


def test_check_prints_the_counts_and_the_memory(tmp_path):
    r = run_cosim("check", str(ROOT / "cases/wave_channel/demo_mps.toml"))
    assert r.returncode == 0, r.stderr
    assert "size: upper (mps): 2,974 particles, ~0.0092 GB; lower (bem): 536 elements, " \
        "~0.016 GB; exchanges (lowpass): 1 matrix, ~0.0005 GB; total ~0.23 GB" in r.stdout, \
        r.stdout


def test_check_reports_a_wrong_case_with_exit_2(tmp_path):
    path = tmp_path / "case_b.toml"
    path.write_text(edit(DEMO_MPS, "matching_depth = 0.15", "matching_depth = 0.30"),
                    encoding="utf-8")
    r = run_cosim("check", str(path))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "OK" not in r.stdout
    assert r.stderr.strip().splitlines() == [
        f"cosim: error: {path}: solvers.upper.tank.depth 0.15 m and solvers.lower."
        "matching_depth 0.3 m must agree (the exchange upper.matching -> lower.matching joins "
        "the matching row and the matching line: z = -0.15 and -0.3 m)"]


FINE = edit(edit(edit(DEMO_MPS, "dp = 0.02", "dp = 0.0002"), "depth = 0.15\n", "depth = 0.1501\n"),
            "matching_depth = 0.15", "matching_depth = 0.1501")   # 18 million particles
HUGE = edit(edit(edit(DEMO_MPS, "dp = 0.02", "dp = 0.00002"), "depth = 0.15\n",
                 "depth = 0.15001\n"), "matching_depth = 0.15", "matching_depth = 0.15001")


def test_the_estimate_counts_a_fine_case_without_building_it(tmp_path):
    path = tmp_path / "fine.toml"
    path.write_text(FINE, encoding="utf-8")
    report = check_case(load_case(path))
    assert report.errors == []
    assert report.sizes["upper"][1].count == 18_381_176   # 25,000 x 750 fluid, walls, plunger
    assert "upper (mps): 18,381,176 particles, ~57 GB; lower (bem): 536 elements" in \
        report.size_line()


def test_a_run_too_big_for_the_memory_stops_before_it_builds_anything(tmp_path):
    path = tmp_path / "huge.toml"   # dp = 20 um: 1.8 billion particles, ~6,000 GB
    path.write_text(HUGE, encoding="utf-8")
    r = run_cosim("run", str(path), cwd=tmp_path, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "MemoryError" not in r.stderr
    assert f"{path}: the run needs ~6162 GB (upper (mps): 1,826,311,976 particles, ~5662 GB; " \
        "lower (bem): 536 elements, ~0.016 GB; exchanges (lowpass): 1 matrix, ~500 GB), more " \
        "than the " in r.stderr, r.stderr
    assert "GB of memory available (MemAvailable)" in r.stderr
    assert not list(tmp_path.glob("*.h5"))


def test_preflight_compares_the_estimate_with_the_memory_available(tmp_path, monkeypatch):
    case = load_case(ROOT / "cases/wave_channel/demo_mps.toml")
    need = check_case(case).total_bytes
    monkeypatch.setattr("cosim.checks.memory_available", lambda *a: need * 1.01)
    preflight(case)
    monkeypatch.setattr("cosim.checks.memory_available", lambda *a: need * 0.99)
    with pytest.raises(SettingsError, match=r"the run needs ~0.23 GB .* more than the 0.22 GB"):
        preflight(case)
    monkeypatch.setattr("cosim.checks.memory_available", lambda *a: None)   # unknown: no stop
    preflight(case)


def test_preflight_stops_a_physically_wrong_case(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(edit(DEMO_MPS, LOWER + "length = 5.0", LOWER + "length = 3.0"),
                    encoding="utf-8")
    with pytest.raises(SettingsError, match=r"solvers.upper.tank.length 5 m and "
                       r"solvers.lower.length 3 m must agree"):
        preflight(load_case(path))


def test_memory_available_reads_meminfo(tmp_path):
    info = tmp_path / "meminfo"
    info.write_text("MemTotal:       32000000 kB\nMemFree:   100 kB\n"
                    "MemAvailable:   24000000 kB\n")
    assert memory_available(info) == 24000000 * 1024.0
    info.write_text("MemTotal:       32000000 kB\n")
    assert memory_available(info) is None
    assert memory_available(tmp_path / "none") is None


# --- the estimates against what the solvers build ------------------------------------------
def test_mps_count_is_the_lattice_it_builds():
    from solvers.mps import MPSSolver

    for name in ("wave_channel/demo_mps.toml", "hydrostatic/case.toml",
                 "dam_break/case_buchner.toml"):
        case = load_case(ROOT / "cases" / name)
        for entry in case.solvers.values():
            if entry.type == "mps":
                solver = MPSSolver(entry.settings)
                solver.initialize(0.0)
                est = MPSSolver.estimate(entry.settings)
                assert est.count == solver.pos.shape[0], name
                assert est.bytes == est.count * MPSSolver.BYTES_PER_PARTICLE


def test_mps_count_with_a_rectangular_body_is_the_lattice_it_builds():
    from solvers.mps import MPSSolver

    # the body's layers and the fluid it displaces are counted from their areas: exact for a
    # box on the lattice (these cases), an estimate for other shapes
    for name in ("floating_box/case_tank.toml", "floating_box/case_still.toml",
                 "floating_box/case_paper_coarse.toml"):
        for entry in load_case(ROOT / "cases" / name).solvers.values():
            if entry.type == "mps":
                solver = MPSSolver(entry.settings)
                solver.initialize(0.0)
                assert MPSSolver.estimate(entry.settings).count == solver.pos.shape[0], name


def test_bem_and_fnbem_counts_are_the_meshes_they_build():
    from solvers.bem import BEMSolver
    from solvers.fnbem import FNBEMSolver

    case = load_case(ROOT / "cases/wave_channel/demo.toml")
    lower = case.solvers["lower"].settings
    bem = BEMSolver(lower)
    bem.initialize(0.0)
    est = BEMSolver.estimate(lower)
    n = len(bem.mesh.nodes)
    assert est.count == len(bem.mesh.elements)
    assert est.bytes == BEMSolver.DENSE_MATRICES * 8.0 * n * n
    line = BEMSolver.geometry(lower).boundaries["matching"]
    np.testing.assert_array_equal(line.points, bem.get_interface("matching").points[:, 0])
    upper = case.solvers["upper"].settings
    fn = FNBEMSolver(upper)
    fn.initialize(0.0)
    assert FNBEMSolver.estimate(upper).count == len(fn._current().bnd.elements)
    line = FNBEMSolver.geometry(upper).boundaries["matching"]
    np.testing.assert_allclose(line.points, fn.get_interface("matching").points[:, 0],
                               rtol=0, atol=1e-12)


def test_mps_matching_row_points_are_the_row_it_builds():
    from solvers.mps import MPSSolver

    entry = load_case(ROOT / "cases/wave_channel/demo_mps.toml").solvers["upper"]
    solver = MPSSolver(entry.settings)
    solver.initialize(0.0)
    row = MPSSolver.geometry(entry.settings).boundaries["matching"]
    pts = solver.get_interface("matching").points
    np.testing.assert_allclose(row.points, pts[:, 0], rtol=0, atol=1e-12)
    assert row.z == (pts[0, 1], pts[0, 1])


def test_lowpass_matrices_are_those_the_coupling_builds():
    from cosim.transfer import _lowpass_matrix

    for name in ("wave_channel/demo_mps.toml", "wave_channel/case_b_coarse.toml"):
        case = load_case(ROOT / "cases" / name)
        est = check_case(case).sizes["exchanges"][1]
        _lowpass_matrix.cache_clear()
        case.build().initialize(0.0)   # runs every exchange once
        assert _lowpass_matrix.cache_info().currsize == est.count == 1, name
        upper = case.solvers["upper"]
        n = len(upper.cls.geometry(upper.settings).boundaries["matching"].points)
        assert est.bytes == 8.0 * n * n   # one (n, n) float64 matrix on the matching row


def test_total_includes_the_base():
    report = check_case(load_case(ROOT / "cases/bem_lower/case.toml"))
    est = report.sizes["lower"][1]
    assert math.isclose(report.total_bytes, BASE_BYTES + est.bytes)
