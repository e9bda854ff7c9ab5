"""HDF5 storage of teleoperation Recordings (h5py; no pickle).

Schema, version 1::

    /                                   attrs: format = "netlfd.recordings", schema_version = 1,
                                               netlfd_version, n_recordings
    /recordings/<i>                     one group per recording, i = 000000, 000001, ... (file order)
        attrs: label (str), dt (s, float64), rate_hz (1 / dt, Hz), n_ticks (int), meta (JSON text)
    /recordings/<i>/signals/<name>      one dataset per signal, shape (T,) or (T, 3),
        attrs: unit, description        dtype float64 (int64 for arrival ticks, bool for flags)

``meta`` holds the task parameters (``task``), the participant parameters (``participant``,
``participant_index``, ``population_seed``), the channel (delay profiles per direction, loss,
interruptions), the deadband, passivity, device and controller settings, the seed and the
per-demonstration calibration bias ``b_ff``. The signal names, units and descriptions are those of
:data:`netlfd.teleop.recording.SIGNAL_INFO` and :data:`netlfd.teleop.recording.CHANNEL_SIGNALS`; the tick
rate is ``1 / dt`` (1 kHz). Datasets are gzip-compressed with the shuffle filter (lossless): loading gives
back bit-identical arrays and equal metadata.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np

from netlfd import __version__
from netlfd.teleop.recording import CHANNEL_SIGNALS, SIGNAL_INFO, Recording

__all__ = [
    "FORMAT",
    "SCHEMA_VERSION",
    "save_recordings",
    "load_recordings",
    "save_recording",
    "load_recording",
]

FORMAT = "netlfd.recordings"
SCHEMA_VERSION = 1


def _describe(name: str) -> tuple[str, str]:
    if name in SIGNAL_INFO:
        return SIGNAL_INFO[name][1], SIGNAL_INFO[name][2]
    return CHANNEL_SIGNALS.get(name, ("", ""))


def save_recordings(path: str | Path, recordings: Sequence[Recording], compression: int = 4) -> Path:
    """Write recordings to one HDF5 file (overwrites).

    Parameters
    ----------
    path : str or Path
    recordings : sequence of Recording
    compression : int
        gzip level 0-9 (0 = uncompressed).
    """
    if len(recordings) == 0:
        raise ValueError("save_recordings: no recordings to save")
    path = Path(path)
    opts = {"compression": "gzip", "compression_opts": compression, "shuffle": True} if compression else {}
    with h5py.File(path, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["netlfd_version"] = __version__
        f.attrs["n_recordings"] = len(recordings)
        root = f.create_group("recordings")
        for i, rec in enumerate(recordings):
            g = root.create_group(f"{i:06d}")
            g.attrs["label"] = rec.label
            g.attrs["dt"] = float(rec.dt)
            g.attrs["rate_hz"] = 1.0 / float(rec.dt)
            g.attrs["n_ticks"] = rec.n_ticks
            g.attrs["meta"] = json.dumps(rec.meta, sort_keys=True)
            sg = g.create_group("signals")
            for name, arr in rec.signals.items():
                arr = np.asarray(arr)
                ds = sg.create_dataset(name, data=arr, **(opts if arr.size > 64 else {}))
                unit, desc = _describe(name)
                ds.attrs["unit"] = unit
                ds.attrs["description"] = desc
    return path


def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise FileNotFoundError(f"load_recordings: {path} does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as err:
        raise ValueError(
            f"load_recordings: {path} is not a readable HDF5 file (truncated or foreign?)"
        ) from err


def load_recordings(path: str | Path) -> list[Recording]:
    """Read every recording of a file written by :func:`save_recordings`.

    Raises
    ------
    ValueError
        For a file that is not HDF5, truncated or corrupt, not a netlfd recordings file, of a newer schema
        version, or missing signals.
    """
    path = Path(path)
    with _open(path) as f:
        fmt = f.attrs.get("format")
        if isinstance(fmt, bytes):
            fmt = fmt.decode()
        if fmt != FORMAT:
            raise ValueError(f"load_recordings: {path} is not a netlfd recordings file (format={fmt!r})")
        version = int(f.attrs.get("schema_version", -1))
        if not 1 <= version <= SCHEMA_VERSION:
            raise ValueError(f"load_recordings: {path} has schema version {version}; this netlfd reads 1")
        if "recordings" not in f:
            raise ValueError(f"load_recordings: {path} has no 'recordings' group")
        expected = int(f.attrs.get("n_recordings", -1))
        names = sorted(f["recordings"])
        if expected != len(names):
            raise ValueError(f"load_recordings: {path} lists {expected} recordings but holds {len(names)}")
        out = []
        for name in names:
            g = f["recordings"][name]
            where = f"{path}:/recordings/{name}"
            try:
                meta = json.loads(g.attrs["meta"])
                dt = float(g.attrs["dt"])
                n = int(g.attrs["n_ticks"])
                sig = {k: ds[()] for k, ds in g["signals"].items()}
            except (KeyError, OSError, json.JSONDecodeError) as err:
                raise ValueError(f"load_recordings: {where} is incomplete or corrupt ({err})") from err
            missing = [s for s in (*SIGNAL_INFO, *CHANNEL_SIGNALS) if s not in sig]
            if missing:
                raise ValueError(f"load_recordings: {where} misses signals {missing}")
            bad = [k for k, v in sig.items() if len(v) != n]
            if bad:
                raise ValueError(f"load_recordings: {where}: signals {bad} do not have n_ticks={n} samples")
            out.append(Recording(sig, dt, meta))
        return out


def save_recording(path: str | Path, recording: Recording, compression: int = 4) -> Path:
    """Write a single recording (a file of one)."""
    return save_recordings(path, [recording], compression)


def load_recording(path: str | Path, index: int = 0) -> Recording:
    """Read recording ``index`` of a file."""
    recs = load_recordings(path)
    if not -len(recs) <= index < len(recs):
        raise ValueError(f"load_recording: {path} holds {len(recs)} recordings, no index {index}")
    return recs[index]
