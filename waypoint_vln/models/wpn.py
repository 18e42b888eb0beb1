"""The Waypoint Prediction Network (WPN) and its HPN variants (Krantz et al. 2021; docs/design.md,
section 3.2).

Per step and env (shapes per env; `N` envs are batched):

    V, D   = RGB / depth encoder maps of the 12 frames        [12, Cv, i, j], [12, Cd, k, l]
    C      = mean-pooled [V, D] of the previous step's chosen frame (zeros at an episode start)
    h_vis  = GRU([mean over frames of relu(W mean-pooled V), relu(W C), a_{t-1}], h_vis)
    S      = BiLSTM(GloVe(instruction))                         [L, Ds] (+ token mask)
    S_hat  = Attn(S, h_vis)                                     (padding masked with -inf)
    V_hat  = spatial Attn of S_hat over each frame's RGB map    [12, rgb_feature_size]
    D_hat  = same over each depth map                           [12, depth_feature_size]
    I      = [V_hat, D_hat, P]  (P = sin, cos of the frame angle) [12, F]
    X      = Attn(I, S_hat)                                     [F]
    h_a    = GRU([X, S_hat, h_vis, a_{t-1}], h_a)               [H]
    Pano   = softmax([I . W h_a (12 logits), w_s . h_a + b_s (STOP)])
    Offset_i, Dist_i from [I_i, h_a];  value = w_v . h_a + b_v

Recurrent state, one flat float tensor [N, state_size]: [h_vis (H), h_a (H), pooled RGB
features of the current step's 12 frames (12 * Cv), pooled depth features (12 * Cd)]; the
pooled features become the next step's context C. `masks` (1 = the step continues the previous
step's episode, 0 = first step of an episode) zero the whole state before it is used.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from waypoint_vln.fileio import DataFileError
from waypoint_vln.geometry import FRAME_SIZE, FRAME_SPACING_DEG, NUM_FRAMES
from waypoint_vln.models.attention import Attention
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.distributions import WaypointActionBatch, WaypointDistribution
from waypoint_vln.models.encoders import (
    CompactEncoder,
    DDPPODepthEncoder,
    ResNet18Encoder,
    freeze,
    load_encoder_weights,
)
from waypoint_vln.models.heads import HEAD_KINDS, ComponentHead
from waypoint_vln.models.instruction import InstructionEncoder
from waypoint_vln.models.recurrent import masked_gru

PREV_ACTION_SIZE = 4
"""a_{t-1} = [r (m), sin theta_D, cos theta_D, offset (rad)]."""
ANGLE_FEATURE_SIZE = 2
"""P = [sin, cos] of the frame angle i * 30 deg."""
ENCODERS = ("compact", "resnet")
ARCHITECTURES = ("wpn", "cma", "seq2seq")
"""`model.architecture` values: `wpn` (this module: WPN and its HPN variants, waypoint actions),
`cma` and `seq2seq` (`models/cma.py`, `models/seq2seq.py`: VLN-CE's cross-modal attention and
sequence-to-sequence baselines, low-level actions)."""


class ModelConfigError(ValueError):
    """A model config value is invalid; the message names the field and the fix."""


@dataclass(frozen=True)
class ModelConfig:
    """The policy: architecture, action space (variant), encoders and layer sizes. YAML key `model`."""

    architecture: str = "wpn"
    """`wpn` (the waypoint networks of this module; `distance` / `offset` pick the variant), `cma`
    or `seq2seq` (VLN-CE's cross-modal attention and sequence-to-sequence agents in the low-level
    action space, `models/cma.py`, `models/seq2seq.py`; they read the encoder and size fields
    below and ignore the distance / offset ones)."""
    distance: str = "continuous"
    """Distance head: `continuous` (truncated Gaussian on [min_distance, max_distance] m),
    `discrete` (softmax over `distance_bins` values from min_bin_distance to max_bin_distance)
    or `none` (always `fixed_distance`: the heading prediction network, HPN)."""
    offset: str = "continuous"
    """Offset head: `continuous` (truncated Gaussian on [-max_offset_deg, max_offset_deg]),
    `discrete` (softmax over `offset_bins` evenly spaced offsets in that range) or `none` (0)."""
    encoder: str = "compact"
    """`compact` (small trainable CNN pair, the CPU default) or `resnet` (ImageNet ResNet-18 for
    RGB and the DD-PPO ResNet-50 for depth, as in the paper)."""
    rgb_size: int = FRAME_SIZE
    """Side (pixels) of the square RGB frames the model expects (default `geometry.FRAME_SIZE`, 48;
    paper: 224). The one declaration of a run's RGB size: the env renders at it."""
    depth_size: int = FRAME_SIZE
    """Side (pixels) of the square depth frames the model expects (default 48; paper: 256)."""
    compact_channels: list[int] = field(default_factory=lambda: [16, 32])
    """Output channels of the compact encoder's conv layers: the first is the patchify conv,
    each further one a 3x3 stride-2 conv (48 px -> 12 x 12 -> 6 x 6 maps by default)."""
    compact_patch: int = 4
    """Kernel size and stride (pixels) of the compact encoder's first conv."""
    rgb_weights: str | None = None
    """Weight file of the RGB encoder (None = random init): a compact encoder's state dict or a
    torchvision resnet18 one; a path, or `pkg:NAME` for a file shipped in the package
    (`models.encoders.resolve_weight_path`, e.g. `pkg:encoders/compact-rgb.pt`)."""
    depth_weights: str | None = None
    """Weight file of the depth encoder (None = random init): a compact encoder's state dict or a
    habitat DD-PPO checkpoint; a path or `pkg:NAME` as for `rgb_weights`."""
    freeze_encoders: bool = False
    """Freeze both visual encoders (no gradients, eval-mode normalisation); the paper freezes them.
    A training config that freezes an encoder without its weight file is refused
    (`frozen_weights_problem`) unless `allow_random_frozen_encoders`."""
    allow_random_frozen_encoders: bool = False
    """Accept `freeze_encoders` with `rgb_weights` / `depth_weights` empty (frozen random encoders:
    only for timing and ablations)."""
    freeze_embeddings: bool = True
    """Keep the GloVe embedding matrix fixed."""
    instruction_hidden_size: int = 64
    """BiLSTM hidden size per direction; token states S have twice this size."""
    hidden_size: int = 128
    """Size of both GRU states (h_vis and h_a)."""
    attention_size: int = 64
    """Query / key size of every attention."""
    rgb_feature_size: int = 64
    """Size of each frame's spatially attended RGB feature V_hat."""
    depth_feature_size: int = 32
    """Size of each frame's spatially attended depth feature D_hat."""
    summary_size: int = 64
    """Size of the projected, frame-averaged RGB summary fed to the visual history GRU."""
    context_size: int = 64
    """Size of the projected previous-frame context C fed to the visual history GRU."""
    max_offset_deg: float = FRAME_SPACING_DEG / 2
    """Offsets lie in [-max_offset_deg, max_offset_deg] degrees (half the 30-degree frame spacing)."""
    min_distance: float = 0.25
    """Lower bound (m) of the continuous distance."""
    max_distance: float = 4.0
    """Upper bound (m) of the continuous distance."""
    offset_bins: int = 7
    """Number of discrete offsets (7: -15, -10, ..., 15 degrees)."""
    distance_bins: int = 6
    """Number of discrete distances (6: 0.25, 0.75, ..., 2.75 m)."""
    min_bin_distance: float = 0.25
    """Smallest discrete distance (m)."""
    max_bin_distance: float = 2.75
    """Largest discrete distance (m)."""
    fixed_distance: float = 0.25
    """The distance (m) of `distance: none` (HPN)."""
    min_offset_sigma_deg: float = 0.5
    """Floor (degrees) added to the continuous offset sigma."""
    min_distance_sigma: float = 0.02
    """Floor (m) added to the continuous distance sigma."""
    progress_monitor: bool = False
    """`wpn` only: add a progress head (the self-monitoring agent of Ma et al., 2019) that predicts
    the episode's progress, the fraction of the start's geodesic distance to the goal covered, in
    [0, 1], from the action state and the position of the instruction attention along the
    instruction (its centroid and spread as fractions of the instruction's length); imitation
    learning fits it with weight `il.progress_weight`, which makes the attention move along the
    instruction as the agent advances. The agent does not read it to act. False: no head (the
    paper's model; checkpoints without the field load as False)."""

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> ModelConfig:
        """The config of a plain dict (e.g. a checkpoint's `model_config`); unknown keys are an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ModelConfigError(f"model config: unknown key(s) {', '.join(unknown)}")
        return cls(**values)

    @property
    def action_space(self) -> str:
        """The env actions the policy emits: `waypoint` (wpn) or `lowlevel` (cma, seq2seq: STOP /
        FORWARD / LEFT / RIGHT ids); the agent protocol's `action_space` (`agents/base.py`)."""
        return "waypoint" if self.architecture == "wpn" else "lowlevel"

    @property
    def kind(self) -> str:
        """`hpn` when the distance is fixed, else `wpn`."""
        return "hpn" if self.distance == "none" else "wpn"

    @property
    def offset_values(self) -> list[float]:
        """Discrete offset bins in radians."""
        m = math.radians(self.max_offset_deg)
        return [float(v) for v in np.linspace(-m, m, self.offset_bins)]

    @property
    def distance_values(self) -> list[float]:
        """Discrete distance bins in metres."""
        return [float(v) for v in np.linspace(self.min_bin_distance, self.max_bin_distance, self.distance_bins)]

    def validate(self) -> None:
        if self.architecture not in ARCHITECTURES:
            raise ModelConfigError(f"model.architecture: {self.architecture!r} is not one of {', '.join(ARCHITECTURES)}")
        for name in ("distance", "offset"):
            if getattr(self, name) not in HEAD_KINDS:
                raise ModelConfigError(f"model.{name}: {getattr(self, name)!r} is not one of {', '.join(HEAD_KINDS)}")
        if self.encoder not in ENCODERS:
            raise ModelConfigError(f"model.encoder: {self.encoder!r} is not one of {', '.join(ENCODERS)}")
        for name in ("rgb_size", "depth_size", "compact_patch", "instruction_hidden_size", "hidden_size", "attention_size",
                     "rgb_feature_size", "depth_feature_size", "summary_size", "context_size"):
            if getattr(self, name) <= 0:
                raise ModelConfigError(f"model.{name}: must be > 0, got {getattr(self, name)}")
        if not self.compact_channels or any(c <= 0 for c in self.compact_channels):
            raise ModelConfigError(f"model.compact_channels: need positive channel counts, got {self.compact_channels}")
        if self.encoder == "resnet" and self.depth_size < 64:
            raise ModelConfigError(f"model.depth_size: the DD-PPO ResNet-50 needs >= 64 px, got {self.depth_size}")
        if not 0.0 < self.max_offset_deg <= 180.0:
            raise ModelConfigError(f"model.max_offset_deg: must be in (0, 180], got {self.max_offset_deg}")
        if not 0.0 <= self.min_distance < self.max_distance:
            raise ModelConfigError(f"model.min_distance / max_distance: need 0 <= min < max, got {self.min_distance}, {self.max_distance}")
        if self.offset_bins < 2 or self.distance_bins < 2:
            raise ModelConfigError("model.offset_bins / distance_bins: need at least 2 bins")
        if not 0.0 <= self.min_bin_distance < self.max_bin_distance:
            raise ModelConfigError(f"model.min_bin_distance / max_bin_distance: need 0 <= min < max, got {self.min_bin_distance}, {self.max_bin_distance}")
        if self.fixed_distance <= 0:
            raise ModelConfigError(f"model.fixed_distance: must be > 0, got {self.fixed_distance}")
        if self.min_offset_sigma_deg <= 0 or self.min_distance_sigma <= 0:
            raise ModelConfigError("model.min_offset_sigma_deg / min_distance_sigma: sigma floors must be > 0")
        if self.progress_monitor and self.architecture != "wpn":
            raise ModelConfigError(f"model.progress_monitor: only the wpn architecture has a progress head, not {self.architecture}")

    def frozen_weights_problem(self) -> str | None:
        """Why training this config would learn through frozen random encoders (None when it would
        not): `freeze_encoders` with an empty `rgb_weights` or `depth_weights`, and no
        `allow_random_frozen_encoders`. Trainers refuse such a config; a policy whose weights come
        from a checkpoint is not concerned."""
        missing = [f"model.{key}" for key in ("rgb_weights", "depth_weights") if not getattr(self, key)]
        if not self.freeze_encoders or not missing or self.allow_random_frozen_encoders:
            return None
        return (f"model.freeze_encoders is true but {' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} empty: "
                f"frozen random encoders learn nothing; give weight files (`waypoint-vln pretrain`, or the shipped "
                f"pkg:encoders/compact-*.pt), set model.freeze_encoders: false, or model.allow_random_frozen_encoders: true")


class PolicyOutput(NamedTuple):
    distribution: WaypointDistribution
    value: Tensor
    rnn_states: Tensor


OBS_KEYS = ("instruction", "angle_features", "prev_action", "prev_frame")
FEATURE_KEYS = ("rgb_features", "depth_features")


def attention_position(weights: Tensor, mask: Tensor) -> Tensor:
    """Where attention `weights` [B, L] over the tokens `mask` [B, L] (True = a word) lie along
    the instruction: [B, 2] = (centroid, spread) of the token positions 0 .. n - 1 scaled to
    [0, 1] by the instruction's n words (a one-word instruction sits at 0)."""
    positions = torch.arange(weights.shape[-1], device=weights.device, dtype=weights.dtype)
    length = (mask.sum(-1, keepdim=True) - 1).clamp(min=1).to(weights.dtype)
    scaled = positions / length
    centroid = (weights * scaled).sum(-1, keepdim=True)
    spread = ((weights * (scaled - centroid) ** 2).sum(-1, keepdim=True) + 1e-8).sqrt()
    return torch.cat([centroid, spread], dim=-1)


def batch_observations(observations: list[dict], device: torch.device | str = "cpu") -> dict[str, Tensor]:
    """Stack per-env observation dicts (numpy or tensors) into batched tensors [N, ...]."""
    if not observations:
        raise ValueError("batch_observations: no observations")
    return {key: torch.as_tensor(np.stack([np.asarray(o[key]) for o in observations])).to(device) for key in observations[0]}


def build_encoders(config: ModelConfig, load_pretrained: bool = True) -> tuple[nn.Module, nn.Module]:
    """The (RGB, depth) encoders of `config.encoder`, with `rgb_weights` / `depth_weights` loaded
    when `load_pretrained` and frozen when `freeze_encoders` (the policy's and pretraining's one
    way to make them)."""
    if config.encoder == "compact":
        rgb = CompactEncoder("rgb", config.compact_channels, config.compact_patch)
        depth = CompactEncoder("depth", config.compact_channels, config.compact_patch)
    else:
        rgb, depth = ResNet18Encoder(), DDPPODepthEncoder(config.depth_size)
    for encoder, weights in ((rgb, config.rgb_weights), (depth, config.depth_weights)):
        if load_pretrained and weights:
            load_encoder_weights(encoder, weights)
    if config.freeze_encoders:
        freeze(rgb), freeze(depth)
    return rgb, depth


class PolicyBase(nn.Module):
    """What every policy of `ARCHITECTURES` shares: its `config`, `rgb_encoder` / `depth_encoder`
    (`build_encoders`) and `instruction_encoder` (set by the subclass), checkpoint I/O in the
    `models.checkpoint.Checkpoint` record, frozen encoders kept in eval mode, and the frame check.
    A subclass sets `architecture` (its `model.architecture` value) and takes `(config, embeddings,
    load_pretrained)`; `models.variants.load_policy` picks the class of a checkpoint."""

    architecture: ClassVar[str]
    obs_keys: ClassVar[tuple[str, ...]]
    """Observations read besides the frames (or their `FEATURE_KEYS` maps)."""
    env_name: ClassVar[str]
    """The env whose observations the policy reads (named in errors)."""
    output_type: ClassVar[type]
    """The (distribution, value, rnn_states) tuple `forward` / `forward_sequence` return."""
    config: ModelConfig
    instruction_encoder: InstructionEncoder
    rgb_encoder: nn.Module
    depth_encoder: nn.Module

    @property
    def action_space(self) -> str:
        """`waypoint` or `lowlevel` (`ModelConfig.action_space`)."""
        return self.config.action_space

    # ---- checkpoints (models/checkpoint.py) ---------------------------------------------------
    @property
    def vocab_size(self) -> int:
        """Rows of the instruction embedding matrix."""
        return int(self.instruction_encoder.embedding.num_embeddings)

    @property
    def embedding_dim(self) -> int:
        """Columns of the instruction embedding matrix (word-vector size)."""
        return int(self.instruction_encoder.embedding.embedding_dim)

    def checkpoint(self, **trainer_fields: Any) -> Checkpoint:
        """This policy's `Checkpoint` record; `trainer_fields` are the record's trainer fields
        (trainer, experiment, seed, benchmark, counters, metrics, resume)."""
        return Checkpoint(model_config=dataclasses.asdict(self.config), model_state=self.state_dict(),
                          vocab_size=self.vocab_size, embedding_dim=self.embedding_dim, **trainer_fields)

    def save(self, path: str | Path, **trainer_fields: Any) -> Path:
        """Write this policy's checkpoint atomically (see `checkpoint`); returns `path`."""
        return self.checkpoint(**trainer_fields).write(path)

    @classmethod
    def from_checkpoint(cls, ckpt: Checkpoint, source: str | Path = "checkpoint") -> PolicyBase:
        """The policy of a checkpoint record (train mode, on the CPU; no pretrained weight files
        are read). `source` names the record in errors, also when it holds another architecture."""
        try:
            config = ModelConfig.from_dict(ckpt.model_config)
            if config.architecture != cls.architecture:
                raise ModelConfigError(f"holds a model.architecture={config.architecture!r} policy, not {cls.architecture!r} "
                                       f"(models.variants.load_policy reads any architecture)")
            policy = cls(config, torch.zeros(ckpt.vocab_size, ckpt.embedding_dim), load_pretrained=False)
        except (ModelConfigError, TypeError) as e:
            raise DataFileError(f"{source}: {e}") from e
        policy.load_weights(ckpt, source)
        return policy

    @classmethod
    def load(cls, path: str | Path, device: torch.device | str = "cpu") -> PolicyBase:
        """The policy saved at `path`, on `device`, in eval mode."""
        return cls.from_checkpoint(Checkpoint.read(path, map_location=device), path).to(device).eval()

    def load_weights(self, ckpt: Checkpoint, source: str | Path = "checkpoint") -> None:
        """Copy a checkpoint's weights into this policy (e.g. `train.init_checkpoint`); the
        architecture and vocabulary size must match (DataFileError naming `source` otherwise)."""
        if ckpt.vocab_size != self.vocab_size:
            raise DataFileError(f"{source}: its vocabulary has {ckpt.vocab_size} words, this policy's {self.vocab_size}; "
                                f"train on the same benchmark")
        try:
            self.load_state_dict(ckpt.model_state)
        except RuntimeError as e:
            first = str(e).strip().splitlines()[-1].strip()
            raise DataFileError(f"{source}: its weights do not fit this model config ({first})") from e

    def train(self, mode: bool = True) -> PolicyBase:
        super().train(mode)
        if self.config.freeze_encoders:
            self.rgb_encoder.eval(), self.depth_encoder.eval()
        return self

    def _set_up(self, config: ModelConfig, load_pretrained: bool) -> None:
        """The start of every subclass's `__init__`: validate `config` (its architecture must be
        this class's), keep it, and build the encoders (`build_encoders`)."""
        config.validate()
        if config.architecture != self.architecture:
            raise ModelConfigError(f"model.architecture: {type(self).__name__} needs {self.architecture!r}, "
                                   f"got {config.architecture!r}")
        self.config = config
        self.rgb_encoder, self.depth_encoder = build_encoders(config, load_pretrained)

    # ---- observations ------------------------------------------------------------------------
    def _features(self, obs: dict[str, Tensor]) -> dict[str, Tensor]:
        """The visual feature maps of `obs`: stored ones (`FEATURE_KEYS`) or `encode(obs)`."""
        missing = [k for k in self.obs_keys if k not in obs]
        if missing:
            raise KeyError(f"observations missing {missing} (expected the {self.env_name} keys)")
        if all(k in obs for k in FEATURE_KEYS):
            return {k: obs[k] for k in FEATURE_KEYS}
        return self.encode(obs)

    def forward(self, obs: dict[str, Tensor], rnn_states: Tensor, masks: Tensor):
        """One step for N envs: obs tensors [N, ...], rnn_states [N, state_size], masks [N].

        Returns `output_type` (distribution with batch [N], value [N], new rnn_states): one step
        of `forward_sequence`."""
        seq = {k: v.unsqueeze(0) for k, v in obs.items()}
        dist, value, states = self.forward_sequence(seq, rnn_states, masks.reshape(1, -1))
        return self.output_type(dist, value[0], states)

    def _check_frames(self, obs: dict[str, Tensor], key: str, size: int, channels: int) -> None:
        """Refuse `obs[key]` unless it is a panorama [..., 12, size, size, channels] (the env's)."""
        x = obs[key]
        if x.dim() < 5 or x.shape[-4] != NUM_FRAMES or x.shape[-1] != channels:
            raise ValueError(f"observation {key!r}: expected [..., {NUM_FRAMES}, H, W, {channels}], got {tuple(x.shape)}")
        if tuple(x.shape[-3:-1]) != (size, size):
            raise ValueError(
                f"observation {key!r} is {x.shape[-3]}x{x.shape[-2]} px but model.{key}_size is {size}: "
                f"render the env at {size}x{size} or set model.{key}_size")


class WaypointPolicy(PolicyBase):
    """WPN / HPN policy with value head. `embeddings` [V, 50]: the GloVe matrix (row 0 = PAD).

    `load_pretrained`: read `config.rgb_weights` / `depth_weights` (set False when a checkpoint's
    state dict will be loaded next, so the weight files need not exist on that machine).
    """

    architecture = "wpn"
    obs_keys = OBS_KEYS
    env_name = "WaypointNavEnv"
    output_type = PolicyOutput

    def __init__(self, config: ModelConfig, embeddings: Tensor | np.ndarray, load_pretrained: bool = True):
        super().__init__()
        self._set_up(config, load_pretrained)
        cv, cd = self.rgb_encoder.out_channels, self.depth_encoder.out_channels
        self.rgb_channels, self.depth_channels = cv, cd
        self.instruction_encoder = InstructionEncoder(embeddings, config.instruction_hidden_size, config.freeze_embeddings)
        ds, h, a = self.instruction_encoder.output_size, config.hidden_size, config.attention_size

        self.rgb_summary = nn.Linear(cv, config.summary_size)
        self.context = nn.Linear(cv + cd, config.context_size)
        self.visual_gru = nn.GRUCell(config.summary_size + config.context_size + PREV_ACTION_SIZE, h)
        self.instruction_attention = Attention(h, ds, a)
        self.rgb_spatial_attention = Attention(ds, cv, a, config.rgb_feature_size)
        self.depth_spatial_attention = Attention(ds, cd, a, config.depth_feature_size)
        frame_size = config.rgb_feature_size + config.depth_feature_size + ANGLE_FEATURE_SIZE
        self.frame_size = frame_size
        self.pano_attention = Attention(ds, frame_size, a)
        self.action_gru = nn.GRUCell(frame_size + ds + h + PREV_ACTION_SIZE, h)
        self.frame_query = nn.Linear(h, frame_size)
        self.stop_logit = nn.Linear(h, 1)
        head_in = frame_size + h
        self.offset_head = ComponentHead(
            config.offset, head_in, squash="tanh", low=-math.radians(config.max_offset_deg),
            high=math.radians(config.max_offset_deg), bins=config.offset_values, fixed=0.0,
            min_sigma=math.radians(config.min_offset_sigma_deg))
        self.distance_head = ComponentHead(
            config.distance, head_in, squash="sigmoid", low=config.min_distance, high=config.max_distance,
            bins=config.distance_values, fixed=config.fixed_distance, min_sigma=config.min_distance_sigma)
        self.value_head = nn.Linear(h, 1)
        self.progress_head = nn.Linear(h + 2, 1) if config.progress_monitor else None

    # ---- recurrent state -------------------------------------------------------------------
    @property
    def state_size(self) -> int:
        return 2 * self.config.hidden_size + NUM_FRAMES * (self.rgb_channels + self.depth_channels)

    def initial_state(self, num_envs: int, device: torch.device | str = "cpu") -> Tensor:
        """Zero recurrent state [num_envs, state_size]."""
        return torch.zeros(num_envs, self.state_size, device=device)

    def _split_state(self, states: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        if states.dim() != 2 or states.shape[1] != self.state_size:
            raise ValueError(f"rnn_states: expected [N, {self.state_size}], got {tuple(states.shape)} (use initial_state(N))")
        h = self.config.hidden_size
        n = states.shape[0]
        h_vis, h_a, rest = states.split([h, h, states.shape[1] - 2 * h], dim=1)
        prev_rgb, prev_depth = rest.split([NUM_FRAMES * self.rgb_channels, NUM_FRAMES * self.depth_channels], dim=1)
        return h_vis, h_a, prev_rgb.reshape(n, NUM_FRAMES, -1), prev_depth.reshape(n, NUM_FRAMES, -1)

    # ---- observations ------------------------------------------------------------------------
    def encode(self, obs: dict[str, Tensor]) -> dict[str, Tensor]:
        """Visual feature maps of `rgb` / `depth` [..., 12, H, W, c] -> `rgb_features`
        [..., 12, Cv, i, j] and `depth_features` [..., 12, Cd, k, l]. With frozen encoders a
        rollout can store these instead of images and pass them to `forward` in their place."""
        for key in ("rgb", "depth"):
            if key not in obs:
                raise KeyError(f"observation {key!r} missing (needed unless {key}_features is given)")
        self._check_frames(obs, "rgb", self.config.rgb_size, 3)
        self._check_frames(obs, "depth", self.config.depth_size, 1)
        out = {}
        for key, encoder in (("rgb", self.rgb_encoder), ("depth", self.depth_encoder)):
            x = obs[key]
            maps = encoder(x.reshape(-1, *x.shape[-3:]))
            out[f"{key}_features"] = maps.view(*x.shape[:-3], *maps.shape[1:])
        return out

    # ---- forward -----------------------------------------------------------------------------
    def forward_sequence(self, obs: dict[str, Tensor], rnn_states: Tensor, masks: Tensor,
                         progress: bool = False) -> PolicyOutput | tuple[PolicyOutput, Tensor]:
        """T steps for N envs (the batched update pass): obs tensors [T, N, ...], rnn_states
        [N, state_size] before step 0, masks [T, N]. Identical to T calls of `forward`.

        Returns (WaypointDistribution with batch [T * N] in time-major order, value [T, N],
        rnn_states after the last step); with `progress` (a policy with `model.progress_monitor`)
        (that output, the progress head's predictions [T, N] in [0, 1])."""
        if progress and self.progress_head is None:
            raise ValueError("progress: this policy has no progress head (model.progress_monitor is false)")
        if masks.dim() != 2:
            raise ValueError(f"masks: expected [T, N], got {tuple(masks.shape)}")
        t_len, n = masks.shape
        feats = self._features(obs)
        rgb_maps, depth_maps = feats["rgb_features"], feats["depth_features"]
        dtype = rgb_maps.dtype
        masks = masks.to(dtype)

        tokens = obs["instruction"].reshape(t_len * n, -1)
        instr, instr_mask = self.instruction_encoder(tokens)  # [T*N, L, Ds], [T*N, L]

        pooled_rgb, pooled_depth = rgb_maps.mean(dim=(-2, -1)), depth_maps.mean(dim=(-2, -1))  # [T, N, 12, C]
        summary = F.relu(self.rgb_summary(pooled_rgb)).mean(dim=2)
        rgb_positions = rgb_maps.flatten(-2).transpose(-1, -2)  # [T, N, 12, ij, Cv]
        depth_positions = depth_maps.flatten(-2).transpose(-1, -2)
        angles = obs["angle_features"].to(dtype)
        prev_actions = obs["prev_action"].to(dtype)
        prev_frames = obs["prev_frame"].long()

        # Everything that does not depend on the recurrent state is computed for all T steps at
        # once, outside the loop: the context C of step t is the pooled map of step t - 1's
        # chosen frame (step 0: the one carried in `rnn_states`), zero at an episode start.
        h_vis, h_a, prev_rgb, prev_depth = self._split_state(rnn_states)
        previous = torch.cat([torch.cat([prev_rgb, prev_depth], dim=-1).unsqueeze(0),
                              torch.cat([pooled_rgb, pooled_depth], dim=-1)[:-1]])  # [T, N, 12, Cv + Cd]
        chosen = prev_frames.clamp(min=0)[..., None, None].expand(-1, -1, 1, previous.shape[-1])
        has_prev = ((prev_frames >= 0) & (masks > 0)).to(dtype).unsqueeze(-1)
        ctx = F.relu(self.context(previous.gather(2, chosen).squeeze(2))) * has_prev
        visual_inputs = torch.cat([summary, ctx, prev_actions], dim=-1)  # [T, N, summary + context + 4]

        # Only the two GRUs are recurrent, and neither reads the other's past: the visual-history
        # GRU runs over all T steps first, then the attentions for all T * N rows at once, then
        # the action GRU (`models.recurrent.masked_gru`).
        h_vis_all, h_vis = masked_gru(self.visual_gru, visual_inputs, h_vis, masks)  # [T*N, H]
        s_hat, token_weights = self.instruction_attention(h_vis_all, instr, instr_mask)
        v_hat, _ = self.rgb_spatial_attention(s_hat, rgb_positions.flatten(0, 1))  # [T*N, 12, rgb_feature_size]
        d_hat, _ = self.depth_spatial_attention(s_hat, depth_positions.flatten(0, 1))
        frames_all = torch.cat([v_hat, d_hat, angles.flatten(0, 1)], dim=-1)  # I [T*N, 12, F]
        x, _ = self.pano_attention(s_hat, frames_all)
        action_inputs = torch.cat([x, s_hat, h_vis_all, prev_actions.flatten(0, 1)], dim=-1)
        hidden, h_a = masked_gru(self.action_gru, action_inputs.view(t_len, n, -1), h_a, masks)  # [T*N, H]
        frame_logits = torch.einsum("bif,bf->bi", frames_all, self.frame_query(hidden))
        pano_logits = torch.cat([frame_logits, self.stop_logit(hidden)], dim=-1)
        head_in = torch.cat([frames_all, hidden.unsqueeze(1).expand(-1, NUM_FRAMES, -1)], dim=-1)
        dist = WaypointDistribution(pano_logits, self.offset_head(head_in), self.distance_head(head_in))
        value = self.value_head(hidden).view(t_len, n)
        states = torch.cat([h_vis, h_a, pooled_rgb[-1].flatten(1), pooled_depth[-1].flatten(1)], dim=1)
        out = PolicyOutput(dist, value, states)
        if not progress:
            return out
        where = attention_position(token_weights, instr_mask)
        return out, torch.sigmoid(self.progress_head(torch.cat([hidden, where], dim=-1))).view(t_len, n)

    @torch.no_grad()
    def act(self, obs: dict[str, Tensor], rnn_states: Tensor, masks: Tensor, deterministic: bool = False,
            generator: torch.Generator | None = None) -> tuple[WaypointActionBatch, Tensor, Tensor, Tensor]:
        """Choose actions for N envs: (action, log_prob [N], value [N], new rnn_states).
        `deterministic` takes the mode of every distribution (evaluation)."""
        dist, value, states = self(obs, rnn_states, masks)
        action = dist.mode() if deterministic else dist.sample(generator)
        return action, dist.log_prob(action), value, states
