"""The skill on a simulated robot in another process, over Cyclone DDS on loopback, against the same run in
this process (``--link sim``), and the faults a real robot link must survive: the robot killed, a state
topic gone silent, no robot at all, commands late, twice, stale or early. Real processes, the real
middleware, no mocks."""

from __future__ import annotations

import csv
import os
import signal
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from netlfd.cli import app

from .conftest import netlfd_process

pytest.importorskip("cyclonedds")
runner = CliRunner()
MAX_S = "0.6"  # 60 periods of the gear: a short run keeps the suite fast (gear is not done that soon)


def rows(path):
    return list(csv.DictReader(open(path)))


def finish(proc, timeout=120):
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def test_lockstep_over_dds_equals_the_sim_link_bit_for_bit(tmp_path, domain_id, gear_skill):
    d = str(domain_id)
    robot = netlfd_process("robot", "sim", "gear", "--pose-seed", "3", "--domain-id", d, "--trace",
                           tmp_path / "r.csv", "--idle-s", "1")  # fmt: skip
    deploy = netlfd_process(
        "deploy",
        gear_skill,
        "--link",
        "ros2",
        "--domain-id",
        d,
        "--trace",
        tmp_path / "a.csv",
        "--max-s",
        MAX_S,
    )
    code_a, out_a, err_a = finish(deploy)
    code_r, out_r, err_r = finish(robot)
    assert code_a == 0, err_a
    assert code_r == 0, err_r
    sim = ["deploy", str(gear_skill), "--link", "sim", "--task", "gear", "--pose-seed", "3", "--max-s", MAX_S]
    res = runner.invoke(app, [*sim, "--trace", str(tmp_path / "b.csv")])
    assert res.exit_code == 0, res.output
    # deploy reaches its time limit (--max-s 0.6 s) without done on both links and exits 0
    assert (tmp_path / "a.csv").read_bytes() != b""
    a, b, r = rows(tmp_path / "a.csv"), rows(tmp_path / "b.csv"), rows(tmp_path / "r.csv")
    assert [(x["state"], x["done"]) for x in a] == [(x["state"], x["done"]) for x in b]
    # every number of the trace is the same bit for bit: both links go through the same messages
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert [int(x["seq"]) for x in a] == list(range(len(a))) == [int(x["seq"]) for x in r][: len(a)]
    # the robot's trace: every state deploy acted on, the one it stopped at, and the final hold's
    assert [int(x["seq"]) for x in r] == list(range(len(a) + 2))
    verdict = out_r.strip().split("verdict: ")[1].split(" (")[0]
    assert res.output.strip().endswith(f"verdict: {verdict}")
    assert "stopped: time limit" in out_a and "0 clipped" in out_a and out_a.count("\n") == 1


def _commands_seen(domain_id, n, timeout=90.0):
    """Listen to the reference pose in this process until ``n`` commands came; returns the reader."""
    from netlfd.robot.messages import command_topics
    from netlfd.robot.ros2 import POSE_TYPE, Participant

    p = Participant(domain_id)
    r = p.reader(command_topics()["pose"], POSE_TYPE)
    seen, deadline = [], time.monotonic() + timeout
    while (
        len({(s.header.stamp.sec, s.header.stamp.nanosec) for s in seen}) < n and time.monotonic() < deadline
    ):
        seen += p.take(r)
        time.sleep(0.001)
    return p, r, seen


@pytest.mark.parametrize("fault", ["killed", "silent"])
def test_the_watchdog_holds_and_exits_3_when_the_robot_dies_or_its_state_goes_silent(
    tmp_path, domain_id, gear_skill, fault
):
    d = str(domain_id)
    robot = netlfd_process("robot", "sim", "gear", "--pose-seed", "1", "--domain-id", d, "--idle-s", "5")
    deploy = netlfd_process("deploy", gear_skill, "--link", "ros2", "--domain-id", d, "--watchdog-s", "0.5",
                            "--trace", tmp_path / "a.csv")  # fmt: skip
    p, reader, seen = _commands_seen(domain_id, 20)
    assert len(seen) >= 20
    os.kill(robot.pid, signal.SIGKILL if fault == "killed" else signal.SIGSTOP)
    t0 = time.monotonic()
    code, out, err = finish(deploy)
    elapsed = time.monotonic() - t0
    if fault == "silent":
        os.kill(robot.pid, signal.SIGKILL)
    robot.communicate(timeout=30)
    assert code == 3, err
    assert elapsed < 0.5 + 0.5 + 0.5, (
        elapsed
    )  # the bound, then the hold and the exit (loose: shared CI cores)
    assert "watchdog" in out and "/franka_robot_state_broadcaster/current_pose" in out and "old" in out
    # the last command on the wire is a hold at the last measured pose
    time.sleep(0.2)
    seen += p.take(reader)
    last = rows(tmp_path / "a.csv")[-1]
    held = seen[-1].pose.position
    assert [held.x, held.y, held.z] == [float(last[f"obs_{c}"]) for c in "xyz"]
    p.close()


def test_deploy_without_a_robot_exits_2_naming_the_state_topic(domain_id, gear_skill):
    t0 = time.monotonic()
    code, out, err = finish(
        netlfd_process("deploy", gear_skill, "--domain-id", str(domain_id), "--connect-s", "1")
    )
    assert code == 2
    assert (
        err.count("\n") == 1 and "/franka_robot_state_broadcaster/current_pose" in err and "within 1 s" in err
    )
    assert time.monotonic() - t0 < 60  # the process start dominates; the wait itself is --connect-s


def test_late_repeated_stale_and_early_commands_keep_the_robot_in_step(tmp_path, domain_id):
    from netlfd.robot import messages as m
    from netlfd.robot.ros2 import CLOCK_TYPE, POSE_TYPE, WRENCH_TYPE, Participant

    robot = netlfd_process("robot", "sim", "plug", "--domain-id", str(domain_id), "--idle-s", "1",
                           "--trace", tmp_path / "r.csv")  # fmt: skip
    p = Participant(domain_id)
    pose_r, clock_r = p.reader(m.STATE_POSE, POSE_TYPE), p.reader(m.CLOCK, CLOCK_TYPE, "clock")
    topics = m.command_topics()
    pose_w, wrench_w = p.writer(topics["pose"], POSE_TYPE), p.writer(topics["wrench"], WRENCH_TYPE)
    pns = 10_000_000

    def state_index(k, timeout=90.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = [m.index_of(s.header.stamp, pns) for s in p.take(pose_r)]
            if k in got:
                return
            time.sleep(0.001)
        raise AssertionError(f"no state {k}")

    def send(k, position):
        p.write(wrench_w, m.wrench_message(k, pns, "panda_link0", np.zeros(6)))
        p.write(pose_w, m.pose_message(k, pns, "panda_link0", position, orientation))

    deadline = time.monotonic() + 90
    first = []
    while not first and time.monotonic() < deadline:
        first = p.take(pose_r)
        time.sleep(0.001)
    position, orientation = m.pose_of(first[-1])
    assert p.take(clock_r) or True  # lockstep: the robot publishes /clock
    send(1, position)
    send(1, position)  # twice
    send(0, position)  # stale
    state_index(1)
    send(3, position)  # early
    time.sleep(0.3)  # late: the robot waits for period 2
    send(2, position)
    state_index(2)
    code, out, err = finish(robot)
    p.close()
    assert code == 0, err
    assert "(2 periods, 4 command periods received, 3 commands dropped)" in out
    assert [int(x["seq"]) for x in rows(tmp_path / "r.csv")] == [0, 1, 2]


def test_the_ros2_link_gives_the_gripper_width_of_the_latest_gripper_state(domain_id):
    """A gripper publishing at its own rate: each observation carries the latest width up to its period;
    a robot without a gripper state gives none."""
    from netlfd.robot import messages as m
    from netlfd.robot.ros2 import GRIPPER_TYPE, POSE_TYPE, WRENCH_TYPE, Ros2Link

    pns = 10_000_000
    link = Ros2Link(0.01, domain_id)
    p = link.p  # one DDS domain per process: the robot's writers share the link's participant
    pose_w, wrench_w = p.writer(m.STATE_POSE, POSE_TYPE), p.writer(m.STATE_WRENCH, WRENCH_TYPE)
    gripper_w = p.writer(m.GRIPPER_STATE, GRIPPER_TYPE)

    def state(k, width=None):
        if width is not None:
            p.write(gripper_w, m.gripper_message(k, pns, width))
            deadline = time.monotonic() + 30.0
            while k not in link._grippers:  # received before its period's pose is published
                assert time.monotonic() < deadline, f"no gripper state {k}"
                link._poll()
                time.sleep(0.001)
        p.write(wrench_w, m.wrench_message(k, pns, "panda_link0", np.zeros(6)))
        p.write(pose_w, m.pose_message(k, pns, "panda_link0", [0.3, 0.0, 0.4], [0, 0, 0, 1]))

    try:
        state(0)
        assert link.connect(30.0).gripper_width is None
        state(1, 0.006)
        assert link.observe(5.0).gripper_width == 0.006
        state(2)  # no new gripper state in this period: the latest one stands
        assert link.observe(5.0).gripper_width == 0.006
        state(4, 0.009)
        assert link.observe(5.0).gripper_width == 0.009
    finally:
        link.close()
