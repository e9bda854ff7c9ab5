"""HSSIM: identity, monotone fall under distortion, brute-force window check, range."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from netlfd.quality import hssim, hssim_map


def _force(n=3000, seed=0):
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [0.3 * np.sin(2 * np.pi * 0.7 * t), 0.2 * np.cos(2 * np.pi * 1.3 * t), 1.2 + 0.5 * np.sin(3 * t)]
    ) + 0.01 * rng.standard_normal((n, 3))


def test_identical_signals_give_one():
    f = _force()
    assert hssim(f, f) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(hssim_map(f[:, 2], f[:, 2]), 1.0, atol=1e-12)


def test_falls_monotonically_with_distortion():
    f = _force()
    rng = np.random.default_rng(1)
    noise = rng.standard_normal(f.shape)
    # additive noise
    values = [hssim(f, f + s * noise) for s in (0.0, 0.05, 0.2, 0.5)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    # attenuation (PC damping reduces the displayed magnitude)
    values = [hssim(f, c * f) for c in (1.0, 0.8, 0.5, 0.2)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    # a time shift (misalignment)
    values = [hssim(f[200:], f[200 - k : len(f) - k]) for k in (0, 20, 80, 200)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))


def test_matches_brute_force_local_window():
    rng = np.random.default_rng(2)
    x = np.abs(1 + 0.3 * rng.standard_normal(600))
    y = np.abs(x + 0.2 * rng.standard_normal(600))
    a, fmax, sig = 1.45, 3.3, 0.01
    local = hssim_map(x, y, fs=1000, exponent=a, f_max=fmax, sigma_s=sig)
    X, Y = x**a, y**a
    L = fmax**a
    c1, c2 = (0.01 * L) ** 2, (0.03 * L) ** 2
    r = int(3.5 * sig * 1000 + 0.5)
    w = np.exp(-0.5 * (np.arange(-r, r + 1) / (sig * 1000)) ** 2)
    w /= w.sum()
    for i in (r + 5, 300, 600 - r - 5):  # away from the edges
        xs, ys = X[i - r : i + r + 1], Y[i - r : i + r + 1]
        mx, my = w @ xs, w @ ys
        vx, vy = w @ (xs - mx) ** 2, w @ (ys - my) ** 2
        cxy = w @ ((xs - mx) * (ys - my))
        s = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx**2 + my**2 + c1) * (vx + vy + c2))
        assert local[i] == pytest.approx(min(max(s, 0.0), 1.0), rel=1e-9, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    x=arrays(np.float64, (80,), elements=st.floats(-4, 4)),
    y=arrays(np.float64, (80,), elements=st.floats(-4, 4)),
)
def test_range_is_unit_interval(x, y):
    v = hssim_map(x, y)
    assert np.all(np.isfinite(v)) and np.all((v >= 0) & (v <= 1))


def test_bad_inputs():
    with pytest.raises(ValueError):
        hssim(np.ones(10), np.ones(11))
    with pytest.raises(ValueError):
        hssim(np.array([1.0, np.nan]), np.ones(2))
