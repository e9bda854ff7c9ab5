"""The offline baselines: HSMM10 + LQT reaches the final pose on a clean task, the wrench channel is
regressed and commanded, the offline stop rule."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from netlfd.studies.insertion.baselines import gmr_trajectory, hsmm_lqt_trajectory
from netlfd.studies.insertion.trials import _run_offline


def clean_demos(n=5, seed=0):
    """A clean insertion: descend 40 mm with a smooth profile, turn 20 deg, press with 10 N at the end."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n):
        T = int(rng.integers(280, 340))
        s = np.linspace(0.0, 1.0, T)
        d = np.zeros((T, 9))
        d[:, 2] = 0.04 * (3 * s**2 - 2 * s**3)
        d[:, 5] = np.deg2rad(20.0) * np.clip(2 * s - 1, 0, 1)
        d[:, 8] = -10.0 * (s > 0.8)
        d += rng.normal(0.0, 1e-5, d.shape) * np.r_[np.ones(6), 1e3 * np.ones(3)]
        demos.append(d)
    return demos


def test_hsmm10_with_lqt_reaches_the_final_pose_on_a_clean_task():
    demos = clean_demos()
    end = np.mean([d[-1, :6] for d in demos], axis=0)
    pose, force = hsmm_lqt_trajectory(demos, 10, seed=0)
    assert force is None and pose.shape == (max(map(len, demos)), 6)
    # within the final state's own spread (its mean averages the last stretch of the turn)
    assert abs(pose[-1, 2] - end[2]) < 0.001 and abs(pose[-1, 5] - end[5]) < np.deg2rad(2.0)
    np.testing.assert_allclose(pose[0], 0.0, atol=1e-9)  # from rest at the bottleneck


@pytest.mark.parametrize("fit", ["gmm", "hsmm"])
def test_baselines_regress_the_demonstrated_wrench(fit):
    demos = clean_demos()
    if fit == "gmm":
        pose, force = gmr_trajectory(demos, 10, seed=0, with_force=True)
    else:
        pose, force = hsmm_lqt_trajectory(demos, 10, seed=0, with_force=True)
    assert force.shape == (len(pose), 3)
    assert force[-1, 2] == pytest.approx(-10.0, abs=1.0) and abs(force[len(force) // 4, 2]) < 1.0


class RecordingWorld:
    """Stands in for an InsertionEnv: records what a trial commands; the arm is still from the start."""

    decision_dt = 0.01

    def __init__(self, limit_s):
        self.limit_s, self.time, self.commands = limit_s, 0.0, []

    def reset(self):
        return SimpleNamespace(tcp_velocity=np.zeros(6))

    def timed_out(self):
        return self.time >= self.limit_s - 1e-9

    def step(self, target, wrench=None):
        self.commands.append((np.array(target), None if wrench is None else np.array(wrench)))
        self.time += self.decision_dt
        return SimpleNamespace(tcp_velocity=np.zeros(6))


def test_offline_trial_commands_the_negated_force_and_stops_when_played_out_and_still():
    pose = np.zeros((50, 6))
    force = np.tile([0.0, 0.0, -8.0], (50, 1))
    world = RecordingWorld(limit_s=5.0)
    result = _run_offline(world, pose, force)
    assert result["stop"] == "end"
    # played out, then still for 0.3 s (30 observations: the one after the last sample, 29 more holds)
    assert len(world.commands) == 50 + 29
    np.testing.assert_allclose(world.commands[0][1], [0.0, 0.0, 8.0])  # pushes as the demonstrations felt
    short = RecordingWorld(limit_s=0.2)
    assert _run_offline(short, pose, None)["stop"] == "timeout"
    assert all(w is None for _, w in short.commands)
