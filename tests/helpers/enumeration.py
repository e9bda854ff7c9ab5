"""Brute-force references on tiny models: enumerate every state path."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.special import logsumexp
from scipy.stats import multivariate_normal


def log_emissions(X, means, covariances):
    """(T, K) log-densities by scipy, independent of netlfd's Cholesky code."""
    return np.column_stack(
        [multivariate_normal(means[k], covariances[k]).logpdf(X) for k in range(len(means))]
    )


def hmm_enumeration(startprob, transmat, log_frameprob):
    """Posteriors gamma (T, K), per-step xi (T-1, K, K) and log-likelihood by enumerating all paths."""
    n_samples, n_states = log_frameprob.shape
    paths = np.array(list(itertools.product(range(n_states), repeat=n_samples)))
    with np.errstate(divide="ignore"):
        log_pi, log_a = np.log(startprob), np.log(transmat)
    lp = log_pi[paths[:, 0]] + log_frameprob[0, paths[:, 0]]
    for t in range(1, n_samples):
        lp = lp + log_a[paths[:, t - 1], paths[:, t]] + log_frameprob[t, paths[:, t]]
    log_lik = logsumexp(lp)
    p = np.exp(lp - log_lik)
    gamma = np.zeros((n_samples, n_states))
    xi = np.zeros((n_samples - 1, n_states, n_states))
    for t in range(n_samples):
        np.add.at(gamma[t], paths[:, t], p)
        if t < n_samples - 1:
            np.add.at(xi[t], (paths[:, t], paths[:, t + 1]), p)
    return gamma, xi, log_lik


def q_weighted(startprob, transmat, means, covariances, demos, weights, posteriors):
    """NetLfD Eq. 3 for given parameters and given posteriors [(gamma, xi) per demonstration]."""
    with np.errstate(divide="ignore"):
        log_pi, log_a = np.log(startprob), np.log(transmat)
    q = 0.0
    for x, w, (gamma, xi) in zip(demos, weights, posteriors, strict=True):
        q += w[0] * np.sum(gamma[0] * np.where(gamma[0] > 0, log_pi, 0.0))
        pair = (w[:-1] * w[1:])[:, None, None] * xi
        q += np.sum(np.where(pair > 0, pair * log_a[None], 0.0))
        q += np.sum(w[:, None] * gamma * log_emissions(x, means, covariances))
    return q
