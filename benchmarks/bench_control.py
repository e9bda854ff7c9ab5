"""LQT: Riccati (O(T)) at T = 1000 and 10^4 against condensed batch least squares at T = 1000."""

from __future__ import annotations

import numpy as np

from benchmarks._timing import best_time, report
from netlfd.control.lqt import LQT


def _problem(T: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    means = np.cumsum(rng.normal(scale=0.01, size=(T, 2)), axis=0)
    return means, 1e3 * np.eye(2)


def main() -> None:
    lqt = LQT(dt=0.01, n_dims=2, order=2, control_cost=1e-3)
    mu, Q = _problem(1000)
    lqt.solve(mu, Q)  # compile / load the numba cache outside the timing
    riccati_1k = best_time(lambda: lqt.solve(mu, Q, method="riccati"), repeat=7)
    batch_1k = best_time(lambda: lqt.solve(mu, Q, method="batch"), repeat=2)
    report("lqt_T1000_riccati_vs_batch", riccati_1k, batch_1k)
    mu10, Q10 = _problem(10_000)
    riccati_10k = best_time(lambda: lqt.solve(mu10, Q10, method="riccati"), repeat=5)
    # Linear scaling: the 10^4 solve against ten times the 10^3 solve (ratio ~1 means O(T)).
    report("lqt_T10000_riccati_vs_10x_T1000", riccati_10k, 10 * riccati_1k)
