"""Saving models to ``.npz`` (arrays) with a JSON header, never pickle.

A model file holds the learned arrays (attributes ending in ``_``), the monitor history and a JSON header
with the format version, the class name and the hyper-parameters. Loading rebuilds the estimator through
``__init__`` and sets the arrays; nothing in the file can run code.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from netlfd.models.base import Monitor

FORMAT = "netlfd-model"
FORMAT_VERSION = 1
_REGISTRY: dict[str, type] = {}


def register(cls: type) -> type:
    """Make a model class loadable by :func:`load` (class decorator)."""
    _REGISTRY[cls.__name__] = cls
    return cls


def _json_scalar(value):
    """numpy scalars in hyper-parameters become plain numbers; anything else cannot be stored."""
    if isinstance(value, np.generic):
        return value.item()
    raise ValueError(f"hyper-parameter value {value!r} cannot be saved (only numbers, strings, None)")


def save(model, path: str | Path) -> Path:
    """Write a fitted model to ``path`` (``.npz`` is appended when missing); returns the path written."""
    name = type(model).__name__
    if name not in _REGISTRY:
        raise TypeError(f"{name} is not a netlfd model that can be saved")
    arrays = {
        key: np.asarray(value)
        for key, value in vars(model).items()
        if key.endswith("_") and isinstance(value, (np.ndarray, int, float, np.number))
    }
    header = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "class": name,
        "params": model.get_params(deep=False),
    }
    monitor = getattr(model, "monitor_", None)
    if monitor is not None:
        header["monitor"] = {
            "tol": monitor.tol,
            "n_iter": monitor.n_iter,
            "converged": monitor.converged,
        }
        arrays["monitor_history"] = np.asarray(monitor.history)
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    np.savez(path, __header__=np.array(json.dumps(header, default=_json_scalar)), **arrays)
    return path


def load(path: str | Path):
    """Read a model written by :func:`save`.

    Raises
    ------
    ValueError
        If the file is not a netlfd model file, or was written by a newer format version.
    """
    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} is not a netlfd model file: {exc}") from exc
    with data:
        if "__header__" not in getattr(data, "files", ()):
            raise ValueError(f"{path} is not a netlfd model file (no netlfd header)")
        try:
            header = json.loads(str(data["__header__"]))
        except (json.JSONDecodeError, ValueError) as exc:  # ValueError: an object (pickled) array
            raise ValueError(f"{path} is not a netlfd model file: unreadable header ({exc})") from exc
        if header.get("format") != FORMAT or header.get("class") not in _REGISTRY:
            raise ValueError(f"{path} is not a netlfd model file (header {header!r})")
        if header["version"] > FORMAT_VERSION:
            raise ValueError(f"{path} has format version {header['version']}, newest known {FORMAT_VERSION}")
        model = _REGISTRY[header["class"]](**header["params"])
        for key in data.files:
            if key.endswith("_"):
                try:
                    value = data[key]
                except ValueError as exc:
                    raise ValueError(f"{path} is not a netlfd model file: array {key}: {exc}") from exc
                setattr(model, key, value.item() if value.ndim == 0 else value)
        if "monitor" in header:
            model.monitor_ = Monitor(header["monitor"]["tol"], header["monitor"]["n_iter"])
            model.monitor_.history = data["monitor_history"].tolist()
            model.monitor_.converged = header["monitor"]["converged"]
    return model
