"""``agibot_to_target`` refuses non-finite poses with an EpisodeError naming the episode and the field (one
NaN in a position or in a quaternion component, on the bundled sample's first episode)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trajbooster.core.errors import EpisodeError
from trajbooster_agibot.config import AgibotMapperConfig, AgibotSourceConfig
from trajbooster_agibot.mapper import AgibotToTarget
from trajbooster_agibot.source import AgibotSource

STATS = Path(__file__).parent / "data" / "target_stats_example.json"


@pytest.mark.parametrize(("field", "index"), [("ee_pos", (5, 0, 2)), ("ee_quat", (7, 1, 0)), ("ee_quat", (3, 0, 3))])
def test_nan_pose_is_refused_naming_the_field(field, index):
    source = AgibotSource(AgibotSourceConfig(cameras=[]))
    ep = source.load(source.episode_ids()[0])
    mapper = AgibotToTarget(AgibotMapperConfig(target_stats=STATS))
    mapper.fit([ep])
    mapper.map(ep)  # the clean episode maps
    arr = np.array(getattr(ep, field), dtype=np.float64, copy=True)
    arr[index] = np.nan
    with pytest.raises(EpisodeError) as err:
        mapper.map(ep.replace(**{field: arr}, episode_id="nan_episode"))
    assert err.value.episode == "nan_episode" and err.value.field == field
