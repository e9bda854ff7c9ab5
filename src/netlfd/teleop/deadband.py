"""Perceptual (Weber) deadband codec with zero-order-hold reconstruction.

The same trigger rule (:func:`netlfd.teleop._loop.db_trigger`) runs inside the 1 kHz loop; this module
exposes it for whole signals. See :class:`netlfd.teleop.config.DeadbandConfig` for the rule.
"""

from __future__ import annotations

import numpy as np

from netlfd.teleop import _loop

__all__ = ["deadband_encode", "FLOOR_DEFAULTS"]

FLOOR_DEFAULTS = {"position": 1e-4, "velocity": 2e-3, "force": 0.02}


def deadband_encode(
    signal: np.ndarray, dbp: float = 0.15, floor: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Deadband-code a sampled signal and reconstruct it by zero-order hold.

    Parameters
    ----------
    signal : array_like, shape (T,) or (T, n)
        Samples (any unit).
    dbp : float
        Deadband parameter in [0, 1).
    floor : float, optional
        Absolute threshold floor in the signal's unit (``None``: the reference rule with ``+1e-5``).

    Returns
    -------
    sent : ndarray of bool, shape (T,)
        Samples that are transmitted (the first one always is).
    held : ndarray, shape like ``signal``
        Receiver output (last transmitted sample held).
    """
    x = np.asarray(signal, dtype=float)
    one_d = x.ndim == 1
    x2 = x[:, None] if one_d else x
    if x2.ndim != 2 or x2.shape[0] < 1:
        raise ValueError(f"deadband_encode: signal must have shape (T,) or (T, n), got {x.shape}")
    if not np.all(np.isfinite(x2)):
        i = int(np.argmax(~np.all(np.isfinite(x2), axis=1)))
        raise ValueError(f"deadband_encode: non-finite signal value at sample {i}")
    if not (0.0 <= dbp < 1.0):
        raise ValueError(f"deadband_encode: dbp must lie in [0, 1), got {dbp}")
    if floor is not None and floor < 0:
        raise ValueError(f"deadband_encode: floor must be >= 0, got {floor}")
    sent, held = _loop.deadband_encode(
        np.ascontiguousarray(x2), float(dbp), floor is not None, 0.0 if floor is None else float(floor)
    )
    return sent, (held[:, 0] if one_d else held)
