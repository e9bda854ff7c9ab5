"""Key points of a set of demonstrations by angle detection (oHMM-PA, Sec. III-D, Eq. 1-4).

A sample is a candidate key point when the trajectory changes direction by more than ``angle_deg``
in the projection onto any plane spanned by two of its variables. The first sample of the first
demonstration and the last sample of every demonstration are always key points. Candidates are then
thinned in time order so that every kept key point lies farther than ``min_distance`` (in normalised
units) from all key points kept before it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["KeyPoints", "extract_keypoints", "normalisation_scale", "angle_candidates"]

# Segments shorter than this (in normalised units) carry no direction; the angle test skips them.
_MIN_SEGMENT = 1e-12


@dataclass(frozen=True)
class KeyPoints:
    """Key points extracted from L demonstrations.

    Attributes
    ----------
    points : ndarray, shape (N, D)
        Key points in the original units of the demonstrations. Row 0 is the first sample of the first
        demonstration; rows 1..L are the last samples of demonstrations 0..L-1 (the final key points).
    demo : ndarray of int, shape (N,)
        Demonstration each key point was taken from.
    index : ndarray of int, shape (N,)
        Sample index of each key point in its demonstration.
    is_final : ndarray of bool, shape (N,)
        True for the L final key points.
    scale : ndarray, shape (D,)
        The normalisation l_norm of Eq. 1 (1 for a variable that is zero everywhere).
    """

    points: np.ndarray
    demo: np.ndarray
    index: np.ndarray
    is_final: np.ndarray
    scale: np.ndarray

    @property
    def n_points(self) -> int:
        """Number of key points N."""
        return int(self.points.shape[0])

    @property
    def n_demos(self) -> int:
        """Number of demonstrations L."""
        return int(self.is_final.sum())

    @property
    def final_states(self) -> np.ndarray:
        """Indices of the final key points, ordered by demonstration, shape (L,)."""
        finals = np.flatnonzero(self.is_final)
        return finals[np.argsort(self.demo[finals], kind="stable")]

    def chain(self, demo: int) -> np.ndarray:
        """Key points of one demonstration in time order, starting at the common first key point.

        Parameters
        ----------
        demo : int
            Demonstration index l.

        Returns
        -------
        ndarray of int, shape (n_l,)
            Key point indices: 0, then the key points taken from demonstration ``demo`` sorted by sample index
            (its final key point last).
        """
        own = np.flatnonzero((self.demo == demo) & (np.arange(self.n_points) != 0))
        own = own[np.argsort(self.index[own], kind="stable")]
        return np.concatenate([[0], own]).astype(np.intp)


def _validate(demos: Sequence[np.ndarray]) -> list[np.ndarray]:
    if len(demos) == 0:
        raise ValueError("extract_keypoints needs at least one demonstration, got none")
    out = []
    dim = None
    for m, d in enumerate(demos):
        arr = np.asarray(d, dtype=np.float64)
        if arr.ndim != 2:
            raise ValueError(f"demonstration {m} must be a (T, D) array, got shape {arr.shape}")
        if arr.shape[0] < 2:
            raise ValueError(f"demonstration {m} has {arr.shape[0]} samples; at least 2 are needed")
        if dim is None:
            dim = arr.shape[1]
        elif arr.shape[1] != dim:
            raise ValueError(f"demonstration {m} has {arr.shape[1]} variables, demonstration 0 has {dim}")
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            t, u = bad[0]
            raise ValueError(f"demonstration {m} has a non-finite value at sample {t}, variable {u}")
        out.append(arr)
    return out


def normalisation_scale(demos: Sequence[np.ndarray]) -> np.ndarray:
    """l_norm of Eq. 1: the largest absolute value of each variable over all samples of all demonstrations.

    Parameters
    ----------
    demos : sequence of ndarray, each shape (T_m, D)

    Returns
    -------
    ndarray, shape (D,)
        Per-variable scale; a variable that is zero everywhere gets 1 so that Eq. 2 stays finite.
    """
    arrays = _validate(demos)
    scale = np.max(np.abs(np.concatenate(arrays, axis=0)), axis=0)
    return np.where(scale > 0.0, scale, 1.0)


def angle_candidates(x: np.ndarray, angle_deg: float) -> np.ndarray:
    """Samples whose direction changes by more than ``angle_deg`` in any two-variable projection (Eq. 3).

    Parameters
    ----------
    x : ndarray, shape (T, D)
        One normalised demonstration.
    angle_deg : float
        Threshold theta in degrees.

    Returns
    -------
    ndarray of bool, shape (T,)
        True at candidate samples; the first and last samples are never candidates (they have no two
        neighbours).
    """
    a = x[1:-1] - x[:-2]  # (T-2, D) incoming segments
    b = x[2:] - x[1:-1]  # (T-2, D) outgoing segments
    u, v = np.triu_indices(x.shape[1], k=1)  # the angle is symmetric in (u, v)
    dot = a[:, u] * b[:, u] + a[:, v] * b[:, v]  # (T-2, P)
    na = np.hypot(a[:, u], a[:, v])
    nb = np.hypot(b[:, u], b[:, v])
    valid = (na > _MIN_SEGMENT) & (nb > _MIN_SEGMENT)
    cos = np.ones_like(dot)
    np.divide(dot, na * nb, out=cos, where=valid)
    cos_threshold = np.cos(np.deg2rad(angle_deg))
    # angle > theta  <=>  cos(angle) < cos(theta) for angles in [0, pi]
    hit = valid & (np.clip(cos, -1.0, 1.0) < cos_threshold)
    out = np.zeros(x.shape[0], dtype=bool)
    out[1:-1] = hit.any(axis=1)
    return out


def extract_keypoints(
    demos: Sequence[np.ndarray], angle_deg: float = 45.0, min_distance: float = 0.3
) -> KeyPoints:
    """Extract key points by the angle test (Eq. 3) and the minimum distance rule (Eq. 4).

    Parameters
    ----------
    demos : sequence of ndarray, each shape (T_m, D)
        L demonstrations in the bottleneck frame (oHMM-PA: D = 9, m, rad and N).
    angle_deg : float
        Direction-change threshold theta in degrees.
    min_distance : float
        Delta_min, the smallest normalised Euclidean distance between a kept candidate and every key point
        kept before it.

    Returns
    -------
    KeyPoints
        The mandatory key points (start of demonstration 0, then the L final samples) come first and are kept
        whatever their distances (Eq. 3 conditions 2-3); candidates follow, scanned demonstration by
        demonstration in time order.
    """
    if not 0.0 < angle_deg < 180.0:
        raise ValueError(f"angle_deg must lie in (0, 180) degrees, got {angle_deg}")
    if min_distance < 0.0:
        raise ValueError(f"min_distance must be non-negative, got {min_distance}")
    arrays = _validate(demos)
    scale = normalisation_scale(arrays)
    normed = [d / scale for d in arrays]

    demo_idx = [0] + list(range(len(arrays)))
    time_idx = [0] + [d.shape[0] - 1 for d in arrays]
    kept = [normed[0][0]] + [x[-1] for x in normed]
    for m, x in enumerate(normed):
        for t in np.flatnonzero(angle_candidates(x, angle_deg)):
            dist = np.linalg.norm(np.asarray(kept) - x[t], axis=1)
            if np.all(dist > min_distance):
                kept.append(x[t])
                demo_idx.append(m)
                time_idx.append(int(t))

    demo_arr = np.asarray(demo_idx, dtype=np.intp)
    time_arr = np.asarray(time_idx, dtype=np.intp)
    points = np.stack([arrays[m][t] for m, t in zip(demo_arr, time_arr, strict=True)])
    is_final = np.zeros(len(points), dtype=bool)
    is_final[1 : len(arrays) + 1] = True
    return KeyPoints(points=points, demo=demo_arr, index=time_arr, is_final=is_final, scale=scale)
