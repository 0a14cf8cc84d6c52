"""The tapered low-pass (``lowpass`` transfer with ``stop``): a local kernel instead of the
sharp truncation's ringing, and the long waves passed whole."""

import numpy as np
import pytest

from cosim.config import build_settings
from cosim.errors import SettingsError
from cosim.transfer import LowpassSettings, cosine_lowpass

X = (np.arange(250) + 0.5) * 0.02          # the 5 m matching row at dp = 20 mm


def test_taper_passes_long_cosines_whole_and_removes_short_ones():
    long = np.cos(2 * np.pi * X / 2.5)      # a DCT mode, longer than cutoff
    short = np.cos(2 * np.pi * X / 0.4)     # shorter than stop
    mid = np.cos(np.pi * 14 * X / 5.0)      # the DCT mode of wavelength 10/14 m
    out = cosine_lowpass(X, long + short, cutoff=1.2, stop=0.5)
    assert np.abs(out - long).max() < 1e-10
    # between stop and cutoff the weight is cos^2 of the wavenumber fraction
    k, kc, ks = 14 * np.pi / 5.0, 2 * np.pi / 1.2, 2 * np.pi / 0.5
    w = np.cos(0.5 * np.pi * (k - kc) / (ks - kc)) ** 2
    got = cosine_lowpass(X, mid, cutoff=1.2, stop=0.5)
    assert np.abs(got - w * mid).max() < 1e-9


def test_taper_kernel_is_local_where_the_sharp_cut_rings():
    # a 0.25 m wide bump (the plunger region): far from it the sharp cut rings at the cutoff
    bump = np.where(X < 0.25, 1.0, 0.0)
    far = X > 1.5
    sharp = np.abs(cosine_lowpass(X, bump, cutoff=1.0)[far]).max()
    taper = np.abs(cosine_lowpass(X, bump, cutoff=1.2, stop=0.5)[far]).max()
    assert sharp > 0.05          # measured 0.061 (6 % of the bump)
    assert taper < 0.1 * sharp   # measured 0.0028
    # both keep the mean
    assert abs(cosine_lowpass(X, bump, 1.2, 0.5).mean() - bump.mean()) < 1e-12


def test_stop_must_lie_below_cutoff():
    with pytest.raises(SettingsError):
        build_settings(LowpassSettings, {"cutoff": 1.0, "stop": 1.0})
    assert build_settings(LowpassSettings, {"cutoff": 1.0}).stop == 0.0
