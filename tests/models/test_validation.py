"""Bad input gives a ValueError that names the demonstration (and sample) at fault."""

import numpy as np
import pytest

from netlfd.models import HSMM, GaussianHMM, GaussianMixture


def _demos():
    rng = np.random.default_rng(0)
    return [rng.normal(size=(30, 2)) for _ in range(3)]


def _with(index, value, sample=4, dim=1):
    demos = _demos()
    demos[index][sample, dim] = value
    return demos


CASES = [
    (lambda: (_with(1, np.nan), None), r"demonstration 1 .*non-finite.*sample 4"),
    (lambda: (_with(2, np.inf, sample=7), None), r"demonstration 2 .*sample 7"),
    (lambda: (_demos()[:2] + [np.zeros((30, 3))], None), r"demonstration 2 has 3 dimensions, expected 2"),
    (lambda: (_demos()[:2] + [np.zeros((1, 2))], None), r"demonstration 2 has 1 samples"),
    (lambda: (_demos()[:1] + [np.zeros(30)], None), r"demonstration 1 must be 2-D"),
    (lambda: ([], None), r"no demonstration"),
    (lambda: (_demos(), [1.0, -1.0, 1.0]), r"demonstration 1 is negative"),
    (lambda: (_demos(), [1.0, 1.0, np.nan]), r"demonstration 2 is negative or non-finite"),
    (lambda: (_demos(), [np.ones(30), np.ones(29), np.ones(30)]), r"demonstration 1 has shape \(29,\)"),
    (
        lambda: (_demos(), [np.ones(30), np.r_[np.ones(10), -0.5, np.ones(19)], 1.0]),
        r"demonstration 1 .* at sample 10",
    ),
    (lambda: (_demos(), [0.0, 0.0, 0.0]), r"zero for every sample"),
    (lambda: (_demos(), [1.0, 1.0]), r"2 entries for 3 demonstrations"),
]


@pytest.mark.parametrize("model", [GaussianMixture(2), GaussianHMM(2), HSMM(2)], ids=type)
@pytest.mark.parametrize(("make", "message"), CASES)
def test_bad_input_is_named(model, make, message):
    X, w = make()
    if isinstance(model, GaussianMixture) and "has 1 samples" in message:
        pytest.skip("a mixture accepts single samples")
    with pytest.raises(ValueError, match=message):
        model.fit(X, sample_weight=w)


def test_more_states_than_samples():
    with pytest.raises(ValueError, match="n_states=50 exceeds the 40"):
        GaussianHMM(50).fit([np.zeros((20, 1)), np.ones((20, 1))])


def test_bad_hyper_parameters():
    X = _demos()
    for model, match in [
        (GaussianHMM(2, covariance_type="tied"), "covariance_type"),
        (GaussianHMM(2, init="magic"), "init"),
        (GaussianHMM(2, topology="ring"), "topology"),
    ]:
        with pytest.raises(ValueError, match=match):
            model.fit(X)


def test_fixed_means_must_be_given():
    with pytest.raises(ValueError, match="means_ must be set"):
        GaussianHMM(2, params="stc", init_params="sc").fit(_demos())
    model = GaussianHMM(2, params="stc", init_params="sc")
    model.means_ = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"means_ has shape \(3, 2\), expected \(2, 2\)"):
        model.fit(_demos())


def test_predict_checks_dimension():
    model = GaussianHMM(2, random_state=0).fit(_demos())
    with pytest.raises(ValueError, match="expected 2"):
        model.predict(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="not fitted"):
        GaussianHMM(2).score(np.zeros((5, 2)))


@pytest.mark.parametrize("reg_covar", [0.0, 1e-6])
def test_singular_covariance_is_regularised_not_nan(reg_covar):
    rng = np.random.default_rng(1)
    demos = [np.column_stack([rng.normal(size=50), np.full(50, 2.0)]) for _ in range(3)]  # constant dim
    for model in (
        GaussianMixture(3, reg_covar=reg_covar, random_state=0),
        HSMM(3, reg_covar=reg_covar, random_state=0),
    ):
        model.fit(demos)
        assert np.isfinite(model.score(demos))
        assert np.all(np.isfinite(model.means_)) and np.all(np.isfinite(model.covariances_))


def test_fixed_means_stay_fixed_and_rest_is_learned():
    rng = np.random.default_rng(2)
    demos = [np.concatenate([rng.normal(0, 0.3, (40, 2)), rng.normal(3, 0.3, (40, 2))]) for _ in range(3)]
    fixed = np.array([[0.1, -0.1], [2.9, 3.1]])
    model = GaussianHMM(2, params="stc", init_params="stc")
    model.means_ = fixed.copy()
    model.fit(demos)
    assert np.array_equal(model.means_, fixed)
    assert model.transmat_[0, 1] > 0 and np.allclose(np.diag(model.covariances_[0]), 0.09, rtol=0.4)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"reg_covar": np.nan}, "reg_covar"), ({"tol": np.nan}, "tol"), ({"n_iter": 2.5}, "n_iter")],
)
def test_non_finite_hyper_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GaussianHMM(2, **kwargs).fit(_demos())


def test_kmeans_needs_enough_distinct_samples():
    X = [np.repeat([[0.0, 0.0], [1.0, 1.0]], 10, axis=0)]
    with pytest.raises(ValueError, match="3 distinct weighted samples.*2"):
        GaussianHMM(3, init="kmeans").fit(X)
    GaussianHMM(3, init="kbins").fit(X)  # time segments need no distinct points


def test_gmr_activations_must_be_probabilities():
    from netlfd.models import GMR

    model = GaussianMixture(2, random_state=0).fit(_demos())
    gmr = GMR(model, [0], [1])
    with pytest.raises(ValueError, match="row 1 is not a probability"):
        gmr.predict(np.zeros((2, 1)), activations=np.array([[0.5, 0.5], [np.nan, 1.0]]))
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        gmr.predict(np.zeros((2, 1)), activations=np.full((2, 3), 1 / 3))
