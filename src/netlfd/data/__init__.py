"""netlfd.data: storage of demonstrations (HDF5 schema for teleoperation recordings)."""

from netlfd.data.hdf5 import (
    FORMAT,
    SCHEMA_VERSION,
    load_recording,
    load_recordings,
    save_recording,
    save_recordings,
)

__all__ = [
    "FORMAT",
    "SCHEMA_VERSION",
    "load_recording",
    "load_recordings",
    "save_recording",
    "save_recordings",
]
