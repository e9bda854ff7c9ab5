"""The ROS 2 wire types are built from rosbags' message definitions, not written by hand: their CDR bytes
equal rosbags' own serialiser for Humble and Jazzy, and the conversion to and from the policy's
observation and command loses no bit."""

import numpy as np
import pytest

from netlfd.robot import messages as m
from netlfd.skill import Command, Observation

ros2 = pytest.importorskip("netlfd.robot.ros2")
pytest.importorskip("cyclonedds")


@pytest.mark.parametrize("distro", m.DISTROS)
def test_cdr_bytes_equal_rosbags_serialiser(distro):
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    msgs = {
        "geometry_msgs/msg/PoseStamped": m.pose_message(
            123456789, 10_000_000, "panda_link0", rng.normal(size=3), q / np.linalg.norm(q)
        ),
        "geometry_msgs/msg/WrenchStamped": m.wrench_message(7, 10_000_000, "panda_link0", rng.normal(size=6)),
        "rosgraph_msgs/msg/Clock": m.clock_message(2**31, 10_000_000),
    }
    ts = m.typestore(distro)
    for ros_type, msg in msgs.items():
        msg = ts.types[ros_type](**{f: getattr(msg, f) for f in msg.__dataclass_fields__})
        sample = ros2.to_idl(msg, ros_type, distro)
        ours = bytes(sample.serialize())
        assert ours == bytes(ts.serialize_cdr(msg, ros_type)), ros_type
        assert ros2.from_idl(type(sample).deserialize(ours), ros_type, distro) == msg
        pkg, _, name = ros_type.split("/")
        assert type(sample).__idl_typename__.replace(".", "::") == f"{pkg}::msg::dds_::{name}_"


@pytest.mark.parametrize("distro", m.DISTROS)
def test_the_gripper_state_is_a_ros2_joint_state_on_the_wire(distro):
    """sensor_msgs/JointState (sequences of strings and doubles): the same CDR bytes as rosbags', and back."""
    ros_type = "sensor_msgs/msg/JointState"
    ts = m.typestore(distro)
    msg = m.gripper_message(42, 10_000_000, 0.0123)
    msg = ts.types[ros_type](**{f: getattr(msg, f) for f in msg.__dataclass_fields__})
    sample = ros2.to_idl(msg, ros_type, distro)
    ours = bytes(sample.serialize())
    assert ours == bytes(ts.serialize_cdr(msg, ros_type))
    back = ros2.from_idl(type(sample).deserialize(ours), ros_type, distro)
    assert list(back.name) == list(m.GRIPPER_JOINTS) and back.header == msg.header
    assert np.array_equal(back.position, msg.position) and back.position.dtype == np.float64
    assert m.width_of(back) == 0.0123


def test_the_gripper_width_round_trips_and_a_foreign_joint_state_is_refused():
    obs = Observation(7, [0.1, 0.2, 0.3], [0, 0, 0, 1], np.zeros(6), gripper_width=0.0061)
    pns = 10_000_000
    back = m.observation_from(*m.state_messages(obs, pns), pns, m.gripper_message(7, pns, 0.0061))
    assert back.gripper_width == 0.0061  # halves of a float add up to it exactly
    assert m.observation_from(*m.state_messages(obs, pns), pns).gripper_width is None
    other = m.msg_type("sensor_msgs/msg/JointState")(
        header=m.gripper_message(0, pns, 0.0).header, name=["elbow"], position=np.array([1.0]),
        velocity=np.zeros(0), effort=np.zeros(0),
    )  # fmt: skip
    with pytest.raises(ValueError, match="panda_finger_joint1"):
        m.width_of(other)


def test_topics_follow_ros2_conventions():
    assert ros2.dds_topic(m.STATE_POSE) == "rt/franka_robot_state_broadcaster/current_pose"
    topics = m.command_topics("my_controller")
    assert topics == {
        "pose": "/my_controller/reference_pose",
        "wrench": "/my_controller/set_cartesian_wrench",
        "stiffness": "/my_controller/set_cartesian_stiffness",
    }


def test_observation_and_command_round_trip_through_the_messages_bit_for_bit():
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    obs = Observation(4321, rng.normal(size=3), q / np.linalg.norm(q), rng.normal(size=6))
    pns = 10_000_000
    back = m.observation_from(*m.state_messages(obs, pns), pns)
    assert back.k == obs.k
    for a, b in (
        (back.position, obs.position),
        (back.orientation, obs.orientation),
        (back.wrench, obs.wrench),
    ):
        assert np.array_equal(a, b)
    cmd = Command(99, obs.position, obs.orientation, wrench=rng.normal(size=6), stiffness=np.full(6, 100.0))
    got = m.command_from(*m.command_messages(cmd, pns), pns)
    assert (
        got.k == 99
        and np.array_equal(got.wrench, cmd.wrench)
        and np.array_equal(got.stiffness, cmd.stiffness)
    )
    # a stamp is k x period in whole nanoseconds; k comes back for any period
    for period in (1_000_000, 10_000_000, 38_988_473):
        assert m.index_of(m.stamp(10**6 + 7, period), period) == 10**6 + 7
    with pytest.raises(ValueError, match="wrench of period"):
        m.observation_from(
            m.pose_message(1, pns, "f", obs.position, obs.orientation),
            m.wrench_message(2, pns, "f", obs.wrench),
            pns,
        )
