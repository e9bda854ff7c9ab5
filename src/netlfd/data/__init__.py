"""netlfd.data: Demonstration / Dataset containers and the HDF5 schemas of recordings and data sets."""

from netlfd.data.demonstration import DATASET_FORMAT, Dataset, Demonstration
from netlfd.data.hdf5 import (
    FORMAT,
    SCHEMA_VERSION,
    load_recording,
    load_recordings,
    save_recording,
    save_recordings,
)
from netlfd.data.recording import DEMONSTRATION_COLUMNS, Recording

__all__ = [
    "DATASET_FORMAT",
    "DEMONSTRATION_COLUMNS",
    "Recording",
    "Dataset",
    "Demonstration",
    "FORMAT",
    "SCHEMA_VERSION",
    "load_recording",
    "load_recordings",
    "save_recording",
    "save_recordings",
]
