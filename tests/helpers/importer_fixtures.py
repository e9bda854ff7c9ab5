"""Small source files for the importer tests, written offline with the real writers (rosbags, pyarrow).

Used by the tests (into ``tmp_path``); run ``python tests/helpers/importer_fixtures.py DIR`` to look at them.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from netlfd.data.examples import EPOCH_NS, example_demos, write_bag, write_csv, write_lerobot

__all__ = ["tiny_demos", "segment_bag", "float_bag", "joint_bag", "write_all"]


def tiny_demos(n: int = 2, duration: float = 0.6):
    """``n`` short synthetic demonstrations (100 Hz, lengths differ by 10 samples)."""
    return example_demos(delays=(0.05, 0.2, 0.35)[:n], duration=duration, seed=1)


def float_bag(path: Path, stamps_ns, values, storage: str = "sqlite3", topic: str = "/follower/pose") -> Path:
    """A bag with one PointStamped topic at the given header stamps (for bad-stamp and NaN cases)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as w:
        c = w.add_connection(topic, "geometry_msgs/msg/PointStamped", typestore=ts)
        for k, (ns, v) in enumerate(zip(stamps_ns, values)):
            stamp = T["builtin_interfaces/msg/Time"](sec=int(ns) // 10**9, nanosec=int(ns) % 10**9)
            msg = T["geometry_msgs/msg/PointStamped"](
                T["std_msgs/msg/Header"](stamp, "world"), T["geometry_msgs/msg/Point"](*map(float, v))
            )
            w.write(c, EPOCH_NS + k * 10_000_000, ts.serialize_cdr(msg, msg.__msgtype__))
    return path


def joint_bag(path: Path, q: np.ndarray, dq: np.ndarray, names=("j1", "j2")) -> Path:
    """A bag of ``/follower/joint_states`` (JointState) at 100 Hz; ``q[k]`` may vary in length."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    with Writer(path, version=9) as w:
        c = w.add_connection("/follower/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
        for k in range(len(q)):
            ns = EPOCH_NS + k * 10_000_000
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            qk = np.asarray(q[k], dtype=float)
            msg = T["sensor_msgs/msg/JointState"](
                T["std_msgs/msg/Header"](stamp, "base"),
                list(names[: len(qk)]),
                qk,
                np.asarray(dq[k], dtype=float),
                np.zeros(0),
            )
            w.write(c, ns, ts.serialize_cdr(msg, msg.__msgtype__))
    return path


def segment_bag(path: Path, storage: str = "mcap") -> tuple[Path, list[tuple[int, int]]]:
    """A bag of 40 poses at 100 Hz with ``/demo/active`` True on samples 5-14 and 20-34.

    Returns the bag and the (first, last) sample index of each marked segment.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    on = np.zeros(40, bool)
    on[5:15] = on[20:35] = True
    with Writer(path, version=9, storage_plugin=plugin) as w:
        cp = w.add_connection("/follower/pose", "geometry_msgs/msg/PointStamped", typestore=ts)
        cs = w.add_connection("/demo/active", "std_msgs/msg/Bool", typestore=ts)
        for k in range(40):
            ns = EPOCH_NS + k * 10_000_000
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            p = T["geometry_msgs/msg/PointStamped"](
                T["std_msgs/msg/Header"](stamp, "world"), T["geometry_msgs/msg/Point"](float(k), 0.0, 0.0)
            )
            w.write(cp, ns, ts.serialize_cdr(p, p.__msgtype__))
            w.write(cs, ns, ts.serialize_cdr(T["std_msgs/msg/Bool"](data=bool(on[k])), "std_msgs/msg/Bool"))
    return path, [(5, 14), (20, 34)]


def write_all(root: Path) -> dict[str, Path]:
    """Every fixture under ``root``: bags (sqlite3 and mcap), a segment bag, a LeRobot folder, CSV files."""
    root.mkdir(parents=True, exist_ok=True)
    demos = tiny_demos(3)
    (root / "bags").mkdir(exist_ok=True)
    for m, d in enumerate(demos):
        write_bag(root / "bags" / f"demo-{m}", d, ("sqlite3", "mcap")[m % 2], EPOCH_NS + m * 10**10)
    segment_bag(root / "segments")
    write_lerobot(root / "lerobot", demos, per_file=2)
    (root / "csv").mkdir(exist_ok=True)
    for m, d in enumerate(demos):
        write_csv(root / "csv" / f"demo-{m}.csv", d)
    return {k: root / k for k in ("bags", "segments", "lerobot", "csv")}


if __name__ == "__main__":
    print(write_all(Path(sys.argv[1] if len(sys.argv) > 1 else "fixtures")))
