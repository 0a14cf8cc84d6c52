"""The figures of cosim_validation.floating_box_paper on signals and particle sets with known
answers."""

import math

import numpy as np
import pytest

from cosim_validation import floating_box_paper as paper


def test_harmonic_fit_and_period_with_a_drift():
    t = np.arange(0.0, 5.0, 0.02)
    y = 0.03 + 0.01 * t - 0.002 * t ** 2 + 0.012 * np.cos(2 * math.pi * t / 0.97 + 0.4)
    amp, _, res = paper.harmonic_fit(t, y, 0.97)
    assert amp == pytest.approx(0.012, rel=1e-9) and res < 1e-12
    assert paper.best_period(t, y, 1.0) == pytest.approx(0.97, rel=1e-4)
    r = paper.motion_figures(t, y, 0.97, 4)
    assert r["upcross_mean"] == pytest.approx(0.97, rel=2e-3)
    assert r["periodicity"] < 1e-6
    # a wrong period leaves a residual and a smaller amplitude
    assert paper.harmonic_fit(t, y, 1.2)[2] > 1e-3


def test_wetted_area_of_a_lattice_block():
    dp = 0.02
    x, z = np.meshgrid((np.arange(20) + 0.5) * dp, (np.arange(10) + 0.5) * dp, indexing="ij")
    fl = np.column_stack([x.ravel(), z.ravel()])
    # walls all round except the top: the fluid's cells end on the bisectors (exact); with
    # reach dp/sqrt 2 the discs cover the square cells, and each top particle's cell adds the
    # disc's segment beyond dp/2, (pi/8 - 1/4) dp^2
    wx = np.concatenate([np.full(12, -0.5 * dp), np.full(12, 20.5 * dp),
                         (np.arange(-1, 21) + 0.5) * dp])
    wz = np.concatenate([(np.arange(-1, 11) + 0.5) * dp, (np.arange(-1, 11) + 0.5) * dp,
                         np.full(22, -0.5 * dp)])
    pts = np.vstack([fl, np.column_stack([wx, wz])])
    kind = np.r_[np.zeros(len(fl)), np.ones(len(wx))]
    a = paper.wetted_area(pts, kind, dp, reach=math.sqrt(0.5) + 1e-9, cell=0.05)
    assert a == pytest.approx((200 + 20 * (math.pi / 8 - 0.25)) * dp * dp, rel=2e-3)
    a1 = paper.wetted_area(pts, kind, dp)   # reach dp: + up to dp/2 along the 0.4 m top
    assert 200 * dp * dp < a1 < (200 + 10) * dp * dp
    # compressing the block by 5 % in z is seen
    squeezed = pts.copy()
    squeezed[:len(fl), 1] *= 0.95
    assert paper.wetted_area(squeezed, kind, dp) < a1 - 0.04 * 200 * dp * dp
