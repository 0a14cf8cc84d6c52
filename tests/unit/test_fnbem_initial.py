"""fnbem's start from a solitary wave or from eta and phi in a file, and their errors."""

import math

import numpy as np
import pytest

from cosim import SettingsError
from cosim.config import build_settings
from solvers.fnbem import FNBEMSolver, Settings
from solvers.fnbem.initial import SOLITARY_TAIL, solitary, solitary_extent
from tests.conftest import run_cosim

H, X0, DEPTH, LENGTH = 0.05, 10.0, 0.5, 20.0
SOLITARY = {"kind": "solitary", "height": H, "x0": X0}


def tank(initial: dict, nf: int = 40, **extra) -> FNBEMSolver:
    table = {"length": LENGTH, "depth": DEPTH,
             "mesh": {"free_surface": nf, "bottom": nf // 2, "walls": 4}, "initial": initial}
    table.update(extra)
    sv = FNBEMSolver(build_settings(Settings, table), "tank")
    sv.initialize(0.0)
    return sv


def write(path, rows: list[str]) -> str:
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return str(path)


def test_solitary_potential_carries_the_volume_flux():
    """d phi / dx = c eta / (h + eta) with c = sqrt(g (h + H)) (the closed-form integral),
    the crest H at x0, phi odd about it."""
    x = np.linspace(X0 - 8.0, X0 + 8.0, 16001)
    eta, phi = solitary(x, H, X0, DEPTH, 9.81)
    c = math.sqrt(9.81 * (DEPTH + H))
    u = np.gradient(phi, x)
    assert np.max(np.abs(u - c * eta / (DEPTH + eta))[1:-1]) < 1e-8 * c
    assert eta[8000] == H and phi[8000] == 0.0
    assert np.allclose(phi, -phi[::-1], rtol=0, atol=1e-14)
    d = solitary_extent(H, DEPTH)
    edge, _ = solitary(np.array([X0 - d, X0 + d]), H, X0, DEPTH, 9.81)
    assert np.allclose(edge, SOLITARY_TAIL * H, rtol=1e-12, atol=0)


def test_solver_starts_from_the_solitary_wave():
    sv = tank(SOLITARY)
    eta, phi = solitary(sv.x, H, X0, DEPTH, 9.81)
    assert np.array_equal(sv.z, eta) and np.array_equal(sv.phi, phi)
    assert sv.x[0] == 0.0 and sv.x[-1] == LENGTH


def test_file_with_the_solitary_start_gives_the_same_start(tmp_path):
    ref = tank(SOLITARY)
    path = write(tmp_path / "start.csv",
                 ["x, eta, phi"] + [", ".join(repr(float(v)) for v in row)
                                    for row in zip(ref.x, ref.z, ref.phi, strict=True)])
    sv = tank({"kind": "file", "file": path})
    assert np.array_equal(sv.x, ref.x)
    assert np.max(np.abs(sv.z - ref.z)) < 1e-12 * H
    assert np.max(np.abs(sv.phi - ref.phi)) < 1e-12 * np.max(np.abs(ref.phi))
    assert sv.refs["volume0"] == pytest.approx(ref.refs["volume0"], rel=1e-12, abs=0)


def test_file_is_interpolated_onto_the_nodes(tmp_path):
    """A finer table than the mesh: the cubic splines give the solitary wave at the nodes to
    the spline's error (dx = 0.05 m against the wave's half-width 1 / kappa = 2.6 m)."""
    x = np.linspace(-0.5, LENGTH + 0.5, 421)
    eta, phi = solitary(x, H, X0, DEPTH, 9.81)
    path = tmp_path / "fine.csv"
    np.savetxt(path, np.column_stack((x, eta, phi)), delimiter=",", header="x, eta, phi")
    sv = tank({"kind": "file", "file": str(path)})
    ref_eta, ref_phi = solitary(sv.x, H, X0, DEPTH, 9.81)
    assert np.max(np.abs(sv.z - ref_eta)) < 1e-6 * H
    assert np.max(np.abs(sv.phi - ref_phi)) < 1e-6 * np.max(np.abs(ref_phi))


def test_solitary_that_does_not_fit_names_x0():
    d = solitary_extent(H, DEPTH)
    with pytest.raises(SettingsError) as err:
        tank({**SOLITARY, "x0": d - 0.01})
    assert err.value.key == "initial.x0" and "does not fit" in str(err.value)
    tank({**SOLITARY, "x0": d + 1e-9})       # just inside
    with pytest.raises(SettingsError) as err:
        tank({**SOLITARY, "x0": LENGTH - d + 0.01})
    assert err.value.key == "initial.x0"
    with pytest.raises(SettingsError) as err:    # a plunger moves the surface's left end
        tank({**SOLITARY, "x0": d + 0.1},
             wavemaker={"kind": "plunger", "width": 0.25, "draft": 0.08})
    assert err.value.key == "initial.x0" and "[0.25, 20]" in str(err.value)


@pytest.mark.parametrize("initial, key, words", [
    ({"kind": "solitary", "x0": X0}, "initial.height", "height > 0"),
    ({**SOLITARY, "height": 0.4}, "initial.height", "0.78 h"),
    ({"kind": "file"}, "initial.file", "needs the CSV file"),
    ({"kind": "still", "file": "start.csv"}, "initial.file", "only with kind = 'file'"),
])
def test_settings_errors_name_the_key(initial, key, words):
    with pytest.raises(SettingsError) as err:
        tank(initial)
    assert err.value.key == key and words in str(err.value), str(err.value)


@pytest.mark.parametrize("rows, words", [
    (None, "no such file"),
    (["0, 0", "10, 0", "20, 0", "30, 0"], "has 2 columns; an initial surface needs three"),
    (["0, 0, 0, 1", "10, 0, 0, 1", "20, 0, 0, 1", "30, 0, 0, 1"], "has 4 columns"),
    (["0", "20"], "has one column; an initial surface needs x, eta and phi"),
    (["0, 0, 0", "10, nan, 0", "20, 0, 0", "30, 0, 0"], "line 2: a value that is not finite"),
    (["0, 0, 0", "10, 0, 0", "5, 0, 0", "30, 0, 0"], "line 3: x does not increase"),
    (["0, 0, 0", "10, 0, 0", "20, 0, 0"], "3 rows of data"),
    (["0, 0, 0", "5, 0, 0", "10, 0, 0", "19.5, 0, 0"], "must cover the free surface [0, 20] m"),
    (["0.1, 0, 0", "5, 0, 0", "10, 0, 0", "20, 0, 0"], "must cover the free surface"),
])
def test_file_errors_name_the_file_and_the_key(tmp_path, rows, words):
    path = tmp_path / "start.csv"
    if rows is not None:
        write(path, rows)
    with pytest.raises(SettingsError) as err:
        tank({"kind": "file", "file": str(path)})
    assert err.value.key == "initial.file" and str(path) in str(err.value)
    assert words in str(err.value), str(err.value)


def test_cli_reports_a_bad_file_in_one_line_with_status_2(tmp_path):
    write(tmp_path / "start.csv", ["0, 0, 0", "10, 0, 0", "15, 0, 0", "19, 0, 0"])
    case = tmp_path / "case.toml"
    case.write_text(f"""
[case]
name = "start"
t_end = 0.1
dt = 0.05

[solvers.tank]
type = "fnbem"
length = {LENGTH}
depth = {DEPTH}

[solvers.tank.initial]
kind = "file"
file = "start.csv"
""", encoding="utf-8")
    r = run_cosim("check", str(case))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(case) in lines[0] and "solvers.tank.initial.file" in lines[0]
    assert str(tmp_path / "start.csv") in lines[0] and "must cover" in lines[0]


def test_standing_wave_from_its_flat_phase_reaches_the_crest_a_quarter_period_later():
    """phase = 'flat': eta = 0 and the wave's phi, on the surface and on a window; a quarter
    period on, the crest a cos(k x) (linear theory at ka = 0.003, 30 elements: within 2 %)."""
    a, L, h = 0.001, 2.0, 0.5
    k = math.pi / L
    w = math.sqrt(9.81 * k * math.tanh(k * h))
    sv = FNBEMSolver(build_settings(Settings, {
        "length": L, "depth": h, "mesh": {"free_surface": 30, "bottom": 16, "walls": 6},
        "window": {"x0": 0.6, "x1": 1.4, "depth": 0.25, "sides": 4, "bottom": 8},
        "initial": {"kind": "standing", "amplitude": a, "phase": "flat"}}), "tank")
    sv.initialize(0.0)
    np.testing.assert_allclose(sv.z, 0.0)
    np.testing.assert_allclose(sv.phi, 9.81 * a / w * np.cos(k * sv.x), rtol=1e-12)
    itf = sv.get_interface("window")
    x, z = itf.points.T
    np.testing.assert_allclose(itf["phi"], 9.81 * a / w * np.cos(k * x)
                               * np.cosh(k * (z + h)) / np.cosh(k * h), rtol=1e-12, atol=1e-15)
    quarter, n = 0.5 * math.pi / w, 40
    for _ in range(n):   # the window's phi from the exact wave at the step's end
        t = sv.time + quarter / n
        itf = sv.get_interface("window")
        x, z = itf.points.T
        phi = (9.81 * a / w * np.cos(k * x) * np.cosh(k * (z + h)) / np.cosh(k * h)
               * math.cos(w * t))
        sv.set_interface("window", itf.replace(fields={"phi": phi}))
        sv.advance(quarter / n)
    assert np.abs(sv.z - a * np.cos(k * sv.x)).max() < 0.02 * a


def test_phase_is_for_the_standing_wave_only():
    with pytest.raises(SettingsError) as e:
        build_settings(Settings, {"initial": {"kind": "still", "phase": "flat"}})
    assert e.value.key == "initial.phase"
