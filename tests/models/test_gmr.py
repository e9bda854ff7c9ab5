"""GMR against the analytic Gaussian conditional and a linear-space mixture reference."""

import warnings

import numpy as np
from scipy.stats import multivariate_normal

from netlfd.models import GMR, HSMM, GaussianMixture


def _gmm(means, covs, weights):
    model = GaussianMixture(len(means))
    model.means_, model.covariances_, model.weights_ = (
        np.asarray(means),
        np.asarray(covs),
        np.asarray(weights),
    )
    return model


def _spd(rng, d):
    a = rng.normal(size=(d, d))
    return a @ a.T + d * np.eye(d)


def test_single_gaussian_equals_analytic_conditional():
    rng = np.random.default_rng(0)
    mean, cov = rng.normal(size=4), _spd(rng, 4)
    gmr = GMR(_gmm([mean], [cov], [1.0]), in_dims=[0, 2], out_dims=[1, 3])
    x = rng.normal(size=(5, 2))
    mu, sigma = gmr.predict(x)
    i, o = [0, 2], [1, 3]
    s_ii_inv = np.linalg.inv(cov[np.ix_(i, i)])
    expected_mu = mean[o] + (cov[np.ix_(o, i)] @ s_ii_inv @ (x - mean[i]).T).T
    expected_sigma = cov[np.ix_(o, o)] - cov[np.ix_(o, i)] @ s_ii_inv @ cov[np.ix_(i, o)]
    np.testing.assert_allclose(mu, expected_mu, rtol=1e-10)
    np.testing.assert_allclose(sigma, np.broadcast_to(expected_sigma, (5, 2, 2)), rtol=1e-10)


def test_mixture_matches_linear_space_reference():
    rng = np.random.default_rng(1)
    means = rng.normal(size=(3, 3))
    covs = np.array([_spd(rng, 3) for _ in range(3)])
    weights = np.array([0.2, 0.5, 0.3])
    gmr = GMR(_gmm(means, covs, weights), in_dims=[0], out_dims=[1, 2])
    x = np.array([[-0.5], [0.3], [1.2]])
    mu, sigma = gmr.predict(x)
    for n, xn in enumerate(x):
        h = np.array(
            [w * multivariate_normal(m[0], c[0, 0]).pdf(xn[0]) for m, c, w in zip(means, covs, weights)]
        )
        h /= h.sum()
        mk = [m[1:] + c[1:, :1] @ np.linalg.inv(c[:1, :1]) @ (xn - m[:1]) for m, c in zip(means, covs)]
        sk = [c[1:, 1:] - c[1:, :1] @ np.linalg.inv(c[:1, :1]) @ c[:1, 1:] for c in covs]
        m_ref = sum(hk * m for hk, m in zip(h, mk))
        s_ref = sum(hk * (s + np.outer(m, m)) for hk, s, m in zip(h, sk, mk)) - np.outer(m_ref, m_ref)
        np.testing.assert_allclose(mu[n], m_ref, rtol=1e-9)
        np.testing.assert_allclose(sigma[n], s_ref, rtol=1e-9)


def test_far_from_the_data_is_finite():
    rng = np.random.default_rng(2)
    X = np.column_stack([np.linspace(0, 1, 300), np.sin(np.linspace(0, 3, 300))]) + 0.01 * rng.normal(
        size=(300, 2)
    )
    gmr = GMR(GaussianMixture(5, random_state=0).fit(X), in_dims=[0], out_dims=[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mu, sigma = gmr.predict(np.array([[-1e6], [1e4], [1e8]]))
    assert np.all(np.isfinite(mu)) and np.all(np.isfinite(sigma))


def test_hsmm_forward_variable_as_activations():
    t = np.linspace(0, 1, 100)
    demos = [np.column_stack([t, np.sin(2 * t) + 0.01 * k]) for k in range(3)]
    model = HSMM(4, topology="left-right", init="kbins", random_state=0).fit(demos)
    h = model.forward_variable(n_steps=100)
    gmr = GMR(model, in_dims=[0], out_dims=[1])
    mu, _ = gmr.predict(t, activations=h)
    slope = model.covariances_[:, 1, 0] / model.covariances_[:, 0, 0]
    cond = model.means_[None, :, 1] + slope[None] * (t[:, None] - model.means_[None, :, 0])
    np.testing.assert_allclose(mu[:, 0], np.einsum("tk,tk->t", h, cond), rtol=1e-9)
    assert np.abs(gmr.predict(t)[0][:, 0] - np.sin(2 * t)).max() < 0.05
