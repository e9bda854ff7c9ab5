"""netlfd.envs: simulated worlds.

Insertion tasks of oHMM-PA (MuJoCo; the project's own Panda MJCF from published kinematic and inertial
parameters with capsule collisions; a wrist force/torque sensor; the 1 kHz Cartesian impedance controller of
:mod:`netlfd.control.impedance` with the paper's nonlinear translational stiffness). Tasks, each with one
parameter dataclass extending :class:`InsertionParams`:

- ``"plug"`` (:class:`PlugParams`): two pins into a movable socket with spring contacts (~15-20 N to push).
- ``"gear"`` (:class:`GearParams`): a gear onto a splined shaft; spline phase uniform over its period, turn
  to align; fixed.
- ``"key"`` (:class:`KeyParams`): a key into a slot at a random angle (align, push in), then a 90 deg turn of
  the core (counter-clockwise seen from above), counted as turned at 80 deg; movable lock.
- ``"screw"`` (:class:`ScrewParams`): a cross-slotted screw on a coupled screw joint; press and turn clockwise
  (3.5 mm, 158 deg: two strokes); fixed.

``make_insertion_task(name, pose_seed=None, params=None, variation=None) -> InsertionEnv``
    ``pose_seed`` draws the object pose (position and yaw on the table), the task's variation (phase, slot
    angle; or ``variation`` in [-1, 1] sets it), the coarse-stage bottleneck error (a 1 mm Gaussian by
    default, ``InsertionParams.coarse``) and the sensor offset, each from its own random stream;
    ``None`` is the nominal pose without errors. :func:`demonstrate` uses pose seeds from 10 000 000 on.
``InsertionEnv``
    ``reset() -> Observation`` (arm at rest at the bottleneck pose, sensor tared); ``step(target, wrench=None)
    -> Observation`` with ``target`` the TCP pose (x, y, z, r_x, r_y, r_z) in the bottleneck frame (m; rad,
    extrinsic xyz Euler angles; a (9,) state mean is accepted, its force part ignored) and ``wrench``
    (force N [, torque N m], shape (3,) or (6,)) in bottleneck axes, added to the impedance force; one step
    is one decision period, 10 ms = 10 control ticks; a far target is approached at most at
    ``max_target_speed`` / ``max_target_angular_speed`` (0.1 m/s, 1.5 rad/s; None: at once).
    ``success()`` judged from the object state, ``progress()`` the quantities it judges (depth, turn, ...);
    ``time_limit_s``, ``timed_out()``, ``time``, ``decision_dt``; ``bottleneck_pose`` (4x4 world pose of the
    TCP at reset = the bottleneck frame; its z axis is the tool axis, pointing down into the object, so
    pushing in is +z and the contact force of a blocked push is -z).
Wrist camera and coarse stage: ``render()`` (the ``"wrist"`` camera, RGB uint8, ``camera_size`` square,
    offscreen through EGL: ``import netlfd`` sets ``MUJOCO_GL=egl``;
    :class:`netlfd.envs.camera.RenderingError` says what is missing when it cannot work),
    ``camera_intrinsics()``, ``camera_pose()`` (OpenCV axes),
    ``tcp_pose()``, ``place_arm(tcp_pose)`` (kinematic), ``true_bottleneck_pose``, ``coarse_start_pose()``,
    ``planar_error(tcp_pose)`` and ``set_coarse_error(error)`` (where the visual coarse stage of
    :mod:`netlfd.vision` stopped; ``InsertionParams.coarse = "vision"`` starts the arm at the coarse start).
``Observation``
    ``d`` (9,) = (x, y, z, r_x, r_y, r_z, F_x, F_y, F_z) in the bottleneck frame, F = force of the environment
    on the tool from the tared, gravity-compensated wrist sensor (mean over the decision period); ``time``,
    ``q``, ``dq``, ``tcp_pose`` (4x4 world), ``tcp_velocity`` (6,) in bottleneck axes, ``force_world``,
    ``torque_world`` (about the flange).
``demonstrate(task_name, n_demos=5, seed=0, params=None) -> list of (T_m, 9) arrays``
    Scripted kinesthetic demonstrations at 100 Hz from the bottleneck pose (a varying speed, a curved
    approach, perception errors, lateral and tilt wobble of the hand, pauses, search motions when blocked),
    each ending with the task done; the task's variation is stratified over the demonstrations.
"""

import importlib

# Names resolve on first use, so that `netlfd.envs.writing` (the teleoperation VE) does not load MuJoCo.
_WHERE = {
    "HumanGuide": "demonstrator",
    "demonstrate": "demonstrator",
    "run_script": "demonstrator",
    "GearEnv": "gear",
    "GearParams": "gear",
    "InsertionEnv": "insertion",
    "InsertionParams": "insertion",
    "Observation": "insertion",
    "KeyEnv": "key",
    "KeyParams": "key",
    "PlugEnv": "plug",
    "PlugParams": "plug",
    "ScrewEnv": "screw",
    "ScrewParams": "screw",
    "BandConfiguration": "rubber_band",
    "RubberBandTask": "rubber_band",
    "novel_configurations": "rubber_band",
    "training_configurations": "rubber_band",
    "TASKS": "tasks",
    "make_insertion_task": "tasks",
}


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"netlfd.envs.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'netlfd.envs' has no attribute {name!r}")


__all__ = [
    "TASKS",
    "BandConfiguration",
    "GearEnv",
    "GearParams",
    "HumanGuide",
    "InsertionEnv",
    "InsertionParams",
    "KeyEnv",
    "KeyParams",
    "Observation",
    "PlugEnv",
    "PlugParams",
    "RubberBandTask",
    "ScrewEnv",
    "ScrewParams",
    "demonstrate",
    "make_insertion_task",
    "novel_configurations",
    "run_script",
    "training_configurations",
]
