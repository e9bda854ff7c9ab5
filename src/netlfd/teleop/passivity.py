"""Energy bookkeeping of a Recording: the passivity invariant and the dissipation ratio RATE.

The observers and passivity controllers themselves (standard TDPA and the TDPA-ER energy-hub
reconstruction, Sec. 4 of the specification) run inside :func:`netlfd.teleop._loop.run_session`.
"""

from __future__ import annotations

import numpy as np

from netlfd.data.recording import Recording

__all__ = ["energy_margin", "dissipation_ratio", "block_dissipation_ratio"]


def energy_margin(rec: Recording) -> np.ndarray:
    """Passivity margin per tick, ``E_1 + E_3 + pending - E_2,out - E_4,out`` (J, summed over axes).

    It is >= 0 at every tick when the passivity controllers are on (spec 4.8): the energy output at the
    external ports never exceeds the input plus the micro-joule excess a PC could not yet dissipate.

    Returns
    -------
    margin : ndarray, shape (T,)
    """
    s = rec.signals
    total = lambda name: s[name].sum(axis=1)  # noqa: E731
    return (
        total("e1")
        + total("e3")
        + total("pending_pc1")
        + total("pending_pc2")
        - total("e2_out")
        - total("e4_out")
    )


def dissipation_ratio(rec: Recording) -> float:
    """RATE = (W_diss^PC1 + W_diss^PC2) / (E_2^R2L + E_4^L2R) over the whole recording, in [0, 1].

    Returns 0 when no output energy was observed (nothing to dissipate).
    """
    s = rec.signals
    w = float(s["w1"][-1].sum() + s["w2"][-1].sum())
    e = float(s["e2_des"][-1].sum() + s["e4_des"][-1].sum())
    return min(1.0, w / e) if e > 0 else 0.0


def block_dissipation_ratio(
    rec: Recording, block_s: float = 1.0, eps: float = 1e-9, no_info: float = 1e-6
) -> np.ndarray:
    """RATE per block from the energy increments within each block (spec 4.7).

    Parameters
    ----------
    block_s : float
        Block length, s.
    eps : float
        Regulariser of the denominator, J.
    no_info : float
        Blocks whose output-energy increment is below this (J) carry no information: RATE = 0 there,
        so that their weight 1 - RATE is 1.

    Returns
    -------
    rate : ndarray, shape (n_blocks,)
        Values in [0, 1]; the last block may be shorter.
    """
    s = rec.signals
    nb = max(1, round(block_s / rec.dt))
    starts = np.arange(0, rec.n_ticks, nb)
    ends = np.minimum(starts + nb, rec.n_ticks)
    w = np.concatenate([[0.0], s["w1"].sum(axis=1) + s["w2"].sum(axis=1)])
    e = np.concatenate([[0.0], s["e2_des"].sum(axis=1) + s["e4_des"].sum(axis=1)])
    dw = w[ends] - w[starts]
    de = e[ends] - e[starts]
    rate = np.clip(dw / (de + eps), 0.0, 1.0)
    return np.where(de < no_info, 0.0, rate)
