"""Turn scalar, diagonal or full gain specifications into matrices."""

from __future__ import annotations

import numpy as np


def gain_matrix(value, size: int, name: str, *, symmetric_psd: bool = True) -> np.ndarray:
    """Gain as a ``(size, size)`` matrix.

    Parameters
    ----------
    value : float, array_like of shape (size,) or (size, size)
        Scalar (times identity), diagonal, or full matrix.
    size : int
        Dimension ``D``.
    name : str
        Used in error messages.
    symmetric_psd : bool
        Require a symmetric positive semi-definite matrix.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = arr * np.eye(size)
    elif arr.ndim == 1:
        if arr.size != size:
            raise ValueError(f"{name} diagonal has {arr.size} entries, expected {size}")
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise ValueError(f"{name} must be a scalar, ({size},) or ({size}, {size}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    if symmetric_psd:
        if not np.allclose(arr, arr.T, atol=1e-12 * (1 + np.abs(arr).max())):
            raise ValueError(f"{name} must be symmetric")
        if np.linalg.eigvalsh(arr).min() < -1e-12 * (1 + np.abs(arr).max()):
            raise ValueError(f"{name} must be positive semi-definite")
    return arr


def critical_damping(stiffness: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Damping ``2 M^{1/2} (M^{-1/2} K M^{-1/2})^{1/2} M^{1/2}`` (critical per mode), shape (D, D).

    For a scalar mass ``m`` this is ``2 sqrt(m K)``; it makes every mode of ``M x'' + D x' + K x``
    critically damped.
    """
    w, V = np.linalg.eigh(mass)
    m_half = (V * np.sqrt(w)) @ V.T
    m_ihalf = (V / np.sqrt(w)) @ V.T
    kw, kV = np.linalg.eigh(m_ihalf @ stiffness @ m_ihalf)
    root = (kV * np.sqrt(np.clip(kw, 0.0, None))) @ kV.T
    return 2.0 * m_half @ root @ m_half
