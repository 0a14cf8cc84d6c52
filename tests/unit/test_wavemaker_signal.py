"""A wavemaker driven by a recorded signal (cosim.signals): reading, interpolation, filtering,
ramp, the one-line errors, paths relative to the case file, the run's times against the record,
and fnbem's flap driven by it (stroke height -> angle)."""

import math
import re

import numpy as np
import pytest

from cosim import SettingsError
from cosim.case import load_case
from cosim.checks import check_case, preflight
from cosim.config import build_settings, settings_to_dict
from cosim.signals import Signal, SignalSettings
from cosim.waves import G, frequency, group_velocity, oscillation, wavenumber


def write(path, rows, header="# a record\n# Time [s],Stroke [m],Other [m]\n"):
    path.write_text(header + "".join(",".join(f"{v:.17g}" for v in r) + "\n" for r in rows))
    return path


@pytest.fixture
def cubic(tmp_path):
    """f(t) = 1 + 2 t - t^2 + 0.5 t^3 at 0.1 s over [0, 3] s, and 10 f in the third column."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.1)
    f = 1 + 2 * t - t**2 + 0.5 * t**3
    return write(tmp_path / "rec.csv", np.column_stack((t, f, 10 * f)))


def f_exact(t):
    return 1 + 2 * t - t**2 + 0.5 * t**3, 2 - 2 * t + 1.5 * t**2, -2 + 3 * t


def test_a_cubic_spline_reproduces_a_cubic_with_its_derivatives(cubic):
    # the not-a-knot spline is exact on a cubic: value, velocity, acceleration
    sig = Signal(SignalSettings(file=str(cubic), column="Stroke [m]"))
    for t in (0.0, 0.05, 1.234, 2.99, 3.0):
        assert sig(t) == pytest.approx(f_exact(t), rel=1e-10, abs=1e-10)
    assert sig.column == "Stroke [m]" and sig.span == (0.0, 3.0)


def test_column_by_index_scale_and_time_shift(cubic):
    sig = Signal(SignalSettings(file=str(cubic), column=2, scale=-0.5, t_shift=1.0))
    assert sig.span == (-1.0, 2.0)
    for t in (-1.0, 0.0, 0.7, 2.0):
        assert sig(t) == pytest.approx(tuple(-5.0 * v for v in f_exact(t + 1.0)), rel=1e-10)


def test_the_ramp_and_its_derivatives(cubic):
    s = SignalSettings(file=str(cubic), column=1, ramp=1.0)
    sig, raw = Signal(s), Signal(SignalSettings(file=str(cubic), column=1))
    assert sig(0.0) == (0.0, 0.0, 0.0)
    assert sig(1.5) == pytest.approx(raw(1.5), rel=1e-12)
    t, h = 0.37, 1e-5   # inside the ramp: the derivatives are those of the value
    assert sig(t)[0] == pytest.approx(0.5 * (1 - math.cos(math.pi * t)) * raw(t)[0], rel=1e-12)
    assert sig(t)[1] == pytest.approx((sig(t + h)[0] - sig(t - h)[0]) / (2 * h), rel=1e-6)
    assert sig(t)[2] == pytest.approx((sig(t + h)[1] - sig(t - h)[1]) / (2 * h), rel=1e-6)


def test_the_lowpass_removes_noise_without_shifting_the_wave(tmp_path):
    # 1 Hz wave plus 20 Hz noise at 50 Hz sampling; cut-off 4 Hz: zero phase, so the wave's
    # amplitude and phase stay to 1e-3 (checked away from the ends) and the noise goes
    t = np.arange(0.0, 40.0, 0.02)
    wave = 0.01 * np.sin(2 * np.pi * t + 0.3)
    path = write(tmp_path / "n.csv", np.column_stack((t, wave + 1e-3 * np.sin(2 * np.pi * 20 * t),
                                                      wave)))
    sig = Signal(SignalSettings(file=str(path), column=1, lowpass=4.0))
    inner = t[(t > 5) & (t < 35)]
    got = np.array([sig(x)[0] for x in inner])
    assert np.max(np.abs(got - 0.01 * np.sin(2 * np.pi * inner + 0.3))) < 1e-5
    raw = Signal(SignalSettings(file=str(path), column=1))
    plain = np.array([raw(x)[0] for x in inner])
    assert np.max(np.abs(plain - 0.01 * np.sin(2 * np.pi * inner + 0.3))) > 9e-4


def test_a_header_line_without_comment_sign_and_a_file_without_names(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("time,x\n0,0\n1,1\n2,4\n3,9\n")
    assert Signal(SignalSettings(file=str(p), column="x"))(1.5)[0] == pytest.approx(2.25)
    q = tmp_path / "bare.csv"
    q.write_text("0,0\n1,1\n2,4\n3,9\n")
    assert Signal(SignalSettings(file=str(q), column=1))(2.5)[0] == pytest.approx(6.25)
    with pytest.raises(SettingsError, match="names no columns; give the column's index"):
        SignalSettings(file=str(q), column="x")


@pytest.mark.parametrize("change, key, message", [
    ({"file": "missing.csv"}, "file", "no such file: .*missing.csv"),
    ({"column": "Strok"}, "column", r"no column 'Strok' in .*rec.csv; its columns are 0: "
     r"'Time \[s\]', 1: 'Stroke \[m\]', 2: 'Other \[m\]' \(did you mean 'Stroke \[m\]'\?\)"),
    ({"column": 3}, "column", r"column 3 is out of range: .* has value columns 1 .. 2"),
    ({"column": 0}, "column", "out of range.*0 is the time"),
    ({"column": "Time [s]"}, "column", "is the time column"),
    ({"lowpass": 5.0}, "lowpass", "below the record's Nyquist frequency 5 Hz"),
    ({"lowpass": -1.0}, "lowpass", "must be >= 0.0"),
    ({"column": 1.5}, "column", "expected a string or an integer"),
])
def test_bad_settings_are_one_line_errors_naming_the_key(cubic, change, key, message):
    table = {"file": str(cubic), "column": 1, **change}
    with pytest.raises(SettingsError) as err:
        build_settings(SignalSettings, table, "wavemaker.signal")
    assert err.value.key == f"wavemaker.signal.{key}"
    assert "\n" not in str(err.value)
    assert re.search(message, str(err.value)), str(err.value)


@pytest.mark.parametrize("text, message", [
    ("# T,x\n0,0\n1,1\n1,2\n2,3\n", r"line 4: the time does not increase \(t = 1 s after 1 s\)"),
    ("# T,x\n0,0\n2,1\n1,2\n3,3\n", r"line 4: the time does not increase"),
    ("# T,x\n0,0\n1,1\n2,oops\n3,3\n", "line 4: not comma-separated numbers: '2,oops'"),
    ("# T,x\n0,0\n1,1\n2\n3,3\n", "line 4: 1 values, the rows before have 2"),
    ("# T,x\n0,0\n1,nan\n2,1\n3,3\n", "line 3: a value that is not finite"),
    ("# T,x\n0,0\n1,1\n2,1\n", "3 rows of data; a signal needs at least 4"),
    ("# only comments\n", "holds no rows of numbers"),
    ("0\n1\n2\n3\n", "one column; a signal needs the time and a value"),
    ("# T,x,y\n0,0\n1,1\n2,4\n3,9\n", None),
    ("# T,x\n# a,b,c\nt,x,y\n0,0\n1,1\n2,4\n3,9\n", "the header names 3 columns, the data has 2"),
])
def test_bad_files_are_one_line_errors_naming_the_line(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    if message is None:   # a comment with the wrong number of names is no header: use indices
        assert Signal(SignalSettings(file=str(p), column=1))(3.0)[0] == pytest.approx(9.0)
        return
    with pytest.raises(SettingsError) as err:
        SignalSettings(file=str(p), column=1)
    assert err.value.key == "file" and "\n" not in str(err.value)
    assert re.search(message, str(err.value)), str(err.value)


def test_a_directory_and_an_undecodable_file(tmp_path):
    with pytest.raises(SettingsError, match="is a directory, not a CSV file"):
        SignalSettings(file=str(tmp_path))
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SettingsError, match="cannot read .*bin.csv"):
        SignalSettings(file=str(p))


def test_uneven_sampling_refuses_the_lowpass_only(tmp_path):
    t = np.concatenate((np.arange(0, 1, 0.02), np.arange(1, 3, 0.03)))
    p = write(tmp_path / "u.csv", np.column_stack((t, np.sin(t), t)))
    Signal(SignalSettings(file=str(p), column=1))
    with pytest.raises(SettingsError, match="lowpass needs an evenly sampled record"):
        SignalSettings(file=str(p), column=1, lowpass=2.0)


def test_reading_outside_the_record_is_an_error_not_an_extrapolation(cubic):
    sig = Signal(SignalSettings(file=str(cubic), column=1, t_shift=0.5))
    sig(2.5)
    with pytest.raises(SettingsError, match=r"the run reached t = 2.6 s, which reads .* at "
                       r"3.1 s, outside its record \[0, 3\] s \(t_shift = 0.5 s\)"):
        sig(2.6)
    with pytest.raises(SettingsError, match="outside its record"):
        sig(-0.6)


CASE = """
[case]
t_end = {t_end}
dt = 0.05

[solvers.tank]
type = "fnbem"
length = 2.0
depth = 0.5

[solvers.tank.mesh]
free_surface = 20
bottom = 10
walls = 6

[solvers.tank.wavemaker]
kind = "flap"
hinge_z = -0.4
stroke_height = 0.6
signal = {{ file = "{file}", column = "Stroke [m]", t_shift = {t_shift} }}
"""


def flap_record(path, period=1.0, stroke=0.01, ramp=1.0, t_end=6.0, dt=0.01):
    """The stroke of oscillation(t, stroke, period, ramp) sampled every dt."""
    t = np.arange(0.0, t_end + 1e-9, dt)
    s = np.array([oscillation(x, stroke, period, ramp)[0] for x in t])
    return write(path, np.column_stack((t, s, np.zeros_like(t))))


def test_a_relative_file_is_taken_from_the_case_files_directory(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    flap_record(tmp_path / "data" / "rec.csv")
    case_file = tmp_path / "case.toml"
    case_file.write_text(CASE.format(t_end=1.0, file="data/rec.csv", t_shift=0.0))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    case = load_case(case_file)
    sig = case.solvers["tank"].settings.wavemaker.signal
    assert sig.file == str(tmp_path / "data" / "rec.csv")   # recorded absolute, for the run file
    assert settings_to_dict(sig)["file"] == str(tmp_path / "data" / "rec.csv")
    assert 'file = "' + str(tmp_path / "data" / "rec.csv") + '"' in case.resolved_toml()
    # in Python (no case file) a relative path is taken from the current directory
    with pytest.raises(SettingsError, match="no such file: " + str(elsewhere / "data")):
        SignalSettings(file="data/rec.csv")


def test_a_run_past_the_end_of_the_record_stops_before_it_starts(tmp_path):
    flap_record(tmp_path / "rec.csv", t_end=6.0)
    case_file = tmp_path / "case.toml"
    case_file.write_text(CASE.format(t_end=5.0, file="rec.csv", t_shift=0.5))
    assert not check_case(load_case(case_file)).errors   # 5 s + 0.5 s lie inside the 6 s
    case = load_case(case_file, {"case.t_end": 5.6})
    errors = check_case(case).errors
    assert len(errors) == 1
    text = str(errors[0])
    assert text.startswith(f"{case_file}: solvers.tank.wavemaker.signal.file: the wavemaker "
                           f"signal {tmp_path / 'rec.csv'} covers the run's t in [-0.5, 5.5] s")
    assert "case.t_end = 5.6 s" in text and "\n" not in text
    with pytest.raises(SettingsError, match="covers the run's t in"):
        preflight(case)


def test_cosim_check_exits_2_on_a_column_that_does_not_exist(tmp_path, capsys):
    from cosim.cli import main

    flap_record(tmp_path / "rec.csv")
    case_file = tmp_path / "case.toml"
    case_file.write_text(CASE.format(t_end=1.0, file="rec.csv", t_shift=0.0)
                         .replace('"Stroke [m]"', '"Stroke"'))
    assert main(["check", str(case_file)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "key 'solvers.tank.wavemaker.signal.column': no column 'Stroke'" in err
    assert "its columns are 0: 'Time [s]', 1: 'Stroke [m]', 2: 'Other [m]'" in err


@pytest.mark.parametrize("table, key, message", [
    ({"kind": "none", "signal": {"file": "REC"}}, "wavemaker.signal.file", "needs a wavemaker"),
    ({"kind": "flap", "amplitude": 0.1, "signal": {"file": "REC"}}, "wavemaker.amplitude",
     "either the sinusoid's amplitude or a signal"),
    ({"kind": "piston", "stroke_height": 1.0}, "wavemaker.stroke_height", "a flap only"),
])
def test_fnbem_wavemaker_settings_that_contradict_each_other(tmp_path, table, key, message):
    from solvers.fnbem import Settings

    rec = flap_record(tmp_path / "rec.csv")
    if "signal" in table:
        table = {**table, "signal": {"file": str(rec)}}
    with pytest.raises(SettingsError, match=message) as err:
        build_settings(Settings, {"wavemaker": table})
    assert err.value.key == key


def test_fnbem_flap_angle_from_the_stroke_above_the_hinge(tmp_path):
    # stroke_height H: the motion law gives x at H above the hinge, the flap turns atan(x / H)
    from solvers.fnbem import Settings
    from solvers.fnbem.geometry import WavemakerMotion

    rec = flap_record(tmp_path / "rec.csv", stroke=0.3)   # a large stroke: atan is not x / H
    s = build_settings(Settings, {"wavemaker": {
        "kind": "flap", "hinge_z": -0.4, "stroke_height": 0.6,
        "signal": {"file": str(rec), "column": 1}}})
    motion, raw = WavemakerMotion(s.wavemaker), Signal(s.wavemaker.signal)
    h = 1e-5
    for t in (0.4, 1.7, 3.3):
        theta, omega, alpha = motion(t)
        assert theta == pytest.approx(math.atan(raw(t)[0] / 0.6), rel=1e-12)
        assert omega == pytest.approx((motion(t + h)[0] - motion(t - h)[0]) / (2 * h), rel=1e-6)
        assert alpha == pytest.approx((motion(t + h)[1] - motion(t - h)[1]) / (2 * h), rel=1e-5)
    assert abs(motion(3.3)[0] - raw(3.3)[0] / 0.6) > 1e-3
    # the same law for the sinusoid: amplitude 0.3 m at 0.6 m above the hinge
    sine = build_settings(Settings, {"wavemaker": {
        "kind": "flap", "hinge_z": -0.4, "stroke_height": 0.6, "amplitude": 0.3}})
    x = oscillation(1.7, 0.3, 1.0, 2.0)[0]
    assert WavemakerMotion(sine.wavemaker)(1.7)[0] == pytest.approx(math.atan(x / 0.6))


def test_fnbem_flap_driven_by_the_record_of_its_sinusoid_runs_like_the_sinusoid(tmp_path):
    # the record of oscillation() at 100 Hz drives the same tank as the sinusoid itself, to
    # the spline's interpolation error: the signal reaches the boundary condition
    from solvers.fnbem import FNBEMSolver, Settings

    rec = flap_record(tmp_path / "rec.csv", stroke=0.02, period=1.0, ramp=1.0, dt=0.01)
    common = {"length": 2.0, "depth": 0.5, "output": {"gauges": [0.5, 1.0]},
              "mesh": {"free_surface": 30, "bottom": 10, "walls": 8}}
    wm = {"kind": "flap", "hinge_z": -0.4, "stroke_height": 0.6}
    by_sine = {**wm, "amplitude": 0.02, "period": 1.0, "ramp_periods": 1.0}
    by_record = {**wm, "signal": {"file": str(rec), "column": "Stroke [m]"}}
    etas = []
    for table in (by_sine, by_record):
        sv = FNBEMSolver(build_settings(Settings, {**common, "wavemaker": table}))
        sv.initialize(0.0)
        for _ in range(30):
            sv.advance(0.05)
        etas.append(sv.series()["eta"])
    assert np.max(np.abs(etas[0])) > 1e-3   # waves were made
    assert np.max(np.abs(etas[1] - etas[0])) < 1e-3 * np.max(np.abs(etas[0]))


def test_the_contract_default_and_fnbem_report_the_recorded_inputs(tmp_path):
    from cosim.solver import Solver
    from solvers.fnbem import FNBEMSolver, Settings

    assert Solver.recorded_inputs(None) == ()
    assert FNBEMSolver.recorded_inputs(Settings()) == ()
    rec = flap_record(tmp_path / "rec.csv", t_end=6.0)
    s = build_settings(Settings, {"wavemaker": {"kind": "flap", "hinge_z": -0.4, "signal": {
        "file": str(rec), "t_shift": 2.0}}})
    (inp,) = FNBEMSolver.recorded_inputs(s)
    assert inp.t == (-2.0, 4.0) and inp.key == "wavemaker.signal.file"


def test_group_velocity_limits_and_derivative():
    h = 1.0
    assert group_velocity(5.0, math.inf) == pytest.approx(G / 10.0, rel=1e-12)
    w = 0.05   # shallow water: c_g -> sqrt(g h)
    assert group_velocity(w, h) == pytest.approx(math.sqrt(G * h), rel=1e-3)
    k, dk = wavenumber(5.4, h), 1e-6   # c_g = d omega / d k
    assert group_velocity(5.4, h) == pytest.approx(
        (frequency(k + dk, h) - frequency(k - dk, h)) / (2 * dk), rel=1e-7)


def test_the_settings_table_of_a_case_file_round_trips(tmp_path):
    # the resolved settings (absolute file) build the same signal again
    rec = flap_record(tmp_path / "rec.csv")
    s = SignalSettings(file=str(rec), column="Stroke [m]", lowpass=10.0, ramp=0.2)
    again = build_settings(SignalSettings, settings_to_dict(s))
    assert again == s
    assert Signal(again)(1.3) == Signal(s)(1.3)



@pytest.mark.parametrize("kh, ratio", [(0.5, 1.0), (1.3, 0.9), (3.0, 0.9), (5.0, 0.6)])
def test_biesel_flap_with_a_hinge_above_the_bottom(kh, ratio):
    # the closed form against its integral: A = k int xi(z) cosh k(h+z) dz 4 sinh kh /
    # (2kh + sinh 2kh), xi = S/2 (1 + z/l) on -l < z < 0 (the piston's xi = S/2 gives Biesel's
    # piston), H = 2A
    from scipy.integrate import quad

    from cosim.waves import biesel_flap, biesel_piston

    h, k = 1.0, kh
    l = ratio * h
    integral = quad(lambda z: 0.5 * (1 + z / l) * math.cosh(k * (h + z)), -l, 0.0,
                    epsabs=1e-13, epsrel=1e-13)[0]
    shape = 4 * math.sinh(kh) / (2 * kh + math.sinh(2 * kh))
    assert biesel_flap(kh, ratio) == pytest.approx(2 * k * integral * shape, rel=1e-10)
    piston = quad(lambda z: 0.5 * math.cosh(k * (h + z)), -h, 0.0)[0]
    assert biesel_piston(kh) == pytest.approx(2 * k * piston * shape, rel=1e-10)
    if ratio == 1.0:
        s, c = math.sinh(kh), math.cosh(kh)
        assert biesel_flap(kh) == pytest.approx(
            4 * s * (kh * s - c + 1) / (kh * (math.sinh(2 * kh) + 2 * kh)), rel=1e-12)
