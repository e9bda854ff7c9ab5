"""LQT: Riccati against batch least squares, exact discretisation, tracking properties."""

import numpy as np
import pytest
from scipy.linalg import expm

from netlfd.control.lqt import LQT, integrator_chain


def _random_problem(rng, T, n, order, full_state):
    d = n * order
    m = d if full_state else n
    mu = rng.normal(size=(T, m))
    L = rng.normal(size=(T, m, m))
    Q = L @ np.swapaxes(L, 1, 2) * rng.uniform(0.0, 10.0, size=(T, 1, 1))
    Q[rng.random(T) < 0.3] = 0.0  # via-point style: many steps untracked
    Q[-1] += np.eye(m)
    return mu, Q, rng.normal(size=d)


@pytest.mark.parametrize("seed", range(6))
def test_riccati_equals_batch_on_random_problems(seed):
    rng = np.random.default_rng(seed)
    n, order = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    T = int(rng.integers(5, 60))
    mu, Q, x0 = _random_problem(rng, T, n, order, full_state=bool(seed % 2))
    lqt = LQT(
        dt=float(rng.uniform(0.005, 0.1)),
        n_dims=n,
        order=order,
        control_cost=float(10 ** rng.uniform(-4, 0)),
    )
    X_r = lqt.solve(mu, Q, x0, method="riccati")
    U_r = lqt.controls_
    X_b = lqt.solve(mu, Q, x0, method="batch")
    scale = 1.0 + np.abs(X_b).max()
    np.testing.assert_allclose(X_r, X_b, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(U_r, lqt.controls_, rtol=0, atol=1e-8 * (1 + np.abs(U_r).max()))


def test_integrator_chain_is_exact_discretisation():
    dt, n, order = 0.03, 2, 3
    A, B = integrator_chain(dt, n, order)
    d = n * order
    Ac = np.zeros((d, d))
    Ac[: d - n, n:] = np.eye(d - n)
    Bc = np.zeros((d, n))
    Bc[d - n :] = np.eye(n)
    # Van Loan: expm([[Ac, Bc], [0, 0]] dt) holds the zero-order-hold A and B.
    big = np.zeros((d + n, d + n))
    big[:d, :d] = Ac
    big[:d, d:] = Bc
    E = expm(big * dt)
    np.testing.assert_allclose(A, E[:d, :d], atol=1e-14)
    np.testing.assert_allclose(B, E[:d, d:], atol=1e-14)


def test_constant_target_converges_and_stops():
    target = np.array([0.3, -0.2])
    T = 600
    lqt = LQT(dt=0.01, n_dims=2, control_cost=1e-3)
    X = lqt.solve(np.tile(target, (T, 1)), 1e3 * np.eye(2), x0=np.zeros(4))
    np.testing.assert_allclose(X[-1, :2], target, atol=1e-4)
    np.testing.assert_allclose(X[-1, 2:], 0.0, atol=1e-3)
    err = np.linalg.norm(X[:, :2] - target, axis=1)
    assert err[T // 2] < 1e-2 * err[0]


def test_higher_control_cost_gives_lower_acceleration():
    rng = np.random.default_rng(3)
    T = 300
    mu = np.repeat(rng.normal(size=(6, 2)), T // 6, axis=0)  # piecewise-constant targets
    rms_acc, rms_err = [], []
    for r in (1e-5, 1e-3, 1e-1):
        lqt = LQT(dt=0.01, n_dims=2, control_cost=r)
        X = lqt.solve(mu, 1e2 * np.eye(2))
        rms_acc.append(np.sqrt(np.mean(lqt.controls_**2)))
        rms_err.append(np.sqrt(np.mean((X[:, :2] - mu) ** 2)))
    assert rms_acc[0] > rms_acc[1] > rms_acc[2]
    assert rms_err[0] < rms_err[1] < rms_err[2]


def test_tracker_reproduces_plan_and_rejects_disturbance():
    rng = np.random.default_rng(4)
    T = 400
    mu = np.cumsum(rng.normal(scale=0.01, size=(T, 2)), axis=0)
    lqt = LQT(dt=0.01, n_dims=2, control_cost=1e-4)
    X = lqt.solve(mu, 1e3 * np.eye(2))
    A, B = lqt.A_, lqt.B_
    tracker = lqt.tracker()
    x = X[0].copy()
    for t in range(T - 1):
        x = A @ x + B @ tracker.step(x)
        np.testing.assert_allclose(x, X[t + 1], atol=1e-10)
    # A velocity kick half way: feedback returns to the plan, replaying open-loop controls does not.
    tracker.reset()
    x_fb = X[0].copy()
    x_ol = X[0].copy()
    for t in range(T - 1):
        if t == T // 2:
            x_fb[2:] += 0.5
            x_ol[2:] += 0.5
        x_fb = A @ x_fb + B @ tracker.step(x_fb)
        x_ol = A @ x_ol + B @ lqt.controls_[t]
    assert np.linalg.norm(x_fb[:2] - X[-1, :2]) < 0.05 * np.linalg.norm(x_ol[:2] - X[-1, :2])


def test_bad_input_is_rejected():
    lqt = LQT(dt=0.01, n_dims=2)
    mu = np.zeros((10, 2))
    with pytest.raises(ValueError, match="NaN"):
        bad = mu.copy()
        bad[3, 1] = np.nan
        lqt.solve(bad, np.eye(2))
    with pytest.raises(ValueError, match="columns"):
        lqt.solve(np.zeros((10, 3)), np.eye(3))
    with pytest.raises(ValueError, match="precisions"):
        lqt.solve(mu, np.eye(3))
    with pytest.raises(ValueError, match="semi-definite; time step 4"):
        Q = np.tile(np.eye(2), (10, 1, 1))
        Q[4] = -np.eye(2)
        lqt.solve(mu, Q)
    with pytest.raises(ValueError, match="method"):
        lqt.solve(mu, np.eye(2), method="qp")
    with pytest.raises(ValueError, match="positive definite"):
        LQT(dt=0.01, n_dims=2, control_cost=0.0)
    with pytest.raises(ValueError, match="dt"):
        LQT(dt=-1.0, n_dims=2)


def test_batch_refuses_sizes_above_its_memory_budget():
    from netlfd.control.lqt import BATCH_MEMORY_BUDGET, batch_memory

    lqt = LQT(dt=0.01, n_dims=3)
    T = 5000  # the dense arrays would take about 8 GiB
    assert batch_memory(T, 6, 3) > BATCH_MEMORY_BUDGET
    means = np.zeros((T, 3))
    with pytest.raises(ValueError, match=r"T=5000 steps needs about 8\.38 GiB.*use method='riccati'"):
        lqt.solve(means, np.eye(3), method="batch")
    assert lqt.solve(means, np.eye(3), method="riccati").shape == (T, 6)
