"""Closest-point position and force errors against the reference letter (NetLfD Sec. V-A).

"The reference trajectory is sampled with a fixed number of equidistant points. The distance from these
sampled points to the closest points on the reproduced trajectory is then used to compute the position
RMSE. The force RMSE is evaluated using the closest points' force error." The trajectory is treated as a
polyline (closest point on a segment, force interpolated linearly along it); only the part drawn on the
paper counts (samples whose normal force exceeds the deposit threshold), measured in the surface plane.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from netlfd.envs.writing import WritingTask

__all__ = ["closest_points", "closest_point_errors", "evaluate_trajectory", "sample_errors"]


def _check(name: str, a: np.ndarray, ndim: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a


def closest_points(
    queries: np.ndarray, polyline: np.ndarray, connected: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point of a polyline to each query point.

    Parameters
    ----------
    queries : ndarray, shape (N, D)
    polyline : ndarray, shape (T, D)
        Vertices (T >= 1).
    connected : ndarray of bool, shape (T - 1,), optional
        Whether vertex ``i`` is joined to ``i + 1`` (default: all); unjoined vertices still count as points.

    Returns
    -------
    dist : ndarray, shape (N,)
        Distance to the closest point.
    seg : ndarray of int64, shape (N,)
        Index ``i`` of the closest segment (vertex i to i + 1, or vertex i alone).
    u : ndarray, shape (N,)
        Position on that segment in [0, 1].
    """
    P = np.asarray(polyline, dtype=float)
    Q = np.asarray(queries, dtype=float)
    if len(P) == 1:
        return np.linalg.norm(Q - P[0], axis=1), np.zeros(len(Q), dtype=np.int64), np.zeros(len(Q))
    A, B = P[:-1], P[1:]
    if connected is not None:
        B = np.where(np.asarray(connected, dtype=bool)[:, None], B, A)
    # append the last vertex as a degenerate segment so that an unjoined end point is reachable
    A = np.vstack([A, P[-1:]])
    B = np.vstack([B, P[-1:]])
    AB = B - A
    L2 = np.einsum("sd,sd->s", AB, AB)
    dist = np.empty(len(Q))
    seg = np.empty(len(Q), dtype=np.int64)
    u_out = np.empty(len(Q))
    # Exact pruning: if the nearest vertex is at r, the closest segment has an endpoint within
    # r + L_max / 2 of the query (L_max: the longest segment).
    tree = cKDTree(P)
    r, _ = tree.query(Q)
    half = 0.5 * float(np.sqrt(L2.max()))
    for n, (q, cand_v) in enumerate(zip(Q, tree.query_ball_point(Q, r + half + 1e-12), strict=True)):
        v = np.asarray(cand_v, dtype=np.int64)
        cand = np.unique(np.concatenate([v, v[v > 0] - 1]))
        aq = q - A[cand]
        ab = AB[cand]
        l2 = L2[cand]
        u = np.clip(np.divide(np.einsum("sd,sd->s", aq, ab), l2, out=np.zeros(len(cand)), where=l2 > 0), 0, 1)
        d2 = np.einsum("sd,sd->s", aq - u[:, None] * ab, aq - u[:, None] * ab)
        j = int(np.argmin(d2))
        dist[n] = np.sqrt(d2[j])
        seg[n] = cand[j]
        u_out[n] = u[j]
    return dist, seg, u_out


def closest_point_errors(
    ref_points: np.ndarray,
    ref_force: np.ndarray,
    trajectory: np.ndarray,
    force: np.ndarray,
    connected: np.ndarray | None = None,
) -> tuple[float, float]:
    """Position and force RMSE from each reference point to the closest point of a trajectory.

    Parameters
    ----------
    ref_points : ndarray, shape (N, D)
        Equidistant reference points (N >= 2), m.
    ref_force : ndarray, shape (N,)
        Reference force at those points, N.
    trajectory : ndarray, shape (T, D)
        Demonstrated or reproduced positions (T >= 1), m.
    force : ndarray, shape (T,)
        Force at the trajectory samples, N.
    connected : ndarray of bool, shape (T - 1,), optional
        Polyline connectivity (see :func:`closest_points`).

    Returns
    -------
    position_rmse : float
        m.
    force_rmse : float
        N.
    """
    R = _check("closest_point_errors: ref_points", ref_points, 2)
    F = _check("closest_point_errors: ref_force", ref_force, 1)
    X = _check("closest_point_errors: trajectory", trajectory, 2)
    f = _check("closest_point_errors: force", force, 1)
    if len(R) < 2:
        raise ValueError(f"closest_point_errors: a reference needs at least 2 points, got {len(R)}")
    if len(F) != len(R):
        raise ValueError(f"closest_point_errors: {len(R)} reference points but {len(F)} reference forces")
    if len(X) < 1 or len(f) != len(X):
        raise ValueError(
            f"closest_point_errors: trajectory has {len(X)} samples and force {len(f)}; need equal, >= 1"
        )
    if X.shape[1] != R.shape[1]:
        raise ValueError(f"closest_point_errors: reference is {R.shape[1]}-D, trajectory {X.shape[1]}-D")
    dist, seg, u = closest_points(R, X, connected)
    nxt = np.minimum(seg + 1, len(X) - 1)
    f_at = (1 - u) * f[seg] + u * f[nxt]
    return float(np.sqrt(np.mean(dist**2))), float(np.sqrt(np.mean((f_at - F) ** 2)))


def evaluate_trajectory(
    task: WritingTask,
    positions: np.ndarray,
    forces: np.ndarray,
    contact_threshold: float | None = None,
    n_ref: int | None = None,
) -> tuple[float, float]:
    """Closest-point position RMSE (m) and force RMSE (N) of a letter against the task's reference.

    Parameters
    ----------
    task : WritingTask
    positions : ndarray, shape (T, 3)
        Pencil-tip positions, m.
    forces : ndarray, shape (T,)
        Normal forces, N.
    contact_threshold : float, optional
        Samples above this force are on the paper (default ``task.f_deposit``). If none is, the whole
        trajectory is used (its forces, below the threshold, then count as missing force).
    n_ref : int, optional
        Number of reference points (default ``task.n_ref``).
    """
    X = _check("evaluate_trajectory: positions", positions, 2)
    f = _check("evaluate_trajectory: forces", forces, 1)
    if X.shape[1] != 3 or len(f) != len(X):
        raise ValueError(f"evaluate_trajectory: positions {X.shape} and forces {f.shape} do not match")
    thr = task.f_deposit if contact_threshold is None else float(contact_threshold)
    on = f > thr
    if not on.any():
        on = np.ones(len(f), dtype=bool)
    idx = np.flatnonzero(on)
    connected = np.diff(idx) == 1
    ref, ref_f = task.reference(n_ref)
    return closest_point_errors(ref[:, :2], ref_f, X[idx, :2], f[idx], connected)


def sample_errors(
    task: WritingTask, positions: np.ndarray, forces: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample errors: distance of each sample to the reference letter and the force error there.

    Used for block-wise Oracle weights (a block covers only part of the letter, so the distance is taken
    from the demonstration to the reference here). The closest letter point is exact for the arc
    (:meth:`WritingTask.nearest_progress`), measured in the surface plane.

    Returns
    -------
    distance : ndarray, shape (T,)
        m.
    force_error : ndarray, shape (T,)
        ``f - F_ref`` at the closest letter point, N.
    """
    X = _check("sample_errors: positions", positions, 2)
    f = _check("sample_errors: forces", forces, 1)
    if len(f) != len(X):
        raise ValueError(f"sample_errors: {len(X)} positions but {len(f)} forces")
    s = task.nearest_progress(X[:, :2])
    dist = np.linalg.norm(X[:, :2] - task.path(s), axis=1)
    return dist, f - task.force(s)
