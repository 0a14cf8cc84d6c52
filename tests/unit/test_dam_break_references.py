"""The dam-break reference series and the Buchner plot script (cosim_validation)."""

import subprocess
import sys

import numpy as np

from cosim_validation import buchner
from cosim_validation.dam_break import decourcy_wall_series, lobovsky_wall_series


def test_reference_series_are_on_a_uniform_grid_and_keep_their_figures():
    t, p = decourcy_wall_series(0.06)
    assert np.allclose(np.diff(t), 0.01) and t[0] == 2.0
    assert np.all(p[t < 2.35] == 0.0)    # dry before the digitised record (from t* = 2.389)
    f = buchner.figures(t, p)
    # the sharp impact at 0.1 H: the peak of the digitised line (1.26 at t* = 2.73, less
    # after the 0.05 running mean) and its plateau
    assert abs(f["t_peak"] - 2.71) < 0.03 and 1.15 < f["p_peak"] < 1.26, f
    lt, lp = lobovsky_wall_series()
    assert abs(buchner.figures(lt, lp)["plateau"] - 0.537) < 0.005


def test_plot_writes_a_png_and_a_missing_file_exits_with_2(tmp_path):
    ts = np.arange(2.0, 5.6, 0.01)
    np.savez(tmp_path / "run.npz", ts=ts, ps=0.4 * np.ones_like(ts), pw=ts * 0,
             **{"p_at_0.06": 0.8 * np.ones_like(ts)})
    out = tmp_path / "p1.png"
    done = subprocess.run([sys.executable, "-m", "cosim_validation.buchner_plot",
                           str(tmp_path / "run.npz"), "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "cosim_validation.buchner_plot",
                          str(tmp_path / "none.npz")], capture_output=True, text=True)
    assert bad.returncode == 2 and "none.npz: no such file" in bad.stderr


def test_large_dam_break_script_runs_a_coarse_column(capsys, monkeypatch):
    # cosim_validation/dam_break_large.py at 10 particles across for 0.2 s: the column has
    # started to fall (gravity alone gives g t = 2 m/s at 0.2 s) and the run ends normally
    import sys

    from cosim_validation import dam_break_large

    monkeypatch.setattr(sys, "argv", ["dam_break_large", "--across", "10", "--t-end", "0.2"])
    dam_break_large.main()
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert "reached t = 0.2 s" in last
    speed = float(last.split("largest speed ")[1].split(" m/s")[0])
    assert 1.0 < speed < 8.0
