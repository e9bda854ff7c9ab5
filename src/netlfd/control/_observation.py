"""Read named channels from a controller observation (a mapping or an object with attributes)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def channel(observation: object, name: str, size: int) -> np.ndarray:
    """Channel ``name`` of ``observation`` as a finite float vector of length ``size``.

    Parameters
    ----------
    observation : Mapping or object
        ``observation[name]`` or ``observation.name``.
    name : str
        Channel name, e.g. ``"position"`` (m), ``"velocity"`` (m/s), ``"force"`` (N).
    size : int
        Expected number of entries.
    """
    if isinstance(observation, Mapping):
        if name not in observation:
            raise ValueError(f"observation has no '{name}' entry (keys: {sorted(observation)})")
        value = observation[name]
    else:
        if not hasattr(observation, name):
            raise ValueError(f"observation of type {type(observation).__name__} has no '{name}'")
        value = getattr(observation, name)
    vec = np.asarray(value, dtype=float).ravel()
    if vec.size != size:
        raise ValueError(f"observation '{name}' has {vec.size} entries, expected {size}")
    if not np.all(np.isfinite(vec)):
        raise ValueError(f"observation '{name}' contains NaN or inf: {vec}")
    return vec
