"""Rotation helpers of the core."""

import numpy as np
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

