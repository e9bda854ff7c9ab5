"""The executor stops on what the robot senses: a final state reached and held in depth, orientation and
force; scripted observation sequences that obey and break the rule."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from netlfd.online.executor import OnlineExecutor
from netlfd.online.pathplan import PathPlanner

FINAL = np.array([0.001, 0.0, 0.010, 0.0, 0.0, 0.0, 0.0, 0.0, -5.0])


def chain_model():
    """Start -> middle -> final, 9-dimensional: the final state pushes on a seat at 10 mm with 5 N."""
    means = np.stack([np.zeros(9), 0.5 * FINAL, FINAL])
    means[1, 8] = 0.0
    a = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    covs = np.stack([np.diag([1e-6] * 3 + [1e-4] * 3 + [0.01] * 3)] * 3)
    return SimpleNamespace(means_=means, covariances_=covs, transmat_=a, final_states_=np.array([2]))


def run(observe, steps=200, **options):
    """Feed ``observe(k)`` for ``steps`` steps (robot at rest); the step at which done came, or None."""
    model = chain_model()
    ex = OnlineExecutor(PathPlanner(model, model.final_states_, 1), **options)
    ex.reset()
    for k in range(steps):
        obs = SimpleNamespace(d=observe(k), tcp_velocity=np.zeros(6))
        if ex.step(obs).done:
            return k
    return None


def test_done_when_a_final_state_is_held_in_depth_orientation_and_force():
    # seated with a 1.5 mm lateral offset (a coarse-stage error): x and y are not compared
    seated = FINAL + np.array([0.0015, -0.001, 0, 0, 0, np.deg2rad(6.0), 0.5, -0.5, 0.3])
    k = run(lambda k: seated)
    assert k is not None and k * 0.01 == pytest.approx(0.3, abs=0.02)  # after hold_time


@pytest.mark.parametrize(
    "offset",
    [
        np.array([0, 0, -0.003, 0, 0, 0, 0, 0, 0]),  # 3 mm short of the seat's depth
        np.array([0, 0, 0, 0, 0, np.deg2rad(30.0), 0, 0, 0]),  # a turn not finished
        np.array([0, 0, 0, 0, 0, 0, 0, 0, 6.0]),  # not pressing as the demonstrations ended
    ],
)
def test_no_done_when_depth_orientation_or_force_differ(offset):
    assert run(lambda k: FINAL + offset) is None


def test_no_done_while_moving_or_when_the_hold_is_broken():
    model = chain_model()
    ex = OnlineExecutor(PathPlanner(model, model.final_states_, 1))
    ex.reset()
    for _ in range(100):
        moving = SimpleNamespace(d=FINAL, tcp_velocity=np.array([0.01, 0, 0, 0, 0, 0]))
        assert not ex.step(moving).done
    # held for 0.2 s, then a force spike: the hold starts again
    for k in range(60):
        force = 8.0 if k == 20 else 0.0
        d = FINAL + np.array([0, 0, 0, 0, 0, 0, 0, 0, force])
        done = ex.step(SimpleNamespace(d=d, tcp_velocity=np.zeros(6))).done
        assert done == (k >= 20 + 30)
        if done:
            break
    assert done


def test_force_tolerance_widens_with_the_states_spread():
    off = FINAL + np.array([0, 0, 0, 0, 0, 0, 0, 0, 4.0])
    assert run(lambda k: off) is None
    assert run(lambda k: off, force_std=np.full((3, 3), 1.5)) is not None


def run_with_width(width, steps=200, **options):
    """As :func:`run` at the final state, with the gripper's width ``width(k)`` (m) in every observation;
    returns (step of done or None, the executor)."""
    model = chain_model()
    ex = OnlineExecutor(PathPlanner(model, model.final_states_, 1), **options)
    ex.reset()
    for k in range(steps):
        obs = SimpleNamespace(d=FINAL, tcp_velocity=np.zeros(6), gripper_width=width(k))
        if ex.step(obs).done:
            return k, ex
    return None, ex


def test_no_done_once_the_gripper_width_left_its_start():
    """A part that turned in the fingers opens them: from then on the hand's pose at a final state says
    nothing about the part, and the run is never done, even when the width comes back (a hex shank a whole
    flat further)."""
    # 6 mm bow, pried 2 mm open after 0.05 s, back at 6 mm after 0.1 s
    k, ex = run_with_width(lambda k: 0.008 if 5 <= k < 10 else 0.006)
    assert k is None and ex.grasp_lost_
    # a change within the tolerance (0.9 mm) and a still grip stop as before, after hold_time
    for width in (lambda k: 0.006 + 0.0009 * (k >= 5), lambda k: 0.006):
        k, ex = run_with_width(width)
        assert k is not None and k * 0.01 == pytest.approx(0.3, abs=0.02) and not ex.grasp_lost_


def test_the_grasp_check_is_off_without_a_width_or_a_tolerance():
    k, ex = run_with_width(lambda k: 0.006 + 0.01 * (k >= 5), grasp_width_tol=None)
    assert k is not None and not ex.grasp_lost_
    assert run(lambda k: FINAL) is not None  # observations without gripper_width
    with pytest.raises(ValueError, match="grasp_width_tol"):
        OnlineExecutor(PathPlanner(chain_model(), np.array([2]), 1), grasp_width_tol=0.0)
