"""netlfd recordings (HDF5, schema ``netlfd.recordings``): the simulator's output as an imported data set.

The learner's view is :meth:`netlfd.data.Recording.demonstration` (columns ``x, y, z, vx, vy, vz, f_n``,
default 100 Hz) and the recordings themselves are the log channels: they hold every signal the
transparency metrics read, under the simulator's names.
"""

from __future__ import annotations

from pathlib import Path

from netlfd.data.demonstration import Dataset
from netlfd.data.hdf5 import load_recordings
from netlfd.data.importers import Imported

__all__ = ["read_recordings"]


def read_recordings(
    source: Path, rate_hz: float | None = None, mapping: dict[str, str] | None = None, segment: str = "all"
) -> Imported:
    """Demonstrations of a netlfd recordings file (``rate_hz`` default 100 Hz; no mapping)."""
    if mapping:
        raise ValueError(
            "--map does not apply to netlfd recordings: their channels are named by the simulator"
        )
    recs = load_recordings(source)
    return Imported(Dataset.from_recordings(recs, 100.0 if rate_hz is None else rate_hz, segment), recs)
