"""``agibot_to_target``'s orientation settings, against rotations built with scipy: ``ee_axes_rotation``
re-labels the tool axes (a 90 deg turn about z makes the mapped x axis the source's y axis) and
``frame_rotation`` turns the whole frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from trajbooster.testing.fixtures import synthetic_episode
from trajbooster_agibot.config import AgibotMapperConfig
from trajbooster_agibot.mapper import AgibotToTarget

STATS = Path(__file__).parent / "data" / "target_stats_example.json"
H = np.sqrt(0.5)


def _matrices(q: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))


def _mapped(**cfg):
    eps = [synthetic_episode(s, num_frames=30, with_video=False) for s in range(3)]
    m = AgibotToTarget(AgibotMapperConfig(target_stats=STATS, **cfg))
    m.fit(eps)
    return eps[0], m.map(eps[0])


def test_ee_axes_rotation_relabels_the_tool_axes():
    ep, out = _mapped(ee_axes_rotation=(H, 0.0, 0.0, H))  # 90 deg about the tool's z
    src, dst = _matrices(ep.ee_quat), _matrices(out.ee_quat)
    np.testing.assert_allclose(dst[..., :, 0], src[..., :, 1], atol=1e-9)    # new x = old y
    np.testing.assert_allclose(dst[..., :, 1], -src[..., :, 0], atol=1e-9)   # new y = old -x
    np.testing.assert_allclose(dst[..., :, 2], src[..., :, 2], atol=1e-9)


def test_frame_rotation_turns_the_frame():
    ep, out = _mapped(frame_rotation=(H, 0.0, 0.0, H), ee_axes_rotation=(1.0, 0.0, 0.0, 0.0))  # frame only
    src, dst = _matrices(ep.ee_quat), _matrices(out.ee_quat)
    turn = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    np.testing.assert_allclose(dst, turn @ src, atol=1e-9)
