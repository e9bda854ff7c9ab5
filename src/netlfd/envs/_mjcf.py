"""Small MJCF text helpers for the task worlds."""

from __future__ import annotations

import numpy as np


def vec(v) -> str:
    """Space-separated numbers for an MJCF attribute."""
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(v))


def pose_attrs(t: np.ndarray) -> str:
    """``pos`` and ``quat`` attributes (MuJoCo w, x, y, z order) of a homogeneous transform (4, 4)."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(t[:3, :3]).ravel())
    return f'pos="{vec(t[:3, 3])}" quat="{vec(q)}"'


def box(center, half, cls: str = "fixture", euler=None, name: str | None = None) -> str:
    """A box geom from its centre and half-sizes (m), optionally turned by MJCF ``euler`` angles (rad)."""
    extra = f' euler="{vec(euler)}"' if euler is not None else ""
    nm = f' name="{name}"' if name else ""
    return f'<geom{nm} class="{cls}" type="box" pos="{vec(center)}" size="{vec(half)}"{extra}/>'


def oriented_box(center, half, rot: np.ndarray, cls: str = "fixture") -> str:
    """A box geom with its axes the columns of ``rot`` (3, 3), centre and half-sizes in m."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return f'<geom class="{cls}" type="box" pos="{vec(center)}" size="{vec(half)}" quat="{vec(q)}"/>'


def box_between(lo, hi, cls: str = "fixture", name: str | None = None) -> str:
    """An axis-aligned box geom between two corners (m)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return box((lo + hi) / 2, np.abs(hi - lo) / 2, cls, name=name)


def pedestal(height: float, half_xy: float = 0.06) -> str:
    """A table block from the floor up to the object base (object frame, base at z = 0)."""
    return box((0, 0, -height / 2), (half_xy, half_xy, height / 2), cls="fixture")


def spring_pad(
    name: str,
    pos,
    axis,
    length: float,
    radius: float,
    preload: float,
    stiffness: float,
    travel: float = 0.003,
) -> str:
    """A spring-loaded contact (a detent or socket spring) that presses a capsule against an inserted part.

    The pad is a child body on a slide joint along ``axis`` (pointing out of the opening), held at its rest
    position by the joint limit with force ``preload`` (N) and a spring of ``stiffness`` (N/m) behind it.

    Parameters
    ----------
    pos : array_like, shape (3,)
        Centre of the pad capsule at rest in the parent frame, m.
    axis : array_like, shape (3,)
        Unit direction in which an inserted part pushes the pad away.
    length, radius : float
        Capsule half-length (along the axis perpendicular to ``axis`` and z) and radius, m.
    """
    axis = np.asarray(axis, dtype=float)
    along = np.cross(axis, [0.0, 0.0, 1.0])
    a, b = -length * along, length * along
    return (
        f'<body name="{name}" pos="{vec(pos)}">'
        f'<joint name="{name}_slide" type="slide" axis="{vec(axis)}" range="0 {travel}" '
        f'stiffness="{stiffness}" springref="{-preload / stiffness:.9g}" damping="10" armature="0.05"/>'
        f'<geom class="fixture" type="capsule" fromto="{vec(a)} {vec(b)}" size="{radius}" mass="0.005"/>'
        "</body>"
    )
