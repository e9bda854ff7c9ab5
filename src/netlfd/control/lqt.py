"""Linear quadratic tracking (LQT) for an integrator chain.

The system is a chain of ``order`` integrators per Cartesian dimension, discretised exactly with
step ``dt``; the state is stacked by derivative, ``x = [p (n), p' (n), ..., p^(order-1) (n)]``, and
the control ``u (n,)`` is the ``order``-th derivative (an acceleration for the default double
integrator). For targets ``mu_t`` with precisions ``Q_t`` the solver minimises

``sum_{t=0}^{T-1} (x_t - mu_t)^T Q_t (x_t - mu_t) + sum_{t=0}^{T-2} u_t^T R u_t``

subject to ``x_{t+1} = A x_t + B u_t`` and a given ``x_0``. Two solvers give the same optimum:
a backward Riccati recursion (O(T), numba kernel) and the condensed batch least-squares solution
(dense, O(T^2) memory, O(T^3) time; for checking and small problems).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["BATCH_MEMORY_BUDGET", "LQT", "LQTTracker", "batch_memory", "integrator_chain"]

# Largest working memory (bytes) the dense batch solver may ask for; the Riccati solver needs O(T d^2).
BATCH_MEMORY_BUDGET = 512 * 2**20


def batch_memory(n_steps: int, state_dim: int, n_controls: int) -> int:
    """Bytes of the dense arrays of the batch solver: ``Su`` and ``Q Su`` (T d x (T-1) n each) and the
    Hessian ((T-1) n squared), float64."""
    rows, cols = n_steps * state_dim, (n_steps - 1) * n_controls
    return 8 * (2 * rows * cols + cols * cols)


def integrator_chain(dt: float, n_dims: int, order: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``n_dims`` chains of ``order`` integrators.

    Parameters
    ----------
    dt : float
        Sampling period in s.
    n_dims : int
        Number of Cartesian dimensions ``n``.
    order : int
        Number of integrators per dimension (2: double integrator, control = acceleration).

    Returns
    -------
    A : ndarray, shape (n * order, n * order)
        State transition, ``A[i-block, j-block] = dt^(j-i) / (j-i)!`` for ``j >= i``.
    B : ndarray, shape (n * order, n)
        Control matrix, ``B[i-block] = dt^(order-i) / (order-i)!``.
    """
    if not dt > 0 or not math.isfinite(dt):
        raise ValueError(f"dt must be a positive finite time step in s, got {dt!r}")
    if n_dims < 1 or order < 1:
        raise ValueError(f"n_dims and order must be >= 1, got n_dims={n_dims}, order={order}")
    eye = np.eye(n_dims)
    A1 = np.zeros((order, order))
    B1 = np.zeros((order, 1))
    for i in range(order):
        for j in range(i, order):
            A1[i, j] = dt ** (j - i) / math.factorial(j - i)
        B1[i, 0] = dt ** (order - i) / math.factorial(order - i)
    return np.kron(A1, eye), np.kron(B1, eye)


@njit(cache=True)
def _riccati_backward(A, B, R, Q, Qmu):  # pragma: no cover - compiled
    """Backward pass: gains ``K (T-1, n, d)`` and affine terms ``k (T-1, n)``.

    Value function ``V_t(x) = x^T P_t x - 2 x^T p_t + c``; the control at step t uses
    ``P_{t+1}, p_{t+1}`` (the value of the state it leads to), which is where the
    classic feedforward index error (``p_t`` instead of ``p_{t+1}``) is avoided.
    """
    T, d, _ = Q.shape
    n = B.shape[1]
    K = np.zeros((T - 1, n, d))
    k = np.zeros((T - 1, n))
    P = Q[T - 1].copy()
    p = Qmu[T - 1].copy()
    At = A.T.copy()
    Bt = B.T.copy()
    for t in range(T - 2, -1, -1):
        BtP = Bt @ P
        S = R + BtP @ B
        rhs = np.empty((n, d + 1))
        rhs[:, :d] = BtP @ A
        rhs[:, d] = Bt @ p
        sol = np.linalg.solve(S, rhs)
        Kt = np.ascontiguousarray(sol[:, :d])
        K[t] = Kt
        k[t] = sol[:, d]
        Acl = A - B @ Kt
        P = Q[t] + At @ P @ Acl
        P = 0.5 * (P + P.T)
        p = Qmu[t] + Acl.T @ p
    return K, k


@njit(cache=True)
def _rollout(A, B, K, k, x0):  # pragma: no cover - compiled
    T = K.shape[0] + 1
    d = A.shape[0]
    n = B.shape[1]
    X = np.empty((T, d))
    U = np.empty((T - 1, n))
    X[0] = x0
    for t in range(T - 1):
        U[t] = k[t] - K[t] @ X[t]
        X[t + 1] = A @ X[t] + B @ U[t]
    return X, U


class LQT:
    """Linear quadratic tracking of a Gaussian target sequence by an integrator chain.

    Parameters
    ----------
    dt : float
        Sampling period in s.
    n_dims : int
        Number of Cartesian dimensions ``n`` (e.g. 2 or 3 for positions).
    order : int, default 2
        Integrators per dimension; the state has ``d = n_dims * order`` entries (position,
        velocity, ...), the control is the ``order``-th derivative.
    control_cost : float or array_like of shape (n, n), default 1e-2
        ``R``: a scalar gives ``R = control_cost * I``; must be symmetric positive definite.
        Larger values give smoother (lower acceleration) trajectories.

    Attributes
    ----------
    A_ : ndarray, shape (d, d)
    B_ : ndarray, shape (d, n)
    R_ : ndarray, shape (n, n)
    gains_ : ndarray, shape (T-1, n, d)
        Feedback gains ``K_t`` of the last Riccati solve: ``u_t = -K_t x_t + feedforward_[t]``.
    feedforward_ : ndarray, shape (T-1, n)
        Feedforward terms ``k_t`` of the last Riccati solve.
    states_ : ndarray, shape (T, d)
    controls_ : ndarray, shape (T-1, n)
    """

    def __init__(
        self,
        dt: float,
        n_dims: int,
        order: int = 2,
        control_cost: float | np.ndarray = 1e-2,
    ) -> None:
        self.dt = dt
        self.n_dims = n_dims
        self.order = order
        self.control_cost = control_cost
        self.A_, self.B_ = integrator_chain(dt, n_dims, order)
        self.R_ = self._control_matrix()

    @property
    def state_dim(self) -> int:
        """Number of state entries ``d = n_dims * order``."""
        return self.n_dims * self.order

    def _control_matrix(self) -> np.ndarray:
        R = np.asarray(self.control_cost, dtype=float)
        n = self.n_dims
        if R.ndim == 0:
            R = R * np.eye(n)
        if R.shape != (n, n):
            raise ValueError(f"control_cost must be a scalar or ({n}, {n}), got shape {R.shape}")
        if not np.all(np.isfinite(R)) or not np.allclose(R, R.T):
            raise ValueError("control_cost must be a finite symmetric matrix")
        if np.linalg.eigvalsh(R).min() <= 0:
            raise ValueError("control_cost must be positive definite")
        return R

    def _targets(self, means, precisions) -> tuple[np.ndarray, np.ndarray]:
        """Validate targets and pad them to the full state with zero precision."""
        mu = np.asarray(means, dtype=float)
        Q = np.asarray(precisions, dtype=float)
        d = self.state_dim
        if mu.ndim != 2 or mu.shape[0] < 2:
            raise ValueError(f"means must have shape (T, k) with T >= 2, got {mu.shape}")
        T, m = mu.shape
        if m > d or m % self.n_dims:
            raise ValueError(f"means have {m} columns; expected a multiple of n_dims={self.n_dims} up to {d}")
        if Q.ndim == 2:
            Q = np.broadcast_to(Q, (T, *Q.shape))
        if Q.shape != (T, m, m):
            raise ValueError(f"precisions must have shape ({T}, {m}, {m}) or ({m}, {m}), got {Q.shape}")
        for name, arr in (("means", mu), ("precisions", Q)):
            bad = np.flatnonzero(~np.isfinite(arr.reshape(T, -1)).all(axis=1))
            if bad.size:
                raise ValueError(f"{name} contain NaN or inf at time step {bad[0]}")
        scale = 1.0 + np.abs(Q).max()
        if not np.allclose(Q, np.swapaxes(Q, 1, 2), atol=1e-10 * scale):
            raise ValueError("precisions must be symmetric")
        low = np.linalg.eigvalsh(0.5 * (Q + np.swapaxes(Q, 1, 2))).min(axis=1)
        if (low < -1e-10 * scale).any():
            t = int(np.flatnonzero(low < -1e-10 * scale)[0])
            raise ValueError(f"precisions must be positive semi-definite; time step {t} is not")
        mu_full = np.zeros((T, d))
        mu_full[:, :m] = mu
        Q_full = np.zeros((T, d, d))
        Q_full[:, :m, :m] = 0.5 * (Q + np.swapaxes(Q, 1, 2))
        return mu_full, Q_full

    def _initial_state(self, x0, mu: np.ndarray) -> np.ndarray:
        d = self.state_dim
        if x0 is None:
            x = np.zeros(d)
            x[: self.n_dims] = mu[0, : self.n_dims]
            return x
        x = np.asarray(x0, dtype=float).ravel()
        if x.size == self.n_dims:
            x = np.concatenate([x, np.zeros(d - self.n_dims)])
        if x.size != d or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be {self.n_dims} positions or {d} finite state entries")
        return x

    def solve(self, means, precisions, x0=None, method: str = "riccati") -> np.ndarray:
        """Optimal state trajectory tracking the targets.

        Parameters
        ----------
        means : array_like, shape (T, k)
            Targets; ``k`` is ``n_dims`` (positions only) up to ``n_dims * order`` (positions,
            velocities, ...). Untargeted derivatives get zero precision.
        precisions : array_like, shape (T, k, k) or (k, k)
            Symmetric positive semi-definite tracking weights (inverse covariances).
        x0 : array_like, shape (d,) or (n_dims,), optional
            Initial state; positions only means zero initial derivatives. Default: the first target
            position at rest.
        method : {"riccati", "batch"}
            ``"riccati"``: O(T) backward recursion, also stores ``gains_`` and ``feedforward_``;
            ``"batch"``: condensed least squares over all controls (dense, for checking; refused when
            its arrays would exceed ``BATCH_MEMORY_BUDGET``, 512 MiB: about T = 1200 for n_dims = 3).

        Returns
        -------
        states : ndarray, shape (T, n_dims * order)
        """
        mu, Q = self._targets(means, precisions)
        x = self._initial_state(x0, mu)
        if method == "riccati":
            Qmu = np.einsum("tij,tj->ti", Q, mu)
            K, k = _riccati_backward(self.A_, self.B_, self.R_, Q, Qmu)
            X, U = _rollout(self.A_, self.B_, K, k, x)
            self.gains_, self.feedforward_ = K, k
        elif method == "batch":
            X, U = self._batch(mu, Q, x)
        else:
            raise ValueError(f"method must be 'riccati' or 'batch', got {method!r}")
        self.states_, self.controls_ = X, U
        return X

    def _batch(self, mu: np.ndarray, Q: np.ndarray, x0: np.ndarray):
        """Condensed least squares.

        ``X = Sx x0 + Su U`` and ``U* = (Su^T Q Su + R)^-1 Su^T Q (mu - Sx x0)``.
        """
        A, B = self.A_, self.B_
        T, d = mu.shape
        n = B.shape[1]
        need = batch_memory(T, d, n)
        if need > BATCH_MEMORY_BUDGET:
            raise ValueError(
                f"method='batch' for T={T} steps needs about {need / 2**30:.2f} GiB, above the budget of "
                f"{BATCH_MEMORY_BUDGET / 2**30:.2f} GiB (BATCH_MEMORY_BUDGET); use method='riccati', "
                "which gives the same optimum in O(T) memory"
            )
        powers = np.empty((T, d, d))
        powers[0] = np.eye(d)
        for t in range(1, T):
            powers[t] = A @ powers[t - 1]
        G = (powers[: T - 1] @ B).reshape((T - 1) * d, n)  # A^j B stacked, j = 0..T-2
        Su = np.zeros((T * d, (T - 1) * n))
        for s in range(T - 1):
            Su[(s + 1) * d :, s * n : (s + 1) * n] = G[: (T - 1 - s) * d]
        free = (powers @ x0).ravel()
        QSu = np.einsum("tij,tjc->tic", Q, Su.reshape(T, d, -1)).reshape(T * d, -1)
        H = Su.T @ QSu + np.kron(np.eye(T - 1), self.R_)
        g = QSu.T @ (mu.ravel() - free)
        U = np.linalg.solve(H, g).reshape(T - 1, n)
        X = (free + Su @ U.ravel()).reshape(T, d)
        return X, U

    def tracker(self) -> LQTTracker:
        """Step object applying the gains of the last Riccati solve online."""
        if not hasattr(self, "gains_"):
            raise ValueError("call solve(..., method='riccati') before tracker()")
        return LQTTracker(self.gains_, self.feedforward_)


class LQTTracker:
    """Online LQT feedback ``u_t = -K_t x_t + k_t`` (closed loop, reacts to disturbances).

    Parameters
    ----------
    gains : ndarray, shape (T-1, n, d)
    feedforward : ndarray, shape (T-1, n)
        After the horizon the last gain and feedforward term are held.
    """

    def __init__(self, gains: np.ndarray, feedforward: np.ndarray) -> None:
        self.gains = np.asarray(gains, dtype=float)
        self.feedforward = np.asarray(feedforward, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Restart at time step 0."""
        self.t_ = 0

    def step(self, state: np.ndarray) -> np.ndarray:
        """Control ``u (n,)`` (highest derivative, e.g. m/s^2) for ``state (d,)``."""
        x = np.asarray(state, dtype=float)
        t = min(self.t_, len(self.gains) - 1)
        self.t_ += 1
        return self.feedforward[t] - self.gains[t] @ x
