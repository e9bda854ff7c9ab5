"""Exact agreement with independent implementations: hmmlearn, scikit-learn and path enumeration."""

import numpy as np
import pytest
from hmmlearn import hmm as hmmlearn_hmm
from sklearn.mixture import GaussianMixture as SkGaussianMixture

from netlfd.models import GaussianHMM, GaussianMixture, _inference

from helpers.enumeration import hmm_enumeration, log_emissions


def _hmm_data(rng, n_demos=3, length=120):
    means = np.array([[0.0, 0.0, 0.0], [3.0, 1.0, -1.0], [-2.0, 3.0, 1.0]])
    trans = np.array([[0.9, 0.08, 0.02], [0.05, 0.9, 0.05], [0.1, 0.1, 0.8]])
    demos = []
    for _ in range(n_demos):
        z = [0]
        for _ in range(length - 1):
            z.append(rng.choice(3, p=trans[z[-1]]))
        demos.append(means[z] + rng.normal(scale=0.8, size=(length, 3)))
    return demos


def _initial(rng, k=3, d=3):
    start = rng.dirichlet(np.ones(k))
    trans = rng.dirichlet(np.ones(k) * 3, size=k)
    means = rng.normal(scale=2.0, size=(k, d))
    a = rng.normal(size=(k, d, d))
    covs = a @ a.transpose(0, 2, 1) + np.eye(d)
    return start, trans, means, covs


@pytest.mark.parametrize("covariance_type", ["full", "diag"])
def test_hmm_matches_hmmlearn_every_iteration(covariance_type):
    rng = np.random.default_rng(1)
    demos = _hmm_data(rng)
    start, trans, means, covs = _initial(rng)
    if covariance_type == "diag":
        covs = covs * np.eye(3)
    ours = GaussianHMM(
        3, covariance_type=covariance_type, reg_covar=0.0, n_iter=20, tol=-np.inf, init_params=""
    )
    ours.startprob_, ours.transmat_, ours.means_, ours.covariances_ = start, trans, means, covs
    ours.fit(demos)

    ref = hmmlearn_hmm.GaussianHMM(
        3,
        covariance_type=covariance_type,
        n_iter=1,
        tol=-np.inf,
        init_params="",
        covars_prior=0.0,
        means_prior=0.0,
        means_weight=0.0,
        implementation="scaling",
    )
    ref.startprob_, ref.transmat_, ref.means_ = start, trans, means
    ref.covars_ = covs if covariance_type == "full" else np.diagonal(covs, axis1=1, axis2=2)
    history = []
    for _ in range(20):  # one iteration per call: hmmlearn keeps only the last two objective values
        ref.fit(np.concatenate(demos), [len(x) for x in demos])
        history.append(ref.monitor_.history[-1])
    np.testing.assert_allclose(ours.monitor_.history, history, rtol=1e-8)
    np.testing.assert_allclose(ours.startprob_, ref.startprob_, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(ours.transmat_, ref.transmat_, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(ours.means_, ref.means_, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(ours.covariances_, ref.covars_, rtol=1e-7, atol=1e-9)
    assert np.isclose(
        ours.score(demos), ref.score(np.concatenate(demos), [len(x) for x in demos]), rtol=1e-10
    )
    assert np.array_equal(ours.predict(demos[0]), ref.predict(demos[0]))


@pytest.mark.parametrize("covariance_type", ["full", "diag"])
def test_gmm_matches_sklearn(covariance_type):
    rng = np.random.default_rng(2)
    X = np.concatenate([rng.normal(loc=c, size=(150, 2)) for c in ([0, 0], [4, 1], [1, 5])])
    _, _, means, covs = _initial(rng, k=3, d=2)
    weights = np.array([0.2, 0.5, 0.3])
    if covariance_type == "diag":
        covs = covs * np.eye(2)
    ours = GaussianMixture(
        3, covariance_type=covariance_type, reg_covar=1e-6, n_iter=40, tol=-np.inf, init_params=""
    )
    ours.weights_, ours.means_, ours.covariances_ = weights, means, covs
    ours.fit(X)
    precisions = np.linalg.inv(covs)
    ref = SkGaussianMixture(
        3,
        covariance_type=covariance_type,
        reg_covar=1e-6,
        max_iter=40,
        tol=0.0,
        weights_init=weights,
        means_init=means,
        precisions_init=precisions
        if covariance_type == "full"
        else np.diagonal(precisions, axis1=1, axis2=2),
    )
    with pytest.warns(Warning):  # sklearn warns it did not converge with tol=0
        ref.fit(X)
    ref_covs = (
        ref.covariances_ if covariance_type == "full" else np.apply_along_axis(np.diag, 1, ref.covariances_)
    )
    np.testing.assert_allclose(ours.weights_, ref.weights_, rtol=1e-8)
    np.testing.assert_allclose(ours.means_, ref.means_, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(ours.covariances_, ref_covs, rtol=1e-8, atol=1e-10)
    assert np.isclose(ours.score(X) / len(X), ref.score(X), rtol=1e-10)


def test_forward_backward_equals_enumeration():
    rng = np.random.default_rng(3)
    start, trans, means, covs = _initial(rng, k=3, d=2)
    X = rng.normal(scale=2.0, size=(6, 2))
    log_b = log_emissions(X, means, covs)
    weight = rng.uniform(0.1, 2.0, size=6)
    gamma, xi, log_lik = hmm_enumeration(start, trans, log_b)
    expected_xi = np.einsum("t,tij->ij", weight[:-1] * weight[1:], xi)
    for result in (
        _inference.forward_backward_scaled(start, trans, log_b, weight[:-1] * weight[1:]),
        _inference.forward_backward_log(np.log(start), np.log(trans), log_b, weight[:-1] * weight[1:]),
    ):
        assert np.isclose(result[0], log_lik, rtol=1e-12)
        np.testing.assert_allclose(result[1], gamma, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(result[2], expected_xi, rtol=1e-10, atol=1e-14)


def test_viterbi_equals_enumeration():
    import itertools

    rng = np.random.default_rng(4)
    start, trans, means, covs = _initial(rng, k=3, d=2)
    X = rng.normal(scale=2.0, size=(6, 2))
    log_b = log_emissions(X, means, covs)
    best, best_path = -np.inf, None
    for path in itertools.product(range(3), repeat=6):
        lp = (
            np.log(start[path[0]])
            + log_b[0, path[0]]
            + sum(np.log(trans[path[t - 1], path[t]]) + log_b[t, path[t]] for t in range(1, 6))
        )
        if lp > best:
            best, best_path = lp, path
    log_prob, path = _inference.viterbi(np.log(start), np.log(trans), log_b)
    assert np.isclose(log_prob, best, rtol=1e-12)
    assert tuple(path) == best_path


def test_scaled_kernel_falls_back_to_log_space_without_underflow():
    # A left-right model whose reachable states are all astronomically unlikely at some sample:
    # the scaled recursion underflows, the model must still give the exact finite log-likelihood.
    model = GaussianHMM(2, init_params="", n_iter=0)
    model.startprob_ = np.array([1.0, 0.0])
    model.transmat_ = np.array([[1.0, 0.0], [0.0, 1.0]])
    model.means_ = np.array([[0.0], [100.0]])
    model.covariances_ = np.array([[[1.0]], [[1.0]]])
    model.fit([np.zeros((3, 1))])
    X = np.concatenate([np.zeros((5, 1)), [[100.0]], np.zeros((5, 1))])
    log_b = log_emissions(X, model.means_, model.covariances_)
    assert not np.isfinite(
        _inference.forward_backward_scaled(model.startprob_, model.transmat_, log_b, np.ones(10))[0]
    )
    assert np.isclose(model.score(X), log_b[:, 0].sum(), rtol=1e-12)
    assert np.all(np.isfinite(model.predict_proba(X)))


def test_scaled_kernel_hands_over_before_denormals_lose_the_path():
    # The sample at 38.3 fits state 1 best, which the chain cannot reach: state 0's scaled emission is
    # a denormal (~1e-318); the result must still be the exact likelihood of staying in state 0.
    model = GaussianHMM(2, init_params="", n_iter=0)
    model.startprob_ = np.array([1.0, 0.0])
    model.transmat_ = np.eye(2)
    model.means_ = np.array([[0.0], [38.3]])
    model.covariances_ = np.array([[[1.0]], [[1.0]]])
    model.fit([np.zeros((3, 1))])
    X = np.array([[0.0], [38.3], [38.3], [0.0]])
    expected = log_emissions(X, model.means_, model.covariances_)[:, 0].sum()
    assert np.isclose(model.score(X), expected, rtol=1e-12)
    np.testing.assert_allclose(model.predict_proba(X)[:, 0], 1.0)
