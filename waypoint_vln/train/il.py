"""Imitation learning from the waypoint expert: teacher forcing and DAgger, data on disk.

The loop is the same for both action spaces of `ModelConfig.action_space`; what depends on it is
an objective (`il_objective(cfg)`): `WaypointObjective` (below: WPN / HPN) or
`il_lowlevel.LowLevelObjective` (the CMA baseline: the low-level oracle's action ids, VLN-CE's
inflection-weighted cross-entropy). Each shard records its `action_space`.

Labels: at every visited state the expert's next waypoint (`agents.expert.WaypointExpert`, its
distance range set to the model's), expressed in the model's action space (`to_model_space`):
discrete offsets take the nearest bin, discrete distances the largest bin not beyond the expert's
point (`floor_bin`), `none` offsets become 0, HPN distances the fixed 0.25 m step; a quantised
waypoint that would collide when executed is replaced by the nearest clear one (`to_model_space`,
`clear_path_check`).

Collection round k executes the expert's label with probability beta_k = il.beta * il.beta_decay**k
and the policy's sampled action otherwise (teacher forcing: beta = 1, one round). Every episode is
written as one shard `<data>/iter<k>/<episode_id>.shard` (`SHARD_FORMAT`; compact observations, the instruction
once, the labels); DAgger trains on the union of all rounds so far. The observations are the
frames (RGB uint8, depth float16) or, with frozen encoders and `il.store_features`, the encoders'
feature maps (`rgb_features`, `depth_features`, float16, computed once per visited state in one
no-grad batch over the envs; the shard records a fingerprint of the encoder weights and the
update refuses shards whose fingerprint differs from the policy's).

Loss per step (valid steps of whole sequences run through the recurrent model, the observed
previous actions being the executed ones): cross-entropy of the Pano label (12 frames + STOP,
STOP weighted by il.stop_weight) + for non-STOP labels the negative log-likelihood of the label's
offset and distance under the chosen frame's heads (cross-entropy for discrete heads, truncated
Gaussian NLL for continuous ones, nothing for fixed heads), + with `il.progress_weight` w > 0 (a
policy with `model.progress_monitor`) w times the squared error of the progress head against
`episode_progress` (`progress_loss`). Each term is averaged over the whole
batch. With `il.bptt_steps` = k > 0 the sequences run in chunks of k steps, the recurrent state
carried across chunks but detached (truncated BPTT): the loss value is the same as unchunked,
gradients stop at chunk boundaries, and k >= the longest sequence is the unchunked step exactly.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from waypoint_vln import seeding
from waypoint_vln.agents.expert import waypoint_completes
from waypoint_vln.agents.policy import PolicyActor
from waypoint_vln.agents.runner import EpisodeResult, run_episodes
from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.env.base import ANGLE_FEATURES
from waypoint_vln.fileio import DataFileError, atomic_write_bytes
from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES, wrap_angle
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.distributions import WaypointActionBatch, WaypointDistribution
from waypoint_vln.models.wpn import FEATURE_KEYS, ModelConfig, PolicyBase, batch_observations
from waypoint_vln.progress import ProgressBar
from waypoint_vln.train.builders import expert_for, make_envs
from waypoint_vln.train.config import ExperimentConfig
from waypoint_vln.train.distributed import DistributedContext, resolve_device
from waypoint_vln.train.il_lowlevel import (
    LowLevelObjective,
    lowlevel_label_batch,
    lowlevel_label_tensors,
)
from waypoint_vln.train.signals import StopRequest
from waypoint_vln.train.trainer import Trainer

SHARD_FORMAT = "waypoint-vln-il-episode-2"
"""The shard format `write_shard` writes: `SHARD_MAGIC`, the header's length (uint64 little-endian),
the header (UTF-8 JSON: `format`, `meta` {episode_id, action_space, success, beta, encoder},
`arrays` {name: [numpy dtype string, shape, byte offset]}; labels are `labels/<key>`), then the
arrays' bytes (C order) at their offsets from the end of the header (`SHARD_ALIGNMENT`). Read with one file read and
zero-copy views (~0.1 ms per shard against ~1 ms for torch's weights-only unpickler, which holds
the GIL and so stalled the gradient step that the read ahead overlaps)."""
SHARD_MAGIC = b"WVLN-IL\x02"
SHARD_ALIGNMENT = 64
"""Every array of a shard starts at a multiple of this many bytes from the file's start (the
header is padded with spaces, each array with zero bytes)."""
SHARD_SUFFIX = ".shard"
"""File name of a shard: `<episode_id>.shard`."""
GOAL_DISTANCE_KEY = "goal_distance"
"""A shard's array of each step's geodesic distance to the goal [T] (float32 metres; privileged,
not an observation): the progress label's source (`episode_progress`). Shards written before it
was stored lack it and train everything but the progress head."""
TORCH_SHARD_FORMAT = "waypoint-vln-il-episode-1"
"""The earlier format (a `torch.save`d dict, `<episode_id>.pt`): still read, never written."""


def to_model_space(action: WaypointAction, model: ModelConfig,
                   is_clear: Callable[[float, float], bool] | None = None) -> WaypointAction:
    """The expert's waypoint as the model can express it (see the module docstring).

    With `is_clear(theta, r)` (the waypoint completes without collision, `clear_path_check`), a
    quantised waypoint that would run into an obstacle is replaced by the nearest clear one: headings within 45 deg of
    the expert's (nearest first), then shorter distance bins; the plain quantisation if none is clear.
    """
    if action.stop:
        return action
    frame, offset = action.decomposed()
    if model.offset == "continuous":
        limit = math.radians(model.max_offset_deg)
        headings = [(frame, min(max(offset, -limit), limit))]
    else:
        bins = model.offset_values if model.offset == "discrete" else [0.0]
        options = [(f % NUM_FRAMES, b) for f in (frame - 1, frame, frame + 1) for b in bins]
        options.sort(key=lambda fb: abs(wrap_angle((fb[0] - frame) * FRAME_SPACING_RAD + fb[1] - offset)))
        headings = [fb for fb in options
                    if abs(wrap_angle((fb[0] - frame) * FRAME_SPACING_RAD + fb[1] - offset)) <= math.radians(45)]
    if model.distance == "continuous":
        distances = [min(max(action.r, model.min_distance), model.max_distance)]
    elif model.distance == "discrete":
        top = floor_bin(action.r, model.distance_values)
        distances = sorted((b for b in model.distance_values if b <= top), reverse=True)
    else:
        distances = [model.fixed_distance]
    if is_clear is not None:
        for f, o in headings:
            theta = wrap_angle(f * FRAME_SPACING_RAD + o)
            for r in distances:
                if is_clear(theta, r):
                    return WaypointAction.from_frame(f, o, r)
    return WaypointAction.from_frame(headings[0][0], headings[0][1], distances[0])


def clear_path_check(sim) -> Callable[[float, float], bool]:
    """is_clear(theta, r): the waypoint, executed from the simulator's current pose, completes
    without collision (`agents.expert.waypoint_completes`: the navigator's own motion sub-steps;
    a straight-segment test samples the line differently and can pass a waypoint whose first
    sub-step is blocked, which the agent would then repeat in place)."""
    return functools.partial(waypoint_completes, sim)


def floor_bin(value: float, bins: list[float]) -> float:
    """The largest bin <= value (the smallest bin when value is below all): a discrete waypoint
    never overshoots the expert's line-of-sight point (nearest-bin rounding up can hit walls)."""
    below = [b for b in bins if b <= value + 1e-9]
    return max(below) if below else min(bins)


def label_batch(labels: list[WaypointAction]) -> WaypointActionBatch:
    """Labels as tensors (frame -1, offset and distance 0 where STOP)."""
    stop = torch.tensor([a.stop for a in labels])
    frames, offsets, distances = [], [], []
    for a in labels:
        frame, offset = a.decomposed() if not a.stop else (-1, 0.0)
        frames.append(frame), offsets.append(offset), distances.append(0.0 if a.stop else a.r)
    return WaypointActionBatch(stop, torch.tensor(frames), torch.tensor(offsets), torch.tensor(distances))


WAYPOINT_LABEL_KEYS = ("stop", "frame", "offset", "distance")


class LabelFormat(NamedTuple):
    """How one action space's labels are stored and batched: `tensors(labels)`, one episode's
    label list as the shard's `labels` dict of [T] tensors; `batch(steps)`, padded [T, B] tensors
    of those keys -> the loss's labels flattened time-major [T * B] (a dataclass of tensors)."""

    tensors: Callable[[list], dict[str, torch.Tensor]]
    batch: Callable[[dict[str, torch.Tensor]], Any]


LABEL_FORMATS: dict[str, LabelFormat] = {
    "waypoint": LabelFormat(lambda labels: dataclasses.asdict(label_batch(labels)),
                            lambda steps: WaypointActionBatch(**{k: steps[k].reshape(-1) for k in WAYPOINT_LABEL_KEYS})),
    "lowlevel": LabelFormat(lowlevel_label_tensors, lowlevel_label_batch),
}
"""`ModelConfig.action_space` -> its `LabelFormat`."""


def label_rows(labels: Any, rows: slice) -> Any:
    """Rows `rows` of a flat label batch (a dataclass of [T * B] tensors)."""
    return dataclasses.replace(labels, **{f.name: getattr(labels, f.name)[rows] for f in dataclasses.fields(labels)})


def labels_to(labels: Any, device: torch.device | str) -> Any:
    """A flat label batch with every tensor on `device`."""
    return dataclasses.replace(labels, **{f.name: getattr(labels, f.name).to(device) for f in dataclasses.fields(labels)})


# ---------------------------------------------------------------- shards on disk

FRAME_KEYS = ("rgb", "depth")
"""The pixel observations a shard stores when it does not store `models.wpn.FEATURE_KEYS`."""


def encoder_fingerprint(policy: PolicyBase) -> str:
    """SHA-256 (hex) of the visual encoders' weights: which encoders computed a shard's features."""
    digest = hashlib.sha256()
    for module in (policy.rgb_encoder, policy.depth_encoder):
        for name, tensor in module.state_dict().items():
            digest.update(name.encode())
            digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


class FrozenFeatures:
    """The frozen encoders of `policy` as a collection step uses them: `encode(observations)`
    returns per observation its `rgb_features` / `depth_features` maps (float32 numpy), all
    observations encoded in one no-grad batch on `device`; `fingerprint` names the weights."""

    def __init__(self, policy: PolicyBase, device: torch.device | str = "cpu"):
        if not policy.config.freeze_encoders:
            raise ValueError("stored features need frozen encoders (model.freeze_encoders: true)")
        self.policy, self.device = policy, device
        self.fingerprint = encoder_fingerprint(policy)

    @torch.no_grad()
    def encode(self, observations: list[dict]) -> list[dict[str, np.ndarray]]:
        frames = batch_observations([{k: o[k] for k in FRAME_KEYS} for o in observations], self.device)
        maps = {k: v.cpu().numpy() for k, v in self.policy.encode(frames).items()}
        return [{k: v[i] for k, v in maps.items()} for i in range(len(observations))]


def _compact(obs: dict, features: dict[str, np.ndarray] | None = None) -> dict:
    """A step's observation as a shard stores it: the frames (RGB uint8, depth float16) or, given,
    the feature maps (float16), and the previous action."""
    if features is None:
        visual = {"rgb": np.asarray(obs["rgb"], dtype=np.uint8), "depth": np.asarray(obs["depth"], dtype=np.float16)}
    else:
        visual = {k: np.asarray(features[k], dtype=np.float16) for k in FEATURE_KEYS}
    return {**visual, "prev_action": np.asarray(obs["prev_action"], dtype=np.float32),
            "prev_frame": np.asarray(obs["prev_frame"], dtype=np.int64)}


def write_shard(path: Path, result: EpisodeResult, instruction: np.ndarray, beta: float,
                encoder: str | None = None, action_space: str = "waypoint") -> Path:
    """One collected episode: stacked compact observations and labels (payload = (obs, label) or
    (obs, label, geodesic distance to the goal in metres), the distances stored as
    `GOAL_DISTANCE_KEY` when every step has one);
    `encoder`: the `encoder_fingerprint` of stored features (None when the shard stores frames);
    `action_space`: the labels' (`LABEL_FORMATS`: WaypointActions or low-level action ids)."""
    steps = [p[0] for p in result.payload]
    labels = LABEL_FORMATS[action_space].tensors([p[1] for p in result.payload])
    arrays = {"instruction": np.asarray(instruction), **{k: np.stack([s[k] for s in steps]) for k in steps[0]},
              **{f"labels/{k}": v.numpy() for k, v in labels.items()}}
    if all(len(p) > 2 for p in result.payload):
        arrays[GOAL_DISTANCE_KEY] = np.asarray([p[2] for p in result.payload], dtype=np.float32)
    table, blobs, offset = {}, [], 0
    for name, array in arrays.items():
        array = np.ascontiguousarray(array)
        table[name] = [array.dtype.str, list(array.shape), offset]
        padding = -array.nbytes % SHARD_ALIGNMENT
        blobs.append(array.tobytes() + bytes(padding))
        offset += array.nbytes + padding
    meta = {"episode_id": result.episode_id, "action_space": action_space, "success": float(result.success),
            "beta": float(beta), "encoder": encoder}
    header = json.dumps({"format": SHARD_FORMAT, "meta": meta, "arrays": table}).encode()
    header += b" " * (-(len(SHARD_MAGIC) + 8 + len(header)) % SHARD_ALIGNMENT)   # arrays start aligned
    return atomic_write_bytes(path, b"".join([SHARD_MAGIC, len(header).to_bytes(8, "little"), header, *blobs]))


def read_shard(path: Path) -> dict:
    """A shard as a dict: its meta fields, torch tensors of its arrays and `labels` {key: tensor}
    (format `SHARD_FORMAT`, or the earlier `TORCH_SHARD_FORMAT`); DataFileError naming the file."""
    try:
        with open(path, "rb") as f:
            buffer = bytearray(os.fstat(f.fileno()).st_size)
            f.readinto(buffer)
        if not buffer.startswith(SHARD_MAGIC):
            return _read_torch_shard(path)
        start = len(SHARD_MAGIC) + 8
        end = start + int.from_bytes(buffer[len(SHARD_MAGIC):start], "little")
        header = json.loads(buffer[start:end])
        if header.get("format") != SHARD_FORMAT:
            raise ValueError(f"format {header.get('format')!r}")
        shard: dict[str, Any] = {"format": SHARD_FORMAT, **header["meta"], "labels": {}}
        for name, (dtype, shape, offset) in header["arrays"].items():
            dtype = np.dtype(dtype)
            array = np.frombuffer(buffer, dtype, math.prod(shape), end + offset).reshape(shape)
            tensor = torch.from_numpy(array)
            if name.startswith("labels/"):
                shard["labels"][name.removeprefix("labels/")] = tensor
            else:
                shard[name] = tensor
    except DataFileError:
        raise
    except Exception as e:
        raise DataFileError(f"{path}: unreadable IL episode shard ({e}); delete the il data dir to recollect") from e
    return shard


def _read_torch_shard(path: Path) -> dict:
    shard = torch.load(path, weights_only=True)
    if not isinstance(shard, dict) or shard.get("format") != TORCH_SHARD_FORMAT:
        raise DataFileError(f"{path}: not an IL episode shard (expected format {SHARD_FORMAT!r} or {TORCH_SHARD_FORMAT!r})")
    return shard


def _visual_keys(shard: dict, path: Path, encoder: str | None) -> tuple[str, ...]:
    """The visual observations `shard` stores; stored features must come from `encoder`."""
    if not all(k in shard for k in FEATURE_KEYS):
        return FRAME_KEYS
    if shard.get("encoder") != encoder:
        raise DataFileError(f"{path}: its features were computed by other encoder weights than this policy's; "
                            f"delete the il data dir to recollect")
    return FEATURE_KEYS


class SequenceBatch(NamedTuple):
    """Episodes padded to the longest (see `load_sequences`)."""

    obs: dict[str, torch.Tensor]
    masks: torch.Tensor
    valid: torch.Tensor
    labels: Any
    """The labels of `LABEL_FORMATS[action space]` (`WaypointActionBatch` or `LowLevelLabels`)."""
    progress: torch.Tensor | None = None
    """[T, B] each step's `episode_progress` (None when a shard has no goal distances)."""


def episode_progress(goal_distance: torch.Tensor) -> torch.Tensor:
    """The progress label of each step of one episode from its geodesic distances to the goal
    [T] (metres): the fraction of the first step's distance covered, 1 - d_t / d_0, clipped to
    [0, 1] (1 at every step of an episode that starts at the goal)."""
    start = goal_distance[0]
    if not start > 0:
        return torch.ones_like(goal_distance)
    return (1.0 - goal_distance / start).clamp(0.0, 1.0)


def shard_action_space(shard: dict) -> str:
    """The action space of a shard's labels (shards written before it was recorded: `waypoint`)."""
    return shard.get("action_space", "waypoint")


def load_sequences(paths: list[Path], encoder: str | None = None, action_space: str | None = None) -> SequenceBatch:
    """Pad episodes to the longest: obs [T, B, ...], masks [T, B] (0 at t = 0), valid [T, B], and
    the labels flattened time-major [T * B] (padding: the episode's last label, excluded through
    `valid`), in the format of the shards' action space (`LABEL_FORMATS`).

    The visual observations are the shards' frames or their stored feature maps (float32), one
    kind for all shards; stored features must carry the fingerprint `encoder`, and the labels must
    be of `action_space` when given (DataFileError otherwise, naming the shard)."""
    shards = [read_shard(p) for p in paths]
    visual = _visual_keys(shards[0], paths[0], encoder)
    space = action_space or shard_action_space(shards[0])
    for path, shard in zip(paths, shards, strict=True):
        if _visual_keys(shard, path, encoder) != visual:
            raise DataFileError(f"{path}: stores {' / '.join(_visual_keys(shard, path, encoder))} but {paths[0]} "
                                f"{' / '.join(visual)}; one IL data dir holds one kind (delete it to recollect)")
        if shard_action_space(shard) != space:
            raise DataFileError(f"{path}: holds {shard_action_space(shard)} labels, this batch needs {space} ones "
                                f"(one IL data dir per action space; delete it to recollect)")
    T, B = max(len(s["prev_frame"]) for s in shards), len(shards)
    obs = {
        **{k: torch.zeros((T, B, *shards[0][k].shape[1:]), dtype=torch.uint8 if k == "rgb" else torch.float32)
           for k in visual},
        "prev_action": torch.zeros(T, B, 4),
        "prev_frame": torch.full((T, B), -1, dtype=torch.int64),
        "instruction": torch.stack([s["instruction"] for s in shards]).unsqueeze(0).expand(T, -1, -1).contiguous(),
        "angle_features": torch.as_tensor(ANGLE_FEATURES).expand(T, B, *ANGLE_FEATURES.shape).contiguous(),
    }
    valid = torch.zeros(T, B, dtype=torch.bool)
    labels = {k: torch.empty((T, B), dtype=v.dtype) for k, v in shards[0]["labels"].items()}
    progress = torch.zeros(T, B) if all(GOAL_DISTANCE_KEY in s for s in shards) else None
    for b, s in enumerate(shards):
        n = len(s["prev_frame"])
        for k in (*visual, "prev_action", "prev_frame"):
            obs[k][:n, b] = s[k]
        valid[:n, b] = True
        for k in labels:
            labels[k][:n, b] = s["labels"][k]
            labels[k][n:, b] = s["labels"][k][-1]
        if progress is not None:
            progress[:n, b] = episode_progress(s[GOAL_DISTANCE_KEY].float())
    masks = torch.ones(T, B)
    masks[0] = 0.0
    return SequenceBatch(obs, masks, valid, LABEL_FORMATS[space].batch(labels), progress)


# ---------------------------------------------------------------- loss


class LossTotals(NamedTuple):
    """The normalisers of a batch's loss terms: the STOP-weighted count of valid steps (Pano
    cross-entropy), valid non-STOP steps (offset / distance NLL), valid steps (accuracy)."""

    pano: torch.Tensor
    moving: torch.Tensor
    valid: torch.Tensor


def _pano_weights(labels: WaypointActionBatch, valid: torch.Tensor, stop_weight: float) -> torch.Tensor:
    return valid * torch.where(labels.stop, torch.full_like(valid, stop_weight), torch.ones_like(valid))


def loss_totals(labels: WaypointActionBatch, valid: torch.Tensor, stop_weight: float = 1.0) -> LossTotals:
    """The `LossTotals` of a whole batch (labels and valid flattened [T * B])."""
    valid = valid.reshape(-1).float()
    return LossTotals(_pano_weights(labels, valid, stop_weight).sum().clamp(min=1e-8),
                      (valid * (~labels.stop).float()).sum().clamp(min=1.0), valid.sum().clamp(min=1.0))


def il_loss(dist: WaypointDistribution, labels: WaypointActionBatch, valid: torch.Tensor,
            stop_weight: float = 1.0, totals: LossTotals | None = None) -> tuple[torch.Tensor, dict[str, float]]:
    """Loss over the valid steps (flattened [T * B]) and its pieces (see the module docstring).

    `totals`: the normalisers of the whole batch when these steps are one chunk of it (default:
    these steps' own), so that the chunks' losses and stats add up to the whole batch's."""
    if totals is None:
        totals = loss_totals(labels, valid, stop_weight)
    valid = valid.reshape(-1).float()
    parts = dist.log_prob_components(labels)
    pano = -(parts["pano"] * _pano_weights(labels, valid, stop_weight)).sum() / totals.pano
    moving = valid * (~labels.stop).float()
    offset = -(parts["offset"] * moving).sum() / totals.moving
    distance = -(parts["distance"] * moving).sum() / totals.moving
    loss = pano + offset + distance
    with torch.no_grad():
        predicted = dist.pano_logits.argmax(-1)
        accuracy = ((predicted == labels.pano_index).float() * valid).sum() / totals.valid
    stats = {"loss/total": loss.item(), "loss/pano_ce": pano.item(), "loss/offset_nll": offset.item(),
             "loss/distance_nll": distance.item(), "il/pano_accuracy": accuracy.item()}
    return loss, stats


def progress_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor, count: torch.Tensor) -> torch.Tensor:
    """The progress head's squared error summed over the valid steps ([T, B] each) / `count`
    (the whole batch's valid steps, so that chunks add up as `il_loss`'s terms do)."""
    return ((predicted - target) ** 2 * valid.float()).sum() / count


class WaypointObjective:
    """What the IL trainer needs of the waypoint action space (the low-level counterpart is
    `il_lowlevel.LowLevelObjective`): `label(env)`, the expert's waypoint in the model's action
    space (`to_model_space`); `loss_totals` / `loss`, `il_loss` with `il.stop_weight`."""

    action_space = "waypoint"
    accuracy_key = "il/pano_accuracy"

    def __init__(self, model: ModelConfig, stop_weight: float):
        self.model, self.expert, self.stop_weight = model, expert_for(model), stop_weight

    def label(self, env) -> WaypointAction:
        """The expert's waypoint at `env`'s current state (privileged: reads `env.sim`, `env.goal`)."""
        return to_model_space(self.expert.next_waypoint(env.sim, env.goal), self.model, clear_path_check(env.sim))

    def loss_totals(self, labels: WaypointActionBatch, valid: torch.Tensor) -> LossTotals:
        return loss_totals(labels, valid, self.stop_weight)

    def loss(self, dist: WaypointDistribution, labels: WaypointActionBatch, valid: torch.Tensor,
             totals: LossTotals) -> tuple[torch.Tensor, dict[str, float]]:
        return il_loss(dist, labels, valid, self.stop_weight, totals)


def il_objective(cfg: ExperimentConfig) -> WaypointObjective | LowLevelObjective:
    """The objective of the model's action space (`ModelConfig.action_space`)."""
    if cfg.model.action_space == "lowlevel":
        return LowLevelObjective(cfg.il.inflection_weight)
    return WaypointObjective(cfg.model, cfg.il.stop_weight)


# ---------------------------------------------------------------- collection


def episode_ids_for_round(cfg: ExperimentConfig, all_ids: list, round_index: int) -> list:
    """The episodes collected in DAgger round `round_index` (all, or a seeded sample)."""
    k = cfg.il.episodes_per_iteration
    if k <= 0 or k >= len(all_ids):
        return list(all_ids)
    rng = seeding.rng(cfg.seed, seeding.RunStream.IL_ROUND_EPISODES, round_index)
    return [all_ids[i] for i in sorted(rng.choice(len(all_ids), size=k, replace=False))]


def round_beta(cfg: ExperimentConfig, round_index: int) -> float:
    if cfg.il.mode == "teacher_forcing":
        return 1.0
    return cfg.il.beta * cfg.il.beta_decay**round_index


class ExpertPolicyMixture:
    """The actor of a collection round (`agents.runner.Actor`): at every step it computes the
    expert's label in the model's action space (`il_objective`) and keeps (compact observation, label) as the step's
    payload; the env executes the label with probability `beta`, else the policy's sampled action
    (`policy` None: always the label). With `features`, the step's frames are encoded once, the
    payload keeps the feature maps and the policy acts on them. The payload also keeps the
    geodesic distance to the goal (metres, privileged) for the progress label."""

    def __init__(self, cfg: ExperimentConfig, policy: PolicyActor | None, beta: float, coins: np.random.Generator,
                 features: FrozenFeatures | None = None):
        self.objective = il_objective(cfg)
        self.policy, self.beta, self.coins, self.features = policy, beta, coins, features
        self.instructions: dict[str, np.ndarray] = {}
        """Instruction tokens of every episode played (by episode id), for its shard."""

    def start(self, slot: int, env) -> None:
        if self.policy is not None:
            self.policy.start(slot)

    def act(self, slots: list[int], envs: list, observations: list[dict]) -> list[tuple[WaypointAction | int, tuple]]:
        features = self.features.encode(observations) if self.features is not None else [None] * len(slots)
        if self.policy is not None:
            seen = observations if self.features is None else [
                {**{k: v for k, v in o.items() if k not in FRAME_KEYS}, **f} for o, f in zip(observations, features, strict=True)]
            proposals = self.policy.actions(slots, seen)
        else:
            proposals = [None] * len(slots)
        choices = []
        for env, obs, feats, proposal in zip(envs, observations, features, proposals, strict=True):
            label = self.objective.label(env)
            self.instructions[str(env.episode.episode_id)] = obs["instruction"]
            use_expert = proposal is None or self.coins.random() < self.beta
            choices.append((label if use_expert else proposal, (_compact(obs, feats), label, env.distance_to_goal())))
        return choices


def stores_features(cfg: ExperimentConfig) -> bool:
    """Whether IL shards store encoder feature maps instead of frames (frozen encoders and
    `il.store_features`)."""
    return cfg.model.freeze_encoders and cfg.il.store_features


def collect_round(cfg: ExperimentConfig, envs: list, policy: PolicyBase, round_index: int, data_dir: Path,
                  device: torch.device, on_episode: Callable[[EpisodeResult], None] | None = None,
                  should_stop: Callable[[], bool] | None = None, episode_ids: list | None = None) -> list[Path]:
    """Roll out the expert/policy mixture of round `round_index` and write one shard per episode
    (a stopped round writes the episodes it finished); the shards store feature maps when
    `stores_features(cfg)`. `on_episode` gets each finished episode's result without its payload
    (the steps are in its shard): memory does not grow with the round's episodes. `episode_ids`:
    the episodes to play (default: the round's, `episode_ids_for_round`)."""
    beta = round_beta(cfg, round_index)
    coins = seeding.rng(cfg.seed, seeding.RunStream.DAGGER_COINS, round_index)
    generator = torch.Generator().manual_seed(seeding.torch_seed(cfg.seed, seeding.TorchStream.DAGGER_ACTIONS, round_index))
    ids = episode_ids if episode_ids is not None else episode_ids_for_round(cfg, [e.episode_id for e in envs[0].episodes], round_index)
    out_dir = data_dir / f"iter{round_index:03d}"
    paths: list[Path] = []
    sampler = PolicyActor(policy, len(envs), deterministic=False, generator=generator, device=device) if beta < 1.0 else None
    features = FrozenFeatures(policy, device) if stores_features(cfg) else None
    actor = ExpertPolicyMixture(cfg, sampler, beta, coins, features)
    fingerprint = features.fingerprint if features is not None else None

    def finished(result: EpisodeResult) -> None:
        instruction = actor.instructions.pop(result.episode_id)
        paths.append(write_shard(out_dir / f"{result.episode_id}{SHARD_SUFFIX}", result, instruction, beta, fingerprint,
                                 cfg.model.action_space))
        if on_episode is not None:
            on_episode(dataclasses.replace(result, payload=[]))

    policy.eval()
    try:
        run_episodes(envs, ids, actor, max_steps=cfg.il.max_steps, on_episode=finished, should_stop=should_stop,
                     keep_payloads=False)
    finally:
        policy.train()
    return sorted(paths)


# ---------------------------------------------------------------- the trainer


class ILTrainer(Trainer):
    """Teacher forcing / DAgger over the train split (the skeleton is `trainer.Trainer`).

    Position in the run (`Checkpoint.resume["position"]`): `round` (collection round), `collected`
    (its shards exist), `epoch` within the round, `batch` within the epoch. Epoch e of round k
    shuffles the shards with a generator seeded from (seed, IL_BATCH_ORDER, k, e), so a resumed run replays the
    same batches. `on_batch(trainer)` is called after every gradient step (tests, time budgets).
    """

    kind = "il"

    def __init__(self, cfg: ExperimentConfig, progress: bool = True, stop: StopRequest | None = None,
                 on_batch: Callable[[ILTrainer], None] | None = None):
        super().__init__(cfg, DistributedContext(device=resolve_device(cfg.train.device)), progress, stop)
        self.on_batch = on_batch
        self.objective = il_objective(cfg)
        self.description = f"IL {cfg.il.mode}"
        self.data_dir = Path(cfg.il.data_dir) if cfg.il.data_dir else self.out_dir / "il_data"
        self.parameters = [p for p in self.policy.parameters() if p.requires_grad]
        # foreach: one call per update for all parameters (the per-tensor loop is ~4 % of a CPU
        # gradient step; the same arithmetic, bit for bit)
        self.optimizer = torch.optim.Adam(self.parameters, lr=cfg.il.lr, eps=cfg.train.adam_eps, foreach=True)
        self.position = {"round": 0, "collected": False, "epoch": 0, "batch": 0}
        self.counters = {"epochs": 0, "gradient_steps": 0, "samples": 0}
        self.shards: dict[int, list[str]] = {}
        self._train_envs: list | None = None
        self._encoder_fingerprint: str | None = None

    # ---- sizes and schedule
    @property
    def rounds(self) -> int:
        return 1 if self.cfg.il.mode == "teacher_forcing" else self.cfg.il.iterations

    def _round_sizes(self) -> list[int]:
        n = len(self.train_split.episodes)
        if self.cfg.train.split_episodes > 0:
            n = min(n, self.cfg.train.split_episodes)
        per = n if self.cfg.il.episodes_per_iteration <= 0 else min(n, self.cfg.il.episodes_per_iteration)
        return [per * (k + 1) for k in range(self.rounds)]

    def total_work(self) -> int:
        """Gradient steps of the whole run."""
        b, e = self.cfg.il.batch_episodes, self.cfg.il.epochs_per_iteration
        return sum(e * math.ceil(n / b) for n in self._round_sizes())

    def done_work(self) -> int:
        """Gradient steps before the current position."""
        b, e = self.cfg.il.batch_episodes, self.cfg.il.epochs_per_iteration
        sizes = self._round_sizes()
        done = sum(e * math.ceil(n / b) for n in sizes[: self.position["round"]])
        if self.position["round"] < len(sizes):
            done += self.position["epoch"] * math.ceil(sizes[self.position["round"]] / b) + self.position["batch"]
        return done

    @property
    def step_count(self) -> int:
        return self.counters["epochs"]

    # ---- checkpoints
    def resume_state(self) -> dict:
        return {"optimizer": self.optimizer.state_dict(), "position": dict(self.position),
                "shards": {str(k): v for k, v in self.shards.items()}}

    def restore(self, ckpt: Checkpoint, path: Path) -> None:
        self.optimizer.load_state_dict(ckpt.resume["optimizer"])
        self.counters = dict(ckpt.counters)
        self.position = dict(ckpt.resume["position"])
        self.shards = {int(k): list(v) for k, v in ckpt.resume["shards"].items()}
        missing = [p for v in self.shards.values() for p in v if not (self.data_dir / p).is_file()]
        if missing:
            raise DataFileError(f"{path}: {len(missing)} IL shard(s) it refers to are missing under {self.data_dir} "
                                f"(e.g. {missing[0]}); restore them or start a new out_dir")

    # ---- envs
    def train_envs(self) -> list:
        if self._train_envs is None:
            self._train_envs = make_envs(self.cfg, self.cfg.train.split, self.cfg.train.num_envs)
        return self._train_envs

    def close(self) -> None:
        for env in self._train_envs or []:
            env.close()
        self._train_envs = None
        super().close()

    # ---- one gradient step
    def stored_encoder(self) -> str | None:
        """The fingerprint the shards' stored features must carry (None when shards store frames)."""
        if not stores_features(self.cfg):
            return None
        if self._encoder_fingerprint is None:  # frozen: computed once, after any checkpoint was loaded
            self._encoder_fingerprint = encoder_fingerprint(self.policy)
        return self._encoder_fingerprint

    def load_batch(self, paths: list[Path]) -> SequenceBatch:
        """The episodes at `paths` as one padded batch (stored features checked against the policy's encoders)."""
        return load_sequences(paths, self.stored_encoder(), self.objective.action_space)

    def loaded_ahead(self, batches: list[list[Path]]) -> Iterator[SequenceBatch]:
        """The `batches` loaded in order, each next one read in a background thread while the
        caller trains on the current one (the shard reads overlap the gradient step)."""
        self.stored_encoder()  # the fingerprint is computed here, not in the thread
        with ThreadPoolExecutor(max_workers=1) as pool:
            pending = pool.submit(self.load_batch, batches[0]) if batches else None
            for i in range(len(batches)):
                batch = pending.result()
                pending = pool.submit(self.load_batch, batches[i + 1]) if i + 1 < len(batches) else None
                yield batch

    def gradient_step(self, paths: list[Path]) -> dict[str, float]:
        """One optimizer step on the episodes at `paths` (see `update`)."""
        return self.update(self.load_batch(paths))

    def update(self, batch: SequenceBatch) -> dict[str, float]:
        """One optimizer step on `batch`, in chunks of `il.bptt_steps` steps (whole sequences
        when 0; see the module docstring); returns the batch's loss stats."""
        obs, masks, valid, labels, progress = batch
        T, B = masks.shape
        obs, masks, valid = {k: v.to(self.device) for k, v in obs.items()}, masks.to(self.device), valid.to(self.device)
        labels = labels_to(labels, self.device)
        totals = self.objective.loss_totals(labels, valid)
        progress_weight = self.cfg.il.progress_weight
        if progress_weight > 0:
            if progress is None:
                raise DataFileError(f"{self.data_dir}: shards without goal distances (collected before they were "
                                    "stored) cannot train il.progress_weight; delete the il data dir to recollect")
            progress = progress.to(self.device)
        chunk = self.cfg.il.bptt_steps or T
        state = self.policy.initial_state(B, self.device)
        stats: dict[str, float] = {}
        self.optimizer.zero_grad()
        for start in range(0, T, chunk):
            steps, rows = slice(start, start + chunk), slice(start * B, (start + chunk) * B)
            chunk_obs = {k: v[steps] for k, v in obs.items()}
            if progress_weight > 0:
                out, predicted = self.policy.forward_sequence(chunk_obs, state, masks[steps], progress=True)
            else:
                out = self.policy.forward_sequence(chunk_obs, state, masks[steps])
            loss, part = self.objective.loss(out.distribution, label_rows(labels, rows), valid[steps], totals)
            if progress_weight > 0:
                mse = progress_loss(predicted, progress[steps], valid[steps], totals.valid)
                loss = loss + progress_weight * mse
                part = {**part, "loss/progress_mse": mse.item()}
            loss.backward()
            state = out.rnn_states.detach()
            for key, value in part.items():
                stats[key] = stats.get(key, 0.0) + value
        stats["il/grad_norm"] = float(torch.nn.utils.clip_grad_norm_(self.parameters, self.cfg.il.max_grad_norm))
        self.optimizer.step()
        self.counters["gradient_steps"] += 1
        self.counters["samples"] += int(valid.sum())
        return stats

    def _epoch_batches(self, round_index: int, epoch: int) -> list[list[Path]]:
        paths = [self.data_dir / p for k in range(round_index + 1) for p in self.shards[k]]
        gen = torch.Generator().manual_seed(seeding.torch_seed(self.cfg.seed, seeding.TorchStream.IL_BATCH_ORDER, round_index, epoch))
        order = torch.randperm(len(paths), generator=gen).tolist()
        b = self.cfg.il.batch_episodes
        return [[paths[i] for i in order[j : j + b]] for j in range(0, len(order), b)]

    def _collect(self, k: int, bar: ProgressBar) -> bool:
        """Collect round k's shards; True when stopped by a request (the round is then redone)."""
        bar.note(f"collecting round {k} (beta {round_beta(self.cfg, k):.2f})")
        started = time.perf_counter()
        results: list[EpisodeResult] = []
        paths = collect_round(self.cfg, self.train_envs(), self.policy, k, self.data_dir, self.device,
                              results.append, lambda: self.stop.requested)
        if self.stop.requested:
            return True
        self.shards[k] = [str(p.relative_to(self.data_dir)) for p in paths]
        self.position.update(collected=True, epoch=0, batch=0)
        n = max(len(results), 1)
        self.logger.log({"il/collect_success": sum(r.success for r in results) / n,
                         "il/collect_spl": sum(r.spl for r in results) / n,
                         "il/collect_steps": float(sum(r.steps for r in results)),
                         "il/collect_seconds": time.perf_counter() - started,
                         "il/beta": round_beta(self.cfg, k)}, self.counters["epochs"])
        self.save()
        return False

    def train_loop(self, bar: ProgressBar) -> bool:
        """The rounds: collect, then `il.epochs_per_iteration` epochs over all shards so far."""
        pos = self.position
        while pos["round"] < self.rounds:
            k = pos["round"]
            if not pos["collected"] and self._collect(k, bar):
                return True
            while pos["epoch"] < self.cfg.il.epochs_per_iteration:
                batches = self._epoch_batches(k, pos["epoch"])
                sums: dict[str, float] = {}
                started, samples0 = time.perf_counter(), self.counters["samples"]
                for batch in self.loaded_ahead(batches[pos["batch"]:]):
                    stats = self.update(batch)
                    pos["batch"] += 1
                    for key, v in stats.items():
                        sums[key] = sums.get(key, 0.0) + v
                    bar.advance(1, loss=stats["loss/total"], acc=stats[self.objective.accuracy_key])
                    if self.on_batch is not None:
                        self.on_batch(self)
                    if self.stop.requested:
                        return True
                seconds = time.perf_counter() - started
                stats = {key: v / max(len(batches), 1) for key, v in sums.items()}
                stats["perf/samples_per_s"] = (self.counters["samples"] - samples0) / max(seconds, 1e-9)
                stats["il/round"] = float(k)
                pos.update(epoch=pos["epoch"] + 1, batch=0)
                self.counters["epochs"] += 1
                self.end_of_step(stats)
            pos.update(round=k + 1, collected=False, epoch=0, batch=0)
        return False


def train_il(cfg: ExperimentConfig, progress: bool = True, resume: bool = False) -> Path:
    """Imitation-learn `cfg` end to end; returns the path of the best checkpoint (by val SPL)."""
    return ILTrainer(cfg, progress).run(resume)
