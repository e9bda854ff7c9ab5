"""netlfd.envs: simulated worlds.

Insertion tasks (MuJoCo, the project's own Panda MJCF, a wrist force/torque sensor and the 1 kHz Cartesian
impedance controller of :mod:`netlfd.control.impedance`):

``make_insertion_task(name, pose_seed=None, params=None) -> InsertionEnv``
    ``name`` in ``"plug" | "gear" | "key" | "screw"``; ``pose_seed`` draws the object pose (position and yaw
    on the table), the task's variation (gear phase, ...) and the coarse-stage bottleneck error; ``None`` is
    the nominal pose. ``params`` is the task's dataclass (:class:`GearParams`, ...), defaults otherwise.
``InsertionEnv``
    ``reset() -> Observation``; ``step(target, wrench=None) -> Observation`` with ``target`` the TCP pose
    (x, y, z, r_x, r_y, r_z) in the bottleneck frame (m, rad, extrinsic xyz Euler angles; a (9,) state mean is
    accepted, its force part ignored) and ``wrench`` (force N [, torque N m]) in bottleneck axes; one step
    is one decision period of 10 ms = 10 control ticks. ``success()`` from the object state, ``time_limit_s``,
    ``timed_out()``, ``time``, ``decision_dt``, ``bottleneck_pose`` (4x4 world pose of the TCP at reset; the
    bottleneck frame, tool z axis pointing into the object).
``Observation``
    ``d`` (9,) = (x, y, z, r_x, r_y, r_z, F_x, F_y, F_z) in the bottleneck frame, F = force of the
    environment on the tool from the gravity-compensated wrist sensor (mean over the decision period);
    ``time``, ``q``, ``dq``,
    ``tcp_pose`` (4x4 world), ``tcp_velocity`` (6,) in bottleneck axes, ``force_world``.
``demonstrate(task_name, n_demos=5, seed=0, params=None) -> list of (T_m, 9) arrays``
    Scripted kinesthetic demonstrations at 100 Hz from the bottleneck pose (human-like speed, misalignment,
    tremor and search when blocked), each ending with the task done.
"""

from netlfd.envs.demonstrator import HumanGuide, demonstrate
from netlfd.envs.gear import GearEnv, GearParams
from netlfd.envs.insertion import InsertionEnv, InsertionParams, Observation
from netlfd.envs.tasks import TASKS, make_insertion_task

__all__ = [
    "TASKS",
    "GearEnv",
    "GearParams",
    "HumanGuide",
    "InsertionEnv",
    "InsertionParams",
    "Observation",
    "demonstrate",
    "make_insertion_task",
]
