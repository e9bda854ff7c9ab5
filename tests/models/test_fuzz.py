"""Issue 8: hypothesis fuzzing of every public fit / predict / load entry.

Whatever the shapes, scales (1e-6 to 1e6), offsets, weights or damaged files, an entry either returns
finite values or raises a ValueError with a message; nothing else (no LinAlgError, ZeroDivisionError,
NaN output or hang). The normal suite runs a few examples per entry; ``make test-slow`` runs many more.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netlfd.models import GMR, HSMM, TPHSMM, GaussianHMM, GaussianMixture, TPGaussianMixture, load, save

FAST = settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
SLOW = settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))


@st.composite
def datasets(draw, bad_values: bool = True):
    """Demonstrations, weights and a description of what was injected."""
    n_demos = draw(st.integers(1, 3))
    dim = draw(st.integers(1, 3))
    scale = 10.0 ** draw(st.integers(-6, 6))
    offset = draw(st.sampled_from([0.0, 1.0, -1e3, 1e6])) * scale
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        T = draw(st.integers(1, 30))
        kind = draw(st.sampled_from(["walk", "noise", "constant", "duplicates"]))
        if kind == "walk":
            x = np.cumsum(rng.normal(size=(T, dim)), axis=0)
        elif kind == "noise":
            x = rng.normal(size=(T, dim))
        elif kind == "constant":
            x = np.ones((T, dim))
        else:
            x = np.repeat(rng.normal(size=(1, dim)), T, axis=0)
            x[: T // 2] += 1.0
        demos.append(x * scale + offset)
    if bad_values and draw(st.integers(0, 3)) == 0:
        m = draw(st.integers(0, n_demos - 1))
        t = draw(st.integers(0, len(demos[m]) - 1))
        demos[m][t, 0] = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e200, 1e155]))
    weights = draw(st.sampled_from(["none", "scalars", "samples", "zeros", "one_zero", "negative", "tiny"]))
    lengths = [len(x) for x in demos]
    if weights == "none":
        w = None
    elif weights == "scalars":
        w = list(rng.uniform(0.1, 2.0, n_demos))
    elif weights == "samples":
        w = [rng.uniform(0.0, 1.0, n) for n in lengths]
    elif weights == "zeros":
        w = [np.zeros(n) for n in lengths]
    elif weights == "one_zero":
        w = [0.0] + [1.0] * (n_demos - 1)
    elif weights == "negative":
        w = [np.r_[-1.0, np.ones(n - 1)] for n in lengths]
    else:
        w = [np.full(n, 1e-300) for n in lengths]
    return demos, w


MODELS = {
    "gmm": lambda k: GaussianMixture(k, n_iter=5, random_state=0),
    "hmm": lambda k: GaussianHMM(k, n_iter=5, random_state=0),
    "hmm-lr-kbins": lambda k: GaussianHMM(k, n_iter=5, topology="left-right", init="kbins", random_state=0),
    "hsmm": lambda k: HSMM(k, n_iter=5, random_state=0),
    "hsmm-diag": lambda k: HSMM(k, n_iter=5, covariance_type="diag", init="random", random_state=0),
}


def _finite(*arrays) -> None:
    for a in arrays:
        assert np.all(np.isfinite(np.asarray(a, dtype=float))), a


def _clear(err: ValueError) -> None:
    assert len(str(err)) > 10, repr(err)


def _exercise(model, demos) -> None:
    """Every inference entry of a fitted core model on the training data: finite or a clear ValueError."""
    _finite(model.means_, model.covariances_)
    np.linalg.cholesky(model.covariances_)
    x = demos[0]
    far = x + 1e3 * (np.abs(x).max() + 1.0)  # far from every state: small probabilities, never NaN
    for call in (
        lambda: model.score(demos),
        lambda: model.predict(x),
        lambda: model.predict_proba(x),
        lambda: model.predict_proba(far),
        lambda: model.bic(demos),
    ):
        try:
            out = call()
        except ValueError as err:
            _clear(err)
            continue
        _finite(out)
    if isinstance(model, HSMM):
        for call in (lambda: model.forward_variable(n_steps=len(x) + 5), lambda: model.sample(len(x) + 1, 0)):
            try:
                out = call()
            except ValueError as err:
                _clear(err)
                continue
            _finite(*(out if isinstance(out, tuple) else (out,)))
    if model.means_.shape[1] >= 2:
        gmr = GMR(model, [0], [1])
        try:
            mean, cov = gmr.predict(x[:, :1])
        except ValueError as err:
            _clear(err)
        else:
            _finite(mean, cov)


def _fit_or_refuse(model, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return model.fit(*args, **kwargs)
        except ValueError as err:
            _clear(err)
            return None


@pytest.mark.parametrize("name", sorted(MODELS))
@FAST
@given(data=datasets(), n_states=st.integers(1, 4))
def test_fit_and_predict(name, data, n_states):
    demos, weights = data
    model = _fit_or_refuse(MODELS[name](n_states), demos, sample_weight=weights)
    if model is not None:
        _exercise(model, demos)


@pytest.mark.parametrize("cls", [TPGaussianMixture, TPHSMM])
@FAST
@given(data=datasets(), n_states=st.integers(1, 3), n_frames=st.integers(1, 2), seed=st.integers(0, 99))
def test_task_parameterized_fit_and_predict(cls, data, n_states, n_frames, seed):
    demos, weights = data
    rng = np.random.default_rng(seed)
    dim = demos[0].shape[1]
    scale = max(float(np.nanmax(np.abs(np.where(np.isfinite(demos[0]), demos[0], 0.0)))), 1e-6)
    frames = [
        [(np.eye(dim) * rng.uniform(0.5, 2.0), rng.normal(size=dim) * scale) for _ in range(n_frames)]
        for _ in demos
    ]
    model = _fit_or_refuse(cls(n_states, n_iter=4, random_state=0), demos, frames, sample_weight=weights)
    if model is None:
        return
    _finite(model.means_, model.covariances_)
    for call in (
        lambda: model.score(demos, frames),
        lambda: model.predict(demos[0], frames[0]),
        lambda: model.predict_proba(demos[0], frames[0]),
        lambda: model.to_global(frames[0]),
    ):
        try:
            out = call()
        except ValueError as err:
            _clear(err)
            continue
        _finite(*(out if isinstance(out, tuple) else (out,)))


GARBAGE = st.sampled_from(
    [
        np.zeros((0, 2)),
        np.zeros((5, 3)),
        np.zeros(5),
        np.zeros((2, 5, 2)),
        [],
        [np.zeros((5, 2)), np.zeros((5, 3))],
        [[1.0, 2.0], [3.0, 4.0]],
        np.array([["a", "b"], ["c", "d"]]),
        np.full((4, 2), np.nan),
        5.0,
    ]
)


@pytest.mark.parametrize("name", sorted(MODELS))
@FAST
@given(X=GARBAGE)
def test_malformed_inputs_give_a_value_error(training, name, X):
    demos = training
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = MODELS[name](2).fit(demos)
    for call in (model.predict, model.predict_proba, model.score, lambda x: MODELS[name](2).fit(x).means_):
        try:
            out = call(X)
        except ValueError as err:
            _clear(err)
        else:
            _finite(out)  # e.g. a nested list that is a valid (T, 2) demonstration


@pytest.fixture(scope="module")
def training():
    rng = np.random.default_rng(0)
    return [np.cumsum(rng.normal(size=(30, 2)), axis=0) for _ in range(3)]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    rng = np.random.default_rng(0)
    demos = [np.cumsum(rng.normal(size=(30, 2)), axis=0) for _ in range(3)]
    folder = tmp_path_factory.mktemp("fuzz")
    out = _Files()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, make in MODELS.items():
            out[name] = save(make(2).fit(demos), folder / f"{name}.npz").read_bytes()
    return out, demos


class _Files(dict):
    """Model files by name; a short repr keeps hypothesis' failure reports readable."""

    def __repr__(self) -> str:
        return f"<{len(self)} model files>"


@FAST
@given(
    which=st.sampled_from(sorted(MODELS)),
    cut=st.one_of(st.none(), st.integers(0, 5000)),
    flips=st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 255)), max_size=4),
)
def test_damaged_model_files(saved, tmp_path_factory, which, cut, flips):
    files, demos = saved
    raw = bytearray(files[which])
    if cut is not None:
        raw = raw[: cut % (len(raw) + 1)]
    for pos, value in flips:
        if raw:
            raw[pos % len(raw)] ^= value
    path = tmp_path_factory.mktemp("damaged") / "model.npz"
    path.write_bytes(bytes(raw))
    try:
        model = load(path)
    except ValueError as err:
        assert "model.npz" in str(err)
        return
    _exercise(model, demos)  # an untouched byte range: the model is whole and valid


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MODELS))
@SLOW
@given(data=datasets(), n_states=st.integers(1, 5))
def test_fit_and_predict_long(name, data, n_states):
    test_fit_and_predict.hypothesis.inner_test(name, data, n_states)


@pytest.mark.slow
@pytest.mark.parametrize("cls", [TPGaussianMixture, TPHSMM])
@SLOW
@given(data=datasets(), n_states=st.integers(1, 3), n_frames=st.integers(1, 3), seed=st.integers(0, 99))
def test_task_parameterized_fit_and_predict_long(cls, data, n_states, n_frames, seed):
    test_task_parameterized_fit_and_predict.hypothesis.inner_test(cls, data, n_states, n_frames, seed)


@pytest.mark.slow
@SLOW
@given(
    which=st.sampled_from(sorted(MODELS)),
    cut=st.one_of(st.none(), st.integers(0, 5000)),
    flips=st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 255)), max_size=8),
)
def test_damaged_model_files_long(saved, tmp_path_factory, which, cut, flips):
    test_damaged_model_files.hypothesis.inner_test(saved, tmp_path_factory, which, cut, flips)
