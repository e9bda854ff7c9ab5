"""The rotation conversions of data.frames, rewritten on Python floats for speed, give the former numpy
code's values bit for bit (the insertion trials' observations and commands pass through them every 10 ms,
so a last-bit change would move every trajectory), and keep its behaviour on bad input."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from netlfd.data.frames import (
    euler_xyz_to_matrix,
    matrix_to_euler_xyz,
    matrix_to_quaternion,
    quaternion_to_matrix,
)


def _former_euler(r):
    ry = -np.arcsin(np.clip(r[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(r[2, 1], r[2, 2]), ry, np.arctan2(r[1, 0], r[0, 0])])


def _former_euler_matrix(angles):
    cx, cy, cz = np.cos(angles[:3])
    sx, sy, sz = np.sin(angles[:3])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _former_quaternion(r):
    r = np.asarray(r, dtype=np.float64)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    i = int(np.argmax((tr, r[0, 0], r[1, 1], r[2, 2])))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4.0])
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array([s / 4.0, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s])
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        q = np.array([(r[0, 1] + r[1, 0]) / s, s / 4.0, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        q = np.array([(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4.0, (r[1, 0] - r[0, 1]) / s])
    q = q / np.linalg.norm(q)
    return -q if q[3] < 0 else q


def _former_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotations(n=3000):
    rng = np.random.default_rng(7)
    mats = list(Rotation.random(n, random_state=rng).as_matrix())
    # Every branch of Shepperd's method (each axis near a half turn), the identity, gimbal lock, and
    # matrices a little off orthonormal (as one built from measured numbers is).
    for axis in np.eye(3):
        for angle in (np.pi, np.pi - 1e-9, 3.0):
            mats.append(Rotation.from_rotvec(angle * axis).as_matrix())
    mats += [np.eye(3), Rotation.from_euler("xyz", [0.3, np.pi / 2, -0.2]).as_matrix()]
    mats += [m + rng.normal(0.0, 1e-7, (3, 3)) for m in mats[:200]]
    return mats


def test_conversions_equal_the_former_code_bit_for_bit():
    for r in _rotations():
        assert np.array_equal(matrix_to_euler_xyz(r), _former_euler(r))
        q = matrix_to_quaternion(r)
        assert np.array_equal(q, _former_quaternion(r))
        noisy = q * (1.0 + 1e-5)
        assert np.array_equal(quaternion_to_matrix(noisy), _former_matrix(noisy))
        angles = _former_euler(r)
        assert np.array_equal(euler_xyz_to_matrix(angles), _former_euler_matrix(angles))


def test_euler_of_a_clipped_entry_and_nan_as_before():
    r = np.eye(3)
    r[2, 0] = 1.0 + 1e-12  # a rounding past 1: clipped to a quarter turn
    assert matrix_to_euler_xyz(r)[1] == -np.pi / 2
    r[2, 0] = np.nan
    assert np.isnan(matrix_to_euler_xyz(r)[1])


@pytest.mark.parametrize("bad", [np.zeros(4), np.array([np.nan, 0, 0, 1.0]), np.ones(3), np.ones(4)])
def test_quaternion_refuses_what_is_no_rotation(bad):
    with pytest.raises(ValueError, match="finite unit 4-vector"):
        quaternion_to_matrix(bad)
