"""The simulated robot node: an insertion world served behind franka_ros2's and the controller's topics.

Lockstep (default): a command's period index is its ``header.stamp`` on the simulated clock (index x
period). The robot runs a period only for the next index; a stale, repeated or early stamp is dropped and
counted. It stamps each state with the index it ran and publishes ``/clock`` with it. The first state,
before any command, is stamped 0. Realtime (``realtime=True``): from the first command on, a period runs
every period of wall time with the newest command received, and no ``/clock`` is published.

It publishes the bottleneck pose (transient local) once, runs no period past the world's time limit, and
keeps answering with its last state (every :data:`REPUBLISH_S` while no command comes) until ``idle_s``
after the last command; then it returns its verdict, as the insertion study judges the world.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netlfd.data.atomic import atomic_path
from netlfd.robot.messages import (
    BOTTLENECK,
    CLOCK,
    DEFAULT_CONTROLLER,
    DEFAULT_ROOT_FRAME,
    GRIPPER_STATE,
    STATE_POSE,
    STATE_WRENCH,
    clock_message,
    command_from,
    command_topics,
    gripper_message,
    index_of,
    state_messages,
    transform_message,
)
from netlfd.robot.sim import period_ns
from netlfd.robot.worlds import InsertionWorld
from netlfd.skill import Command

__all__ = ["REPUBLISH_S", "NodeResult", "serve", "NODE_TRACE_COLUMNS"]

REPUBLISH_S = 0.05
#: ``sent_s``: the host's monotonic clock when the state was first published, s (one-way latency on a host).
NODE_TRACE_COLUMNS = (
    "seq", "t", "x", "y", "z", "qx", "qy", "qz", "qw", "fx", "fy", "fz", "tx", "ty", "tz", "sent_s"
)  # fmt: skip


@dataclass
class NodeResult:
    """What the node did: periods run, commands dropped (stale, repeated or early), its verdict, and the
    distinct command periods received."""

    periods: int
    dropped: int
    verdict: str
    received: int = 0

    def line(self) -> str:
        """The one line the node prints."""
        return (
            f"verdict: {self.verdict} ({self.periods} periods, {self.received} command periods received, "
            f"{self.dropped} commands dropped)"
        )


def serve(
    task: str,
    pose_seed: int,
    domain_id: int | None = None,
    config: str | None = None,
    realtime: bool = False,
    trace: str | Path | None = None,
    idle_s: float = 2.0,
    time_limit: float | None = None,
    controller: str = DEFAULT_CONTROLLER,
    frame_id: str = DEFAULT_ROOT_FRAME,
    ready=None,
) -> NodeResult:
    """Serve ``task`` at ``pose_seed`` until ``idle_s`` after the last command (module docstring).

    Parameters
    ----------
    ready : callable, optional
        Called once the first state is published (e.g. to print that the node is up).
    """
    from netlfd.robot.ros2 import CLOCK_TYPE, GRIPPER_TYPE, POSE_TYPE, WRENCH_TYPE, Participant

    # a period of a throwaway copy first: the compiled kernels load before the first state is published
    warm = InsertionWorld(task, pose_seed, time_limit)
    warm.apply(Command(1, warm.observation().position, warm.observation().orientation))
    warm.env.close()
    world = InsertionWorld(task, pose_seed, time_limit)
    pns = period_ns(world.period)
    p = Participant(domain_id, config)
    topics = command_topics(controller)
    pose_w, wrench_w = p.writer(STATE_POSE, POSE_TYPE), p.writer(STATE_WRENCH, WRENCH_TYPE)
    gripper_w = p.writer(GRIPPER_STATE, GRIPPER_TYPE)
    clock_w = None if realtime else p.writer(CLOCK, CLOCK_TYPE, "clock")
    bn_w = p.writer(BOTTLENECK, POSE_TYPE, "latched")
    pose_r, wrench_r = p.reader(topics["pose"], POSE_TYPE), p.reader(topics["wrench"], WRENCH_TYPE)
    stiff_r = p.reader(topics["stiffness"], WRENCH_TYPE)
    p.write(bn_w, transform_message(world.bottleneck(), frame_id))
    rows: list[list] = []

    def publish() -> None:
        obs = world.observation()
        pose, wrench = state_messages(obs, pns, frame_id)
        if clock_w is not None:
            p.write(clock_w, clock_message(obs.k, pns))
        if obs.gripper_width is not None:  # before the pose: a link takes a period once its pose is there
            p.write(gripper_w, gripper_message(obs.k, pns, obs.gripper_width))
        p.write(wrench_w, wrench)
        p.write(pose_w, pose)

    def record() -> None:
        obs = world.observation()
        nums = np.r_[obs.position, obs.orientation, obs.wrench]
        rows.append([obs.k, repr(obs.k * world.period), *(repr(float(v)) for v in nums), 0.0])

    def publish_new() -> None:
        rows[-1][-1] = repr(time.monotonic())
        publish()

    record()
    publish_new()
    if ready is not None:
        ready()
    dropped = 0
    received: set[int] = set()
    wrenches: dict[int, object] = {}
    last_command = None
    last_publish = time.monotonic()
    latest: Command | None = None
    next_tick = time.monotonic() + world.period
    while True:
        now = time.monotonic()
        if last_command is not None and now - last_command > idle_s:
            break
        p.take(stiff_r)  # stiffness: the world's controller keeps its own law (docs/robot.md)
        for msg in p.take(wrench_r):
            wrenches[index_of(msg.header.stamp, pns)] = msg
        poses = p.take(pose_r)
        if poses:
            last_command = time.monotonic()
        for msg in poses:
            k = index_of(msg.header.stamp, pns)
            received.add(k)
            cmd = command_from(msg, wrenches.pop(k, None), None, pns)
            if realtime:
                if latest is None:  # the wall clock starts with the first command
                    next_tick = time.monotonic() + world.period
                latest = cmd
                continue
            if k != world.k + 1 or world.timed_out():
                dropped += int(k != world.k + 1)
                publish()  # answer with the last state
                continue
            world.apply(cmd)
            record()
            publish_new()
            last_publish = time.monotonic()
            for old in [j for j in wrenches if j <= k]:
                del wrenches[old]
        if realtime and latest is not None and time.monotonic() >= next_tick:
            next_tick += world.period
            if not world.timed_out():
                world.apply(Command(world.k + 1, latest.position, latest.orientation, latest.wrench))
                record()
                publish_new()
            else:
                publish()
            last_publish = time.monotonic()
        elif time.monotonic() - last_publish > REPUBLISH_S:
            publish()
            last_publish = time.monotonic()
        time.sleep(0.0002)
    if trace is not None:
        path = Path(trace)
        with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(NODE_TRACE_COLUMNS)
            out.writerows(rows)
    result = NodeResult(world.k, dropped, world.verdict(), len(received))
    p.close()
    return result
