"""The key-point HMM of oHMM-PA (Sec. III-C): states = key points, means fixed, the rest by Baum-Welch.

Initial parameters, before Baum-Welch updates covariances, transitions and priors (``params="stc"``
of the core's :class:`~netlfd.models.GaussianHMM`):

- means: the key points, never updated;
- covariances: of the samples whose nearest key point (normalised distance, Eq. 2) is that state,
  around the key point, plus ``covar_floor`` times each variable's overall variance (a state with
  few samples would otherwise be singular);
- transitions: the "HMM tree": every demonstration's key points in time order form a left-to-right
  chain from the common first state to its final state (``chain="own"``), or the chain of the key
  points nearest to its samples in time order (``chain="nearest"``, which lets demonstrations share
  states); the self-transition of each state matches the demonstration's mean dwell time per state;
  final states are absorbing;
- priors: all mass on the first state (every demonstration starts at the bottleneck pose).

Zero transitions stay zero under Baum-Welch, so the tree's structure is kept and its probabilities
learned. Baum-Welch runs on the demonstrations normalised by l_norm (Eq. 2): Gaussians map exactly
back to the original units, and ``reg_covar`` then acts relative to each variable's range (m, rad
and N differ by orders of magnitude; an absolute regulariser would swamp positions or vanish on
forces).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from netlfd.models import GaussianHMM
from netlfd.online.keypoints import KeyPoints, extract_keypoints

__all__ = ["KeyPointHMM", "initial_transitions", "initial_covariances", "nearest_keypoints"]


def nearest_keypoints(keypoints: KeyPoints, x: np.ndarray) -> np.ndarray:
    """Index of the nearest key point (normalised Euclidean distance) of each sample, shape (T,)."""
    z = np.asarray(x, dtype=np.float64) / keypoints.scale
    k = keypoints.points / keypoints.scale
    d2 = (z**2).sum(axis=1)[:, None] - 2.0 * z @ k.T + (k**2).sum(axis=1)[None, :]
    return np.argmin(d2, axis=1)


def _chain(keypoints: KeyPoints, demo: np.ndarray, m: int, how: str) -> np.ndarray:
    if how == "own":
        return keypoints.chain(m)
    labels = nearest_keypoints(keypoints, demo)
    labels[0] = 0
    labels[-1] = keypoints.final_states[m]
    # a demonstration passing near another one's final state does not end there
    finals = set(keypoints.final_states.tolist())
    labels[:-1] = np.where(np.isin(labels[:-1], list(finals)), -1, labels[:-1])
    labels = labels[labels >= 0]
    keep = np.concatenate([[True], labels[1:] != labels[:-1]])
    return labels[keep]


def initial_transitions(
    keypoints: KeyPoints, demos: Sequence[np.ndarray], chain: Literal["own", "nearest"] = "own"
) -> tuple[np.ndarray, np.ndarray]:
    """Initial transition matrix of the HMM tree and the initial state distribution.

    Parameters
    ----------
    keypoints : KeyPoints
    demos : sequence of ndarray, each shape (T_m, D)
        The demonstrations the key points came from, in the same order.
    chain : {"own", "nearest"}
        Which key points form demonstration m's chain (see the module docstring).

    Returns
    -------
    transmat : ndarray, shape (N, N)
        Rows sum to 1; counts of the chains' steps plus self-transitions for the mean dwell time.
    startprob : ndarray, shape (N,)
        One-hot on state 0.
    """
    if chain not in ("own", "nearest"):
        raise ValueError(f"chain must be 'own' or 'nearest', got {chain!r}")
    n = keypoints.n_points
    if len(demos) != keypoints.n_demos:
        raise ValueError(f"{len(demos)} demonstrations given for key points of {keypoints.n_demos}")
    counts = np.zeros((n, n))
    for m, demo in enumerate(demos):
        states = _chain(keypoints, demo, m, chain)
        if len(states) > len(demo):
            raise ValueError(f"demonstration {m} is shorter than its chain of {len(states)} states")
        stays = max(len(demo) / len(states) - 1.0, 0.0)  # mean dwell per state minus the step out
        for a, b in zip(states[:-1], states[1:], strict=True):
            counts[a, b] += 1.0
            counts[a, a] += stays
    finals = keypoints.final_states
    counts[finals] = 0.0
    counts[finals, finals] = 1.0
    empty = counts.sum(axis=1) <= 0  # a state on no chain (possible with chain="nearest")
    counts[empty, np.flatnonzero(empty)] = 1.0
    transmat = counts / counts.sum(axis=1, keepdims=True)
    startprob = np.zeros(n)
    startprob[0] = 1.0
    return transmat, startprob


def initial_covariances(
    keypoints: KeyPoints,
    demos: Sequence[np.ndarray],
    covar_floor: float = 1e-2,
    min_variance: float = 1e-12,
) -> np.ndarray:
    """Covariances of the samples nearest to each key point, around the key point.

    Returns
    -------
    ndarray, shape (N, D, D)
        Sample covariance about the (fixed) mean plus ``covar_floor`` times the overall per-variable
        variance on the diagonal, at least ``min_variance``.
    """
    x = np.concatenate([np.asarray(d, dtype=np.float64) for d in demos])
    labels = nearest_keypoints(keypoints, x)
    floor = np.maximum(covar_floor * x.var(axis=0), min_variance)
    n, dim = keypoints.points.shape
    covs = np.empty((n, dim, dim))
    for k in range(n):
        diff = x[labels == k] - keypoints.points[k]
        scatter = diff.T @ diff / len(diff) if len(diff) else np.zeros((dim, dim))
        covs[k] = scatter + np.diag(floor)
    return covs


class KeyPointHMM:
    """Key points (Eq. 1-4) as fixed state means of a Gaussian HMM trained by Baum-Welch.

    Parameters
    ----------
    angle_deg, min_distance : float
        Key point extraction (theta and Delta_min of Eq. 3-4).
    chain : {"own", "nearest"}
        Initial transition chains (see module docstring).
    n_iter, tol, reg_covar : int, float, float
        Baum-Welch settings of the core's GaussianHMM.
    covar_floor : float
        Share of each variable's overall variance added to the initial covariances.
    random_state : int or None

    Attributes
    ----------
    keypoints_ : KeyPoints
    hmm_ : GaussianHMM
        The trained model (``params="stc"``), in normalised units (data divided by
        ``keypoints_.scale``).
    means_, covariances_, transmat_, startprob_ : ndarray
        The parameters in original units, shapes (N, D), (N, D, D), (N, N), (N,).
    final_states_ : ndarray of int, shape (L,)
    n_demos_ : int
    """

    def __init__(
        self,
        angle_deg: float = 45.0,
        min_distance: float = 0.3,
        chain: Literal["own", "nearest"] = "own",
        n_iter: int = 20,
        tol: float = 1e-4,
        reg_covar: float = 1e-6,
        covar_floor: float = 1e-2,
        random_state: int | None = 0,
    ) -> None:
        self.angle_deg = angle_deg
        self.min_distance = min_distance
        self.chain = chain
        self.n_iter = n_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.covar_floor = covar_floor
        self.random_state = random_state

    def fit(self, demos: Sequence[np.ndarray], keypoints: KeyPoints | None = None) -> KeyPointHMM:
        """Extract key points (unless given) and train the HMM on the demonstrations.

        Parameters
        ----------
        demos : sequence of ndarray, each shape (T_m, D)
        keypoints : KeyPoints, optional
            Key points of ``demos`` computed beforehand.
        """
        demos = [np.asarray(d, dtype=np.float64) for d in demos]
        kp = extract_keypoints(demos, self.angle_deg, self.min_distance) if keypoints is None else keypoints
        transmat, startprob = initial_transitions(kp, demos, self.chain)
        scale = kp.scale
        normed = [d / scale for d in demos]
        hmm = GaussianHMM(
            n_states=kp.n_points,
            covariance_type="full",
            reg_covar=self.reg_covar,
            n_iter=self.n_iter,
            tol=self.tol,
            params="stc",
            init_params="",
            random_state=self.random_state,
        )
        hmm.means_ = kp.points / scale
        hmm.covariances_ = initial_covariances(
            kp, demos, self.covar_floor, self.reg_covar * scale**2
        ) / np.outer(scale, scale)
        hmm.transmat_ = transmat
        hmm.startprob_ = startprob
        hmm.fit(normed)
        self.keypoints_ = kp
        self.hmm_ = hmm
        self.covariances_ = hmm.covariances_ * np.outer(scale, scale)
        self.final_states_ = kp.final_states
        self.n_demos_ = kp.n_demos
        return self

    @property
    def means_(self) -> np.ndarray:
        return self.keypoints_.points

    @property
    def transmat_(self) -> np.ndarray:
        return self.hmm_.transmat_

    @property
    def startprob_(self) -> np.ndarray:
        return self.hmm_.startprob_

    @property
    def n_states_(self) -> int:
        return int(self.keypoints_.n_points)
