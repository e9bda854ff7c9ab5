"""Variable impedance command of NetLfD Eq. 13 for attractor-based reproduction.

``F_t = K^P_{z*_t} (y*_t - x_t) - K^V_t x'_t``: the stiffness of the most likely model state
``z*_t`` pulls the end effector to the LQT attractor trajectory ``y*_t``, the damping dissipates.
Eq. 13 prints ``+ K^V x'``; with a positive semi-definite damping matrix (as in Eq. 12, where the
same ``K^V`` enters with the opposite sign to the acceleration) the dissipative term is
``- K^V x'``, which is what is implemented.
"""

from __future__ import annotations

import numpy as np

from netlfd.control._gains import critical_damping, gain_matrix
from netlfd.control._observation import channel

__all__ = ["VariableImpedanceController"]


class VariableImpedanceController:
    """Step object for Eq. 13 at a fixed control rate.

    Parameters
    ----------
    stiffness : ndarray, shape (K, D, D)
        Per-state stiffness ``K^P_i`` in N/m (e.g. from ``estimate_state_stiffness``).
    damping : "critical", float, (D,) or (D, D)
        ``K^V`` in N s/m; ``"critical"`` uses ``2 sqrt(m K^P_i)`` per state, so the damping
        follows the stiffness in time.
    mass : float, (D,) or (D, D), default 1.0
        Inertia in kg, only used for ``damping="critical"``.

    Attributes
    ----------
    t_ : int
        Index of the next step; after the end of the plan the last sample is held.
    """

    def __init__(self, stiffness: np.ndarray, damping="critical", mass=1.0) -> None:
        self.stiffness = stiffness
        self.damping = damping
        self.mass = mass
        K = np.asarray(stiffness, dtype=float)
        if K.ndim != 3 or K.shape[1] != K.shape[2]:
            raise ValueError(f"stiffness must have shape (K, D, D), got {K.shape}")
        D = K.shape[1]
        self._stiffness = np.stack([gain_matrix(Ki, D, f"stiffness of state {i}") for i, Ki in enumerate(K)])
        if isinstance(damping, str):
            if damping != "critical":
                raise ValueError(f"damping must be 'critical' or a gain, got {damping!r}")
            M = gain_matrix(mass, D, "mass")
            if np.linalg.eigvalsh(M).min() <= 0:
                raise ValueError("mass must be positive definite")
            self._damping = np.stack([critical_damping(Ki, M) for Ki in self._stiffness])
        else:
            self._damping = np.broadcast_to(gain_matrix(damping, D, "damping"), K.shape)

    @property
    def n_dims(self) -> int:
        """Cartesian dimension ``D``."""
        return self._stiffness.shape[1]

    def reset(self, attractor: np.ndarray, states: np.ndarray) -> None:
        """Load a plan.

        Parameters
        ----------
        attractor : ndarray, shape (T, D)
            Attractor trajectory ``y*`` in m (e.g. LQT positions).
        states : ndarray, shape (T,) int
            Most likely state ``z*_t`` per step.
        """
        y = np.asarray(attractor, dtype=float)
        z = np.asarray(states)
        D, K = self.n_dims, self._stiffness.shape[0]
        if y.ndim != 2 or y.shape[1] != D or y.shape[0] < 1:
            raise ValueError(f"attractor must have shape (T, {D}), got {y.shape}")
        bad = np.flatnonzero(~np.isfinite(y).all(axis=1))
        if bad.size:
            raise ValueError(f"attractor contains NaN or inf at step {bad[0]}")
        if z.shape != (y.shape[0],) or not np.issubdtype(z.dtype, np.integer):
            raise ValueError(f"states must be {y.shape[0]} integer labels, got {z.shape} {z.dtype}")
        if z.min() < 0 or z.max() >= K:
            raise ValueError(f"states must lie in [0, {K}), got range [{z.min()}, {z.max()}]")
        self.attractor_, self.states_ = y, z
        self.t_ = 0

    def step(self, observation) -> np.ndarray:
        """Cartesian force command ``F (D,)`` in N.

        Parameters
        ----------
        observation : Mapping or object
            ``position`` (D,) in m and ``velocity`` (D,) in m/s of the end effector.
        """
        if not hasattr(self, "attractor_"):
            raise ValueError("call reset(attractor, states) before step()")
        x = channel(observation, "position", self.n_dims)
        v = channel(observation, "velocity", self.n_dims)
        t = min(self.t_, len(self.states_) - 1)
        self.t_ += 1
        i = self.states_[t]
        return self._stiffness[i] @ (self.attractor_[t] - x) - self._damping[i] @ v
