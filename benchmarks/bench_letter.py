"""Letter study: the precomputed GMR velocity field against GMR.predict, and k-means inside HSMM fits with
one BLAS/OpenMP thread against the default thread pool (the reason the study limits threads)."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from netlfd.envs.writing import WritingTask
from netlfd.models import GMR, HSMM
from netlfd.studies.letter import _ConditionalMean

from benchmarks._timing import best_time, report


def _letter_data(rate: float = 20.0, n: int = 4) -> list[np.ndarray]:
    task = WritingTask()
    rng = np.random.default_rng(0)
    demos = []
    for m in range(n):
        t = np.arange(0.0, 12.0 + m, 1.0 / rate)
        p, _ = task.nominal_trajectory(t * task.t_nom / t[-1])
        p = p[:, :2] + rng.normal(0.0, 3e-4, (len(t), 2))
        demos.append(np.column_stack([p, np.gradient(p, 1.0 / rate, axis=0)]))
    return demos


def main() -> None:
    demos = _letter_data()
    model = HSMM(n_states=12, reg_covar=1e-9, n_iter=30, random_state=0).fit(demos)
    x = demos[0][100:101, :2]
    fast = _ConditionalMean(model, [0, 1], [2, 3])
    gmr = GMR(model, [0, 1], [2, 3])
    report(
        "letter_velocity_field_single_query_vs_GMR.predict",
        best_time(lambda: fast(x), repeat=5, number=200),
        best_time(lambda: gmr.predict(x), repeat=5, number=200),
    )

    def fit():
        HSMM(n_states=12, reg_covar=1e-9, n_iter=30, random_state=0).fit(demos)

    with threadpool_limits(limits=1):
        one = best_time(fit, repeat=2)
    report("letter_hsmm12_fit_one_thread_vs_default_threads", one, best_time(fit, repeat=2))
