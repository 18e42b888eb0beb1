"""Visual encoders: panorama frames -> spatial feature maps (the maps are kept, never pooled here).

Every encoder takes a batch of frames channels-last, as the env emits them (RGB uint8
[B, H, W, 3]; depth float [B, H, W, 1] in [0, 1]), and returns float maps [B, C, h, w];
`out_channels` is C.

- `CompactEncoder`: a small conv stack (a patchify conv, then 3x3 stride-2 convs) for CPU training.
- `ResNet18Encoder`: torchvision's ResNet-18 up to layer4 (512 x 7 x 7 at 224 px), parameter
  names identical to torchvision's `resnet18` so its ImageNet state dict loads (fc.* ignored).
- `DDPPODepthEncoder`: habitat's DD-PPO `ResNetEncoder` with the `resnet50` backbone
  (32 base planes, GroupNorm with 16 groups), 2x average pooling in front and the 3x3
  `compression` conv behind (128 x 4 x 4 at 256 px); names match a DD-PPO checkpoint's
  `...net.visual_encoder.*` entries.

Weight files (`model.rgb_weights` / `model.depth_weights`, `resolve_weight_path`): a plain path,
or `pkg:NAME` for a file shipped with the package under `waypoint_vln/resources/NAME` (in a clone
also reachable as `checkpoints/NAME`), e.g. `pkg:encoders/compact-rgb.pt`. `load_encoder_weights`
reads the state-dict format of each encoder kind: compact encoders' own names (`net.0.weight`,
...), torchvision `resnet18` names, habitat DD-PPO `visual_encoder.*` names; `waypoint-vln
pretrain` writes all three (docs/pretrain.md).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor, nn
from torch.nn import functional as F

PACKAGE_WEIGHTS_PREFIX = "pkg:"
"""A weight path starting with this names a file under `SHIPPED_WEIGHTS_DIR`."""
SHIPPED_WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "resources"
"""Where `pkg:` weight names point (package data: present in a clone and in an installed wheel)."""
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class WeightFileError(ValueError):
    """A pretrained weight file is missing or does not fit the encoder; the message names it."""


def _to_channels_first(images: Tensor, channels: int, name: str) -> Tensor:
    if images.dim() != 4 or images.shape[-1] != channels:
        raise ValueError(f"{name}: expected frames [B, H, W, {channels}], got shape {tuple(images.shape)}")
    return images.permute(0, 3, 1, 2)


def _rgb_unit(images: Tensor) -> Tensor:
    """uint8 (or 0..255 float) RGB [B, H, W, 3] -> float [B, 3, H, W] in [0, 1]."""
    return _to_channels_first(images, 3, "rgb").float() / 255.0


def _depth_unit(images: Tensor) -> Tensor:
    """depth [B, H, W, 1] in [0, 1] -> float [B, 1, H, W]."""
    return _to_channels_first(images, 1, "depth").float()


def freeze(module: nn.Module) -> nn.Module:
    """Stop gradients into `module` and put it in eval mode (its owner keeps it there)."""
    for p in module.parameters():
        p.requires_grad_(False)
    return module.eval()


class CompactEncoder(nn.Module):
    """A patchify conv (kernel = stride = `patch`) then 3x3 stride-2 convs, ReLU after each:
    [B, H, W, c] -> [B, channels[-1], H / (patch * 2^(len(channels) - 1)), ...].

    The non-overlapping first layer is 2-3x cheaper on CPU (forward and backward) than a stack
    of 3x3 stride-2 convs with the same output size (docs/models.md)."""

    def __init__(self, modality: str, channels: list[int] | tuple[int, ...], patch: int = 4):
        super().__init__()
        if modality not in ("rgb", "depth"):
            raise ValueError(f"CompactEncoder: modality must be 'rgb' or 'depth', got {modality!r}")
        if not channels or patch < 1:
            raise ValueError("CompactEncoder: need at least one conv layer and patch >= 1")
        self.modality = modality
        c_in = 3 if modality == "rgb" else 1
        layers: list[nn.Module] = [nn.Conv2d(c_in, channels[0], kernel_size=patch, stride=patch), nn.ReLU(inplace=True)]
        for c_prev, c_out in zip(channels[:-1], channels[1:], strict=True):
            layers += [nn.Conv2d(c_prev, c_out, kernel_size=3, stride=2, padding=1), nn.ReLU(inplace=True)]
        self.net = nn.Sequential(*layers)
        self.out_channels = int(channels[-1])

    def forward(self, images: Tensor) -> Tensor:
        if self.modality == "rgb":  # 0..255 -> [0, 1] folded into the first conv's weights (cheaper)
            first = self.net[0]
            x = _to_channels_first(images, 3, "rgb").float()
            x = F.relu(F.conv2d(x, first.weight / 255.0, first.bias, stride=first.stride))
            return self.net[2:](x)
        return self.net(_depth_unit(images))


class _BasicBlock(nn.Module):
    """torchvision's ResNet BasicBlock (names conv1, bn1, conv2, bn2, downsample)."""

    def __init__(self, inplanes: int, planes: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or inplanes != planes:
            self.downsample = nn.Sequential(nn.Conv2d(inplanes, planes, 1, stride=stride, bias=False), nn.BatchNorm2d(planes))

    def forward(self, x: Tensor) -> Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


class ResNet18Encoder(nn.Module):
    """ResNet-18 trunk (ImageNet-normalised RGB) -> [B, 512, H/32, W/32]."""

    out_channels = 512

    def __init__(self) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        planes = [64, 128, 256, 512]
        inplanes = 64
        for i, p in enumerate(planes):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(_BasicBlock(inplanes, p, stride), _BasicBlock(p, p)))
            inplanes = p
        self.register_buffer("pixel_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("pixel_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: Tensor) -> Tensor:
        x = (_rgb_unit(images) - self.pixel_mean) / self.pixel_std
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


class _Bottleneck(nn.Module):
    """habitat's DD-PPO Bottleneck: `convs` (1x1, 3x3 (stride), 1x1 with GroupNorm) + downsample."""

    expansion = 4

    def __init__(self, inplanes: int, planes: int, ngroups: int, stride: int = 1, downsample: nn.Module | None = None):
        super().__init__()
        out = planes * self.expansion
        self.convs = nn.Sequential(
            nn.Conv2d(inplanes, planes, 1, bias=False), nn.GroupNorm(ngroups, planes), nn.ReLU(True),
            nn.Conv2d(planes, planes, 3, stride=stride, padding=1, bias=False), nn.GroupNorm(ngroups, planes), nn.ReLU(True),
            nn.Conv2d(planes, out, 1, bias=False), nn.GroupNorm(ngroups, out),
        )
        self.downsample = downsample
        self.relu = nn.ReLU(True)

    def forward(self, x: Tensor) -> Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        return self.relu(self.convs(x) + identity)


class _DDPPOResNet50(nn.Module):
    """habitat's `resnet50(in_channels, base_planes, ngroups)` (names conv1.0/1, layer1..4)."""

    def __init__(self, in_channels: int, base_planes: int, ngroups: int):
        super().__init__()
        self.conv1 = nn.Sequential(
            nn.Conv2d(in_channels, base_planes, 7, stride=2, padding=3, bias=False),
            nn.GroupNorm(ngroups, base_planes), nn.ReLU(True),
        )
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        self.inplanes = base_planes
        for i, blocks in enumerate((3, 4, 6, 3)):
            setattr(self, f"layer{i + 1}", self._make_layer(ngroups, base_planes * 2**i, blocks, 1 if i == 0 else 2))
        self.final_channels = self.inplanes

    def _make_layer(self, ngroups: int, planes: int, blocks: int, stride: int) -> nn.Sequential:
        out = planes * _Bottleneck.expansion
        downsample = None
        if stride != 1 or self.inplanes != out:
            downsample = nn.Sequential(nn.Conv2d(self.inplanes, out, 1, stride=stride, bias=False), nn.GroupNorm(ngroups, out))
        layers = [_Bottleneck(self.inplanes, planes, ngroups, stride, downsample)]
        self.inplanes = out
        layers += [_Bottleneck(out, planes, ngroups) for _ in range(1, blocks)]
        return nn.Sequential(*layers)

    def forward(self, x: Tensor) -> Tensor:
        x = self.maxpool(self.conv1(x))
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


class _RunningMeanAndVar(nn.Module):
    """habitat's input normaliser (buffers _mean, _var, _count); inference-time use only."""

    def __init__(self, channels: int):
        super().__init__()
        self.register_buffer("_mean", torch.zeros(1, channels, 1, 1))
        self.register_buffer("_var", torch.zeros(1, channels, 1, 1))
        self.register_buffer("_count", torch.zeros(()))

    def forward(self, x: Tensor) -> Tensor:
        return (x - self._mean) * torch.rsqrt(torch.clamp(self._var, min=1e-2))


class DDPPODepthEncoder(nn.Module):
    """DD-PPO depth ResNet-50 (32 base planes, 16 groups): [B, S, S, 1] -> [B, c, S/64, S/64].

    c = round(2048 / (S/64)^2) as in habitat (128 at S = 256). `normalize_inputs` adds habitat's
    running mean / var input normaliser (present in checkpoints trained with it).
    """

    def __init__(self, depth_size: int = 256, base_planes: int = 32, ngroups: int = 16, normalize_inputs: bool = False):
        super().__init__()
        final_spatial = int(depth_size // 2 * (1.0 / 2**5))
        if final_spatial < 1:
            raise ValueError(f"DDPPODepthEncoder: depth_size {depth_size} too small (need >= 64)")
        self.running_mean_and_var = _RunningMeanAndVar(1) if normalize_inputs else nn.Sequential()
        self.backbone = _DDPPOResNet50(1, base_planes, ngroups)
        self.out_channels = int(round(2048 / final_spatial**2))
        self.compression = nn.Sequential(
            nn.Conv2d(self.backbone.final_channels, self.out_channels, 3, padding=1, bias=False),
            nn.GroupNorm(1, self.out_channels), nn.ReLU(True),
        )

    def forward(self, images: Tensor) -> Tensor:
        x = F.avg_pool2d(_depth_unit(images), 2)
        x = self.running_mean_and_var(x)
        return self.compression(self.backbone(x))


def resolve_weight_path(value: str | Path) -> Path:
    """The file of a `model.*_weights` value: `pkg:NAME` -> `SHIPPED_WEIGHTS_DIR / NAME`, any other
    value is a path as given (relative to the working directory)."""
    text = str(value)
    if text.startswith(PACKAGE_WEIGHTS_PREFIX):
        name = Path(text[len(PACKAGE_WEIGHTS_PREFIX):])
        if name.is_absolute() or ".." in name.parts or not name.parts:
            raise WeightFileError(f"{text}: a `pkg:` weight name is a relative path inside the package, e.g. pkg:encoders/compact-rgb.pt")
        return SHIPPED_WEIGHTS_DIR / name
    return Path(text)


def _read_state_dict(path: str | Path) -> dict[str, Tensor]:
    path = resolve_weight_path(path)
    if not path.exists():
        raise WeightFileError(f"{path}: weight file not found (`waypoint-vln pretrain --config pretrain-...` "
                              f"writes encoder weights, docs/pretrain.md; or leave the path empty)")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types for corrupt / foreign files
        raise WeightFileError(f"{path}: cannot be read as a torch state dict ({e})") from e
    if isinstance(obj, dict) and isinstance(obj.get("state_dict"), dict):
        obj = obj["state_dict"]
    if not isinstance(obj, dict) or not all(isinstance(v, Tensor) for v in obj.values()):
        raise WeightFileError(f"{path}: expected a state dict (name -> tensor) or a checkpoint with 'state_dict'")
    return obj


def _load_exact(module: nn.Module, weights: dict[str, Tensor], path: str | Path, what: str) -> None:
    own = module.state_dict()
    missing = sorted(set(own) - set(weights))
    unexpected = sorted(set(weights) - set(own))
    wrong = sorted(k for k in set(own) & set(weights) if own[k].shape != weights[k].shape)
    if missing or unexpected or wrong:
        parts = [f"{name}: {keys[:5]}{' ...' if len(keys) > 5 else ''}" for name, keys in
                 (("missing", missing), ("unexpected", unexpected), ("shape mismatch", wrong)) if keys]
        raise WeightFileError(f"{path}: not a {what} state dict ({'; '.join(parts)})")
    module.load_state_dict(weights)


def load_compact_weights(encoder: CompactEncoder, path: str | Path) -> None:
    """Load a `CompactEncoder` state dict (names `net.<i>.weight` / `.bias`, as `state_dict()`
    writes them); the channels, patch and modality must match the file's."""
    _load_exact(encoder, _read_state_dict(path), path, f"compact {encoder.modality} encoder "
                f"(channels {[m.out_channels for m in encoder.net if isinstance(m, nn.Conv2d)]})")


def load_resnet18_weights(encoder: ResNet18Encoder, path: str | Path) -> None:
    """Load a torchvision `resnet18` state dict (`fc.*` ignored)."""
    weights = {k: v for k, v in _read_state_dict(path).items() if not k.startswith("fc.")}
    _load_exact(encoder, weights, path, "torchvision resnet18")


def load_ddppo_depth_weights(encoder: DDPPODepthEncoder, path: str | Path) -> None:
    """Load the visual encoder of a habitat DD-PPO checkpoint.

    Keys such as `actor_critic.net.visual_encoder.backbone.layer1.0.convs.0.weight` (or without
    the `actor_critic.` prefix, or already relative to the encoder) are matched by stripping
    everything up to `visual_encoder.`; other entries (policy heads, RNN) are ignored.
    """
    weights = {}
    for key, value in _read_state_dict(path).items():
        if "visual_encoder." in key:
            weights[key.split("visual_encoder.", 1)[1]] = value
        elif key.split(".", 1)[0] in ("backbone", "compression", "running_mean_and_var"):
            weights[key] = value
    if not weights:
        raise WeightFileError(f"{path}: no `visual_encoder.*` (or backbone / compression) entries: not a DD-PPO checkpoint")
    if any(k.startswith("running_mean_and_var.") for k in weights) and not isinstance(encoder.running_mean_and_var, _RunningMeanAndVar):
        encoder.running_mean_and_var = _RunningMeanAndVar(1)
    _load_exact(encoder, weights, path, "DD-PPO ResNet-50 depth encoder")


DDPPO_FILE_PREFIX = "actor_critic.net.visual_encoder."
"""Where a habitat DD-PPO checkpoint keeps its depth encoder; `encoder_file_state` writes it so."""


def encoder_file_state(encoder: nn.Module) -> dict[str, Tensor]:
    """The state dict to save as `encoder`'s weight file, in its kind's format (`load_encoder_weights`
    reads it back): compact and ResNet-18 (torchvision names) as `state_dict()`, DD-PPO depth with
    habitat's `actor_critic.net.visual_encoder.` prefix. Tensors are detached CPU copies."""
    state = {k: v.detach().cpu().clone() for k, v in encoder.state_dict().items()}
    if isinstance(encoder, DDPPODepthEncoder):
        return {DDPPO_FILE_PREFIX + k: v for k, v in state.items()}
    return state


def load_encoder_weights(encoder: nn.Module, path: str | Path) -> None:
    """Load `path` (`resolve_weight_path`) into any encoder of this module by its kind's format."""
    if isinstance(encoder, CompactEncoder):
        load_compact_weights(encoder, path)
    elif isinstance(encoder, ResNet18Encoder):
        load_resnet18_weights(encoder, path)
    elif isinstance(encoder, DDPPODepthEncoder):
        load_ddppo_depth_weights(encoder, path)
    else:
        raise TypeError(f"load_encoder_weights: no weight format for {type(encoder).__name__}")
