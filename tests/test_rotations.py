"""Rotation helpers of the core."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trajbooster.core.rotations import matrix_to_rotvec, to_heading_frame


def test_matrix_to_rotvec_matches_scipy_including_half_turns():
    rots = Rotation.random(200, random_state=0).as_matrix()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    near_pi = np.stack([Rotation.from_rotvec(axis * a).as_matrix() for a in (np.pi, np.pi - 1e-5, 1e-10, 0.0)])
    rots = np.concatenate([rots, near_pi])
    got = matrix_to_rotvec(rots)
    for r, v in zip(rots, got, strict=True):
        ref = Rotation.from_matrix(r).as_rotvec()
        if np.linalg.norm(ref) > np.pi - 1e-4:  # +-axis * pi are the same rotation
            assert np.allclose(Rotation.from_rotvec(v).as_matrix(), r, atol=1e-9)
        else:
            assert np.allclose(v, ref, atol=1e-9)


def test_heading_frame_puts_the_heading_on_x_for_batches_of_yaws():
    yaw = np.array([[0.0, 0.5], [-2.0, 3.0]])
    ahead = np.stack([np.cos(yaw), np.sin(yaw)], -1) * 0.3          # 0.3 m along each heading
    left = np.stack([-np.sin(yaw), np.cos(yaw)], -1) * 0.1          # 0.1 m to its left
    np.testing.assert_allclose(to_heading_frame(ahead + left, yaw), np.broadcast_to([0.3, 0.1], (2, 2, 2)),
                               atol=1e-12)



def test_quaternion_order_conversions_on_known_rotations():
    """90 deg about z is wxyz (cos 45, 0, 0, sin 45), written out by hand; scipy's own quaternion is xyzw."""
    from trajbooster.core.rotations import (
        from_rotation,
        quat_to_matrix,
        to_rotation,
        wxyz_to_xyzw,
        xyzw_to_wxyz,
    )

    h = np.sqrt(0.5)
    rz = Rotation.from_euler("z", 90, degrees=True)
    np.testing.assert_allclose(xyzw_to_wxyz(rz.as_quat()), [h, 0, 0, h], atol=1e-12)
    np.testing.assert_allclose(wxyz_to_xyzw(np.array([h, 0, 0, h])), rz.as_quat(), atol=1e-12)
    np.testing.assert_allclose(from_rotation(rz)[0], [h, 0, 0, h], atol=1e-12)
    np.testing.assert_allclose(to_rotation(np.array([h, h, 0, 0])).as_matrix()[0],
                               [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)  # 90 deg about x
    np.testing.assert_allclose(quat_to_matrix(np.array([h, 0, h, 0])), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)


def test_quat_angle_error_is_the_rotation_angle_between():
    """Against scipy's magnitude of the relative rotation, for random pairs and a few known angles."""
    from trajbooster.core.rotations import from_rotation, quat_angle_error

    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    got = quat_angle_error(from_rotation(a), from_rotation(b))
    np.testing.assert_allclose(got, (a.inv() * b).magnitude(), atol=1e-7)
    ident = from_rotation(Rotation.identity(3))
    turns = from_rotation(Rotation.from_euler("x", [[30], [90], [180]], degrees=True))
    np.testing.assert_allclose(quat_angle_error(turns, ident), np.radians([30, 90, 180]), atol=1e-7)
    np.testing.assert_allclose(quat_angle_error(-turns, ident), np.radians([30, 90, 180]), atol=1e-7)  # q ~ -q


def test_slerp_matches_scipy_slerp_including_sign_flips_and_equal_neighbours():
    """Resampling equals scipy's ``Slerp`` on unnormalised tracks whose samples flip sign (q and -q) and some
    of whose neighbours are (nearly) equal, at times inside, on and outside the knots (clamped)."""
    from scipy.spatial.transform import Slerp

    from trajbooster.core.rotations import from_rotation, slerp, to_rotation

    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.01, 0.5, 40))
    q = rng.normal(size=(40, 4)) * 1.7
    q[10:20] = q[9] + rng.normal(0.0, 1e-7, (10, 4))     # nearly equal neighbours
    q[25] = q[24]                                        # equal neighbours
    q[1::3] *= -1.0                                      # the same rotations with the other sign
    x = np.concatenate([rng.uniform(t[0] - 1.0, t[-1] + 1.0, 300), t])
    ref = from_rotation(Slerp(t, to_rotation(q))(np.clip(x, t[0], t[-1])))
    out = slerp(t, q, x)
    assert out.shape == (len(x), 4) and np.all(out[:, 0] >= 0)
    assert np.allclose(out, ref, atol=1e-12)
    with pytest.raises(ValueError, match="strictly increasing"):
        slerp(np.array([0.0, 0.0]), q[:2], x)
