"""Attractor (Eq. 12) and stiffness estimation on data from known spring-damper systems."""

import numpy as np
import pytest

from netlfd.control.attractor import (
    derivatives,
    estimate_state_stiffness,
    estimate_stiffness,
    virtual_attractor,
)

DT = 1e-3


def _spd(rng, low, high, D=2):
    V, _ = np.linalg.qr(rng.normal(size=(D, D)))
    return (V * rng.uniform(low, high, size=D)) @ V.T


def _simulate(rng, attractors, stiffness, damping, mass, steps_per_state):
    """Mass-spring-damper, semi-implicit Euler; returns x, v, a (exact), f, labels."""
    D = attractors.shape[1]
    x = rng.normal(scale=0.05, size=D)
    v = np.zeros(D)
    xs, vs, accs, fs, labels = [], [], [], [], []
    for i, y in enumerate(attractors):
        for k in range(steps_per_state):
            f = 2.0 * np.sin(np.array([3.0, 5.0])[:D] * k * DT + i) + rng.normal(scale=0.5, size=D)
            a = np.linalg.solve(mass, stiffness[i] @ (y - x) - damping @ v + f)
            xs.append(x.copy()), vs.append(v.copy()), accs.append(a), fs.append(f), labels.append(i)
            v = v + DT * a
            x = x + DT * v
    return tuple(np.array(z) for z in (xs, vs, accs, fs)) + (np.array(labels),)


def test_state_stiffness_recovers_true_spring_damper():
    rng = np.random.default_rng(0)
    K_true = np.stack([_spd(rng, 50, 400), _spd(rng, 400, 1500), _spd(rng, 20, 100)])
    damping = np.diag([20.0, 30.0])
    mass = np.diag([1.5, 1.5])
    demos = []
    for _ in range(3):
        y = rng.normal(scale=0.1, size=(3, 2))
        demos.append((y, _simulate(rng, y, K_true, damping, mass, 400)))
    # Each demonstration has its own attractors: estimate per demo-state, stacked as 9 "states".
    x, v, a, f, z = (list(c) for c in zip(*(d[1] for d in demos), strict=True))
    means = np.concatenate([d[0] for d in demos])
    labels = [zi + 3 * m for m, zi in enumerate(z)]
    K_hat = estimate_state_stiffness(x, v, a, f, labels, means, damping, mass, bounds=(1, 5000))
    np.testing.assert_allclose(K_hat, np.tile(K_true, (3, 1, 1)), rtol=1e-8, atol=1e-6)


def test_stiffness_from_finite_differences_is_close():
    rng = np.random.default_rng(1)
    K_true = _spd(rng, 100, 600)[None]
    damping = 2.0 * np.sqrt(300.0) * np.eye(2)
    y = np.array([[0.2, -0.1]])
    x, _, _, f, _ = _simulate(rng, y, K_true, damping, np.eye(2), 1500)
    v, a = derivatives(x, DT)
    K_hat = estimate_stiffness(x, v, a, f, y[0], damping)
    assert np.linalg.norm(K_hat - K_true[0]) < 0.02 * np.linalg.norm(K_true[0])


def test_attractor_of_known_system_is_its_target():
    rng = np.random.default_rng(2)
    K = np.stack([_spd(rng, 100, 300)] * 2)
    damping = np.diag([15.0, 25.0])
    y = np.array([[0.1, 0.0], [-0.05, 0.2]])
    x, v, a, f, z = _simulate(rng, y, K, damping, np.eye(2), 300)
    att = virtual_attractor(x, v, a, f, K[0], damping)
    np.testing.assert_allclose(att, y[z], atol=1e-10)
    att_tv = virtual_attractor(x, v, a, f, K[z], damping)
    np.testing.assert_allclose(att_tv, y[z], atol=1e-10)


def test_bounded_stiffness_is_the_constrained_optimum():
    rng = np.random.default_rng(3)
    V, _ = np.linalg.qr(rng.normal(size=(2, 2)))
    K_true = ((V * np.array([30.0, 2500.0])) @ V.T)[None]  # both eigenvalues outside the bounds
    damping = 40.0 * np.eye(2)
    y = np.array([[0.1, 0.1]])
    x, v, a, f, _ = _simulate(rng, y, K_true, damping, np.eye(2), 800)
    k_min, k_max = 80.0, 1000.0
    K_hat = estimate_stiffness(x, v, a, f, y[0], damping, bounds=(k_min, k_max))
    w = np.linalg.eigvalsh(K_hat)
    assert np.allclose(K_hat, K_hat.T) and w.min() >= k_min - 1e-9 and w.max() <= k_max + 1e-9

    def cost(K):
        return np.sum(((y[0] - x) @ K.T - (a + v @ damping.T - f)) ** 2)

    best = cost(K_hat)
    for _ in range(300):  # feasible perturbations (random SPD matrices within the bounds)
        S = K_hat + rng.normal(scale=rng.choice([1.0, 30.0]), size=(2, 2))
        wv, V = np.linalg.eigh(0.5 * (S + S.T))
        S = (V * np.clip(wv, k_min, k_max)) @ V.T
        assert cost(S) >= best * (1 - 1e-9)


def test_unexcited_state_and_bad_input_raise():
    x = np.zeros((50, 2))
    with pytest.raises(ValueError, match="state 1"):
        estimate_state_stiffness(
            [x + np.random.default_rng(0).normal(size=x.shape)],
            [x],
            [x],
            None,
            [np.zeros(50, dtype=int)],
            np.zeros((2, 2)),
            1.0,
        )
    bad = x.copy()
    bad[7, 0] = np.nan
    with pytest.raises(ValueError, match="demonstration 0: .*sample 7"):
        estimate_state_stiffness([bad], [x], [x], None, [np.zeros(50, dtype=int)], np.zeros((1, 2)), 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        virtual_attractor(x, x, x, None, np.diag([1.0, 0.0]), 1.0)


def test_state_stiffness_uses_the_sample_weights():
    rng = np.random.default_rng(5)
    damping, mass = np.diag([20.0, 30.0]), np.eye(2)
    y = np.array([[0.1, 0.0], [-0.05, 0.2]])
    stiff = [np.stack([_spd(rng, 100, 300)] * 2), np.stack([_spd(rng, 600, 900)] * 2)]
    runs = [_simulate(rng, y, k, damping, mass, 300) for k in stiff]
    x, v, a, f, z = (list(c) for c in zip(*runs, strict=True))
    only_first = estimate_state_stiffness(
        x[:1], v[:1], a[:1], f[:1], z[:1], y, damping, mass, bounds=(1, 5000)
    )
    weighted = estimate_state_stiffness(
        x, v, a, f, z, y, damping, mass, sample_weight=[1.0, 0.0], bounds=(1, 5000)
    )
    np.testing.assert_allclose(weighted, only_first, rtol=1e-10)
    np.testing.assert_allclose(weighted, stiff[0], rtol=1e-6, atol=1e-6)
    both = estimate_state_stiffness(x, v, a, f, z, y, damping, mass, bounds=(1, 5000))
    assert not np.allclose(both, only_first, rtol=1e-3)
