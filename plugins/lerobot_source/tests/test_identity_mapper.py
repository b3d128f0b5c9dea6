"""The ``identity`` mapper passes target-frame episodes through untouched and refuses any other frame."""

from __future__ import annotations

import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster.testing.fixtures import synthetic_episode
from trajbooster_lerobot.identity import IdentityMapper, IdentityMapperConfig


def test_target_frame_episode_passes_through_unchanged():
    ep = synthetic_episode(3, num_frames=30, frame="target_workspace", with_video=False)
    out = IdentityMapper(IdentityMapperConfig()).map(ep)
    for name in ("timestamps", "ee_pos", "ee_quat", "closure"):
        assert np.array_equal(getattr(out, name), getattr(ep, name)), name
    assert out.frame == "target_workspace" and out.clipped.dtype == bool and not out.clipped.any()
    assert out.meta["workspace_mapping"]["mapper"] == "identity"


def test_other_frames_are_refused_naming_the_frame():
    ep = synthetic_episode(3, num_frames=30, frame="agibot_base", with_video=False)
    with pytest.raises(EpisodeError, match="'agibot_base'") as err:
        IdentityMapper(IdentityMapperConfig()).map(ep)
    assert err.value.field == "frame" and err.value.episode == ep.episode_id
