"""The ``sim`` link: a simulated world (:mod:`netlfd.robot.worlds`) in this process, in lockstep.

Every state and command goes through the same ROS 2 message conversion as the ``ros2`` link
(:mod:`netlfd.robot.messages`, rosbags' message classes, in process), so the two links give bit-identical
runs. A command for any period but the next is dropped and counted, as the robot node does.
"""

from __future__ import annotations

import numpy as np

from netlfd.robot.link import RobotLink
from netlfd.robot.messages import (
    DEFAULT_ROOT_FRAME,
    command_from,
    command_messages,
    gripper_message,
    observation_from,
    state_messages,
    transform_message,
    transform_of,
)
from netlfd.robot.worlds import World
from netlfd.skill import Command, Observation

__all__ = ["SimLink", "period_ns"]


def period_ns(period: float) -> int:
    """A period in whole nanoseconds (the unit of every stamp)."""
    ns = int(round(float(period) * 1e9))
    if ns <= 0:
        raise ValueError(f"the period must be positive, got {period!r} s")
    return ns


class SimLink(RobotLink):
    """A world in this process behind the message conversion.

    Parameters
    ----------
    world : World
    frame_id : str
        ``frame_id`` of the messages (the root frame).
    """

    lockstep = True

    def __init__(self, world: World, frame_id: str = DEFAULT_ROOT_FRAME) -> None:
        self.world = world
        self.frame_id = frame_id
        self.period_ns = period_ns(world.period)
        self.state_topic = f"the simulated {getattr(world, 'task', 'world')}"
        self._returned = -1
        self.dropped = 0

    def _state(self) -> Observation:
        obs = self.world.observation()
        pose, wrench = state_messages(obs, self.period_ns, self.frame_id)
        w = obs.gripper_width
        gripper = None if w is None else gripper_message(obs.k, self.period_ns, w)
        return observation_from(pose, wrench, self.period_ns, gripper)

    def connect(self, timeout_s: float) -> Observation:
        obs = self._state()
        self._returned = obs.k
        return obs

    def observe(self, timeout_s: float = 0.0) -> Observation | None:
        obs = self._state()
        if obs.k <= self._returned:
            return None
        self._returned = obs.k
        return obs

    def send(self, command: Command) -> None:
        pose, wrench, stiffness = command_messages(command, self.period_ns, self.frame_id)
        received = command_from(pose, wrench, stiffness, self.period_ns)
        if received.k != self.world.k + 1:
            self.dropped += 1
            return
        self.world.apply(received)

    def bottleneck(self, timeout_s: float = 0.0) -> np.ndarray | None:
        pose = self.world.bottleneck()
        return None if pose is None else transform_of(transform_message(pose, self.frame_id))

    def last_message_age(self) -> float:
        return 0.0

    def verdict(self) -> str | None:
        return self.world.verdict()
