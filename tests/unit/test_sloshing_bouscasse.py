"""The measures of cosim_validation.sloshing_bouscasse on records with known answers: bore
arrival and peak, the RMS difference against the experiment, the interior number density; and
a run that diverges."""

import numpy as np
import pytest

from cosim_validation import sloshing_bouscasse as S
from solvers.mps.geometry import lattice_constants


def test_bore_arrival_is_the_level_up_crossing_and_the_peak_the_window_maximum():
    t = np.arange(8.5, 11.0 + 1e-9, 0.0025)
    eta = np.full(t.shape, -0.01)
    for k, (t0, peak) in enumerate([(8.8, 0.05), (9.9, 0.06), (10.7, 0.055)]):
        front = (t >= t0) & (t < t0 + 0.1)
        eta[front] = -0.01 + (peak + 0.01) * (t[front] - t0) / 0.1   # a linear front
        eta[(t >= t0 + 0.1) & (t < t0 + 0.3)] = peak - 0.01 * k
    got = S.bores(t, eta)
    assert len(got) == 3
    for (arrival, peak), (t0, p) in zip(got, [(8.8, 0.05), (9.9, 0.06), (10.7, 0.055)],
                                        strict=True):
        assert arrival == pytest.approx(t0 + 0.1 * (S.LEVEL + 0.01) / (p + 0.01), abs=1e-9)
        assert peak == pytest.approx(max(p, p - 0.01 * [0.05, 0.06, 0.055].index(p)))
    # a record that stops inside a window gives no bore there
    assert len(S.bores(t[t < 10.2], eta[t < 10.2])) == 1


def test_rms_difference_against_the_experiment():
    tm, em = S.measured()
    assert tm[0] > 8.5 and tm[-1] < 11.0 and em.max() == pytest.approx(0.060)
    t = np.linspace(8.0, 11.5, 20001)
    assert S.rms_difference(t, np.interp(t, tm, em)) < 2e-3   # resampling only
    assert S.rms_difference(t, np.interp(t, tm, em) + 0.006) == pytest.approx(0.1, abs=2e-3)
    assert np.isnan(S.rms_difference(t[t < 10.5], em[:1].repeat((t < 10.5).sum())))


def test_interior_density_of_a_lattice_is_n0():
    dp = 0.01
    x, z = np.meshgrid((np.arange(-4, 20) + 0.5) * dp, (np.arange(-4, 12) + 0.5) * dp)
    pts = np.column_stack([x.ravel(), z.ravel()])
    kind = np.where((pts[:, 0] > 0) & (pts[:, 0] < 0.15) & (pts[:, 1] > 0), 0, 1)   # walls
    surface = (kind == 0) & (pts[:, 1] > 0.11)            # the top row
    n0 = lattice_constants(2.1 * dp, 0, dp)[0]
    assert S.interior_density(pts, kind, surface, dp, 2.1 * dp, n0) == pytest.approx(1.0)
    pts[kind == 0] *= 1.01                                # 1 % stretched: n drops
    assert S.interior_density(pts, kind, surface, dp, 2.1 * dp, n0) < 0.99


def test_a_run_that_diverges_is_reported_in_the_table_not_as_a_traceback(tmp_path, capsys):
    """A sway of 7 cm at a 20 ms period throws the fluid out of the tank at once: the script
    says where the run stopped and writes the table from what the run file holds."""
    from cosim_validation.sloshing_bouscasse import main

    assert main(["-o", str(tmp_path), "--quick", "--set", "solvers.tank.sway.period=0.02"]) == 0
    assert "h/dp = 6: the run stopped:" in capsys.readouterr().out
    table = (tmp_path / "sloshing_bouscasse.md").read_text()
    assert "(SolverDiverged)" in table and "ran to the end NO" in table
