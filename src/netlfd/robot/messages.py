"""ROS 2 wire messages of the robot link, as rosbags' message classes, and the conversion to and from the
skill policy's :class:`~netlfd.skill.Observation` and :class:`~netlfd.skill.Command`.

Every link builds its observation through these functions (the in-process ``sim`` link too), so the runs
of two links are bit-identical: every number on the wire is a float64 and every stamp an integer count of
nanoseconds.

Topics (ROS names; DDS topics are ``rt/`` + the name without its leading slash), with their types:

===============================================================  ============================================
``/franka_robot_state_broadcaster/current_pose``                 geometry_msgs/PoseStamped, TCP in the base
``/franka_robot_state_broadcaster/external_wrench_in_base_frame`` geometry_msgs/WrenchStamped, of the
                                                                 robot on the environment (libfranka's
                                                                 sign), base axes
``<controller>/reference_pose``                                  geometry_msgs/PoseStamped, target pose
``<controller>/set_cartesian_wrench``                            geometry_msgs/WrenchStamped, base axes
``<controller>/set_cartesian_stiffness``                         geometry_msgs/WrenchStamped (force:
                                                                 translational N/m, torque: rotational
                                                                 N m/rad)
``/franka_gripper/joint_states``                                 sensor_msgs/JointState of the Franka Hand's
                                                                 two finger joints, each at half the width
                                                                 (optional: a robot without it gives no
                                                                 gripper width)
``/netlfd/bottleneck_pose``                                      geometry_msgs/PoseStamped (transient local)
``/clock``                                                       rosgraph_msgs/Clock (simulated time)
===============================================================  ============================================

Stamps: period ``k`` is ``k x period`` on the simulated clock (in lockstep the stamp *is* the index).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from netlfd.data.robot_state import WRENCH_SIGN
from netlfd.skill import Command, Observation

__all__ = [
    "DISTROS",
    "STATE_POSE",
    "STATE_WRENCH",
    "GRIPPER_STATE",
    "GRIPPER_JOINTS",
    "BOTTLENECK",
    "CLOCK",
    "DEFAULT_CONTROLLER",
    "DEFAULT_ROOT_FRAME",
    "STIFFNESS_LIMITS",
    "command_topics",
    "typestore",
    "msg_type",
    "stamp",
    "index_of",
    "pose_message",
    "wrench_message",
    "gripper_message",
    "width_of",
    "clock_message",
    "state_messages",
    "observation_from",
    "command_messages",
    "command_from",
    "pose_of",
    "transform_message",
    "transform_of",
]

#: The ROS 2 distributions whose message definitions the link is checked against (same bytes for these).
DISTROS = ("humble", "jazzy")
STATE_POSE = "/franka_robot_state_broadcaster/current_pose"
STATE_WRENCH = "/franka_robot_state_broadcaster/external_wrench_in_base_frame"
#: The Franka Hand's state as franka_gripper publishes it (its node's namespace may differ on a lab's setup).
GRIPPER_STATE = "/franka_gripper/joint_states"
#: Its two finger joints; each finger's position is half the gap between them, m.
GRIPPER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
BOTTLENECK = "/netlfd/bottleneck_pose"
CLOCK = "/clock"
DEFAULT_CONTROLLER = "cartesian_impedance_controller"
DEFAULT_ROOT_FRAME = "panda_link0"
#: The ranges Mayr and Salt-Ducaju's controller accepts: translational N/m, rotational N m/rad.
STIFFNESS_LIMITS = ((0.0, 2000.0), (0.0, 300.0))


def command_topics(controller: str = DEFAULT_CONTROLLER) -> dict[str, str]:
    """ROS names of the controller's command topics: ``pose``, ``wrench``, ``stiffness``."""
    base = "/" + controller.strip("/")
    return {
        "pose": f"{base}/reference_pose",
        "wrench": f"{base}/set_cartesian_wrench",
        "stiffness": f"{base}/set_cartesian_stiffness",
    }


@lru_cache(maxsize=4)
def typestore(distro: str = "humble"):
    """rosbags' type store of a ROS 2 distribution (its message definitions)."""
    from rosbags.typesys import Stores, get_typestore

    stores = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY}
    if distro not in stores:
        raise ValueError(f"unknown ROS 2 distribution {distro!r}; choose from {DISTROS}")
    return get_typestore(stores[distro])


def msg_type(name: str, distro: str = "humble"):
    """rosbags' message class, e.g. ``geometry_msgs/msg/PoseStamped``."""
    return typestore(distro).types[name]


def stamp(k: int, period_ns: int):
    """builtin_interfaces/Time of period ``k``: ``k x period`` ns."""
    ns = int(k) * int(period_ns)
    return msg_type("builtin_interfaces/msg/Time")(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def index_of(time, period_ns: int) -> int:
    """The period index of a stamp (rounded to the nearest period)."""
    ns = int(time.sec) * 1_000_000_000 + int(time.nanosec)
    return int((ns + period_ns // 2) // period_ns)


def _header(k: int, period_ns: int, frame_id: str):
    return msg_type("std_msgs/msg/Header")(stamp=stamp(k, period_ns), frame_id=frame_id)


def pose_message(k: int, period_ns: int, frame_id: str, position: np.ndarray, orientation: np.ndarray):
    """geometry_msgs/PoseStamped of a position (3,) m and quaternion (x, y, z, w)."""
    p, q = (float(v) for v in position), [float(v) for v in orientation]
    pose = msg_type("geometry_msgs/msg/Pose")(
        position=msg_type("geometry_msgs/msg/Point")(*p),
        orientation=msg_type("geometry_msgs/msg/Quaternion")(*q),
    )
    return msg_type("geometry_msgs/msg/PoseStamped")(header=_header(k, period_ns, frame_id), pose=pose)


def wrench_message(k: int, period_ns: int, frame_id: str, wrench: np.ndarray):
    """geometry_msgs/WrenchStamped of a wrench (6,): force then torque."""
    v3 = msg_type("geometry_msgs/msg/Vector3")
    w = [float(v) for v in wrench]
    body = msg_type("geometry_msgs/msg/Wrench")(force=v3(*w[:3]), torque=v3(*w[3:]))
    return msg_type("geometry_msgs/msg/WrenchStamped")(header=_header(k, period_ns, frame_id), wrench=body)


def gripper_message(k: int, period_ns: int, width: float):
    """sensor_msgs/JointState of the gripper's two fingers at a width (m): each finger at half of it."""
    half = float(width) / 2.0
    return msg_type("sensor_msgs/msg/JointState")(
        header=_header(k, period_ns, ""),
        name=list(GRIPPER_JOINTS),
        position=np.array([half, half]),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def width_of(msg) -> float:
    """The gap between the fingers (m) of a gripper JointState: the sum of its finger joints' positions.

    Raises
    ------
    ValueError
        When the message lacks a finger joint of :data:`GRIPPER_JOINTS` or a position for it.
    """
    names, position = list(msg.name), np.asarray(msg.position, dtype=np.float64)
    missing = [j for j in GRIPPER_JOINTS if j not in names]
    if missing or len(position) != len(names):
        raise ValueError(
            f"gripper state: expected positions of {list(GRIPPER_JOINTS)}, got names {names} and "
            f"{len(position)} positions"
        )
    return float(sum(position[names.index(j)] for j in GRIPPER_JOINTS))


def clock_message(k: int, period_ns: int):
    """rosgraph_msgs/Clock at period ``k``."""
    return msg_type("rosgraph_msgs/msg/Clock")(clock=stamp(k, period_ns))


def pose_of(msg) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and quaternion (x, y, z, w) of a PoseStamped."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def transform_message(pose: np.ndarray, frame_id: str = DEFAULT_ROOT_FRAME):
    """PoseStamped (stamp 0) of a homogeneous transform (4, 4): the bottleneck pose."""
    from netlfd.data.frames import matrix_to_quaternion

    pose = np.asarray(pose, dtype=np.float64)
    return pose_message(0, 1, frame_id, pose[:3, 3], matrix_to_quaternion(pose[:3, :3]))


def transform_of(msg) -> np.ndarray:
    """The homogeneous transform (4, 4) of a PoseStamped."""
    from netlfd.data.frames import make_pose, quaternion_to_matrix

    position, orientation = pose_of(msg)
    return make_pose(position, quaternion_to_matrix(orientation))


def _wrench_of(msg) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def state_messages(observation: Observation, period_ns: int, frame_id: str = DEFAULT_ROOT_FRAME):
    """The robot's two state messages (pose, wrench) of an observation, stamped with its period."""
    k = observation.k
    return (
        pose_message(k, period_ns, frame_id, observation.position, observation.orientation),
        # the topic carries libfranka's sign (the robot's wrench on the environment); the observation
        # holds the environment's on the tool, as the worlds and the imported demonstrations do
        wrench_message(k, period_ns, frame_id, WRENCH_SIGN * observation.wrench),
    )


def observation_from(pose_msg, wrench_msg, period_ns: int, gripper_msg=None) -> Observation:
    """The policy's observation of the two state messages (the pose's stamp gives the period) and, when
    given, the gripper's state (its width, :func:`width_of`; the gripper publishes at its own rate, so its
    stamp is not compared).

    Raises
    ------
    ValueError
        When the two stamps differ (a pose and a wrench of different periods) or a number is not finite.
    """
    k = index_of(pose_msg.header.stamp, period_ns)
    if wrench_msg is not None and index_of(wrench_msg.header.stamp, period_ns) != k:
        raise ValueError(
            f"state pose of period {k} and wrench of period {index_of(wrench_msg.header.stamp, period_ns)}"
        )
    position, orientation = pose_of(pose_msg)
    wrench = np.zeros(6) if wrench_msg is None else WRENCH_SIGN * _wrench_of(wrench_msg)
    width = None if gripper_msg is None else width_of(gripper_msg)
    return Observation(k, position, orientation, wrench, gripper_width=width)


def command_messages(command: Command, period_ns: int, frame_id: str = DEFAULT_ROOT_FRAME):
    """(pose, wrench or None, stiffness or None) messages of a command, stamped with its period."""
    k = command.k
    pose = pose_message(k, period_ns, frame_id, command.position, command.orientation)
    wrench = None if command.wrench is None else wrench_message(k, period_ns, frame_id, command.wrench)
    stiff = None if command.stiffness is None else wrench_message(k, period_ns, frame_id, command.stiffness)
    return pose, wrench, stiff


def command_from(pose_msg, wrench_msg, stiffness_msg, period_ns: int) -> Command:
    """The command the robot side reads from its messages (as :func:`command_messages` wrote them)."""
    position, orientation = pose_of(pose_msg)
    return Command(
        k=index_of(pose_msg.header.stamp, period_ns),
        position=position,
        orientation=orientation,
        wrench=None if wrench_msg is None else _wrench_of(wrench_msg),
        stiffness=None if stiffness_msg is None else _wrench_of(stiffness_msg),
    )
