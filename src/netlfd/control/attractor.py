"""Virtual attractor (NetLfD Eq. 12) and per-state stiffness estimation.

A demonstration is read as a mass-spring-damper pulled towards a moving attractor ``y_t``:
``M x''_t = K^P (y_t - x_t) - K^V x'_t + f^e_t``, hence
``y_t = x_t + (K^P)^{-1} (K^V x'_t + M x''_t - f^e_t)`` (Eq. 12, unit mass in the paper).

Conversely, once a model gives one attractor point per state (its mean ``mu_i``), the stiffness
of state i is the SPD matrix that best explains the demonstrations with that constant attractor:
``min_K sum_t w_t || K (mu_i - x_t) - (M x''_t + K^V x'_t - f^e_t) ||^2`` with
``k_min I <= K <= k_max I`` (what the device can render).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_sylvester

from netlfd.control._gains import gain_matrix

__all__ = ["derivatives", "estimate_state_stiffness", "estimate_stiffness", "virtual_attractor"]


def derivatives(positions: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration by second-order central differences.

    Parameters
    ----------
    positions : ndarray, shape (T, D)
        Positions in m, sampled every ``dt`` s (T >= 3).
    dt : float
        Sampling period in s.

    Returns
    -------
    velocities : ndarray, shape (T, D), m/s
    accelerations : ndarray, shape (T, D), m/s^2
    """
    x = _series(positions, "positions")
    if x.shape[0] < 3:
        raise ValueError(f"positions need at least 3 samples for derivatives, got {x.shape[0]}")
    v = np.gradient(x, dt, axis=0, edge_order=2)
    return v, np.gradient(v, dt, axis=0, edge_order=2)


def _series(arr, name: str, dim: int | None = None, length: int | None = None) -> np.ndarray:
    x = np.asarray(arr, dtype=float)
    if x.ndim != 2:
        raise ValueError(f"{name} must have shape (T, D), got {x.shape}")
    if dim is not None and x.shape[1] != dim:
        raise ValueError(f"{name} have {x.shape[1]} columns, expected {dim}")
    if length is not None and x.shape[0] != length:
        raise ValueError(f"{name} have {x.shape[0]} samples, expected {length}")
    bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
    if bad.size:
        raise ValueError(f"{name} contain NaN or inf at sample {bad[0]}")
    return x


def _drive(velocities, accelerations, forces, damping, mass, T: int, D: int) -> np.ndarray:
    """``M x'' + K^V x' - f^e`` per sample, shape (T, D)."""
    v = _series(velocities, "velocities", D, T)
    a = _series(accelerations, "accelerations", D, T)
    f = np.zeros((T, D)) if forces is None else _series(forces, "forces", D, T)
    Kv = gain_matrix(damping, D, "damping")
    M = gain_matrix(mass, D, "mass")
    return a @ M.T + v @ Kv.T - f


def virtual_attractor(
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray | None,
    stiffness,
    damping,
    mass=1.0,
) -> np.ndarray:
    """Attractor trajectory of Eq. 12, ``y_t = x_t + K_P^{-1}(K_V x'_t + M x''_t - f_t)``.

    Parameters
    ----------
    positions, velocities, accelerations : ndarray, shape (T, D)
        End-effector state in m, m/s, m/s^2.
    forces : ndarray, shape (T, D) or None
        Environment force on the end effector in N (measured or estimated); None means free motion.
    stiffness : float, (D,), (D, D) or ndarray (T, D, D)
        ``K^P`` in N/m, symmetric positive definite (constant or per sample).
    damping : float, (D,) or (D, D)
        ``K^V`` in N s/m.
    mass : float, (D,) or (D, D), default 1.0
        Inertia in kg; 1 reproduces the paper's mass-normalised form.

    Returns
    -------
    attractor : ndarray, shape (T, D), m
    """
    x = _series(positions, "positions")
    T, D = x.shape
    z = _drive(velocities, accelerations, forces, damping, mass, T, D)
    K = np.asarray(stiffness, dtype=float)
    if K.ndim == 3:
        if K.shape != (T, D, D) or not np.all(np.isfinite(K)):
            raise ValueError(f"time-varying stiffness must be a finite ({T}, {D}, {D}) array")
        if np.linalg.eigvalsh(0.5 * (K + np.swapaxes(K, 1, 2))).min() <= 0:
            raise ValueError("stiffness must be positive definite at every sample")
        return x + np.linalg.solve(K, z[..., None])[..., 0]
    K = gain_matrix(K, D, "stiffness")
    if np.linalg.eigvalsh(K).min() <= 0:
        raise ValueError("stiffness must be positive definite")
    return x + np.linalg.solve(K, z.T).T


def _project_spd(K: np.ndarray, k_min: float, k_max: float) -> np.ndarray:
    """Nearest (Frobenius) symmetric matrix with eigenvalues in ``[k_min, k_max]``."""
    w, V = np.linalg.eigh(0.5 * (K + K.T))
    return (V * np.clip(w, k_min, k_max)) @ V.T


def _fit_spd(C: np.ndarray, M: np.ndarray, k_min: float, k_max: float, n_iter: int) -> np.ndarray:
    """Minimise ``tr(K C K) - 2 tr(K M^T)`` over symmetric K with eigenvalues in the bounds.

    The unconstrained symmetric optimum solves ``K C + C K = M + M^T``; when it leaves the bounds
    the convex constrained problem is solved by accelerated projected gradient.
    """
    rhs = M + M.T
    K = solve_sylvester(C, C, rhs)
    K = 0.5 * (K + K.T)
    w = np.linalg.eigvalsh(K)
    if w.min() >= k_min and w.max() <= k_max:
        return K
    step = 1.0 / (2.0 * np.linalg.eigvalsh(C).max())
    K = _project_spd(K, k_min, k_max)
    Y, t = K, 1.0
    for _ in range(n_iter):
        K_next = _project_spd(Y - step * (Y @ C + C @ Y - rhs), k_min, k_max)
        t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        Y = K_next + ((t - 1.0) / t_next) * (K_next - K)
        if np.abs(K_next - K).max() <= 1e-12 * (1.0 + np.abs(K).max()):
            return K_next
        K, t = K_next, t_next
    return K


def estimate_stiffness(
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray | None,
    targets: np.ndarray,
    damping,
    mass=1.0,
    weights: np.ndarray | None = None,
    bounds: tuple[float, float] = (1.0, 2000.0),
    n_iter: int = 2000,
) -> np.ndarray:
    """SPD stiffness explaining the motion as a spring towards ``targets``.

    Minimises ``sum_t w_t || K (targets_t - x_t) - (M x''_t + K^V x'_t - f_t) ||^2`` over symmetric
    ``K`` with eigenvalues in ``bounds``.

    Parameters
    ----------
    positions, velocities, accelerations : ndarray, shape (T, D)
        In m, m/s, m/s^2.
    forces : ndarray, shape (T, D) or None
        Environment force on the end effector in N.
    targets : ndarray, shape (T, D) or (D,)
        Attractor point per sample (a state mean) in m.
    damping : float, (D,) or (D, D)
        ``K^V`` in N s/m used when the demonstrations' attractors were formed.
    mass : float, (D,) or (D, D)
        Inertia in kg (1: mass-normalised).
    weights : ndarray, shape (T,), optional
        Non-negative sample weights (state responsibilities times demonstration weights).
    bounds : (float, float)
        Eigenvalue bounds ``(k_min, k_max)`` in N/m, ``0 < k_min <= k_max``.
    n_iter : int
        Iterations of the projected gradient when the bounds are active.

    Returns
    -------
    stiffness : ndarray, shape (D, D), N/m
    """
    x = _series(positions, "positions")
    T, D = x.shape
    y = np.broadcast_to(np.asarray(targets, dtype=float), (T, D))
    y = _series(y, "targets", D, T)
    z = _drive(velocities, accelerations, forces, damping, mass, T, D)
    w = _weights(weights, T)
    C, M = _moments(y - x, z, w)
    return _solve_state(C, M, bounds, n_iter, "the samples")


def _weights(weights, T: int) -> np.ndarray:
    if weights is None:
        return np.ones(T)
    w = np.asarray(weights, dtype=float)
    if w.shape != (T,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights must be {T} finite non-negative values")
    return w


def _moments(E: np.ndarray, Z: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``C = sum w e e^T`` and ``M = sum w z e^T``."""
    return (E * w[:, None]).T @ E, (Z * w[:, None]).T @ E


def _solve_state(C, M, bounds, n_iter: int, what: str) -> np.ndarray:
    k_min, k_max = float(bounds[0]), float(bounds[1])
    if not 0 < k_min <= k_max < np.inf:
        raise ValueError(f"bounds must satisfy 0 < k_min <= k_max < inf, got {bounds}")
    w = np.linalg.eigvalsh(C)
    if w.max() <= 0 or w.min() <= 1e-12 * w.max():
        raise ValueError(
            f"{what} do not excite every direction (displacement moment matrix eigenvalues {w}); "
            "the stiffness is not identifiable"
        )
    return _fit_spd(C, M, k_min, k_max, n_iter)


def estimate_state_stiffness(
    positions: list[np.ndarray],
    velocities: list[np.ndarray],
    accelerations: list[np.ndarray],
    forces: list[np.ndarray] | None,
    activations: list[np.ndarray],
    means: np.ndarray,
    damping,
    mass=1.0,
    sample_weight=None,
    bounds: tuple[float, float] = (1.0, 2000.0),
    n_iter: int = 2000,
) -> np.ndarray:
    """Stiffness per model state, the state means acting as constant attractors.

    Parameters
    ----------
    positions, velocities, accelerations : list of ndarray, shape (T_m, D)
        One entry per demonstration, in m, m/s, m/s^2.
    forces : list of ndarray, shape (T_m, D), or None
        Environment forces in N.
    activations : list of ndarray, shape (T_m,) int or (T_m, K)
        Most likely state per sample (e.g. Viterbi) or state responsibilities.
    means : ndarray (K, D), or list of ndarray (K, D) or (T_m, K, D)
        Attractor point of each state in m (the position part of the state means): shared by all
        demonstrations, or per demonstration (a task-parameterized model's global means in that
        demonstration's frames, time-varying for moving frames).
    damping : float, (D,) or (D, D)
        ``K^V`` in N s/m.
    mass : float, (D,) or (D, D)
        Inertia in kg.
    sample_weight : None, list of float or list of ndarray (T_m,)
        Demonstration (or per-sample) reliability weights, multiplied into the activations.
    bounds : (float, float)
        Eigenvalue bounds in N/m.
    n_iter : int
        Projected-gradient iterations when the bounds are active.

    Returns
    -------
    stiffness : ndarray, shape (K, D, D), N/m; each symmetric with eigenvalues in ``bounds``.
    """
    n_demos = len(positions)
    shared = isinstance(means, np.ndarray) and means.ndim == 2
    per_demo = [np.asarray(means, dtype=float)] * n_demos if shared else list(means)
    if len(per_demo) != n_demos:
        raise ValueError(f"means has {len(per_demo)} demonstrations, positions has {n_demos}")
    K, D = per_demo[0].shape[-2:]
    lists = {"velocities": velocities, "accelerations": accelerations, "activations": activations}
    if forces is not None:
        lists["forces"] = forces
    for name, seq in lists.items():
        if len(seq) != n_demos:
            raise ValueError(f"{name} has {len(seq)} demonstrations, positions has {n_demos}")
    C = np.zeros((K, D, D))
    M = np.zeros((K, D, D))
    for m in range(n_demos):
        try:
            x = _series(positions[m], "positions", D)
            T = x.shape[0]
            z = _drive(
                velocities[m],
                accelerations[m],
                None if forces is None else forces[m],
                damping,
                mass,
                T,
                D,
            )
            h = _activations(activations[m], T, K)
            mu = _demo_means(per_demo[m], T, K, D)
            w_demo = np.ones(T) if sample_weight is None else _demo_weight(sample_weight[m], T)
        except ValueError as err:
            raise ValueError(f"demonstration {m}: {err}") from None
        h = h * w_demo[:, None]
        for i in range(K):
            Ci, Mi = _moments(mu[:, i] - x, z, h[:, i])
            C[i] += Ci
            M[i] += Mi
    return np.stack([_solve_state(C[i], M[i], bounds, n_iter, f"state {i}") for i in range(K)])


def _demo_means(means: np.ndarray, T: int, K: int, D: int) -> np.ndarray:
    """State means of one demonstration as ``(T, K, D)``."""
    mu = np.asarray(means, dtype=float)
    if mu.shape not in ((K, D), (T, K, D)) or not np.all(np.isfinite(mu)):
        raise ValueError(f"means must be finite with shape ({K}, {D}) or ({T}, {K}, {D}), got {mu.shape}")
    return np.broadcast_to(mu, (T, K, D))


def _activations(h, T: int, K: int) -> np.ndarray:
    a = np.asarray(h)
    if a.ndim == 1:
        if a.shape != (T,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"state labels must be {T} integers")
        if a.min() < 0 or a.max() >= K:
            raise ValueError(f"state labels must lie in [0, {K}), got range [{a.min()}, {a.max()}]")
        return np.eye(K)[a]
    a = a.astype(float)
    if a.shape != (T, K) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"activations must be {T} labels or a finite non-negative ({T}, {K}) array")
    return a


def _demo_weight(w, T: int) -> np.ndarray:
    arr = np.asarray(w, dtype=float)
    if arr.ndim == 0:
        arr = np.full(T, float(arr))
    if arr.shape != (T,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"sample_weight must be a non-negative scalar or {T} values")
    return arr
