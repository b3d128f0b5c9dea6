import pytest
import torch

from trajbooster.core.plugins import get_registry
from trajbooster_gr00t.backbones.base import BackboneUnavailableError
from trajbooster_gr00t.backbones.small import encode_bytes, spatial_softmax


def test_small_backbone_tokens():
    bb = get_registry().create("gr00t.backbone", {"type": "small", "grid": 3, "text_tokens": 2})
    mod = bb.build(64, ("ego_view", "wrist"), (32, 32))
    tokens, mask = mod(torch.rand(4, 2, 3, 32, 32), ["a", "bb", "", "pick up the cube"])
    assert tokens.shape == (4, 2 * 9 + 2, 64) and mask.all()
    # the instruction changes the text tokens only
    t2, _ = mod(torch.rand(4, 2, 3, 32, 32), ["zzz"] * 4)
    assert not torch.allclose(tokens[:, -2:], t2[:, -2:])


def test_keypoint_tokens_follow_the_camera_count():
    bb = get_registry().create("gr00t.backbone", {"type": "small", "grid": 2, "keypoints": 3, "text_tokens": 1})
    mod = bb.build(32, ("ego_view", "wrist"), (32, 32))
    tokens, _ = mod(torch.rand(2, 2, 3, 32, 32), ["a", "b"])
    assert tokens.shape == (2, 2 * (4 + 3) + 1, 32)


def test_spatial_softmax_finds_the_peak_cell():
    # a 4 x 5 map whose channel 0 peaks at row 1, column 3 and channel 1 at row 3, column 0: cell centres in
    # [-1, 1] are -1 + (2 i + 1) / n, i.e. x = -1 + 7/5 = 0.4, y = -1 + 3/4 = -0.25 and x = -0.8, y = 0.75
    feat = torch.zeros(1, 2, 4, 5)
    feat[0, 0, 1, 3] = 50.0
    feat[0, 1, 3, 0] = 50.0
    out = spatial_softmax(feat, torch.tensor(1.0))
    torch.testing.assert_close(out, torch.tensor([[0.4, -0.8, -0.25, 0.75]]), atol=1e-4, rtol=0)
    # a flat map averages to the centre
    torch.testing.assert_close(spatial_softmax(torch.zeros(1, 1, 3, 3), torch.tensor(1.0)), torch.zeros(1, 2))


def test_byte_encoding_pads_and_cuts():
    ids, mask = encode_bytes(["ab", "é"], max_len=4)
    assert ids.shape == (2, 2) and mask.tolist() == [[True, True], [True, True]]
    ids, mask = encode_bytes(["abcdefgh"], max_len=4)
    assert ids.shape == (1, 4)


def test_eagle_missing_weights_names_folder_and_package(tmp_path):
    folder = tmp_path / "no_such_gr00t"
    bb = get_registry().create("gr00t.backbone", {"type": "eagle", "weights_dir": str(folder)})
    with pytest.raises(BackboneUnavailableError) as info:
        bb.build(2048, ("ego_view",), (224, 224))
    msg = str(info.value)
    assert str(folder) in msg and "does not exist" in msg
    assert "flash-attn" in msg  # flash-attn is not installed on the CPU test machines
    assert "eagle2hg-processor-groot-n1p5" in msg  # lerobot's Eagle asset folder


def test_eagle_check_config_lists_each_problem(tmp_path):
    folder = tmp_path / "weights"
    folder.mkdir()
    (folder / "config.json").write_text("{}")
    cfg = get_registry().parse_config("gr00t.backbone", {"type": "eagle", "weights_dir": str(folder)})
    problems = dict(get_registry().get("gr00t.backbone", "eagle").cls.check_config(cfg))
    assert "no *.safetensors weights" in problems["weights_dir"]
    assert "vocab.json" in problems["(processor assets)"]


def test_policy_validate_reports_backbone_problems(tmp_path):
    reg = get_registry()
    cfg = reg.parse_config("policy", {"type": "gr00t_flow", "preset": "n1_5",
                                      "backbone": {"type": "eagle", "weights_dir": str(tmp_path / "w")}})
    problems = reg.get("policy", "gr00t_flow").cls.check_config(cfg)
    assert any(f == "backbone.weights_dir" and str(tmp_path / "w") in m for f, m in problems)


def test_policy_with_missing_eagle_fails_clearly(tmp_path):
    pol = get_registry().create("policy", {"type": "gr00t_flow", "backbone": {
        "type": "eagle", "weights_dir": str(tmp_path / "absent")}})
    with pytest.raises(BackboneUnavailableError, match="absent"):
        pol.build_model()


def test_unknown_backbone_lists_known():
    with pytest.raises(Exception, match="eagle, small"):
        get_registry().parse_config("policy", {"type": "gr00t_flow", "backbone": {"type": "clip"}})
