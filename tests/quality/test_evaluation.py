"""Closest-point position/force RMSE against a brute-force dense resampling."""

import numpy as np
import pytest

from netlfd.envs.writing import WritingTask
from netlfd.quality import closest_point_errors, evaluate_trajectory


def _dense(poly, f, m=400):
    seg = []
    fs = []
    for i in range(len(poly) - 1):
        u = np.linspace(0, 1, m)[:, None]
        seg.append(poly[i] + u * (poly[i + 1] - poly[i]))
        fs.append(f[i] + u[:, 0] * (f[i + 1] - f[i]))
    return np.vstack(seg), np.concatenate(fs)


def test_matches_brute_force():
    rng = np.random.default_rng(0)
    ref = rng.uniform(-1, 1, size=(30, 2))
    ref_f = rng.uniform(0, 2, size=30)
    traj = np.cumsum(rng.normal(scale=0.2, size=(25, 2)), axis=0)
    f = rng.uniform(0, 2, size=25)
    pos, frc = closest_point_errors(ref, ref_f, traj, f)
    P, F = _dense(traj, f)
    d = np.linalg.norm(ref[:, None] - P[None], axis=2)
    j = np.argmin(d, axis=1)
    assert pos == pytest.approx(np.sqrt(np.mean(d[np.arange(30), j] ** 2)), rel=1e-4)
    assert frc == pytest.approx(np.sqrt(np.mean((F[j] - ref_f) ** 2)), rel=2e-3, abs=2e-3)


def test_exact_reference_scores_zero_and_offset_scores_offset():
    task = WritingTask()
    pts, f = task.reference(500)
    pos, frc = evaluate_trajectory(task, pts, f)
    assert pos < 1e-5 and frc < 1e-3
    # a concentric arc 2 mm outside: every reference point is 2 mm away; force off by 0.3 N
    th = np.linspace(np.deg2rad(30), np.deg2rad(330), 2000)
    r = task.radius + 0.002
    arc = np.column_stack([r * np.cos(th), r * np.sin(th), np.full(len(th), task.surface_z)])
    pos, frc = evaluate_trajectory(task, arc, np.full(len(th), 0.3) + task.force(0.5) * 0)
    assert pos == pytest.approx(0.002, rel=1e-3)
    # samples off the paper do not count as drawn
    lifted = f.copy()
    lifted[250:] = 0.0
    pos_lifted, _ = evaluate_trajectory(task, pts, lifted)
    assert pos_lifted > 0.01


def test_bad_inputs():
    task = WritingTask()
    with pytest.raises(ValueError, match="at least 2"):
        closest_point_errors(np.zeros((1, 2)), np.zeros(1), np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError):
        closest_point_errors(np.zeros((3, 2)), np.zeros(3), np.zeros((3, 2)), np.zeros(4))
    with pytest.raises(ValueError):
        task.reference(1)
    with pytest.raises(ValueError):
        WritingTask(n_ref=1)


def test_sample_errors_match_dense_reference():
    from netlfd.quality import sample_errors

    task = WritingTask()
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(-0.05, 0.05, (60, 2)), np.zeros(60)])
    f = rng.uniform(0, 2, 60)
    dist, ferr = sample_errors(task, X, f)
    ref, ref_f = task.reference(50_001)
    dense_d = []
    dense_f = []
    for x, fx in zip(X, f, strict=True):
        dd = np.linalg.norm(ref[:, :2] - x[:2], axis=1)
        j = np.argmin(dd)
        dense_d.append(dd[j])
        dense_f.append(fx - ref_f[j])
    np.testing.assert_allclose(dist, dense_d, atol=5e-6)
    np.testing.assert_allclose(ferr, dense_f, atol=1e-4)
