"""The paper's offline baselines as trajectories: GMR of (pose [, force]) given time, HSMM + LQT.

Each returns ``pose`` (T, 6) in the bottleneck frame (m, rad) at 100 Hz and, with ``with_force``, the
regressed force ``force`` (T, 3) in N that the executor negates into a commanded wrench (as oHMM-PA does
with its key points' force), else None.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["DT", "gmr_trajectory", "hsmm_lqt_trajectory"]

#: Sampling period of the demonstrations and the replayed trajectories, s.
DT = 0.01


def _channels(with_force: bool) -> list[int]:
    return list(range(9 if with_force else 6))


def gmr_trajectory(
    demos: Sequence[np.ndarray], n_states: int, seed: int, with_force: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """GMR of the pose (and force) given time; each demonstration's time stretched to the mean duration.

    Parameters
    ----------
    demos : sequence of ndarray, each shape (T_m, 9)
        (x, y, z, r_x, r_y, r_z, F_x, F_y, F_z) in the bottleneck frame at 100 Hz.
    n_states : int
        GMM components.
    seed : int
        Seed of the GMM's k-means initialisation.
    with_force : bool
        Fit (t, pose, force) and regress the force too.

    Returns
    -------
    pose : ndarray, shape (T, 6)
    force : ndarray, shape (T, 3) or None
        T is the mean demonstration length.
    """
    from netlfd.models import GMR, GaussianMixture

    dims = _channels(with_force)
    n_steps = int(round(np.mean([len(d) for d in demos])))
    duration = (n_steps - 1) * DT
    data = [np.column_stack([np.linspace(0.0, duration, len(d)), d[:, dims]]) for d in demos]
    gmm = GaussianMixture(n_states=n_states, random_state=seed).fit(data)
    out = list(range(1, len(dims) + 1))
    mean, _ = GMR(gmm, in_dims=[0], out_dims=out).predict(np.arange(n_steps) * DT)
    return mean[:, :6], (mean[:, 6:9] if with_force else None)


def hsmm_lqt_trajectory(
    demos: Sequence[np.ndarray],
    n_states: int,
    seed: int,
    with_force: bool = False,
    control_cost: float = 1e-2,
) -> tuple[np.ndarray, np.ndarray | None]:
    """HSMM reproduction: the forward variable's most likely state per step, its pose Gaussian tracked by LQT.

    The horizon is the longest demonstration, so the forward variable reaches the final state; LQT (a
    double integrator per pose coordinate, from rest at the bottleneck) follows the selected states' means
    with their precisions, which brings the trajectory to the final state's mean (an average of the means
    by the forward variable instead stops short of it). With ``with_force`` the HSMM is fitted on (pose,
    force) and the force is the force mean of the state that LQT tracks at each step (as oHMM-PA commands
    its targeted key point's force).

    Parameters
    ----------
    demos : sequence of ndarray, each shape (T_m, 9)
    n_states : int
    seed : int
        Seed of the HSMM's k-means initialisation.
    with_force : bool
    control_cost : float
        LQT control cost R (per unit of acceleration squared); smaller tracks the states more tightly.

    Returns
    -------
    pose : ndarray, shape (T, 6)
    force : ndarray, shape (T, 3) or None
    """
    from netlfd.control.lqt import LQT
    from netlfd.control.reproduction import reproduce
    from netlfd.models import HSMM

    dims = _channels(with_force)
    hsmm = HSMM(n_states=n_states, random_state=seed).fit([d[:, dims] for d in demos])
    n_steps = max(len(d) for d in demos)
    lqt = LQT(dt=DT, n_dims=6, order=2, control_cost=control_cost)
    rep = reproduce(hsmm, lqt, n_steps, dims=list(range(6)), x0=np.zeros(6))
    force = hsmm.means_[rep.states, 6:9] if with_force else None
    return rep.trajectory[:, :6], force
