"""Group metadata (absolute, rotation_type, parts): checked on construction, kept through to_dict."""

from __future__ import annotations

import pytest

from trajbooster.core.exporter import modality_json
from trajbooster.core.types import Group, Layout

POSE = Group("pose", ("x", "y", "z", "qw", "qx", "qy", "qz"), parts=(
    Group("position", ("x", "y", "z")), Group("orientation", ("qw", "qx", "qy", "qz"), rotation_type="quaternion")))


def test_rotation_type_must_be_known_and_fit_the_group():
    with pytest.raises(ValueError, match="unknown rotation_type"):
        Group("r", ("a", "b", "c"), rotation_type="quat")
    with pytest.raises(ValueError, match="quaternion has 4 channels, the group has 3"):
        Group("r", ("a", "b", "c"), rotation_type="quaternion")
    assert Group("r", ("a", "b", "c"), rotation_type="axis_angle").rotation_type == "axis_angle"


def test_parts_must_be_contiguous_runs_of_the_group():
    with pytest.raises(ValueError, match="not a contiguous run"):
        Group("pose", ("x", "y", "z"), parts=(Group("xz", ("x", "z")),))
    assert POSE.part_slice("orientation") == slice(3, 7)


def test_metadata_survives_to_dict_and_old_dicts_read_as_defaults():
    layout = Layout((Group("arm", ("a", "b")), Group("base", ("vx", "h"), absolute=False), POSE))
    assert Layout.from_dict(layout.to_dict()) == layout
    assert layout.to_dict()[0] == {"name": "arm", "names": ["a", "b"]}
    assert Layout.from_dict([{"name": "arm", "names": ["a", "b"]}]).groups[0].absolute is True


def test_modality_json_lists_parts_at_their_columns():
    state = Layout((Group("arm", ("a", "b")), POSE))
    action = Layout((Group("base", ("vx", "h"), absolute=False),))
    m = modality_json(state, action, ["front"], {"rs_view": "front", "wrist": "missing"})
    assert m["state"]["orientation"] == {"start": 5, "end": 9, "absolute": True, "rotation_type": "quaternion",
                                         "dtype": "float32", "original_key": "observation.state"}
    assert m["state"]["pose"]["start"] == 2 and "rotation_type" not in m["state"]["pose"]
    assert m["action"]["base"]["absolute"] is False
    assert m["video"] == {"front": {"original_key": "observation.images.front"},
                          "rs_view": {"original_key": "observation.images.front"}}
    with pytest.raises(ValueError, match="used twice"):
        modality_json(Layout((Group("pose", ("p",)), Group("q", ("x",), parts=(Group("pose", ("x",)),)))),
                      action, [])
