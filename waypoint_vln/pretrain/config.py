"""Pretraining configs: which benchmark's train scenes, which encoder shapes, which schedule.

Shipped configs live below the experiment configs (`waypoint_vln/configs/pretrain/pretrain-*.yaml`,
also `configs/pretrain/` in a clone) and load by name: `load_pretrain_config("pretrain-compact")`.
The encoder shapes are the `model` section's encoder keys (`encoder`, `rgb_size`, `depth_size`,
`compact_channels`, `compact_patch`; the policy keys are ignored), so weights pretrained with a
config load into a policy with the same `model` keys; `model.rgb_weights` / `depth_weights`, when
given, are the starting point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.models.wpn import ModelConfig
from waypoint_vln.sim.simulator import SimConfig
from waypoint_vln.train.config import SHIPPED_CONFIGS_DIR, config_path

SHIPPED_PRETRAIN_CONFIGS_DIR = SHIPPED_CONFIGS_DIR / "pretrain"
"""The pretraining configs installed with the package."""


@dataclass(frozen=True)
class PretrainSchedule:
    """Frames and optimisation of one pretraining run. YAML key `pretrain`."""

    poses_per_scene: int = 16
    """Panoramas (12 frames each) rendered per train scene, at random walkable poses."""
    label_rays: int = 16
    """Side of the per-frame ray grid that finds the visible objects (label_rays^2 rays a frame)."""
    epochs: int = 10
    """Passes over the frames."""
    batch_frames: int = 128
    """Frames per optimiser step."""
    lr: float = 1e-3
    """Adam learning rate."""
    weight_decay: float = 0.0
    """Adam (L2) weight decay."""
    checkpoint_interval: int = 1
    """Epochs between `latest.pt` writes (0 = only at the end)."""
    device: str = "cpu"
    """`cpu`, `cuda` or `auto`."""
    torch_threads: int = 1
    """torch.set_num_threads (0 leaves torch's default)."""

    def validate(self) -> None:
        for key in ("poses_per_scene", "label_rays", "epochs", "batch_frames"):
            if getattr(self, key) < 1:
                raise ConfigError(f"pretrain.{key}={getattr(self, key)}: must be >= 1")
        if self.device not in ("cpu", "cuda", "auto"):
            raise ConfigError(f"pretrain.device={self.device!r}: expected cpu, cuda or auto")


@dataclass(frozen=True)
class PretrainConfig:
    """One pretraining run: `waypoint-vln pretrain --config FILE|NAME`."""

    name: str = "pretrain"
    """Run name (written into the weight sidecars)."""
    data_dir: str = "data/standard"
    """The benchmark whose train scenes are rendered (never its val_unseen / test scenes)."""
    out_dir: str = "runs/pretrain"
    """Run folder: `rgb.pt`, `depth.pt` and their `.json` sidecars, `latest.pt`, `tensorboard/`."""
    seed: int = 0
    """Root of the poses, the initial weights and the frame order."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """The encoder shapes (module docstring)."""
    sim: SimConfig = field(default_factory=SimConfig)
    """Camera and walkable-grid settings of the renders (frame sizes follow `model`)."""
    pretrain: PretrainSchedule = field(default_factory=PretrainSchedule)

    DERIVED_KEYS: ClassVar[dict[str, str]] = {"sim.rgb_size": "model.rgb_size", "sim.depth_size": "model.depth_size"}

    def validate(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"seed={self.seed}: must be >= 0")
        try:
            self.model.validate()
        except ValueError as e:
            raise ConfigError(str(e)) from e
        if self.model.freeze_encoders:
            raise ConfigError("model.freeze_encoders: pretraining trains the encoders; set it to false in the pretrain config")
        self.pretrain.validate()


def load_pretrain_config(name_or_path: str | Path, overrides: list[str] | None = None) -> PretrainConfig:
    """The validated pretraining config of a file or shipped name, plus `key=value` overrides."""
    return load_config(PretrainConfig, config_path(name_or_path, SHIPPED_PRETRAIN_CONFIGS_DIR), overrides)
