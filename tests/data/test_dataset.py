"""Demonstration / Dataset containers: conversion to the learners' arrays, weights, exact HDF5 round trip."""

import numpy as np
import pytest

from netlfd.data import Dataset, Demonstration
from netlfd.envs.writing import WritingTask
from netlfd.quality import sample_weights
from netlfd.teleop import DEMONSTRATION_COLUMNS, simulate

LETTER = WritingTask()


@pytest.fixture(scope="module")
def recs():
    return [simulate(LETTER, participant=1, delay=d, seed=i) for i, d in enumerate((0.2, 0.4))]


def test_from_recordings_matches_recording_api(recs, tmp_path):
    w = sample_weights(recs, "hssim", rate_hz=100, segment="contact")
    ds = Dataset.from_recordings(recs, rate_hz=100, segment="contact", weights=w)
    assert ds.columns == DEMONSTRATION_COLUMNS
    for d, r, wi in zip(ds.arrays(), recs, ds.sample_weight(), strict=True):
        np.testing.assert_array_equal(d, r.demonstration(100, "contact"))
        assert wi.shape == (len(d),)
    xy_f = ds.arrays("x", "y", "f_n")[0]
    np.testing.assert_array_equal(xy_f, ds[0].data[:, [0, 1, 6]])
    back = Dataset.load(ds.save(tmp_path / "ds.h5"))
    for a, b in zip(ds.demonstrations, back.demonstrations, strict=True):
        assert np.array_equal(a.data, b.data) and np.array_equal(a.t, b.t)
        assert np.array_equal(a.weights, b.weights) and a.meta == b.meta and a.columns == b.columns
    assert Dataset.from_recordings(recs).sample_weight() is None


def test_bad_containers(tmp_path):
    with pytest.raises(ValueError):
        Demonstration(np.zeros((3, 2)), ("a",), np.arange(3.0))
    with pytest.raises(ValueError):
        Demonstration(np.zeros((3, 1)), ("a",), np.arange(4.0))
    with pytest.raises(ValueError):
        Demonstration(np.array([[0.0], [np.nan]]), ("a",), np.arange(2.0))
    with pytest.raises(ValueError):
        Demonstration(np.zeros((2, 1)), ("a",), np.arange(2.0), weights=np.array([1.0, -1.0]))
    with pytest.raises(ValueError):
        Dataset(
            [
                Demonstration(np.zeros((2, 1)), ("a",), np.arange(2.0)),
                Demonstration(np.zeros((2, 1)), ("b",), np.arange(2.0)),
            ]
        )
    bad = tmp_path / "x.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"0" * 50)
    with pytest.raises(ValueError, match="not a readable HDF5"):
        Dataset.load(bad)
