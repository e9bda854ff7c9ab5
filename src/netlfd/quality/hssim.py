"""HSSIM: a haptic structural-similarity index for force signals (reconstruction, spec 5.3).

The primary paper (Hassen & Steinbach, QoMEX 2018) was not available; every choice below is a named
parameter ([P]/[R] of the specification):

* Stevens' power law ``psi(F) = (|F| / 1 N)^exponent`` maps force magnitudes to perceived intensity
  (default exponent 1.7, "muscle force"; 1.1 and 1.45 are the alternatives of the Stevens table);
* local statistics over a Gaussian window of ``sigma_s = 20 ms`` truncated at 3.5 sigma, population
  covariance (SSIM of Wang et al. 2004 in 1-D, in time);
* ``C1 = (K1 L)^2``, ``C2 = (K2 L)^2`` with ``K1 = 0.01``, ``K2 = 0.03`` and ``L = psi(f_max)``,
  ``f_max = 3.3 N`` (device range);
* the local map is clipped to [0, 1] and pooled by its mean (over a demonstration or a block).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

__all__ = ["hssim", "hssim_map"]


def _magnitude(f: np.ndarray, name: str) -> np.ndarray:
    f = np.asarray(f, dtype=float)
    if f.ndim not in (1, 2):
        raise ValueError(f"hssim: {name} must have shape (T,) or (T, n), got {f.shape}")
    if not np.all(np.isfinite(f)):
        i = int(np.argmax(~np.isfinite(f.reshape(len(f), -1)).all(axis=1)))
        raise ValueError(f"hssim: {name} has a non-finite value at sample {i}")
    return np.linalg.norm(f, axis=1) if f.ndim == 2 else np.abs(f)


def hssim_map(
    f_ref: np.ndarray,
    f_test: np.ndarray,
    fs: float = 1000.0,
    exponent: float = 1.7,
    f_max: float = 3.3,
    sigma_s: float = 0.020,
    k1: float = 0.01,
    k2: float = 0.03,
    truncate: float = 3.5,
) -> np.ndarray:
    """Local HSSIM map of two time-aligned force signals.

    Parameters
    ----------
    f_ref, f_test : array_like, shape (T,) or (T, n)
        Reference and test forces in N, already aligned in time (T >= 2).
    fs : float
        Sampling rate, Hz.
    exponent : float
        Stevens exponent of the perceptual mapping.
    f_max : float
        Force range of the device, N (sets the dynamic range ``L = f_max^exponent``).
    sigma_s : float
        Standard deviation of the Gaussian window, s.
    k1, k2 : float
        SSIM stabilising constants.
    truncate : float
        Window truncation in standard deviations.

    Returns
    -------
    local : ndarray, shape (T,)
        Local similarity, clipped to [0, 1].
    """
    r = _magnitude(f_ref, "f_ref")
    d = _magnitude(f_test, "f_test")
    if r.shape != d.shape:
        raise ValueError(f"hssim: f_ref has {len(r)} samples but f_test has {len(d)}")
    if len(r) < 2:
        raise ValueError(f"hssim: need at least 2 samples, got {len(r)}")
    if not (fs > 0 and exponent > 0 and f_max > 0 and sigma_s > 0):
        raise ValueError("hssim: fs, exponent, f_max and sigma_s must be > 0")
    x, y = r**exponent, d**exponent
    L = f_max**exponent
    c1, c2 = (k1 * L) ** 2, (k2 * L) ** 2

    def g(z: np.ndarray) -> np.ndarray:
        return gaussian_filter1d(z, sigma_s * fs, truncate=truncate, mode="nearest")

    mx, my = g(x), g(y)
    vx = g(x * x) - mx * mx
    vy = g(y * y) - my * my
    cxy = g(x * y) - mx * my
    s = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))
    return np.clip(s, 0.0, 1.0)


def hssim(f_ref: np.ndarray, f_test: np.ndarray, **kwargs) -> float:
    """Mean of :func:`hssim_map` (1 for identical signals, lower as the test signal is distorted)."""
    return float(np.mean(hssim_map(f_ref, f_test, **kwargs)))
