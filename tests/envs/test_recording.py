"""The Panda recording (netlfd.envs.recording): encoder quantisation through the kinematics, the
external-wrench estimate's noise, decimation to the 100 Hz decision steps, the ideal recording as it was."""

import hashlib

import mujoco
import numpy as np
import pytest
from scipy import stats

from netlfd.envs.insertion import InsertionParams
from netlfd.envs.plug import PlugParams
from netlfd.envs.recording import (
    ENCODER_STEP,
    WRENCH_FORCE_NOISE_STD,
    WRENCH_TORQUE_NOISE_STD,
    check_recording,
    external_wrench,
    quantise_angles,
)
from netlfd.envs.tasks import TASKS, make_insertion_task
from netlfd.studies.insertion import InsertionStudyConfig

from helpers.panda_dh import dh_tcp

# The plug world of pose seed 3 driven 6 mm off the socket's axis onto its face (contact from step ~50).
_PUSH = [np.array([0.006, 0.0, 0.0004 * k, 0.0, 0.0, 0.0]) for k in range(70)]
# SHA-256 of those observations (d, q, tcp_pose, force_world, torque_world of reset and 70 steps) as the
# code before the Panda recording gave them (commit 8b0b38e, then the only recording): "ideal" must keep them.
_IDEAL_DIGEST = "571ebcd7fae33b81466d034698494be110287ad58c8f087aaa5378da5b04e598"


def _plug(**options):
    return make_insertion_task("plug", pose_seed=3, params=PlugParams(**options))


def _digest(observations) -> str:
    rows = [
        np.concatenate([o.d, o.q, o.tcp_pose.ravel(), o.force_world, o.torque_world]) for o in observations
    ]
    return hashlib.sha256(np.concatenate(rows).tobytes()).hexdigest()


def test_ideal_recording_is_the_earlier_one_bit_for_bit():
    env = _plug(recording="ideal")
    obs = [env.reset()] + [env.step(t) for t in _PUSH]
    assert _digest(obs) == _IDEAL_DIGEST


def test_panda_recording_is_the_default_and_changes_no_physics():
    assert InsertionParams().recording == "panda"
    assert InsertionStudyConfig().recording == "panda"
    ideal, panda = _plug(recording="ideal"), _plug()
    ideal.reset()
    panda.reset()
    for t in _PUSH:
        ideal.step(t)
        panda.step(t)
    # The recording reads the state; the world evolves the same.
    np.testing.assert_array_equal(ideal.data.qpos, panda.data.qpos)


def test_pose_is_the_quantised_encoders_through_the_kinematics():
    env = _plug()
    env.reset()
    tcp_z = float(env.model.site("tcp").pos[2])
    off = 0
    for t in _PUSH[:30]:
        obs = env.step(t)
        counts = obs.q / ENCODER_STEP
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        true_q = env.data.qpos[:7]
        assert np.all(np.abs(obs.q - true_q) <= ENCODER_STEP / 2 + 1e-12)
        off += int(np.count_nonzero(obs.q != true_q))
        np.testing.assert_allclose(obs.tcp_pose, dh_tcp(obs.q, tcp_z), atol=1e-9)
    assert off > 0  # the angles were rounded, not passed through


def test_quantise_angles():
    step = 0.01
    np.testing.assert_allclose(quantise_angles([0.0149, 0.0151, -0.0251], step), [0.01, 0.02, -0.03])
    np.testing.assert_array_equal(quantise_angles([0.123], 0.0), [0.123])


def test_wrench_estimate_inverts_the_jacobian_transpose():
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(6, 7))
    w = rng.normal(size=6)
    np.testing.assert_allclose(external_wrench(jac, jac.T @ w), w, atol=1e-12)


def test_wrench_estimate_is_numpys_pseudo_inverse_bit_for_bit():
    """external_wrench restates numpy.linalg.pinv's steps (for speed): the same bits, full rank or not."""
    rng = np.random.default_rng(6)
    for i in range(300):
        jac = rng.normal(size=(6, 7)) * 10.0 ** rng.integers(-3, 2)
        if i % 3 == 0:
            jac[5] = 2.0 * jac[4]  # a singular direction: pinv's cut-off zeroes it
        if i % 5 == 0:
            jac[:, 3] = 0.0
        tau = rng.normal(size=7)
        np.testing.assert_array_equal(external_wrench(jac, tau), np.linalg.pinv(jac.T) @ tau)


def test_wrench_about_the_flange_moves_the_torque_by_the_lever_arm():
    env = _plug()
    env.reset()
    for t in _PUSH[:60]:  # in contact with the socket's face from about step 50
        env.step(t)
    rec = env._recorder
    state = rec.rng.bit_generator.state
    at_tcp = rec.wrench(env.data)
    rec.rng.bit_generator.state = state  # the same noise draw
    at_flange = rec.wrench_about_flange(env.data)
    arm = env.data.site_xpos[rec.tcp_site] - env.data.site_xpos[rec.ft_site]
    assert np.linalg.norm(at_tcp[:3]) > 1.0
    np.testing.assert_array_equal(at_flange[:3], at_tcp[:3])
    np.testing.assert_array_equal(at_flange[3:], at_tcp[3:] + np.cross(arm, at_tcp[:3]))


def test_panda_observation_velocity_is_the_tcp_jacobian_of_the_state():
    """The TCP velocity of a Panda observation comes through the Jacobian the wrench estimate computed: the
    one of the same site at the same state, as computing it again gives."""
    env = _plug()
    env.reset()
    for t in _PUSH[:60]:
        obs = env.step(t)
    jac = np.zeros((6, env.model.nv))
    mujoco.mj_jacSite(env.model, env.data, jac[:3], jac[3:], env.model.site("tcp").id)
    twist = jac[:, :7] @ env.data.qvel[:7]
    rot_t = env._bn_inv[:3, :3]
    assert np.linalg.norm(twist) > 0.0
    np.testing.assert_array_equal(obs.tcp_velocity, np.concatenate([rot_t @ twist[:3], rot_t @ twist[3:]]))


def _hold(env, steps):
    env.reset()
    hold = np.zeros(6)
    obs = [env.step(hold) for _ in range(steps)]
    force = np.array([o.force_world for o in obs])
    # Back from the flange to the TCP, about which the estimate's torque noise is stated.
    arm = env.data.site_xpos[env.model.site("tcp").id] - env.data.site_xpos[env.model.site("ft").id]
    torque = np.array([o.torque_world for o in obs]) - np.cross(arm, force)
    return force, torque


def test_wrench_noise_at_a_static_hold_has_the_stated_spread_per_100hz_sample():
    env = make_insertion_task("plug", pose_seed=None)  # in free space at the bottleneck: no contact
    n = 400
    force, torque = _hold(env, n)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n - 1)
    for values, sigma in ((force, WRENCH_FORCE_NOISE_STD), (torque, WRENCH_TORQUE_NOISE_STD)):
        for axis in range(3):
            x = values[:, axis]
            assert lo < (n - 1) * x.var(ddof=1) / sigma**2 < hi, (axis, x.std(ddof=1), sigma)
            assert abs(x.mean()) < 4 * sigma / np.sqrt(n)
            # One 1 kHz sample per step: consecutive 100 Hz samples are independent.
            assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 4 / np.sqrt(n)


def test_wrench_estimate_agrees_with_the_wrist_sensor_in_static_contact():
    ideal, panda = _plug(recording="ideal"), _plug(recording="panda", wrench_noise_std=(0.0, 0.0))
    ideal.reset()
    panda.reset()
    press = _PUSH[-1]
    for t in _PUSH + [press] * 100:
        a, b = ideal.step(t), panda.step(t)
    assert a.force_world[2] > 10.0  # pressed onto the socket's face
    np.testing.assert_allclose(b.force_world, a.force_world, atol=0.1)


def test_wrench_estimate_reads_a_known_applied_wrench():
    # A force and torque on the held part (at its centre of mass), as in the wrist sensor's own test.
    env = make_insertion_task("key", pose_seed=3, params=TASKS["key"].params_class(wrench_noise_std=(0, 0)))
    env.reset()
    tool = env.model.body("tool").id
    force, torque = np.array([2.0, 1.0, -4.0]), np.array([0.1, -0.2, 0.3])
    env.data.xfrc_applied[tool] = np.concatenate([force, torque])
    for k in range(60):
        obs = env.step(np.zeros(6))
        if k in (0, 59):  # moving at first, at rest at the end: the estimate is the model's, not a spring's
            arm = env.data.xipos[tool] - env.data.site_xpos[env.model.site("ft").id]
            np.testing.assert_allclose(obs.force_world, force, atol=1e-6)
            np.testing.assert_allclose(obs.torque_world, torque + np.cross(arm, force), atol=1e-6)


def test_decimation_takes_the_state_at_the_last_tick_not_the_mean():
    options = dict(wrench_noise_std=(0.0, 0.0), max_target_speed=None, max_target_angular_speed=None)
    coarse = _plug(**options)
    fine = _plug(control_ticks=1, **options)
    coarse.reset()
    fine.reset()
    gap = 0.0
    for t in _PUSH:
        a = coarse.step(t)
        ticks = [fine.step(t) for _ in range(10)]
        b = ticks[-1]
        np.testing.assert_allclose(a.tcp_pose, b.tcp_pose, atol=1e-9)
        np.testing.assert_allclose(a.force_world, b.force_world, atol=1e-6)
        mean = np.mean([o.force_world for o in ticks], axis=0)
        gap = max(gap, float(np.max(np.abs(mean - b.force_world))))
    assert gap > 0.1  # the contact's transient: an average would differ


def test_recording_is_validated():
    with pytest.raises(ValueError, match="recording"):
        check_recording("perfect")
    with pytest.raises(ValueError, match="recording"):
        make_insertion_task("plug", params=PlugParams(recording="perfect"))
    with pytest.raises(ValueError, match="encoder_step"):
        make_insertion_task("plug", params=PlugParams(encoder_step=-1.0))
    with pytest.raises(ValueError, match="recording"):
        InsertionStudyConfig(recording="perfect").check()
