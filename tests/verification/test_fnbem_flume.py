"""The NTNU flume (cases/ship_section) at a very coarse mesh: fnbem driven by the measured flap
stroke of calibration run 1061 (T = 1.158 s), the first harmonic at WP1 (x = 3 m) over the
steady window that 14 s of the run give (3 periods).

What the coarse run can promise, and the bounds (measured: 180 free-surface elements, 28 per
wavelength; the case's mesh, 700, in brackets):

- the phase against the measured probe: +5.7 deg (+3.6); bound 10 deg, the comparison's own
  criterion. A wrong sign of the stroke (180 deg) or a t_shift off by 0.05 s (16 deg) fails
  it;
- the amplitude against linear theory for the measured stroke (Biesel's flap hinged 0.9 m
  below the still water, cosim.waves.biesel_flap): -0.5 % (0.0 %); bound 3 %. The case's
  stroke_height at 0.9 m instead of 1.5 m gives +66 %.

The amplitude against the measured probe is not asserted: with the stroke read as the data's
README states (at 1.5 m above the hinge), fnbem and linear theory both give 0.55 of the
measured wave (cases/ship_section/README.md, Limits).
"""

from pathlib import Path

import pytest

from cosim.waves import biesel_flap, wavenumber

ROOT = Path(__file__).resolve().parents[2]


def calibration_module():
    from cosim_validation import flume_calibration

    return flume_calibration


def test_coarse_flume_phase_at_wp1_and_amplitude_against_linear_theory(tmp_path):
    fc = calibration_module()
    h5, case = fc.simulate("1061", tmp_path, dict(fc.QUICK))
    rows, data = fc.compare("1061", h5, case)
    wp1 = next(r for r in rows if r["probe"] == "WP1")
    assert wp1["comp"] is not None and wp1["meas"] is not None
    flap = data["flap"]
    assert wp1["comp"].window[1] - wp1["comp"].window[0] == pytest.approx(3 * flap.period)
    assert abs(wp1["phase_err"]) < 10.0, wp1

    # linear theory for the measured stroke as the set-up states it: at 1.5 m above the hinge,
    # which lies 0.9 m below the still water (h = 1 m)
    t, cols, _ = fc.measured("1061")
    wm = fc.first_harmonic(t, cols["WM_Position [m]"], flap.omega, flap.full)
    stroke_swl = 2.0 * wm.amplitude * 0.9 / 1.5
    linear = 0.5 * stroke_swl * biesel_flap(wavenumber(flap.omega, 1.0), 0.9)
    assert wp1["comp"].amplitude == pytest.approx(linear, rel=0.03), (wp1, linear)


@pytest.mark.parametrize("run", ["1061", "1101_1", "1102"])
def test_the_flume_cases_check_clean_and_their_windows_fit_in_the_run(run):
    # each case's run covers the steady windows the comparison takes at WP1, WP4 and WP6
    from cosim.case import load_case
    from cosim.checks import check_case

    fc = calibration_module()
    case = load_case(ROOT / f"cases/ship_section/flume_{run}.toml")
    assert not check_case(case).errors
    _, _, flap = fc.measured(run)
    t_shift = case.solvers["flume"].settings.wavemaker.signal.t_shift
    assert 0.5 < flap.start - t_shift < 2.0   # the run starts before the flap moves
    for x, _ in fc.PROBES.values():
        lo, hi = fc.steady_window(flap, x, t_shift)
        assert hi - lo > 3 * flap.period and hi <= case.case.t_end
