"""Weighted Gaussian mixture model."""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from netlfd.models._validation import check_probabilities
from netlfd.models.base import EmissionStats, GaussianEmissionModel, Monitor, nearest


class GaussianMixture(GaussianEmissionModel):
    """Gaussian mixture fitted by weighted EM.

    The M-step maximises ``sum_t w_t sum_i gamma_ti log(pi_i N(x_t | mu_i, Sigma_i))`` (NetLfD Eq. 3
    without the transition term): mixture weights ``pi_i ∝ sum_t w_t gamma_ti`` and Eq. 6-7 for the
    Gaussians. Since that is the EM of the weighted log-likelihood ``sum_t w_t log p(x_t)``, ``monitor_``
    records exactly this quantity, and it never decreases, whatever the weights.

    Parameters
    ----------
    n_states : int
        Number of Gaussian components K.
    covariance_type : {"full", "diag"}
        ``covariances_`` is always stored as ``(K, D, D)``; "diag" keeps it diagonal.
    reg_covar : float
        Added to the covariance diagonals after every M-step.
        Absolute (units of the data squared), as in scikit-learn and hmmlearn; in addition every
        covariance keeps eigenvalues of at least 1e-10 times the data's variance (per dimension), a
        floor that only acts where reg_covar is too small for the data's scale.
    n_iter : int
        Maximum number of EM iterations.
    tol : float
        Stop when the objective changes by less than ``tol`` between iterations.
    init : {"kmeans", "kbins", "random"}
        How the initial Gaussians are found.
    params, init_params : str
        Letters of what is learned / initialised: ``w`` weights, ``m`` means, ``c`` covariances. A letter
        missing from ``init_params`` means its attribute (``weights_``, ``means_``, ``covariances_``) must be
        set before ``fit``.
    random_state : int or None

    Attributes
    ----------
    weights_ : (K,) array
    means_ : (K, D) array
    covariances_ : (K, D, D) array
    monitor_ : Monitor
    """

    def __init__(
        self,
        n_states: int = 1,
        covariance_type: str = "full",
        reg_covar: float = 1e-6,
        n_iter: int = 100,
        tol: float = 1e-4,
        init: str = "kmeans",
        params: str = "wmc",
        init_params: str = "wmc",
        random_state: int | None = None,
    ) -> None:
        self.n_states = n_states
        self.covariance_type = covariance_type
        self.reg_covar = reg_covar
        self.n_iter = n_iter
        self.tol = tol
        self.init = init
        self.params = params
        self.init_params = init_params
        self.random_state = random_state

    def fit(self, X, sample_weight=None) -> GaussianMixture:
        """Fit to one ``(T, D)`` array or a list of them, with optional per-demo or per-sample weights."""
        self._check_hyper_parameters()
        seqs, weights = self._prepare(X, sample_weight, min_length=1)
        X_all, w_all = np.concatenate(seqs), np.concatenate(weights)
        rng = np.random.default_rng(self.random_state)
        self._init_emissions(seqs, weights, rng)
        if "w" in self.init_params:
            labels = nearest(X_all, self.means_)
            self.weights_ = np.bincount(labels, weights=w_all, minlength=self.n_states) + 1e-10
            self.weights_ /= self.weights_.sum()
        elif not hasattr(self, "weights_"):
            raise ValueError("weights_ must be set before fit when 'w' is not in init_params")
        self.monitor_ = Monitor(self.tol, self.n_iter)
        bounds = np.cumsum([0] + [len(x) for x in seqs[:-1]])
        for _ in range(self.n_iter):
            log_lik, resp = self._responsibilities(X_all, range(len(seqs)), bounds)
            self.monitor_.report(float(w_all @ log_lik))
            self._m_step(X_all, w_all, resp)
            if self.monitor_.converged:
                break
        self._warn_if_not_converged()
        return self

    def _responsibilities(self, X: np.ndarray, demos=(0,), bounds=None) -> tuple[np.ndarray, np.ndarray]:
        log_joint = self._log_emission(X, demos, bounds) + np.log(np.maximum(self.weights_, 1e-300))
        log_lik = logsumexp(log_joint, axis=1)
        return log_lik, np.exp(log_joint - log_lik[:, None])

    def _m_step(self, X: np.ndarray, w: np.ndarray, resp: np.ndarray) -> None:
        weighted = resp * w[:, None]
        stats = EmissionStats(self.means_, self.covariance_type == "diag")
        stats.add(X, weighted)
        if "w" in self.params:
            self.weights_ = stats.mass / stats.mass.sum()
        self._m_step_emissions(stats)

    def score(self, X) -> float:
        """Total log-likelihood of all samples of all demonstrations (not the per-sample mean)."""
        seqs = self._check_fitted_input(X)
        return float(sum(self._responsibilities(x, (m,))[0].sum() for m, x in enumerate(seqs)))

    def score_samples(self, X: np.ndarray) -> np.ndarray:
        """Log-likelihood ``log p(x_t)`` of each row of a ``(T, D)`` array."""
        (x,) = self._check_fitted_input([X])
        return self._responsibilities(x)[0]

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Responsibilities ``(T, K)`` of the components for each row of ``X``."""
        (x,) = self._check_fitted_input([X])
        return self._responsibilities(x)[1]

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Most responsible component of each row, ``(T,)``."""
        return self.predict_proba(X).argmax(axis=1)

    def sample(self, n_samples: int = 1, random_state=None) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n_samples`` points; returns ``X (n, D)`` and their components ``(n,)``."""
        n_samples = self._check_sample_size("n_samples", n_samples)
        rng = np.random.default_rng(random_state)
        labels = rng.choice(self.n_states, size=n_samples, p=self.weights_)
        return self._sample_emissions(labels, rng), labels

    _param_letters = "wmc"
    _fitted_attributes = (*GaussianEmissionModel._fitted_attributes, "weights_")

    def _check_fitted_arrays(self) -> None:
        super()._check_fitted_arrays()
        self.weights_ = check_probabilities("weights_", self.weights_, (self.n_states,))

    @property
    def mixture_weights_(self) -> np.ndarray:
        """Component weights used by GMR."""
        return self.weights_

    def n_parameters(self) -> int:
        """Number of free parameters learned by ``fit``."""
        return self._n_emission_parameters() + (self.n_states - 1 if "w" in self.params else 0)
