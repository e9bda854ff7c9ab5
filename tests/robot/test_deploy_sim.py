"""``netlfd deploy --link sim``: the policy loop on a world in this process. The workspace box clips (and
counts) what leaves it, skills whose channels do not map are refused in one line, a writing skill runs on
the follower, and ``--link ros2`` without Cyclone DDS says in one line how to install it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from netlfd.cli import app
from netlfd.robot.deploy import Limits, deploy, limits_of
from netlfd.robot.sim import SimLink
from netlfd.robot.worlds import make_world
from netlfd.skill import Skill, policy_from_skill_file

from .conftest import FIXTURES, SRC
from helpers.reproduce_fixtures import FIXTURES as REPRODUCE
from helpers.skill_data import stroke_demos

runner = CliRunner()


def test_a_command_outside_the_workspace_box_is_clipped_and_counted_never_sent_raw():
    policy = policy_from_skill_file(FIXTURES / "gear.npz")
    link = SimLink(make_world("gear", 2, 0.3))
    first = link.connect(1.0)
    bn = link.bottleneck()
    frames = {"bottleneck": bn}
    full = limits_of(policy, first, frames)
    # the box of the demonstrations, its depth cut 3 mm below the start: the approach must be clipped
    start_z = (np.linalg.inv(bn) @ np.r_[first.position, 1.0])[2]
    hi = full.hi.copy()
    hi[2] = start_z + 0.003
    box = Limits(full.frame, full.lo, hi, full.force_max)
    sent = []
    send = link.send
    link.send = lambda c: (sent.append(c), send(c))[1]
    res = deploy(policy, link, frames, max_s=0.3, limits=box, first=first)
    assert res.clipped > 0 and res.stop == "time limit" and res.exit_code == 0
    # nothing beyond the box reached the robot (but the final hold, at the pose the robot measured)
    local_z = [(np.linalg.inv(bn) @ np.r_[c.position, 1.0])[2] for c in sent[:-1]]
    assert max(local_z) <= hi[2] + 1e-12
    assert res.sent == len(sent) == res.periods + 1  # every period and the final hold
    assert f"{res.clipped} clipped" in res.summary()


def test_skills_whose_channels_do_not_map_are_refused_in_one_line(tmp_path):
    from netlfd.data import Dataset, Demonstration
    from netlfd.skill import learn

    ds = stroke_demos()
    renamed = Dataset(
        [Demonstration(d.data, ("q.0", "q.1", "vq.0", "vq.1"), d.t, None, {}) for d in ds.demonstrations]
    )
    learn(renamed, ["q.0", "q.1"], ["vq.0", "vq.1"], "whsmm", 2, n_iter=2).save(tmp_path / "joints.npz")
    res = runner.invoke(app, ["deploy", str(tmp_path / "joints.npz"), "--link", "sim", "--task", "writing"])
    assert res.exit_code == 2
    assert res.output.count("\n") == 1 and "'q.0' does not map to a robot command" in res.output


def test_a_writing_skill_runs_on_the_follower_through_the_sim_link(tmp_path):
    from netlfd.skill import reproduce_skill

    skill = Skill.load(REPRODUCE / "writing.npz")
    trace = tmp_path / "w.csv"
    args = [
        "deploy",
        str(REPRODUCE / "writing.npz"),
        "--link",
        "sim",
        "--task",
        "writing",
        "--trace",
        str(trace),
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "stopped: done" in res.output and "verdict: ran" in res.output and " 0 clipped" in res.output
    rows = np.genfromtxt(trace, delimiter=",", names=True)
    assert len(rows) == skill.card["mean_length"]
    # the start is the first state's mean; offline, the kinematic robot draws the letter from there
    ref = reproduce_skill(skill, np.asarray(skill.model.means_)[0][:2]).data[:, :2]
    path = np.column_stack([rows["obs_x"], rows["obs_y"]])
    gap = np.min(np.linalg.norm(path[:, None] - ref[None], axis=2), axis=1)
    # the follower lags its impedance but writes the letter: within 5 mm of the offline path, to its end
    assert gap.max() < 0.005 and np.linalg.norm(path[-1] - ref[-1]) < 0.005
    assert np.all(np.ptp(path, axis=0) > 0.5 * np.ptp(ref, axis=0))


def test_the_ros2_link_without_cyclonedds_says_how_to_install_it():
    code = "import sys; sys.modules['cyclonedds'] = None; from netlfd.cli import main; main()"
    out = subprocess.run(
        [sys.executable, "-c", code, "deploy", str(FIXTURES / "gear.npz"), "--link", "ros2"],
        capture_output=True, text=True, env={"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin"}, timeout=300,
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "pip install 'netlfd[ros2]'" in out.stderr


@pytest.mark.parametrize("bad", [["--connect-s", "0"], ["--link", "serial"], ["--bottleneck", "1,2"]])
def test_bad_options_are_one_line_errors(bad):
    res = runner.invoke(app, ["deploy", str(FIXTURES / "gear.npz"), *bad])
    assert res.exit_code == 2 and res.output.count("\n") == 1


def test_limits_clip_position_force_and_stiffness_and_hold_a_non_finite_command():
    from netlfd.skill import Command

    box = Limits(np.eye(4), np.zeros(3), np.ones(3), 10.0)
    q = np.array([0.0, 0.0, 0.0, 1.0])
    hold = Command(1, np.full(3, 0.5), q)
    inside = Command(
        1, np.full(3, 0.5), q, np.r_[3.0, 0, 0, 0, 0, 0], np.r_[np.full(3, 500.0), np.full(3, 20.0)]
    )
    assert box.clip(inside, hold) == (inside, False)
    out, clipped = box.clip(
        Command(1, [2.0, -1.0, 0.5], q, np.r_[0, 0, -40.0, 0, 0, 0], np.full(6, 5000.0)), hold
    )
    assert clipped and np.array_equal(out.position, [1.0, 0.0, 0.5])
    assert np.allclose(out.wrench, [0, 0, -10.0, 0, 0, 0]) and np.array_equal(
        out.stiffness, [2000] * 3 + [300] * 3
    )
    out, clipped = box.clip(Command(1, [np.nan, 0, 0], q, np.zeros(6)), hold)
    assert clipped and np.array_equal(out.position, hold.position) and out.wrench is None


def test_an_ohmm_pa_start_outside_the_demonstrated_box_is_refused_unless_forced():
    far = ["--bottleneck", "0.4,0.1,0.3,1,0,0,0", "--max-s", "0.05"]  # 10 cm and more from where the arm is
    res = runner.invoke(app, ["deploy", str(FIXTURES / "gear.npz"), "--link", "sim", "--task", "gear", *far])
    assert res.exit_code == 2 and res.output.count("\n") == 1
    assert "in the bottleneck frame, outside the demonstrated" in res.output and "--force" in res.output
    res = runner.invoke(
        app, ["deploy", str(FIXTURES / "gear.npz"), "--link", "sim", "--task", "gear", *far, "--force"]
    )
    assert res.exit_code == 0, res.output


def test_the_sim_link_carries_the_insertion_worlds_gripper_width():
    """The in-process link goes through the same gripper message as the ros2 link: the key's bow, 6 mm
    between the pads, arrives as the observation's width."""
    from netlfd.robot.sim import SimLink
    from netlfd.robot.worlds import InsertionWorld

    world = InsertionWorld("key", 3)
    obs = SimLink(world).connect(1.0)
    assert obs.gripper_width == world.observation().gripper_width
    assert abs(obs.gripper_width - 0.006) < 1e-5
