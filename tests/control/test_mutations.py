"""Issue 8, item 9: tests for single-line changes of the core that no test noticed before."""

import numpy as np

from netlfd.control import LQT
from netlfd.control.force import DirectForceController
from netlfd.control.reproduction import reproduce
from netlfd.models import GMR, HSMM, GaussianHMM


def test_default_velocity_reference_of_eq11_is_in_m_per_s():
    # x_d moves at 0.1 m/s sampled every dt = 1 ms: the reference velocity is 0.1 m/s, not 1e-4 m/sample.
    dt = 1e-3
    t = np.arange(50)[:, None] * dt
    xd = np.c_[0.1 * t, -0.2 * t, np.zeros_like(t)]
    ctrl = DirectForceController(dt, stiffness=100.0, damping=10.0)
    ctrl.reset(xd, np.zeros_like(xd))
    np.testing.assert_allclose(ctrl.velocities_, np.tile([0.1, -0.2, 0.0], (50, 1)), atol=1e-12)
    ctrl.t_ = 10
    cmd = ctrl.step({"position": xd[10], "velocity": np.zeros(3), "force": np.zeros(3)})
    np.testing.assert_allclose(cmd, 10.0 * np.array([0.1, -0.2, 0.0]), atol=1e-9)  # K^V x'_d


def _unequal_hmm():
    # State 0 explains three times as many samples as state 1.
    rng = np.random.default_rng(0)
    demos = [np.r_[rng.normal(0.0, 0.3, (60, 2)), rng.normal(3.0, 0.3, (20, 2))] for _ in range(4)]
    return GaussianHMM(2, init="kbins", topology="left-right", random_state=0).fit(demos), demos


def test_hmm_gmr_weights_states_by_their_training_occupancy():
    model, demos = _unequal_hmm()
    post = np.concatenate([model.predict_proba(x) for x in demos])
    occupancy = post.sum(axis=0) / post.sum()
    np.testing.assert_allclose(model.mixture_weights_, occupancy, rtol=1e-6)
    assert occupancy[0] > 2.5 * occupancy[1]
    # Independent reference: responsibilities by hand with those weights, at a point between the states.
    gmr = GMR(model, in_dims=[0], out_dims=[1])
    x_in = np.array([[1.5]])
    dens = np.array(
        [
            occupancy[k]
            * np.exp(-0.5 * (1.5 - model.means_[k, 0]) ** 2 / model.covariances_[k, 0, 0])
            / np.sqrt(2 * np.pi * model.covariances_[k, 0, 0])
            for k in range(2)
        ]
    )
    np.testing.assert_allclose(gmr.responsibilities(x_in)[0], dens / dens.sum(), rtol=1e-8)


def test_reproduction_states_are_aligned_with_the_forward_variable():
    rng = np.random.default_rng(1)
    centres = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    demos = [
        centres[np.repeat(np.arange(3), [15, 25, 20])] + 0.1 * rng.normal(size=(60, 2)) for _ in range(5)
    ]
    model = HSMM(3, topology="left-right", init="kbins", random_state=0).fit(demos)
    rep = reproduce(model, LQT(dt=0.01, n_dims=2), 60)
    h = model.forward_variable(n_steps=60)
    np.testing.assert_array_equal(rep.states, h.argmax(axis=1))
    switches = np.flatnonzero(np.diff(rep.states)) + 1
    assert rep.states[0] == 0 and len(switches) == 2
    # The first switch happens where state 1 overtakes state 0 in h, not one step later.
    first = switches[0]
    assert h[first, 1] > h[first, 0] and h[first - 1, 0] >= h[first - 1, 1]
    np.testing.assert_allclose(rep.means, model.means_[h.argmax(axis=1)])
