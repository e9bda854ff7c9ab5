"""The project's own MJCF of the Franka Emika Panda arm (no meshes, capsule collisions).

Body frames are Craig's modified-DH link frames, inertials are the identified link parameters of Gaz et al.
(2019), joint and torque limits are Franka's published Panda values; the Franka Hand is one rigid body with
its published mass, and a task tool is attached rigidly below it with its tip at the tool centre point (TCP).
The arm is torque controlled (one motor per joint, ``ctrl`` = joint torque in N m).
"""

from __future__ import annotations

import numpy as np

#: Joint lower and upper limits, rad, shape (7, 2).
JOINT_LIMITS = np.array(
    [
        [-2.8973, 2.8973],
        [-1.7628, 1.7628],
        [-2.8973, 2.8973],
        [-3.0718, -0.0698],
        [-2.8973, 2.8973],
        [-0.0175, 3.7525],
        [-2.8973, 2.8973],
    ]
)
#: Joint torque limits, N m, shape (7,).
TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
#: The ready pose of franka_ros, rad, shape (7,); the tool z axis points straight down there.
READY_POSE = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
#: Mass of the Franka Hand, kg.
HAND_MASS = 0.73

_S = 0.7071067811865476
# body, parent placement (pos, quat), mass, CoM, fullinertia (Ixx Iyy Izz Ixy Ixz Iyz), capsules (from, to, r)
_LINKS = [
    (
        "link1",
        (0, 0, 0.333),
        (1, 0, 0, 0),
        4.970684,
        (0.003875, 0.002081, -0.04762),
        (0.70337, 0.70661, 0.0091170, -0.000139, 0.006772, 0.019169),
        [((0, 0, -0.170), (0, 0, -0.005), 0.060), ((0, -0.070, 0), (0, 0, 0), 0.060)],
    ),
    (
        "link2",
        (0, 0, 0),
        (_S, -_S, 0, 0),
        0.646926,
        (-0.003141, -0.02872, 0.003495),
        (0.007962, 0.02811, 0.025995, -0.003925, 0.010254, 0.000704),
        [((0, 0, 0), (0, 0, 0.070), 0.060), ((0, -0.170, 0), (0, -0.005, 0), 0.060)],
    ),
    (
        "link3",
        (0, -0.316, 0),
        (_S, _S, 0, 0),
        3.228604,
        (0.027518, 0.039252, -0.066502),
        (0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805),
        [((0, 0, -0.100), (0, 0, 0.040), 0.060), ((0.0825, 0, 0), (0.0825, 0.055, 0), 0.060)],
    ),
    (
        "link4",
        (0.0825, 0, 0),
        (_S, _S, 0, 0),
        3.587895,
        (-0.05317, 0.104419, 0.027454),
        (0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641),
        [((0, 0, 0), (0, 0, 0.055), 0.060), ((-0.0825, -0.040, 0), (-0.0825, 0.100, 0), 0.060)],
    ),
    (
        "link5",
        (-0.0825, 0.384, 0),
        (_S, -_S, 0, 0),
        1.225946,
        (-0.011953, 0.041065, -0.038437),
        (0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229),
        [((0, 0.010, -0.244), (0, 0.064, 0.003), 0.067)],
    ),
    (
        "link6",
        (0, 0, 0),
        (_S, _S, 0, 0),
        1.666555,
        (0.060149, -0.014117, -0.010517),
        (0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341),
        [((0, 0, 0.010), (0, 0, 0.030), 0.055), ((0.088, -0.035, 0), (0.088, 0.045, 0), 0.050)],
    ),
    (
        "link7",
        (0.088, 0, 0),
        (_S, _S, 0, 0),
        0.735522,
        (0.010517, -0.004252, 0.061597),
        (0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741),
        [
            ((0, 0, 0.060), (0, 0, 0.087), 0.045),
            ((-0.015, -0.015, 0.086), (0.055, 0.055, 0.086), 0.032),
        ],
    ),
]


def _vec(v) -> str:
    return " ".join(f"{float(x):.15g}" for x in v)


def panda_bodies_xml(tool_xml: str, tcp_z: float) -> str:
    """MJCF ``<body>`` tree of the arm, from link0 to the hand with the tool inside.

    Parameters
    ----------
    tool_xml : str
        MJCF elements (geoms, sites, inertials of child bodies) placed in the hand body frame, whose z axis
        is the tool axis and whose origin is the flange.
    tcp_z : float
        Distance of the tool tip (the TCP site ``tcp``) from the flange along the hand z axis, m.

    Returns
    -------
    str
        The ``link0`` body element. Sites: ``ft`` at the flange (wrist force/torque sensor), ``tcp``.
    """
    out = [
        '<body name="link0" childclass="panda">',
        '<inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769" '
        'fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>',
        '<geom type="box" pos="-0.041 0 0.070" size="0.113 0.095 0.070"/>',
    ]
    for i, (name, pos, quat, mass, com, inertia, capsules) in enumerate(_LINKS):
        lo, hi = JOINT_LIMITS[i]
        out.append(f'<body name="{name}" pos="{_vec(pos)}" quat="{_vec(quat)}">')
        out.append(f'<inertial pos="{_vec(com)}" mass="{mass}" fullinertia="{_vec(inertia)}"/>')
        out.append(f'<joint name="joint{i + 1}" range="{lo} {hi}"/>')
        for a, b, r in capsules:
            out.append(f'<geom type="capsule" fromto="{_vec(a)} {_vec(b)}" size="{r}"/>')
    out += [
        f'<body name="hand" pos="0 0 0.107" quat="{np.cos(np.pi / 8):.15g} 0 0 {-np.sin(np.pi / 8):.15g}">',
        f'<inertial pos="-0.01 0 0.03" mass="{HAND_MASS}" diaginertia="0.001 0.0025 0.0017"/>',
        '<geom type="capsule" fromto="0 -0.076 0.004 0 0.081 0.004" size="0.032"/>',
        '<geom type="capsule" fromto="0 -0.076 0.043 0 0.081 0.043" size="0.032"/>',
        '<site name="ft" pos="0 0 0" size="0.005"/>',
        f'<site name="tcp" pos="0 0 {tcp_z:.9g}" size="0.003"/>',
        tool_xml,
        "</body>",
    ]
    out += ["</body>"] * len(_LINKS)
    out.append("</body>")
    return "\n".join(out)


def panda_scene_xml(tool_xml: str, tcp_z: float, world_xml: str = "", extra_xml: str = "") -> str:
    """A complete MJCF scene: 1 kHz ``implicitfast``, the torque-controlled arm, a wrist F/T sensor and a
    world.

    Parameters
    ----------
    tool_xml, tcp_z
        See :func:`panda_bodies_xml`.
    world_xml : str
        Elements placed in ``<worldbody>`` (fixtures, objects).
    extra_xml : str
        Top-level elements added after the actuators (``<equality>``, ``<contact>``, ...).
    """
    motors = "\n".join(
        f'<motor name="motor{i + 1}" joint="joint{i + 1}" ctrlrange="{-t} {t}"/>'
        for i, t in enumerate(TORQUE_LIMITS)
    )
    return f"""<mujoco model="panda_insertion">
<compiler angle="radian" autolimits="true"/>
<option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="3"/>
<default>
  <default class="panda">
    <joint armature="0.1" damping="1"/>
    <geom contype="1" conaffinity="1" group="1" rgba="0.9 0.9 0.9 1"/>
  </default>
  <default class="fixture">
    <geom solref="0.005 1" solimp="0.95 0.99 0.001" margin="0" friction="0.5 0.005 0.0001"
          rgba="0.4 0.5 0.7 1"/>
  </default>
</default>
<worldbody>
<light pos="0.5 0 1.5" dir="0 0 -1"/>
<geom name="floor" type="plane" size="2 2 0.1" rgba="0.3 0.3 0.3 1"/>
{panda_bodies_xml(tool_xml, tcp_z)}
{world_xml}
</worldbody>
<contact><exclude body1="link0" body2="link1"/></contact>
<actuator>
{motors}
</actuator>
<sensor>
<force name="ft_force" site="ft"/>
<torque name="ft_torque" site="ft"/>
</sensor>
{extra_xml}
</mujoco>"""


def solve_ik(
    model,
    data,
    target_pos: np.ndarray,
    target_rot: np.ndarray,
    q_init: np.ndarray,
    site: str = "tcp",
    tol: float = 1e-7,
    max_iter: int = 200,
) -> np.ndarray:
    """Joint angles that put ``site`` at a pose, by damped least squares inside the joint limits.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The scene; ``data.qpos`` of the arm is overwritten (other joints are left as they are).
    target_pos : ndarray, shape (3,)
        Site position in the world frame, m.
    target_rot : ndarray, shape (3, 3)
        Site orientation in the world frame.
    q_init : ndarray, shape (7,)
        Start of the iteration, rad (the solution stays on its branch).

    Returns
    -------
    ndarray, shape (7,)
        Joint angles, rad.

    Raises
    ------
    ValueError
        If the pose is not reached within ``max_iter`` iterations (out of reach or at a joint limit).
    """
    import mujoco

    from netlfd.control.impedance import rotation_error

    sid = model.site(site).id
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    q = np.array(q_init, dtype=float)
    for _ in range(max_iter):
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err = np.concatenate(
            [
                target_pos - data.site_xpos[sid],
                -rotation_error(data.site_xmat[sid].reshape(3, 3), target_rot),
            ]
        )
        if np.linalg.norm(err) < tol:
            return q
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        jac = np.vstack([jacp[:, :7], jacr[:, :7]])
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), err)
        q = np.clip(q + dq, JOINT_LIMITS[:, 0] + 1e-3, JOINT_LIMITS[:, 1] - 1e-3)
    raise ValueError(
        f"inverse kinematics did not reach the pose {target_pos} (residual {np.linalg.norm(err):.3g})"
    )
