"""Properties of the reliability-weighted M-step (NetLfD Eq. 3-7)."""

import numpy as np
import pytest

from netlfd.models import HSMM, GaussianHMM, GaussianMixture

from helpers.enumeration import hmm_enumeration, log_emissions, q_weighted


def _demos(seed=0, n=4, length=80):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, length)
    return [
        np.column_stack(
            [t + 0.02 * rng.normal(size=length), np.sin(3 * t + 0.3 * m) + 0.05 * rng.normal(size=length)]
        )
        for m in range(n)
    ]


MODELS = {
    "gmm": lambda: GaussianMixture(4, n_iter=15, tol=-np.inf, random_state=0),
    "hmm": lambda: GaussianHMM(4, n_iter=15, tol=-np.inf, random_state=0),
    "hsmm": lambda: HSMM(4, n_iter=15, tol=-np.inf, topology="left-right", init="kbins", random_state=0),
}


def _params(model):
    names = [
        "weights_",
        "startprob_",
        "transmat_",
        "means_",
        "covariances_",
        "duration_means_",
        "duration_stds_",
    ]
    return {n: getattr(model, n) for n in names if hasattr(model, n)}


def _assert_same(a, b, rtol=1e-10):
    pa, pb = _params(a), _params(b)
    assert pa.keys() == pb.keys()
    for name in pa:
        np.testing.assert_allclose(pa[name], pb[name], rtol=rtol, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("kind", MODELS)
def test_unit_weights_equal_no_weights(kind):
    demos = _demos()
    plain = MODELS[kind]().fit(demos)
    ones = MODELS[kind]().fit(demos, sample_weight=[np.ones(len(x)) for x in demos])
    scalars = MODELS[kind]().fit(demos, sample_weight=[1.0] * len(demos))
    _assert_same(plain, ones, rtol=1e-12)
    _assert_same(plain, scalars, rtol=1e-12)
    np.testing.assert_allclose(plain.monitor_.history, ones.monitor_.history, rtol=1e-12)


@pytest.mark.parametrize("kind", MODELS)
@pytest.mark.parametrize("zeroed", [1, 3])
def test_zero_weight_demo_equals_removing_it(kind, zeroed):
    demos = _demos()
    weights = [np.linspace(0.5, 1.0, len(x)) for x in demos]
    weights[zeroed] = np.zeros(len(demos[zeroed]))
    with_zero = MODELS[kind]().fit(demos, sample_weight=weights)
    keep = [m for m in range(len(demos)) if m != zeroed]
    without = MODELS[kind]().fit([demos[m] for m in keep], sample_weight=[weights[m] for m in keep])
    _assert_same(with_zero, without, rtol=1e-9)


def _set_initial(model, source):
    for name, value in _params(source).items():
        if name in ("weights_", "startprob_", "transmat_", "means_", "covariances_"):
            setattr(model, name, value.copy())
    return model


def test_integer_weight_equals_duplication_for_gmm():
    demos = _demos()
    start = MODELS["gmm"]().fit(demos)
    weighted = _set_initial(GaussianMixture(4, n_iter=10, tol=-np.inf, init_params=""), start)
    weighted.fit(demos, sample_weight=[3.0, 1.0, 1.0, 2.0])
    duplicated = _set_initial(GaussianMixture(4, n_iter=10, tol=-np.inf, init_params=""), start)
    duplicated.fit(demos + [demos[0], demos[0], demos[3]])
    _assert_same(weighted, duplicated, rtol=1e-9)


def test_integer_weight_equals_duplication_for_hmm_with_fixed_transitions():
    # Eq. 4, 6, 7 weight by w: a weight of 2 is a second copy. Transitions (Eq. 5) are not learned here.
    demos = _demos()
    start = MODELS["hmm"]().fit(demos)
    kwargs = dict(n_iter=10, tol=-np.inf, init_params="", params="smc")
    weighted = _set_initial(GaussianHMM(4, **kwargs), start).fit(demos, sample_weight=[2, 1, 1, 1])
    duplicated = _set_initial(GaussianHMM(4, **kwargs), start).fit(demos + [demos[0]])
    _assert_same(weighted, duplicated, rtol=1e-9)


def _tiny_problem(seed):
    rng = np.random.default_rng(seed)
    model = GaussianHMM(3, n_iter=0, init_params="", reg_covar=0.0)
    model.startprob_ = rng.dirichlet(np.ones(3))
    model.transmat_ = rng.dirichlet(np.ones(3) * 2, size=3)
    model.means_ = rng.normal(scale=1.5, size=(3, 2))
    model.covariances_ = np.array([np.eye(2) * s for s in (0.5, 1.0, 2.0)])
    demos = [rng.normal(scale=1.5, size=(6, 2)) for _ in range(3)]
    return model, demos


def _posteriors(model, demos):
    out = []
    for x in demos:
        gamma, xi, _ = hmm_enumeration(
            model.startprob_, model.transmat_, log_emissions(x, model.means_, model.covariances_)
        )
        out.append((gamma, xi))
    return out


def _one_m_step(model, demos, weights):
    new = GaussianHMM(3, n_iter=1, tol=-np.inf, init_params="", reg_covar=0.0)
    for name in ("startprob_", "transmat_", "means_", "covariances_"):
        setattr(new, name, getattr(model, name).copy())
    return new.fit(demos, sample_weight=weights)


def test_transitions_are_weighted_by_product_of_neighbouring_weights():
    model, demos = _tiny_problem(5)
    rng = np.random.default_rng(6)
    weights = [rng.uniform(0.0, 2.0, size=6) for _ in demos]
    post = _posteriors(model, demos)
    numerator = sum(np.einsum("t,tij->ij", w[:-1] * w[1:], xi) for w, (_, xi) in zip(weights, post))
    expected = numerator / numerator.sum(axis=1, keepdims=True)
    new = _one_m_step(model, demos, weights)
    np.testing.assert_allclose(new.transmat_, expected, rtol=1e-10)
    # A scalar weight of 2 counts the demonstration's transitions 4 times, not twice (as a copy would).
    new = _one_m_step(model, demos, [2.0, 1.0, 1.0])
    four = 4 * post[0][1].sum(0) + post[1][1].sum(0) + post[2][1].sum(0)
    np.testing.assert_allclose(new.transmat_, four / four.sum(axis=1, keepdims=True), rtol=1e-10)
    two = 2 * post[0][1].sum(0) + post[1][1].sum(0) + post[2][1].sum(0)
    assert not np.allclose(new.transmat_, two / two.sum(axis=1, keepdims=True), rtol=1e-3)
    start = 2 * post[0][0][0] + post[1][0][0] + post[2][0][0]
    np.testing.assert_allclose(new.startprob_, start / 4.0, rtol=1e-10)


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_each_m_step_maximises_q_w(seed):
    model, demos = _tiny_problem(seed)
    rng = np.random.default_rng(seed)
    weights = [rng.uniform(0.0, 2.0, size=6) for _ in demos]
    post = _posteriors(model, demos)
    new = _one_m_step(model, demos, weights)

    def q(start, trans, means, covs):
        return q_weighted(start, trans, means, covs, demos, weights, post)

    best = q(new.startprob_, new.transmat_, new.means_, new.covariances_)
    assert best >= q(model.startprob_, model.transmat_, model.means_, model.covariances_)
    for _ in range(50):
        eps = 0.05
        start = (1 - eps) * new.startprob_ + eps * rng.dirichlet(np.ones(3))
        trans = (1 - eps) * new.transmat_ + eps * rng.dirichlet(np.ones(3), size=3)
        means = new.means_ + eps * rng.normal(size=new.means_.shape)
        a = eps * rng.normal(size=(3, 2, 2))
        covs = new.covariances_ + a @ a.transpose(0, 2, 1) - 0.5 * eps**2 * np.eye(2)
        if np.any(np.linalg.eigvalsh(covs) <= 0):
            continue
        assert best >= q(start, trans, new.means_, new.covariances_)
        assert best >= q(new.startprob_, new.transmat_, means, new.covariances_)
        assert best >= q(new.startprob_, new.transmat_, new.means_, covs)


@pytest.mark.parametrize("kind", MODELS)
def test_unit_weight_log_likelihood_never_decreases(kind):
    history = np.array(MODELS[kind]().fit(_demos(3)).monitor_.history)
    assert np.all(np.diff(history) >= -1e-8 * np.abs(history[1:]))


def test_gmm_weighted_objective_never_decreases_with_time_varying_weights():
    demos = _demos(4)
    rng = np.random.default_rng(0)
    weights = [rng.uniform(0, 1, len(x)) for x in demos]
    history = np.array(MODELS["gmm"]().fit(demos, sample_weight=weights).monitor_.history)
    assert np.all(np.diff(history) >= -1e-8 * np.abs(history[1:]))


def test_down_weighted_outlier_demo_moves_the_model_less():
    demos = _demos(5)
    outlier = demos[0] + np.array([0.0, 0.4])  # a demonstration drawn 0.4 too high: one bad teacher

    def model():
        return GaussianHMM(4, init="kbins", topology="left-right", random_state=0)

    data = demos[1:] + [outlier]
    clean = model().fit(demos[1:])
    plain = model().fit(data)
    weighted = model().fit(data, sample_weight=[1, 1, 1, 0.05])

    def shift(model):
        return np.abs(np.sort(model.means_[:, 1]) - np.sort(clean.means_[:, 1])).mean()

    assert shift(weighted) < 0.5 * shift(plain)


@pytest.mark.parametrize("scale", [1e-170, 1e150])
def test_a_common_weight_factor_changes_nothing(scale):
    demos = _demos(6)
    weights = [np.linspace(0.2, 1.0, len(x)) * (m + 1) for m, x in enumerate(demos)]
    base = MODELS["hsmm"]().fit(demos, sample_weight=weights)
    scaled = MODELS["hsmm"]().fit(demos, sample_weight=[w * scale for w in weights])
    _assert_same(base, scaled, rtol=1e-9)
