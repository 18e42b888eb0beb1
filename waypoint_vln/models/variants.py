"""The paper's six action spaces by name (Table 1; distance / offset), on either encoder setup.

| name   | distance   | offset     |
|--------|------------|------------|
| wpn-cc | continuous | continuous |
| wpn-dc | discrete   | continuous |
| wpn-dd | discrete   | discrete   |
| wpn-d- | discrete   | none       |
| hpn-c  | none       | continuous |
| hpn--  | none       | none       |

`variant(name)` gives the CPU configuration (compact encoders, 48 px); `paper_variant(name)`
the paper's (ResNet-18 RGB at 224 px, DD-PPO ResNet-50 depth at 256 px, frozen, hidden 512).
"""

from __future__ import annotations

import dataclasses

from waypoint_vln.models.wpn import ModelConfig, ModelConfigError

VARIANTS: dict[str, tuple[str, str]] = {
    "wpn-cc": ("continuous", "continuous"),
    "wpn-dc": ("discrete", "continuous"),
    "wpn-dd": ("discrete", "discrete"),
    "wpn-d-": ("discrete", "none"),
    "hpn-c": ("none", "continuous"),
    "hpn--": ("none", "none"),
}
"""name -> (distance head kind, offset head kind)."""

PAPER_SIZES = dict(
    encoder="resnet", rgb_size=224, depth_size=256, freeze_encoders=True, hidden_size=512,
    instruction_hidden_size=128, attention_size=128, rgb_feature_size=256, depth_feature_size=128,
    summary_size=256, context_size=256,
)
"""Overrides that turn the CPU configuration into the paper's."""


def variant(name: str, **overrides) -> ModelConfig:
    """ModelConfig of a named variant (CPU sizes), with optional field overrides."""
    if name not in VARIANTS:
        raise ModelConfigError(f"unknown model variant {name!r}; choose one of {', '.join(VARIANTS)}")
    clash = sorted({"distance", "offset"} & set(overrides))
    if clash:
        raise ModelConfigError(f"variant {name!r} fixes {', '.join(clash)}; pick another variant instead of overriding it")
    distance, offset = VARIANTS[name]
    config = dataclasses.replace(ModelConfig(), distance=distance, offset=offset, **overrides)
    config.validate()
    return config


def paper_variant(name: str, **overrides) -> ModelConfig:
    """ModelConfig of a named variant at paper scale (`PAPER_SIZES`), with optional overrides."""
    return variant(name, **{**PAPER_SIZES, **overrides})


def variant_name(config: ModelConfig) -> str:
    """The variant name of a config's (distance, offset) pair."""
    for name, kinds in VARIANTS.items():
        if kinds == (config.distance, config.offset):
            return name
    raise ModelConfigError(f"model.distance={config.distance!r}, model.offset={config.offset!r} is none of the paper variants")
