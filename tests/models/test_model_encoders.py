"""Encoders: shapes, and loading weights saved in torchvision / habitat DD-PPO key formats."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from waypoint_vln.models.encoders import (
    DDPPO_FILE_PREFIX,
    SHIPPED_WEIGHTS_DIR,
    CompactEncoder,
    DDPPODepthEncoder,
    ResNet18Encoder,
    WeightFileError,
    encoder_file_state,
    load_ddppo_depth_weights,
    load_encoder_weights,
    load_resnet18_weights,
    resolve_weight_path,
)
from waypoint_vln.models.variants import paper_variant
from waypoint_vln.models.wpn import WaypointPolicy


def torchvision_resnet18_state_dict(seed: int = 0) -> dict[str, torch.Tensor]:
    """A state dict with exactly torchvision's resnet18 keys and shapes (written out here, not
    taken from our module), random values."""
    g = torch.Generator().manual_seed(seed)
    sd: dict[str, torch.Tensor] = {}

    def bn(prefix, c):
        sd[f"{prefix}.weight"] = torch.rand(c, generator=g) + 0.5
        sd[f"{prefix}.bias"] = torch.randn(c, generator=g) * 0.1
        sd[f"{prefix}.running_mean"] = torch.randn(c, generator=g) * 0.1
        sd[f"{prefix}.running_var"] = torch.rand(c, generator=g) + 0.5
        sd[f"{prefix}.num_batches_tracked"] = torch.tensor(100)

    sd["conv1.weight"] = torch.randn(64, 3, 7, 7, generator=g) * 0.05
    bn("bn1", 64)
    inplanes = 64
    for layer, planes in zip((1, 2, 3, 4), (64, 128, 256, 512), strict=True):
        for block in (0, 1):
            cin = inplanes if block == 0 else planes
            p = f"layer{layer}.{block}"
            sd[f"{p}.conv1.weight"] = torch.randn(planes, cin, 3, 3, generator=g) * 0.05
            bn(f"{p}.bn1", planes)
            sd[f"{p}.conv2.weight"] = torch.randn(planes, planes, 3, 3, generator=g) * 0.05
            bn(f"{p}.bn2", planes)
            if block == 0 and layer > 1:
                sd[f"{p}.downsample.0.weight"] = torch.randn(planes, cin, 1, 1, generator=g) * 0.05
                bn(f"{p}.downsample.1", planes)
        inplanes = planes
    sd["fc.weight"] = torch.randn(1000, 512, generator=g)
    sd["fc.bias"] = torch.randn(1000, generator=g)
    return sd


# habitat DD-PPO resnet50 (32 base planes) key -> shape, written out from habitat's layout.
HABITAT_KEYS = {
    "backbone.conv1.0.weight": (32, 1, 7, 7),
    "backbone.conv1.1.weight": (32,),
    "backbone.layer1.0.convs.0.weight": (32, 32, 1, 1),
    "backbone.layer1.0.convs.3.weight": (32, 32, 3, 3),
    "backbone.layer1.0.convs.6.weight": (128, 32, 1, 1),
    "backbone.layer1.0.convs.7.bias": (128,),
    "backbone.layer1.0.downsample.0.weight": (128, 32, 1, 1),
    "backbone.layer2.0.convs.3.weight": (64, 64, 3, 3),
    "backbone.layer2.3.convs.6.weight": (256, 64, 1, 1),
    "backbone.layer3.5.convs.0.weight": (128, 512, 1, 1),
    "backbone.layer4.0.downsample.0.weight": (1024, 512, 1, 1),
    "backbone.layer4.2.convs.7.weight": (1024,),
    "compression.0.weight": (128, 1024, 3, 3),
    "compression.1.weight": (128,),
}


def test_compact_encoder_shapes():
    rgb = CompactEncoder("rgb", [16, 32])(torch.randint(0, 256, (5, 48, 48, 3), dtype=torch.uint8))
    depth = CompactEncoder("depth", [16, 32])(torch.rand(5, 48, 48, 1))
    assert rgb.shape == (5, 32, 6, 6) and depth.shape == (5, 32, 6, 6)
    assert CompactEncoder("rgb", [4, 8, 16], patch=2)(torch.zeros(1, 32, 32, 3, dtype=torch.uint8)).shape == (1, 16, 4, 4)
    with pytest.raises(ValueError, match=r"\[B, H, W, 1\]"):
        CompactEncoder("depth", [8])(torch.rand(5, 48, 48, 3))


def test_resnet18_loads_torchvision_state_dict(tmp_path):
    sd = torchvision_resnet18_state_dict()
    path = tmp_path / "resnet18.pth"
    torch.save(sd, path)
    enc = ResNet18Encoder()
    load_resnet18_weights(enc, path)
    own = enc.state_dict()
    assert set(own) == {k for k in sd if not k.startswith("fc.")}
    for k, v in own.items():
        assert torch.equal(v, sd[k]), k
    out = enc.eval()(torch.randint(0, 256, (2, 224, 224, 3), dtype=torch.uint8))
    assert out.shape == (2, 512, 7, 7)


def test_ddppo_depth_encoder_loads_habitat_checkpoint(tmp_path):
    enc = DDPPODepthEncoder(256)
    own = enc.state_dict()
    for key, shape in HABITAT_KEYS.items():
        assert tuple(own[key].shape) == shape, key
    g = torch.Generator().manual_seed(0)
    weights = {f"actor_critic.net.visual_encoder.{k}": torch.randn(v.shape, generator=g) for k, v in own.items()}
    weights["actor_critic.net.state_encoder.rnn.weight_ih_l0"] = torch.randn(4, 4)  # ignored
    weights["actor_critic.action_distribution.linear.weight"] = torch.randn(4, 4)  # ignored
    path = tmp_path / "gibson-2plus-resnet50.pth"
    torch.save({"state_dict": weights, "extra_state": {"step": 1}}, path)
    fresh = DDPPODepthEncoder(256)
    load_ddppo_depth_weights(fresh, path)
    for k, v in fresh.state_dict().items():
        assert torch.equal(v, weights[f"actor_critic.net.visual_encoder.{k}"]), k
    out = fresh(torch.rand(1, 256, 256, 1))
    assert out.shape == (1, 128, 4, 4)


def test_ddppo_checkpoint_with_input_normaliser(tmp_path):
    enc = DDPPODepthEncoder(128)
    weights = {f"net.visual_encoder.{k}": v for k, v in enc.state_dict().items()}
    weights["net.visual_encoder.running_mean_and_var._mean"] = torch.full((1, 1, 1, 1), 0.5)
    weights["net.visual_encoder.running_mean_and_var._var"] = torch.full((1, 1, 1, 1), 4.0)
    weights["net.visual_encoder.running_mean_and_var._count"] = torch.tensor(10.0)
    torch.save({"state_dict": weights}, tmp_path / "ckpt.pth")
    load_ddppo_depth_weights(enc, tmp_path / "ckpt.pth")
    x = torch.full((1, 2, 2, 1), 0.5)
    torch.testing.assert_close(enc.running_mean_and_var(x.permute(0, 3, 1, 2)), torch.zeros(1, 1, 2, 2))


def test_bad_weight_files_raise_clear_errors(tmp_path):
    with pytest.raises(WeightFileError, match="not found"):
        load_resnet18_weights(ResNet18Encoder(), tmp_path / "missing.pth")
    sd = torchvision_resnet18_state_dict()
    del sd["layer3.1.conv2.weight"]
    torch.save(sd, tmp_path / "partial.pth")
    with pytest.raises(WeightFileError, match=r"partial.pth.*missing.*layer3.1.conv2.weight"):
        load_resnet18_weights(ResNet18Encoder(), tmp_path / "partial.pth")
    torch.save({"state_dict": {"actor_critic.net.prev_action_embedding.weight": torch.zeros(2)}}, tmp_path / "other.pth")
    with pytest.raises(WeightFileError, match="not a DD-PPO checkpoint"):
        load_ddppo_depth_weights(DDPPODepthEncoder(256), tmp_path / "other.pth")
    (tmp_path / "junk.pth").write_text("not a checkpoint")
    with pytest.raises(WeightFileError, match="junk.pth"):
        load_resnet18_weights(ResNet18Encoder(), tmp_path / "junk.pth")


def test_paper_policy_loads_weights_from_config_paths(tmp_path, embeddings):
    rgb_path, depth_path = tmp_path / "rgb.pth", tmp_path / "depth.pth"
    torch.save(torchvision_resnet18_state_dict(seed=3), rgb_path)
    depth = DDPPODepthEncoder(128)
    torch.save({"state_dict": {f"actor_critic.net.visual_encoder.{k}": v + 1 for k, v in depth.state_dict().items()}}, depth_path)
    config = paper_variant("wpn-dc", depth_size=128, rgb_weights=str(rgb_path), depth_weights=str(depth_path))
    policy = WaypointPolicy(config, embeddings)
    assert torch.equal(policy.rgb_encoder.conv1.weight, torchvision_resnet18_state_dict(seed=3)["conv1.weight"])
    assert torch.equal(policy.depth_encoder.compression[0].weight, depth.compression[0].weight + 1)
    assert not any(p.requires_grad for p in policy.depth_encoder.parameters())


def test_policy_from_checkpoint_needs_no_weight_files(tmp_path, embeddings):
    config = paper_variant("hpn--", depth_size=128, rgb_weights=str(tmp_path / "gone.pth"), depth_weights=str(tmp_path / "gone2.pth"))
    with pytest.raises(WeightFileError, match="gone.pth"):
        WaypointPolicy(config, embeddings)
    policy = WaypointPolicy(config, embeddings, load_pretrained=False)
    assert policy.state_size > 0


def test_weight_files_keep_torchvision_and_habitat_names(tmp_path):
    rgb = ResNet18Encoder()
    assert set(encoder_file_state(rgb)) == {k for k in torchvision_resnet18_state_dict() if not k.startswith("fc.")}
    depth = DDPPODepthEncoder(128)
    state = encoder_file_state(depth)
    assert all(k.startswith(DDPPO_FILE_PREFIX) for k in state)
    assert f"{DDPPO_FILE_PREFIX}backbone.layer1.0.convs.0.weight" in state and f"{DDPPO_FILE_PREFIX}compression.0.weight" in state
    torch.save({k: v + 1 for k, v in state.items()}, tmp_path / "depth.pt")
    fresh = DDPPODepthEncoder(128)
    load_encoder_weights(fresh, tmp_path / "depth.pt")
    assert torch.equal(fresh.compression[0].weight, depth.compression[0].weight + 1)


def test_compact_weights_load_and_must_fit(tmp_path):
    enc = CompactEncoder("depth", [8, 16])
    torch.save(encoder_file_state(enc), tmp_path / "d.pt")
    fresh = CompactEncoder("depth", [8, 16])
    load_encoder_weights(fresh, tmp_path / "d.pt")
    x = torch.rand(2, 48, 48, 1)
    assert torch.equal(fresh(x), enc(x))
    with pytest.raises(WeightFileError, match=r"d.pt: not a compact depth encoder \(channels \[8, 32\]\)"):
        load_encoder_weights(CompactEncoder("depth", [8, 32]), tmp_path / "d.pt")


def test_pkg_weight_names_resolve_inside_the_package():
    assert resolve_weight_path("pkg:encoders/compact-rgb.pt") == SHIPPED_WEIGHTS_DIR / "encoders" / "compact-rgb.pt"
    assert resolve_weight_path("runs/x/rgb.pt") == Path("runs/x/rgb.pt")
    for bad in ("pkg:../../etc/passwd", "pkg:/abs.pt", "pkg:"):
        with pytest.raises(WeightFileError, match="relative path inside the package"):
            resolve_weight_path(bad)

