"""Issue 8, item 5 and 8: covariances positive definite and accurate at any data scale or offset, empty
k-means clusters re-seeded, sufficient statistics streamed."""

import tracemalloc
import warnings

import numpy as np
import pytest

from netlfd.models import TPHSMM, GaussianHMM, GaussianMixture
from netlfd.models.base import RELATIVE_COVARIANCE_FLOOR, EmissionStats, _reseed_empty


def _plateaus(scale, seed=0):
    # A dimension constant (up to 1e-3) within each of 4 states whose levels lie ~scale apart: with a common
    # centre for the statistics, its variance came out negative at scale 1e5.
    rng = np.random.default_rng(seed)
    levels = rng.normal(size=4) * scale
    demos = []
    for _ in range(3):
        lab = np.repeat(np.arange(4), 25)
        demos.append(np.c_[levels[lab] + rng.normal(size=100) * 1e-3, rng.normal(size=100) * scale])
    return demos


@pytest.mark.parametrize("cls", [GaussianMixture, GaussianHMM])
@pytest.mark.parametrize("covariance_type", ["full", "diag"])
@pytest.mark.parametrize("scale", [1e5, 1e6])
def test_covariances_positive_definite_at_large_scales(cls, covariance_type, scale):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in (1, 3):  # data sets where a common centre gave a negative variance
            model = cls(4, covariance_type=covariance_type, init="kbins", n_iter=10, random_state=0)
            model.fit(_plateaus(scale, seed))
            low = np.linalg.eigvalsh(model.covariances_).min()
            # The within-state variance of the plateau dimension is 1e-6: it must survive, plus reg_covar.
            assert low > 1e-6


def test_relative_floor_keeps_rank_deficient_data_positive_definite():
    rng = np.random.default_rng(1)
    t = rng.normal(size=(300, 1)) * 1e5 + 3e5
    X = np.c_[t, 2.0 * t, -t]  # rank one: every covariance is singular up to round-off
    model = GaussianMixture(2, reg_covar=0.0, init="kbins", n_iter=5, random_state=0).fit(X)
    scale = X.std(axis=0)
    white = model.covariances_ / (scale[:, None] * scale[None, :])
    assert np.linalg.eigvalsh(white).min() >= 0.99 * RELATIVE_COVARIANCE_FLOOR
    np.linalg.cholesky(model.covariances_)


def test_sufficient_statistics_are_centred_per_state():
    # Eq. 7 at an offset of 1e6 must equal the covariances without the offset (translation invariance).
    rng = np.random.default_rng(2)
    X = rng.normal(size=(400, 3)) @ rng.normal(size=(3, 3))
    models = []
    for offset in (0.0, 1e6):
        m = GaussianMixture(3, init="kbins", n_iter=1, tol=-np.inf, random_state=0)
        models.append(m.fit(X + offset))
    np.testing.assert_allclose(models[1].covariances_, models[0].covariances_, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(models[1].means_ - 1e6, models[0].means_, atol=1e-8)


def test_emission_stats_match_a_direct_sum_and_stream():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(10_000, 5)) + 1e4
    resp = rng.dirichlet(np.ones(3), size=len(X))
    means = X[:3] + 0.1
    stats = EmissionStats(means, diag=False)
    stats.add(X, resp)
    for k in range(3):
        d = X - means[k]
        np.testing.assert_allclose(stats.second[k], (d * resp[:, k, None]).T @ d, rtol=1e-12)
        np.testing.assert_allclose(stats.first[k], resp[:, k] @ d, rtol=1e-9, atol=1e-9)
    diag = EmissionStats(means, diag=True)
    diag.add(X, resp)
    np.testing.assert_allclose(diag.second, np.diagonal(stats.second, axis1=1, axis2=2), rtol=1e-12)
    # Streaming: no (T, D^2) array; a (T, D^2) product here would need T*D*D*8 = 2 MB.
    X = rng.normal(size=(20_000, 12))
    resp = rng.dirichlet(np.ones(4), size=len(X))
    tracemalloc.start()
    EmissionStats(X[:4], diag=False).add(X, resp)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 0.5 * X.shape[0] * 12 * 12 * 8


@pytest.mark.parametrize("offset", [1e9, 1e10])
@pytest.mark.parametrize("cls", [GaussianMixture, GaussianHMM])
def test_kmeans_far_from_the_origin(cls, offset):
    rng = np.random.default_rng(0)
    demos = [rng.normal(size=(50, 2)) + offset for _ in range(3)]
    model = cls(5, init="kmeans", n_iter=3, random_state=0).fit(demos)
    assert np.isfinite(model.means_).all()
    assert len(np.unique(np.round(model.means_ - offset, 3), axis=0)) == 5


def test_empty_clusters_are_reseeded():
    Z = np.array([[0.0], [0.1], [0.2], [5.0], [5.1], [9.0]])
    w = np.ones(6)
    labels = _reseed_empty(Z, w, np.array([0, 0, 0, 1, 1, 1]), 4)
    mass = np.bincount(labels, minlength=4)
    assert (mass > 0).all()
    assert labels[5] in (2, 3)  # the farthest sample from its centre moves first
    # Zero-weight samples do not count as members and are never moved.
    w = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0])
    labels = _reseed_empty(Z, w, np.array([0, 0, 0, 0, 1, 1]), 2)
    assert np.bincount(labels, weights=w, minlength=2).min() > 0
    assert (labels[4:] == 1).all()


def test_task_parameterized_high_dimensional_fit_streams():
    # 1 kHz task-parameterized data: F=4 frames of D=6 (24 stacked dimensions).
    rng = np.random.default_rng(4)
    demos = [np.cumsum(rng.normal(size=(3000, 6)) * 1e-3, axis=0) for _ in range(2)]
    frames = [[(np.eye(6), rng.normal(size=6)) for _ in range(4)] for _ in demos]
    tracemalloc.start()
    TPHSMM(4, n_iter=2, random_state=0).fit(demos, frames)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 6000 * 24 * 24 * 8  # the (T, D^2) array of the old E-step alone was this large
