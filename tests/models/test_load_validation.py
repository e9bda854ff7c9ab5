"""Issue 8, item 3: every damaged or edited model file gives one ValueError before a model is returned."""

import io
import json
import zipfile

import numpy as np
import pytest

from netlfd.models import HSMM, TPHSMM, GaussianMixture, load, save


def _demos():
    rng = np.random.default_rng(0)
    return [np.cumsum(rng.normal(size=(40, 2)), axis=0) for _ in range(3)]


@pytest.fixture(scope="module")
def hsmm_file(tmp_path_factory):
    return save(HSMM(3, random_state=0).fit(_demos()), tmp_path_factory.mktemp("m") / "hsmm.npz")


def _members(path):
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _rewrite(src, dst, **changes):
    arrays = _members(src)
    for key, value in changes.items():
        if value is None:
            arrays.pop(key)
        else:
            arrays[key] = value
    np.savez(dst, **arrays)
    return dst


def _header(path):
    return json.loads(str(_members(path)["__header__"]))


def _with_header(src, dst, header):
    return _rewrite(src, dst, __header__=np.array(json.dumps(header)))


def test_valid_file_still_loads(hsmm_file):
    model = load(hsmm_file)
    assert model.predict(_demos()[0]).shape == (40,)


@pytest.mark.parametrize("cut", [0, 10, 200, -30])
def test_truncated_or_empty_files(hsmm_file, tmp_path, cut):
    data = hsmm_file.read_bytes()
    bad = tmp_path / "cut.npz"
    bad.write_bytes(data[:cut])
    with pytest.raises(ValueError, match="cut.npz is not a netlfd model file"):
        load(bad)


def test_bad_crc(hsmm_file, tmp_path):
    # Flip a byte inside the stored (uncompressed) means_ member: the zip CRC no longer matches.
    raw = bytearray(hsmm_file.read_bytes())
    with zipfile.ZipFile(io.BytesIO(bytes(raw))) as zf:
        info = zf.getinfo("means_.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.file_size - 3
    raw[start] ^= 0xFF
    bad = tmp_path / "crc.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="crc.npz is not a netlfd model file"):
        load(bad)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h: [1, 2], "not a netlfd model header"),
        (lambda h: {**h, "version": "1"}, "version must be an integer"),
        (lambda h: {k: v for k, v in h.items() if k != "version"}, "version must be an integer"),
        (lambda h: {**h, "class": ["HSMM"]}, "unknown model class"),
        (lambda h: {**h, "params": [3]}, "params must be a JSON object"),
        (lambda h: {**h, "params": {**h["params"], "evil": 1}}, "unknown hyper-parameters"),
        (lambda h: {**h, "params": {**h["params"], "n_states": "3"}}, "n_states"),
        (lambda h: {**h, "params": {**h["params"], "covariance_type": 7}}, "covariance_type"),
        (lambda h: {**h, "monitor": {"tol": 1}}, "monitor"),
    ],
)
def test_bad_headers(hsmm_file, tmp_path, edit, message):
    bad = _with_header(hsmm_file, tmp_path / "h.npz", edit(_header(hsmm_file)))
    with pytest.raises(ValueError, match=message):
        load(bad)


def _model_arrays(path):
    return {k: v for k, v in _members(path).items() if k != "__header__"}


@pytest.mark.parametrize(
    ("key", "make", "message"),
    [
        ("means_", lambda a: a["means_"] * np.nan, r"means_ has a non-finite value at index \(0, 0\)"),
        ("means_", lambda a: a["means_"][:2], r"means_ has shape \(2, 2\)"),
        ("covariances_", lambda a: a["covariances_"][:, :1, :1], r"covariances_ has shape"),
        ("covariances_", lambda a: -a["covariances_"], r"covariances_\[0\] is not positive definite"),
        ("covariances_", lambda a: np.zeros_like(a["covariances_"]), "not positive definite"),
        ("transmat_", lambda a: np.array([[1.5, -0.5, 0], [0, 0, 1], [1, 0, 0]]), "negative probability"),
        ("transmat_", lambda a: np.full((3, 3), 0.5), r"transmat_ must sum to 1 \(row 0\)"),
        ("startprob_", lambda a: np.zeros(3), "startprob_ must sum to 1"),
        ("startprob_", lambda a: np.array(["a", "b", "c"]), "startprob_ must hold numbers"),
        ("duration_means_", lambda a: np.array([5.0, -1.0, 5.0]), "duration_means_ must be positive"),
        ("max_duration_", lambda a: np.array(2**40), r"max_duration_ must be in \[1, 1000000\]"),
        ("max_duration_", lambda a: np.array(3.5), "max_duration_ must be an integer"),
        ("n_features_in_", lambda a: np.array(5), "n_features_in_=5"),
        ("duration_stds_", None, "duration_stds_ is missing"),
        ("predict_", lambda a: np.zeros(3), "unexpected array 'predict_'"),
        ("monitor_history", lambda a: np.array(["x"]), "monitor_history"),
    ],
)
def test_bad_arrays(hsmm_file, tmp_path, key, make, message):
    bad = _rewrite(
        hsmm_file, tmp_path / "a.npz", **{key: None if make is None else make(_members(hsmm_file))}
    )
    with pytest.raises(ValueError, match=message):
        load(bad)


def test_mixture_weights_and_frames_are_checked(tmp_path):
    gmm = save(GaussianMixture(2, random_state=0).fit(_demos()), tmp_path / "gmm.npz")
    with pytest.raises(ValueError, match="weights_ must sum to 1"):
        load(_rewrite(gmm, tmp_path / "w.npz", weights_=np.array([0.9, 0.9])))
    demos = _demos()
    frames = [[(np.eye(2), np.zeros(2)), (np.eye(2), np.ones(2))] for _ in demos]
    tp = save(TPHSMM(2, n_iter=3, random_state=0).fit(demos, frames), tmp_path / "tp.npz")
    assert load(tp).n_frames_ == 2
    with pytest.raises(ValueError, match="do not make the 4 dimensions"):
        load(_rewrite(tp, tmp_path / "f.npz", n_frames_=np.array(3)))
    covs = _members(tp)["covariances_"].copy()
    covs[:, 0, 3] = covs[:, 3, 0] = 1e-3
    with pytest.raises(ValueError, match="block diagonal"):
        load(_rewrite(tp, tmp_path / "b.npz", covariances_=covs))


def test_missing_file_and_pickle_still_refused(tmp_path):
    with pytest.raises(ValueError, match="missing.npz"):
        load(tmp_path / "missing.npz")
    evil = tmp_path / "evil.npz"
    np.savez(evil, __header__=np.array([{"x": 1}], dtype=object), means_=np.array([object()], dtype=object))
    with pytest.raises(ValueError, match="not a netlfd model file"):
        load(evil)


def test_damaged_zip_version_field(hsmm_file, tmp_path):
    # Found by the fuzz suite: zipfile raises NotImplementedError for an unknown "version needed".
    raw = bytearray(hsmm_file.read_bytes())
    entry = raw.find(b"PK\x01\x02", raw.find(b"means_.npy"))
    raw[entry + 6] = 109  # version 10.9
    bad = tmp_path / "version.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="version.npz is not a netlfd model file"):
        load(bad)
