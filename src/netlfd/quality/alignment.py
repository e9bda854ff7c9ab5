"""Temporal alignment of the follower force F_f (before PC2) with the displayed leader force F_l (after PC1).

Two alignments (spec 5.3, step 1):

* ``"delay"`` (default): the reference of leader tick ``k`` is the follower force at the latest tick ``s``
  whose R2L packet *would* be processed by tick ``k`` (``arrival_r2l[s] <= k``, loss ignored), i.e. F_f at
  ``t - T_b``. This removes exactly the network delay and keeps what degrades the display: deadband hold,
  lost packets, communication interruptions, PC1 damping and saturation.
* ``"held_packet"`` ([P] of the specification): the reference is F_f at the send time of the R2L packet the
  leader actually holds. This also removes the deadband hold and the losses (the held packet *is* that
  F_f), leaving only PC1 and saturation; it is kept as an option.

The displayed force is the reaction ``F_l* = -F_f``, so the comparison is between ``F_l`` and ``-F_f``.
"""

from __future__ import annotations

import numpy as np

from netlfd.data.recording import Recording

__all__ = ["ALIGNMENTS", "source_ticks", "aligned_forces"]

ALIGNMENTS = ("delay", "held_packet")


def source_ticks(rec: Recording, alignment: str = "delay") -> np.ndarray:
    """Follower tick whose force is the reference of each leader tick (-1: none yet).

    Returns
    -------
    src : ndarray of int64, shape (T,)
    """
    n = rec.n_ticks
    if alignment == "delay":
        arrival = np.asarray(rec["arrival_r2l"], dtype=np.int64)
        best = np.full(n, -1, dtype=np.int64)
        ok = arrival < n
        np.maximum.at(best, arrival[ok], np.flatnonzero(ok))
        return np.maximum.accumulate(best)
    if alignment == "held_packet":
        ts = np.asarray(rec["held_r2l_tsend"])
        return np.where(ts >= 0, np.round(ts / rec.dt), -1).astype(np.int64)
    raise ValueError(f"aligned_forces: alignment must be one of {ALIGNMENTS}, got {alignment!r}")


def aligned_forces(
    rec: Recording, alignment: str = "delay", component: str = "vector"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference ``-F_f`` (aligned) and test ``F_l`` forces of a recording.

    Parameters
    ----------
    rec : Recording
    alignment : {"delay", "held_packet"}
    component : {"vector", "z"}
        Full 3-D force, or the normal (z) component only.

    Returns
    -------
    ref, test : ndarray, shape (T, 3) or (T,)
        Aligned reference and displayed force, N (zero where no reference exists yet).
    valid : ndarray of bool, shape (T,)
        Ticks that have a reference sample.
    """
    src = source_ticks(rec, alignment)
    valid = src >= 0
    ref = np.zeros((rec.n_ticks, 3))
    ref[valid] = -np.asarray(rec["f_f"])[src[valid]]
    test = np.asarray(rec["f_l"], dtype=float)
    if component == "z":
        return ref[:, 2], test[:, 2], valid
    if component != "vector":
        raise ValueError(f"aligned_forces: component must be 'vector' or 'z', got {component!r}")
    return ref, test, valid
