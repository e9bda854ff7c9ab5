"""Eq. 13 variable impedance and Eq. 11 direct force control, closed loop on point masses."""

import numpy as np
import pytest

from netlfd.control.force import DirectForceController
from netlfd.control.variable_impedance import VariableImpedanceController

DT = 1e-3


def test_variable_impedance_static_deflection_follows_state_stiffness():
    """Under a constant external force the mass rests at ``y + K_i^{-1} f`` for the active state."""
    K = np.stack([np.array([[400.0, 100.0], [100.0, 200.0]]), np.diag([2000.0, 50.0])])
    ctrl = VariableImpedanceController(K, damping="critical", mass=2.0)
    T = 6000
    states = np.repeat([0, 1], T // 2)
    y = np.tile([0.1, -0.05], (T, 1))
    ctrl.reset(y, states)
    f_ext = np.array([3.0, -2.0])
    x, v = np.zeros(2), np.zeros(2)
    rest = {}
    for t in range(T):
        F = ctrl.step({"position": x, "velocity": v})
        v = v + DT * (F + f_ext) / 2.0
        x = x + DT * v
        if t in (T // 2 - 1, T - 1):
            rest[states[t]] = x.copy()
    for i in (0, 1):
        np.testing.assert_allclose(rest[i], y[0] + np.linalg.solve(K[i], f_ext), atol=1e-5)


def test_critical_damping_gives_no_overshoot():
    K = np.array([[[900.0, 300.0], [300.0, 400.0]]])
    ctrl = VariableImpedanceController(K, damping="critical", mass=1.0)
    T = 3000
    ctrl.reset(np.tile([1.0, 1.0], (T, 1)), np.zeros(T, dtype=int))
    x, v = np.zeros(2), np.zeros(2)
    w, V = np.linalg.eigh(K[0])
    modal = []
    for _ in range(T):
        F = ctrl.step({"position": x, "velocity": v})
        v = v + DT * F
        x = x + DT * v
        modal.append(V.T @ (x - 1.0))
    modal = np.array(modal)
    start = V.T @ (np.zeros(2) - 1.0)
    # each mode decays without crossing zero (tiny tolerance for the Euler discretisation)
    assert np.all(modal * np.sign(start) > -1e-4)
    assert np.abs(modal[-1]).max() < 1e-4


def test_variable_impedance_rejects_bad_input():
    ctrl = VariableImpedanceController(np.stack([np.eye(2)]), damping=1.0)
    with pytest.raises(ValueError, match="reset"):
        ctrl.step({"position": np.zeros(2), "velocity": np.zeros(2)})
    with pytest.raises(ValueError, match="states must lie"):
        ctrl.reset(np.zeros((3, 2)), np.array([0, 1, 0]))
    ctrl.reset(np.zeros((3, 2)), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="velocity"):
        ctrl.step({"position": np.zeros(2)})
    with pytest.raises(ValueError, match="NaN"):
        ctrl.step({"position": np.array([np.nan, 0.0]), "velocity": np.zeros(2)})


def _press_on_wall(ctrl, T, k_wall, x_d, f_d):
    """Point mass (1 kg) in 3-D above a spring wall at z = 0; returns contact-force history."""
    ctrl.reset(np.tile(x_d, (T, 1)), np.tile(f_d, (T, 1)), velocities=np.zeros((T, 3)))
    x, v = np.array([0.0, 0.0, 0.01]), np.zeros(3)
    contact, pos = [], []
    for _ in range(T):
        # force applied by the mass to the wall (pressing: negative z)
        fe = np.array([0.0, 0.0, -k_wall * max(0.0, -x[2])])
        F = ctrl.step({"position": x, "velocity": v, "force": fe})
        v = v + DT * (F - fe)
        x = x + DT * v
        contact.append(fe[2])
        pos.append(x.copy())
    return np.array(contact), np.array(pos)


def test_direct_force_control_reaches_desired_contact_force():
    f_d = np.array([0.0, 0.0, -5.0])
    x_d = np.array([0.05, -0.02, 0.0])
    ctrl = DirectForceController(
        DT,
        stiffness=[500.0, 500.0, 0.0],
        damping=[45.0, 45.0, 40.0],
        force_gain=[0.0, 0.0, 0.5],
        force_integral_gain=[0.0, 0.0, 20.0],
        integral_limit=5.0,
    )
    contact, pos = _press_on_wall(ctrl, 5000, 2e4, x_d, f_d)
    assert abs(contact[-1] - f_d[2]) < 1e-3 * abs(f_d[2])
    np.testing.assert_allclose(pos[-1, :2], x_d[:2], atol=1e-5)
    # Without the integral term a position offset on z leaves a force error (what K^IF removes).
    p_only = DirectForceController(
        DT, stiffness=[500.0, 500.0, 300.0], damping=40.0, force_gain=[0.0, 0.0, 0.5]
    )
    contact_p, _ = _press_on_wall(p_only, 5000, 2e4, x_d + [0, 0, 0.01], f_d)
    assert abs(contact_p[-1] - f_d[2]) > 1.0


def test_direct_force_control_rejects_bad_input():
    ctrl = DirectForceController(DT, 1.0, 1.0)
    with pytest.raises(ValueError, match="forces have 4 samples"):
        ctrl.reset(np.zeros((5, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="dt"):
        DirectForceController(0.0, 1.0, 1.0)
