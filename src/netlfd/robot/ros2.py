"""ROS 2 over Cyclone DDS without ROS: message types built from rosbags' message definitions, and a
participant that speaks ROS 2's wire protocol (DDS topics ``rt/<name>``, CDR little-endian payloads).

The types are not written by hand: :func:`idl_type` walks rosbags' field definitions of a ROS 2
distribution (:func:`netlfd.robot.messages.typestore`) and builds each struct with
``cyclonedds.idl.make_idl_struct`` under ROS 2's DDS type name (``geometry_msgs::msg::dds_::PoseStamped_``).
Their CDR bytes equal rosbags' serialiser (tested for Humble and Jazzy). ROS 2 Iron and later also announce
a type hash in discovery, which this participant does not send (see docs/robot.md).

DDS configuration: Cyclone's default interfaces plus 127.0.0.1 as a unicast peer (:data:`DEFAULT_CONFIG`),
so two processes on one host always find each other (multicast may be off on the loopback interface);
``CYCLONEDDS_URI`` or an explicit configuration replaces it.

QoS (:func:`qos`): commands and state are reliable, volatile, keep-last 10 (ROS 2's default profile, what
``cartesian_impedance_controller`` and franka_ros2 subscribe and publish with); the bottleneck pose is
reliable and transient-local, keep-last 1 (a late subscriber still gets it); ``/clock`` is reliable,
keep-last 1 (ROS's best-effort clock subscribers match it).

Only this module imports ``cyclonedds`` (an optional extra: ``pip install 'netlfd[ros2]'``).
"""

from __future__ import annotations

import os
import time
from functools import lru_cache

import numpy as np

from netlfd.robot.link import RobotLink
from netlfd.robot.messages import (
    BOTTLENECK,
    CLOCK,
    DEFAULT_CONTROLLER,
    DEFAULT_ROOT_FRAME,
    GRIPPER_STATE,
    STATE_POSE,
    STATE_WRENCH,
    command_messages,
    command_topics,
    index_of,
    msg_type,
    observation_from,
    transform_of,
    typestore,
    wrench_message,
)

__all__ = [
    "DEFAULT_CONFIG",
    "INSTALL_HINT",
    "require_cyclonedds",
    "dds_topic",
    "dds_type_name",
    "idl_type",
    "to_idl",
    "from_idl",
    "qos",
    "Participant",
    "Ros2Link",
    "POSE_TYPE",
    "WRENCH_TYPE",
    "GRIPPER_TYPE",
    "CLOCK_TYPE",
]

POSE_TYPE = "geometry_msgs/msg/PoseStamped"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
GRIPPER_TYPE = "sensor_msgs/msg/JointState"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
INSTALL_HINT = "the ros2 link needs Cyclone DDS's Python binding: pip install 'netlfd[ros2]'"
# Writers linger 50 ms (Cyclone's default: 1 s) when leaving for a dead reader's acknowledgements: a deploy
# whose robot died exits at once, while a live reader on loopback acknowledges within a millisecond.
DEFAULT_CONFIG = (
    "<CycloneDDS><Domain id='any'><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
    "<Internal><WriterLingerDuration>50 ms</WriterLingerDuration></Internal></Domain></CycloneDDS>"
)
#: How long a write may block on a reader that does not acknowledge (a dead robot): then it is dropped.
MAX_BLOCKING_S = 0.01


def require_cyclonedds():
    """The ``cyclonedds`` module, or a one-line ImportError saying how to install it."""
    try:
        import cyclonedds  # noqa: F401
        import cyclonedds.idl
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return cyclonedds


def dds_topic(name: str) -> str:
    """DDS topic of a ROS topic name: ``/a/b`` -> ``rt/a/b``."""
    return "rt/" + name.lstrip("/")


def dds_type_name(ros_type: str) -> str:
    """ROS 2's DDS type name: ``geometry_msgs/msg/Pose`` -> ``geometry_msgs::msg::dds_::Pose_``."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


@lru_cache(maxsize=64)
def idl_type(ros_type: str, distro: str = "humble"):
    """The Cyclone DDS struct of a ROS 2 message, from rosbags' field definitions of ``distro``.

    Raises
    ------
    ValueError
        For a field kind the link has no use for (arrays and sequences of messages are not needed by its
        message types and are refused rather than guessed; sequences of base types are, a JointState's).
    """
    require_cyclonedds()
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t
    from rosbags.typesys.base import Nodetype

    base = {
        "bool": bool,
        "float32": t.float32,
        "float64": t.float64,
        "int8": t.int8,
        "int16": t.int16,
        "int32": t.int32,
        "int64": t.int64,
        "uint8": t.uint8,
        "uint16": t.uint16,
        "uint32": t.uint32,
        "uint64": t.uint64,
        "string": str,
    }
    _consts, fields = typestore(distro).fielddefs[ros_type]
    annotations = {}
    for name, (kind, detail) in fields:
        if kind == Nodetype.BASE and detail[0] in base:
            annotations[name] = base[detail[0]]
        elif kind == Nodetype.NAME:
            annotations[name] = idl_type(detail, distro)
        elif kind == Nodetype.SEQUENCE and detail[0][0] == Nodetype.BASE and detail[0][1][0] in base:
            annotations[name] = t.sequence[base[detail[0][1][0]]]
        else:
            raise ValueError(f"{ros_type}.{name}: field kind {kind!r} {detail!r} is not supported")
    return make_idl_struct(ros_type.split("/")[-1] + "_", dds_type_name(ros_type), annotations)


def to_idl(msg, ros_type: str, distro: str = "humble"):
    """A rosbags message as the Cyclone struct of :func:`idl_type` (field by field, values unchanged)."""
    cls = idl_type(ros_type, distro)
    _consts, fields = typestore(distro).fielddefs[ros_type]
    values = {}
    for name, (_kind, detail) in fields:
        v = getattr(msg, name)
        if isinstance(detail, str):
            v = to_idl(v, detail, distro)
        elif isinstance(v, np.ndarray):  # rosbags holds a numeric sequence as an array, Cyclone as a list
            v = v.tolist()
        values[name] = v
    return cls(**values)


#: numpy's type of each ROS base type, for rosbags' arrays of a numeric sequence.
_NUMPY_OF = {
    "bool": np.bool_, "float32": np.float32, "float64": np.float64, "int8": np.int8, "int16": np.int16,
    "int32": np.int32, "int64": np.int64, "uint8": np.uint8, "uint16": np.uint16, "uint32": np.uint32,
    "uint64": np.uint64,
}  # fmt: skip


def from_idl(sample, ros_type: str, distro: str = "humble"):
    """A Cyclone struct back as the rosbags message (the inverse of :func:`to_idl`)."""
    from rosbags.typesys.base import Nodetype

    _consts, fields = typestore(distro).fielddefs[ros_type]
    values = {}
    for name, (kind, detail) in fields:
        v = getattr(sample, name)
        if isinstance(detail, str):
            v = from_idl(v, detail, distro)
        elif kind == Nodetype.SEQUENCE and detail[0][1][0] != "string":
            v = np.array(v, dtype=_NUMPY_OF[detail[0][1][0]])
        values[name] = v
    return msg_type(ros_type, distro)(**values)


def qos(kind: str):
    """Cyclone QoS of a topic kind: ``"stream"`` (state, commands), ``"latched"`` (bottleneck pose),
    ``"clock"`` (module docstring)."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    reliable = Policy.Reliability.Reliable(duration(seconds=MAX_BLOCKING_S))
    if kind == "stream":
        return Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(10))
    if kind == "latched":
        return Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
    if kind == "clock":
        return Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(1))
    raise ValueError(f"unknown QoS kind {kind!r}")


class Participant:
    """One DDS participant with ROS 2 topics: ``writer(name, type, kind)``, ``reader(...)``, ``take``.

    Parameters
    ----------
    domain_id : int, optional
        DDS domain (default ``ROS_DOMAIN_ID``, else 0).
    config : str, optional
        Cyclone XML configuration (default: ``CYCLONEDDS_URI`` when set, else :data:`DEFAULT_CONFIG`).
    distro : {"humble", "jazzy"}
        Message definitions to build the types from.
    """

    def __init__(self, domain_id: int | None = None, config: str | None = None, distro: str = "humble"):
        require_cyclonedds()
        from cyclonedds.domain import Domain, DomainParticipant

        if domain_id is None:
            domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
        if not 0 <= int(domain_id) <= 232:
            raise ValueError(f"--domain-id must be in 0..232 (DDS's range for ROS 2), got {domain_id}")
        self.domain_id = int(domain_id)
        self.distro = distro
        if config is None and not os.environ.get("CYCLONEDDS_URI"):
            config = DEFAULT_CONFIG
        # a Domain object configures the domain before the participant joins it
        self._domain = Domain(self.domain_id, config) if config is not None else None
        self.dp = DomainParticipant(self.domain_id)
        self._topics: dict[str, object] = {}
        self._types: dict[object, str] = {}

    def _topic(self, name: str, ros_type: str):
        from cyclonedds.topic import Topic

        if name not in self._topics:
            self._topics[name] = Topic(self.dp, dds_topic(name), idl_type(ros_type, self.distro))
        return self._topics[name]

    def writer(self, name: str, ros_type: str, kind: str = "stream"):
        """A writer of ROS topic ``name``; write rosbags messages with :meth:`write`."""
        from cyclonedds.pub import DataWriter

        w = DataWriter(self.dp, self._topic(name, ros_type), qos=qos(kind))
        self._types[w] = ros_type
        return w

    def reader(self, name: str, ros_type: str, kind: str = "stream"):
        """A reader of ROS topic ``name``; read rosbags messages with :meth:`take`."""
        from cyclonedds.sub import DataReader

        r = DataReader(self.dp, self._topic(name, ros_type), qos=qos(kind))
        self._types[r] = ros_type
        return r

    def write(self, writer, msg) -> bool:
        """Publish a rosbags message; False when a reader that does not acknowledge (a dead process) kept it
        from being queued within :data:`MAX_BLOCKING_S`."""
        from cyclonedds.core import DDSException

        try:
            writer.write(to_idl(msg, self._types[writer], self.distro))
        except DDSException:
            return False
        return True

    def take(self, reader, n: int = 64) -> list:
        """Every sample waiting on ``reader`` (up to ``n``), as rosbags messages, oldest first."""
        ros_type = self._types[reader]
        cls = idl_type(ros_type, self.distro)
        # a writer leaving the graph is announced by a sample without data: not a message
        return [from_idl(s, ros_type, self.distro) for s in reader.take(n) if isinstance(s, cls)]

    def close(self) -> None:
        """Leave the domain now (the writers' last samples are flushed first, for at most the linger time).

        Entities are deleted here rather than at interpreter exit, where Cyclone would wait for every
        unacknowledged sample of a dead reader.
        """
        if self.dp is None:
            return
        for entity in [*self._types, *self._topics.values(), self.dp]:
            entity.__del__()  # Cyclone's own delete; the later garbage collection finds it gone
        self.dp = None
        self._topics.clear()
        self._types.clear()
        self._domain = None


class Ros2Link(RobotLink):
    """The deploy side of a ROS 2 robot (:class:`~netlfd.robot.link.RobotLink`): reads the two franka_ros2
    state topics (paired by stamp), ``/clock`` and the bottleneck pose, writes the controller's commands.

    Parameters
    ----------
    period : float
        The skill's period, s (stamps are ``k x period``).
    domain_id : int, optional
    config : str, optional
        Cyclone XML (see :class:`Participant`).
    controller : str
        Controller name: commands go to ``<controller>/reference_pose`` and its wrench and stiffness topics.
    root_frame : str
        ``frame_id`` of the commands.
    """

    def __init__(
        self,
        period: float,
        domain_id: int | None = None,
        config: str | None = None,
        controller: str = DEFAULT_CONTROLLER,
        root_frame: str = DEFAULT_ROOT_FRAME,
    ) -> None:
        from netlfd.robot.sim import period_ns

        self.period_ns = period_ns(period)
        self.root_frame = root_frame
        self.p = Participant(domain_id, config)
        topics = command_topics(controller)
        self.state_topic = STATE_POSE
        self._pose_r = self.p.reader(STATE_POSE, POSE_TYPE)
        self._wrench_r = self.p.reader(STATE_WRENCH, WRENCH_TYPE)
        self._gripper_r = self.p.reader(GRIPPER_STATE, GRIPPER_TYPE)
        self._clock_r = self.p.reader(CLOCK, CLOCK_TYPE, "clock")
        self._bn_r = self.p.reader(BOTTLENECK, POSE_TYPE, "latched")
        self._pose_w = self.p.writer(topics["pose"], POSE_TYPE)
        self._wrench_w = self.p.writer(topics["wrench"], WRENCH_TYPE)
        self._stiff_w = self.p.writer(topics["stiffness"], WRENCH_TYPE)
        self.lockstep = False
        self._poses: dict[int, object] = {}
        self._wrenches: dict[int, object] = {}
        self._grippers: dict[int, object] = {}
        self._returned = -1
        self._last_arrival = None
        self._bottleneck = None
        self._stiffness = None
        self.pose_seen = self.wrench_seen = self.gripper_seen = False
        #: Host monotonic time (s) each state period first arrived (the benchmark's latency).
        self.arrivals: dict[int, float] = {}

    def _poll(self) -> None:
        now = time.monotonic()
        for msg in self.p.take(self._pose_r):
            k = index_of(msg.header.stamp, self.period_ns)
            if k not in self._poses and k > self._returned:
                self.arrivals.setdefault(k, now)
            self._poses[k] = msg
            self._last_arrival, self.pose_seen = now, True
        for msg in self.p.take(self._wrench_r):
            self._wrenches[index_of(msg.header.stamp, self.period_ns)] = msg
            self.wrench_seen = True
        for msg in self.p.take(self._gripper_r):
            self._grippers[index_of(msg.header.stamp, self.period_ns)] = msg
            self.gripper_seen = True
        if self.p.take(self._clock_r):
            self.lockstep = True
        for msg in self.p.take(self._bn_r):
            self._bottleneck = transform_of(msg)

    def _fresh(self):
        # In lockstep a robot that publishes its gripper publishes it for every period (the node does):
        # wait for it, so that both links see the same widths. Else the gripper has its own rate (30 Hz in
        # franka_gripper): the latest state up to the period is the gripper's width then.
        paired = self.lockstep and self.gripper_seen
        ready = [
            k
            for k in self._poses
            if k > self._returned and k in self._wrenches and (not paired or k in self._grippers)
        ]
        if not ready:
            return None
        k = max(ready)
        earlier = [j for j in self._grippers if j <= k]
        gripper = self._grippers[max(earlier)] if earlier else None
        obs = observation_from(self._poses[k], self._wrenches[k], self.period_ns, gripper)
        self._returned = k
        for d in (self._poses, self._wrenches):  # keep the maps small
            for old in [j for j in d if j <= k]:
                del d[old]
        for old in [j for j in earlier if j < max(earlier)]:
            del self._grippers[old]
        return obs

    def observe(self, timeout_s: float = 0.0):
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while True:
            self._poll()
            obs = self._fresh()
            if obs is not None or time.monotonic() >= deadline:
                return obs
            time.sleep(0.0002)

    def connect(self, timeout_s: float):
        from netlfd.robot.link import NoRobotError

        obs = self.observe(timeout_s)
        if obs is None:
            missing = [
                t for t, seen in ((STATE_POSE, self.pose_seen), (STATE_WRENCH, self.wrench_seen)) if not seen
            ]
            raise NoRobotError(
                f"no robot state within {timeout_s:g} s on {' and '.join(missing or [STATE_POSE])} "
                f"(domain {self.p.domain_id}); is the robot up, on this domain id?"
            )
        # the robot's /clock comes with its state: give it a moment to arrive
        deadline = time.monotonic() + 0.3
        while not self.lockstep and time.monotonic() < deadline:
            self._poll()
            time.sleep(0.001)
        return obs

    def send(self, command) -> None:
        pose, wrench, stiffness = command_messages(command, self.period_ns, self.root_frame)
        if stiffness is not None and (
            self._stiffness is None or not np.array_equal(command.stiffness, self._stiffness)
        ):
            self.p.write(self._stiff_w, stiffness)
            self._stiffness = np.array(command.stiffness)
        # the wrench first: the robot acts on the pose of a period and takes the wrench stamped with it
        self.p.write(
            self._wrench_w,
            wrench
            if wrench is not None
            else wrench_message(command.k, self.period_ns, self.root_frame, np.zeros(6)),
        )
        self.p.write(self._pose_w, pose)

    def bottleneck(self, timeout_s: float = 0.0):
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while self._bottleneck is None and time.monotonic() < deadline:
            self._poll()
            time.sleep(0.001)
        self._poll()
        return self._bottleneck

    def last_message_age(self) -> float:
        return float("inf") if self._last_arrival is None else time.monotonic() - self._last_arrival

    def close(self) -> None:
        self.p.close()
        self._pose_r = self._wrench_r = self._clock_r = self._bn_r = None
        self._pose_w = self._wrench_w = self._stiff_w = None
