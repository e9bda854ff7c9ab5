"""Task-parameterized GMM and HSMM with reliability weights (WTP-GMM, WTP-HSMM; NetLfD Sec. III-B, IV-A).

Each sample ``x_t`` of demonstration m is seen from F frames, ``x_t^(j) = A_j^{-1} (x_t - b_j)``, and
the models are fitted on the stacked local coordinates ``[x_t^(1); ...; x_t^(F)]`` (F*D values) with
covariances constrained to be block diagonal over frames. The emission of state i is then the product
``prod_j N(x_t^(j) | mu_i^(j), Sigma_i^(j))`` and the weighted M-step of the core models (Eq. 6-7,
``w_{m,t} gamma_{m,t,i}``), restricted to each diagonal block, is the per-frame M-step of WTP-HSMM;
priors, transitions and durations are shared by the frames (Eq. 4-5 unchanged). The E-step and the
weight semantics are those of :class:`~netlfd.models.GaussianMixture` and :class:`~netlfd.models.HSMM`.

For a new situation, :meth:`to_global` maps each frame's Gaussians back with its ``(A, b)`` and
multiplies them per state.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import clone

from netlfd.models._validation import as_sequences, check_int
from netlfd.models.frames import Frame, check_frames, product_of_frames
from netlfd.models.gmm import GaussianMixture
from netlfd.models.hsmm import HSMM
from netlfd.models.persistence import register

__all__ = ["TPHSMM", "Frame", "TPGaussianMixture"]


class _TaskParameterized:
    """Frame handling shared by the task-parameterized models (mixed in before the core class)."""

    # -- frames -------------------------------------------------------------------------------
    def _stack(self, X, frames, fitted: bool) -> list[np.ndarray]:
        """Stacked local coordinates ``(T_m, F*D)`` of each demonstration."""
        dim = self.frame_dim_ if fitted else None
        seqs = as_sequences(X, n_features=dim, min_length=1)
        checked = check_frames(frames, len(seqs), seqs[0].shape[1], [len(x) for x in seqs])
        if fitted and len(checked[0]) != self.n_frames_:
            raise ValueError(f"got {len(checked[0])} frames per demonstration, model has {self.n_frames_}")
        if not fitted:
            self.n_frames_ = len(checked[0])
            self.frame_dim_ = seqs[0].shape[1]
        return [
            np.concatenate([f.to_local(x) for f in row], axis=1) for x, row in zip(seqs, checked, strict=True)
        ]

    def _regularised(self, covariances: np.ndarray) -> np.ndarray:
        # Every covariance of the model passes here: zeroing the cross-frame blocks makes the
        # stacked Gaussian the product of independent per-frame Gaussians.
        out = super()._regularised(covariances)
        frame_of = np.repeat(np.arange(self.n_frames_), self.frame_dim_)
        return out * (frame_of[:, None] == frame_of[None, :])

    @property
    def frame_means_(self) -> np.ndarray:
        """Frame-local means ``mu_i^(j)``, shape (K, F, D)."""
        return self.means_.reshape(self.n_states, self.n_frames_, self.frame_dim_)

    @property
    def frame_covariances_(self) -> np.ndarray:
        """Frame-local covariances ``Sigma_i^(j)``, shape (K, F, D, D)."""
        F, D = self.n_frames_, self.frame_dim_
        blocks = self.covariances_.reshape(self.n_states, F, D, F, D)
        return np.stack([blocks[:, j, :, j, :] for j in range(F)], axis=1)

    def to_global(self, frames, return_precision: bool = False):
        """State Gaussians in global coordinates for new frames (product over frames).

        Parameters
        ----------
        frames : sequence of F Frame or (A, b) tuples
            The task parameters of the new situation; time-varying frames give time-varying Gaussians.
        return_precision : bool
            Also return the precisions ``sum_j A_j^{-T} Lambda_i^(j) A_j^{-1}``.

        Returns
        -------
        means : ndarray, shape (K, D), or (T, K, D) for time-varying frames
        covariances : ndarray, shape (K, D, D) or (T, K, D, D)
        precisions : ndarray, same shape as covariances (only with ``return_precision``)
        """
        self._check_is_fitted()
        if frames is None or isinstance(frames, (str, bytes)) or not hasattr(frames, "__len__"):
            raise ValueError(
                f"to_global needs the {self.n_frames_} frames of the new situation, got {frames!r}"
            )
        (checked,) = check_frames([frames], 1, self.frame_dim_)
        if len(checked) != self.n_frames_:
            raise ValueError(f"got {len(checked)} frames, the model has {self.n_frames_}")
        mean, cov, prec = product_of_frames(checked, self.frame_means_, self.frame_covariances_)
        return (mean, cov, prec) if return_precision else (mean, cov)

    def global_model(self, frames):
        """The core model (GaussianMixture or HSMM) with its Gaussians moved to static ``frames``.

        Priors, transitions and durations are shared; means and covariances are the frame product
        (:meth:`to_global`). The result works with everything that takes a core model, e.g.
        ``GMR(tp_gmm.global_model(frames), in_dims=[0], out_dims=[1, 2])``.
        """
        mean, cov = self.to_global(frames)
        if mean.ndim == 3:
            raise ValueError("global_model needs static frames; use to_global for time-varying ones")
        core = self._core_class
        params = core().get_params(deep=False)
        model = core(**{k: v for k, v in self.get_params(deep=False).items() if k in params})
        skip = {"means_", "covariances_", "n_frames_", "frame_dim_", "n_features_in_"}
        for key, value in vars(self).items():
            if key.endswith("_") and key not in skip:
                setattr(model, key, value)
        model.means_, model.covariances_ = mean, cov
        model.n_features_in_ = mean.shape[1]
        return model

    def _check_fitted_arrays(self) -> None:
        super()._check_fitted_arrays()
        n_frames = check_int("n_frames_", self.n_frames_, 1)
        frame_dim = check_int("frame_dim_", self.frame_dim_, 1)
        if n_frames * frame_dim != self.means_.shape[1]:
            raise ValueError(
                f"n_frames_={n_frames} frames of frame_dim_={frame_dim} do not make the "
                f"{self.means_.shape[1]} dimensions of means_"
            )
        frame_of = np.repeat(np.arange(n_frames), frame_dim)
        cross = self.covariances_ * (frame_of[:, None] != frame_of[None, :])
        if cross.any():
            raise ValueError("covariances_ must be block diagonal over frames")

    def _check_is_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise ValueError(f"{type(self).__name__} is not fitted yet: call fit first")

    # -- fitting ------------------------------------------------------------------------------
    def fit(self, X, frames=None, sample_weight=None):
        """Fit to demonstrations seen from their task frames.

        Parameters
        ----------
        X : (T, D) array or list of (T_m, D) arrays
            Demonstrations in global coordinates.
        frames : list of M lists of F Frame (or (A, b) tuples)
            ``frames[m][j]``: frame j of demonstration m, static or time-varying over its T_m samples.
        sample_weight : None, one scalar per demonstration, or one (T_m,) array per demonstration
            Reliability weights (NetLfD Eq. 4-7, applied per frame).

        Returns
        -------
        self
        """
        if not isinstance(self.n_init, (int, np.integer)) or self.n_init < 1:
            raise ValueError(f"n_init must be a positive integer, got {self.n_init!r}")
        stacked = self._stack(X, frames, fitted=False)
        if self.n_init == 1:
            super().fit(stacked, sample_weight)
            return self
        # Restarts: independent seeds, keep the run whose last E-step objective is highest.
        seeds = np.random.default_rng(self.random_state).integers(2**31 - 1, size=self.n_init)
        best, best_value = None, -np.inf
        for seed in seeds:
            run = clone(self).set_params(random_state=int(seed), n_init=1)
            run.n_frames_, run.frame_dim_ = self.n_frames_, self.frame_dim_
            super(_TaskParameterized, run).fit(stacked, sample_weight)
            value = run.monitor_.history[-1] if run.monitor_.history else -np.inf
            if best is None or value > best_value:
                best, best_value = run, value
        learned = {k: v for k, v in vars(best).items() if k.endswith("_")}
        vars(self).update(learned)
        return self

    # -- inference ----------------------------------------------------------------------------
    def score(self, X, frames) -> float:
        """Total log-likelihood of the demonstrations' local coordinates (product over frames)."""
        self._check_is_fitted()
        return super().score(self._stack(X, frames, fitted=True))

    def log_emission(self, X: np.ndarray, frames) -> np.ndarray:
        """``sum_j log N(x_t^(j) | mu_i^(j), Sigma_i^(j))`` of one demonstration, shape (T, K)."""
        self._check_is_fitted()
        return super().log_emission(self._stack([X], [frames], fitted=True)[0])

    def _global_sample(self, states: np.ndarray, frames, rng) -> np.ndarray:
        """One global sample per entry of ``states`` from the frame product of its state."""
        mean, cov = self.to_global(frames)
        if mean.ndim == 3:
            if mean.shape[0] != len(states):
                raise ValueError(f"time-varying frames have {mean.shape[0]} steps, need {len(states)}")
            mu, sigma = mean[np.arange(len(states)), states], cov[np.arange(len(states)), states]
        else:
            mu, sigma = mean[states], cov[states]
        noise = rng.standard_normal(mu.shape)
        return mu + np.einsum("nij,nj->ni", np.linalg.cholesky(sigma), noise)

    def bic(self, X, frames) -> float:
        """Bayesian information criterion ``-2 log L + p log N``; lower is better."""
        n_samples = sum(len(x) for x in as_sequences(X, min_length=1))
        return -2.0 * self.score(X, frames) + self.n_parameters() * np.log(n_samples)

    def aic(self, X, frames) -> float:
        """Akaike information criterion ``-2 log L + 2 p``; lower is better."""
        return -2.0 * self.score(X, frames) + 2.0 * self.n_parameters()

    def _n_emission_parameters(self) -> int:
        F, D = self.n_frames_, self.frame_dim_
        n = 0
        if "m" in self.params:
            n += self.n_states * F * D
        if "c" in self.params:
            n += self.n_states * F * (D if self.covariance_type == "diag" else D * (D + 1) // 2)
        return n


@register
class TPGaussianMixture(_TaskParameterized, GaussianMixture):
    """Task-parameterized Gaussian mixture with reliability weights (WTP-GMM).

    Parameters
    ----------
    n_states : int
    covariance_type : {"full", "diag"}
        Structure of each frame's covariance block.
    reg_covar : float
        Added to the diagonal of every frame covariance after each M-step.
        Absolute; a floor relative to the data's variance keeps covariances positive definite.
    n_iter, tol : int, float
        EM iteration cap and tolerance on the weighted log-likelihood.
    init : {"kbins", "kmeans", "random"}
        Initial assignment: equal time segments of each demonstration (default, usual for LfD),
        k-means or random samples on the stacked frame coordinates.
    params, init_params : str
        As :class:`~netlfd.models.GaussianMixture` (``w``, ``m``, ``c``).
    n_init : int
        Restarts with independent seeds (useful with "kmeans"/"random"); the best final objective wins.
    random_state : int or None

    Attributes
    ----------
    weights_ : (K,) array
    means_ : (K, F*D) array, stacked frame-local means (see ``frame_means_`` (K, F, D))
    covariances_ : (K, F*D, F*D) array, block diagonal (see ``frame_covariances_`` (K, F, D, D))
    n_frames_, frame_dim_ : int
    monitor_ : Monitor
    """

    def __init__(
        self,
        n_states: int = 1,
        covariance_type: str = "full",
        reg_covar: float = 1e-6,
        n_iter: int = 100,
        tol: float = 1e-4,
        init: str = "kbins",
        params: str = "wmc",
        init_params: str = "wmc",
        n_init: int = 1,
        random_state: int | None = None,
    ) -> None:
        super().__init__(
            n_states=n_states,
            covariance_type=covariance_type,
            reg_covar=reg_covar,
            n_iter=n_iter,
            tol=tol,
            init=init,
            params=params,
            init_params=init_params,
            random_state=random_state,
        )
        self.n_init = n_init

    _core_class = GaussianMixture
    _fitted_attributes = (*GaussianMixture._fitted_attributes, "n_frames_", "frame_dim_")

    def score_samples(self, X: np.ndarray, frames) -> np.ndarray:
        """Log-likelihood of each sample of one demonstration, shape (T,)."""
        self._check_is_fitted()
        return super().score_samples(self._stack([X], [frames], fitted=True)[0])

    def predict_proba(self, X: np.ndarray, frames) -> np.ndarray:
        """Responsibilities of the components for each sample of one demonstration, (T, K)."""
        self._check_is_fitted()
        return GaussianMixture.predict_proba(self, self._stack([X], [frames], fitted=True)[0])

    def predict(self, X: np.ndarray, frames) -> np.ndarray:
        """Most responsible component of each sample of one demonstration, (T,)."""
        return self.predict_proba(X, frames).argmax(axis=1)

    def sample(self, n_samples: int, frames, random_state=None) -> tuple[np.ndarray, np.ndarray]:
        """Draw global points for the situation ``frames``; returns ``X (n, D)`` and components."""
        n_samples = self._check_sample_size("n_samples", n_samples)
        rng = np.random.default_rng(random_state)
        labels = rng.choice(self.n_states, size=n_samples, p=self.weights_)
        return self._global_sample(labels, frames, rng), labels


@register
class TPHSMM(_TaskParameterized, HSMM):
    """Task-parameterized hidden semi-Markov model with reliability weights (WTP-HSMM).

    Parameters
    ----------
    n_states : int
    covariance_type : {"full", "diag"}
        Structure of each frame's covariance block.
    reg_covar : float
        Added to the diagonal of every frame covariance after each M-step.
        Absolute; a floor relative to the data's variance keeps covariances positive definite.
    n_iter, tol : int, float
        Baum-Welch iteration cap and tolerance (see :class:`~netlfd.models.GaussianHMM` for what is
        monitored with time-varying weights).
    init : {"kbins", "kmeans", "random"}
        Initial assignment: equal time segments of each demonstration (default), k-means or random
        samples on the stacked frame coordinates.
    params, init_params : str
        As :class:`~netlfd.models.GaussianHMM` (``s``, ``t``, ``m``, ``c``).
    topology : {"full", "left-right"}
    min_duration_std, max_duration : float, int or None
        As :class:`~netlfd.models.HSMM` (samples).
    n_init : int
        Restarts with independent seeds; the best last E-step objective wins.
    random_state : int or None

    Attributes
    ----------
    startprob_, transmat_, duration_means_, duration_stds_, max_duration_ : as HSMM
    means_ : (K, F*D) array, stacked frame-local means (see ``frame_means_`` (K, F, D))
    covariances_ : (K, F*D, F*D) array, block diagonal (see ``frame_covariances_``)
    n_frames_, frame_dim_ : int
    monitor_ : Monitor
    """

    def __init__(
        self,
        n_states: int = 1,
        covariance_type: str = "full",
        reg_covar: float = 1e-6,
        n_iter: int = 100,
        tol: float = 1e-4,
        init: str = "kbins",
        params: str = "stmc",
        init_params: str = "stmc",
        topology: str = "full",
        min_duration_std: float = 1.0,
        max_duration: int | None = None,
        n_init: int = 1,
        random_state: int | None = None,
    ) -> None:
        super().__init__(
            n_states=n_states,
            covariance_type=covariance_type,
            reg_covar=reg_covar,
            n_iter=n_iter,
            tol=tol,
            init=init,
            params=params,
            init_params=init_params,
            topology=topology,
            min_duration_std=min_duration_std,
            max_duration=max_duration,
            random_state=random_state,
        )
        self.n_init = n_init

    _core_class = HSMM
    _fitted_attributes = (*HSMM._fitted_attributes, "n_frames_", "frame_dim_")

    def forward_variable(
        self, X: np.ndarray | None = None, frames=None, n_steps: int | None = None
    ) -> np.ndarray:
        """State activations ``(T, K)``; without ``X`` the model's own state prediction over n_steps.

        Parameters
        ----------
        X : (T, D) array, optional
            A demonstration in global coordinates (needs ``frames``).
        frames : sequence of F Frame, optional
            Its task frames.
        n_steps : int, optional
            Horizon when ``X`` is not given.
        """
        self._check_is_fitted()
        if X is None:
            return super().forward_variable(n_steps=n_steps)
        if frames is None:
            raise ValueError("forward_variable with observations needs their frames")
        return super().forward_variable(self._stack([X], [frames], fitted=True)[0])

    def predict_proba(self, X: np.ndarray, frames) -> np.ndarray:
        """Filtered state activations of one demonstration, (T, K)."""
        return self.forward_variable(X, frames)

    def predict(self, X: np.ndarray, frames) -> np.ndarray:
        """Most likely segmentation (explicit-duration Viterbi) of one demonstration, (T,)."""
        self._check_is_fitted()
        return super().predict(self._stack([X], [frames], fitted=True)[0])

    def sample(self, n_steps: int, frames, random_state=None) -> tuple[np.ndarray, np.ndarray]:
        """Draw a global trajectory ``(n_steps, D)`` for ``frames`` and its states ``(n_steps,)``."""
        rng = np.random.default_rng(random_state)
        states = self.sample_states(n_steps, rng)
        return self._global_sample(states, frames, rng), states
