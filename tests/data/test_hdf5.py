"""HDF5 round trip is exact; truncated, foreign and incomplete files give clear errors."""

import h5py
import numpy as np
import pytest

from netlfd.data import load_recording, load_recordings, save_recording, save_recordings
from netlfd.envs.writing import WritingTask
from netlfd.quality import weight_table
from netlfd.teleop import Channel, Participant, SinusoidalDelay, simulate

LETTER = WritingTask()


@pytest.fixture(scope="module")
def recs():
    return [
        simulate(LETTER, participant=Participant.sample(3), delay=0.2, seed=1, label="const"),
        simulate(LETTER, participant=1, delay=Channel(SinusoidalDelay.netlfd(1), loss_r2l=0.1), seed=2),
    ]


def test_round_trip_is_exact(tmp_path, recs):
    path = save_recordings(tmp_path / "d.h5", recs)
    back = load_recordings(path)
    assert len(back) == 2
    for a, b in zip(recs, back, strict=True):
        assert a.dt == b.dt and a.meta == b.meta and a.label == b.label
        assert set(a.signals) == set(b.signals)
        for k in a.signals:
            x, y = np.asarray(a.signals[k]), b.signals[k]
            assert x.dtype == y.dtype and x.shape == y.shape, k
            assert np.array_equal(x, y), k
    # what is computed from a loaded recording equals what is computed from the original
    w0 = weight_table(recs[:1]).raw
    w1 = weight_table(back[:1]).raw
    for m in w0:
        np.testing.assert_array_equal(w0[m][0], w1[m][0])
    single = load_recording(save_recording(tmp_path / "one.h5", recs[0]))
    assert np.array_equal(single["x_f"], recs[0]["x_f"])


def test_truncated_file(tmp_path, recs):
    path = save_recordings(tmp_path / "d.h5", recs)
    data = path.read_bytes()
    cut = tmp_path / "cut.h5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated|corrupt|incomplete"):
        load_recordings(cut)


def test_foreign_files(tmp_path):
    txt = tmp_path / "notes.h5"
    txt.write_text("hello")
    with pytest.raises(ValueError, match="not a readable HDF5"):
        load_recordings(txt)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(ValueError, match="not a netlfd recordings file"):
        load_recordings(other)
    with pytest.raises(FileNotFoundError):
        load_recordings(tmp_path / "missing.h5")


def test_incomplete_and_newer_files(tmp_path, recs):
    path = save_recordings(tmp_path / "d.h5", recs[:1])
    with h5py.File(path, "a") as f:
        del f["recordings/000000/signals/t"]
    with pytest.raises(ValueError, match="'t'"):
        load_recordings(path)
    path = save_recordings(tmp_path / "e.h5", recs[:1])
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 99
    with pytest.raises(ValueError, match="schema version 99"):
        load_recordings(path)
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 1
    with pytest.raises(ValueError, match="before the human operator v2"):
        load_recordings(path)


def test_corrupt_signals_and_meta_are_named(tmp_path, recs):
    path = save_recordings(tmp_path / "n.h5", recs[:1])
    with h5py.File(path, "a") as f:
        f["recordings/000000/signals/delay_l2r"][40] = np.nan
    with pytest.raises(ValueError, match=r"000000.*'delay_l2r' is not finite at sample 40"):
        load_recordings(path)
    path = save_recordings(tmp_path / "m.h5", recs[:1])
    with h5py.File(path, "a") as f:
        f["recordings/000000"].attrs["meta"] = "[1, 2]"
    with pytest.raises(ValueError, match="meta must be a JSON object"):
        load_recordings(path)
    path = save_recordings(tmp_path / "s.h5", recs[:1])
    with h5py.File(path, "a") as f:
        del f["recordings/000000/signals/f_l"]
    (rec,) = load_recordings(path)
    with pytest.raises(ValueError, match=r"needs the signals \['f_l'\]"):
        rec.require(("f_f", "f_l"), "HSSIM")
    with pytest.raises(ValueError):
        save_recordings(tmp_path / "empty.h5", [])
