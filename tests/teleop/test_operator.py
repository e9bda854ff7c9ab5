"""Operator noise statistics and delay-independent noise; crossover regression visible in the log."""

import numpy as np
from scipy import signal

from netlfd.teleop import Participant, simulate
from netlfd.teleop.operator import operator_noise


def test_noise_is_unit_and_band_limited():
    p = Participant(tremor_rms=0.005)
    z = operator_noise(200_000, p, np.random.default_rng(0))
    np.testing.assert_allclose(z[:10].std(axis=1), 1.0, rtol=0.05)
    f, pxx = signal.welch(z[0], fs=1000, nperseg=4096)
    assert pxx[f > 40].sum() < 0.01 * pxx.sum()  # 10 Hz low-pass perception noise
    f, pxx = signal.welch(z[10], fs=1000, nperseg=4096)
    assert 8 <= f[np.argmax(pxx)] <= 12
    np.testing.assert_allclose(z[10:].std(axis=1), 0.005, rtol=0.1)


def test_noise_does_not_depend_on_the_delay():
    a = simulate(participant=0, delay=0.0, seed=3, max_duration=40)
    b = simulate(participant=0, delay=0.4, seed=3, max_duration=40)
    assert a.meta["b_ff"] == b.meta["b_ff"]


def test_crossover_regression_lowers_gains_with_delay():
    low = simulate(participant=0, delay=0.0, seed=0)
    high = simulate(participant=0, delay=0.4, seed=0)
    assert high["k_c"].max() < low["k_c"].max()
    assert high["k_z"].max() < low["k_z"].max()
    local = simulate(participant=0, delay=0.4, seed=0, visual_delay=False)
    assert local["k_c"].max() == low["k_c"].max()
