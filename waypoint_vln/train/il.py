"""Imitation learning from the waypoint expert: teacher forcing and DAgger, data on disk.

Labels: at every visited state the expert's next waypoint (`agents.expert.WaypointExpert`, its
distance range set to the model's), expressed in the model's action space (`to_model_space`):
discrete offsets take the nearest bin, discrete distances the largest bin not beyond the expert's
point (`floor_bin`), `none` offsets become 0, HPN distances the fixed 0.25 m step; a quantised
waypoint whose straight segment is blocked is replaced by the nearest clear one (`to_model_space`).

Collection round k executes the expert's label with probability beta_k = il.beta * il.beta_decay**k
and the policy's sampled action otherwise (teacher forcing: beta = 1, one round). Every episode is
written as one shard `<data>/iter<k>/<episode_id>.pt` (compact observations: RGB uint8, depth
float16, the instruction once; the labels); DAgger trains on the union of all rounds so far.

Loss per step (valid steps of whole sequences run through the recurrent model, the observed
previous actions being the executed ones): cross-entropy of the Pano label (12 frames + STOP,
STOP weighted by il.stop_weight) + for non-STOP labels the negative log-likelihood of the label's
offset and distance under the chosen frame's heads (cross-entropy for discrete heads, truncated
Gaussian NLL for continuous ones, nothing for fixed heads).
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from waypoint_vln import seeding
from waypoint_vln.agents.policy import PolicyActor
from waypoint_vln.agents.runner import EpisodeResult, run_episodes
from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.env.base import ANGLE_FEATURES
from waypoint_vln.fileio import DataFileError, atomic_write_bytes
from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES, wrap_angle
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.distributions import WaypointActionBatch, WaypointDistribution
from waypoint_vln.models.wpn import ModelConfig, WaypointPolicy
from waypoint_vln.progress import ProgressBar
from waypoint_vln.sim.agent import forward_vector
from waypoint_vln.train.builders import expert_for, make_envs
from waypoint_vln.train.config import ExperimentConfig
from waypoint_vln.train.distributed import DistributedContext, resolve_device
from waypoint_vln.train.signals import StopRequest
from waypoint_vln.train.trainer import Trainer

SHARD_FORMAT = "waypoint-vln-il-episode-1"


def to_model_space(action: WaypointAction, model: ModelConfig,
                   is_clear: Callable[[float, float], bool] | None = None) -> WaypointAction:
    """The expert's waypoint as the model can express it (see the module docstring).

    With `is_clear(theta, r)` (straight segment to the waypoint walkable), a quantised waypoint
    that would run into an obstacle is replaced by the nearest clear one: headings within 45 deg of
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
    """is_clear(theta, r): the straight segment from the agent to that waypoint is walkable."""
    position = np.asarray(sim.state.position, dtype=np.float64)
    heading = float(sim.state.heading)

    def is_clear(theta: float, r: float) -> bool:
        target = position + r * np.asarray(forward_vector(heading + theta))
        return bool(sim.grid.segment_is_walkable(position, target))

    return is_clear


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


# ---------------------------------------------------------------- shards on disk


def _compact(obs: dict) -> dict:
    return {"rgb": np.asarray(obs["rgb"], dtype=np.uint8), "depth": np.asarray(obs["depth"], dtype=np.float16),
            "prev_action": np.asarray(obs["prev_action"], dtype=np.float32),
            "prev_frame": np.asarray(obs["prev_frame"], dtype=np.int64)}


def write_shard(path: Path, result: EpisodeResult, instruction: np.ndarray, beta: float) -> Path:
    """One collected episode: stacked compact observations and labels (payload = (obs, label))."""
    steps = [p[0] for p in result.payload]
    labels = label_batch([p[1] for p in result.payload])
    shard = {
        "format": SHARD_FORMAT,
        "episode_id": result.episode_id,
        "instruction": torch.as_tensor(instruction),
        **{k: torch.as_tensor(np.stack([s[k] for s in steps])) for k in steps[0]},
        "labels": {k: getattr(labels, k) for k in ("stop", "frame", "offset", "distance")},
        "success": result.success,
        "beta": beta,
    }
    buffer = io.BytesIO()
    torch.save(shard, buffer)
    return atomic_write_bytes(path, buffer.getvalue())


def read_shard(path: Path) -> dict:
    try:
        shard = torch.load(path, weights_only=True)
    except Exception as e:
        raise DataFileError(f"{path}: unreadable IL episode shard ({e}); delete the il data dir to recollect") from e
    if not isinstance(shard, dict) or shard.get("format") != SHARD_FORMAT:
        raise DataFileError(f"{path}: not an IL episode shard (expected format {SHARD_FORMAT!r})")
    return shard


def load_sequences(paths: list[Path]) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor, WaypointActionBatch]:
    """Pad episodes to the longest: obs [T, B, ...], masks [T, B] (0 at t = 0), valid [T, B], and
    the labels flattened time-major [T * B] (padding: STOP, excluded through `valid`)."""
    shards = [read_shard(p) for p in paths]
    T, B = max(len(s["prev_frame"]) for s in shards), len(shards)
    obs = {
        "rgb": torch.zeros((T, B, *shards[0]["rgb"].shape[1:]), dtype=torch.uint8),
        "depth": torch.zeros((T, B, *shards[0]["depth"].shape[1:]), dtype=torch.float32),
        "prev_action": torch.zeros(T, B, 4),
        "prev_frame": torch.full((T, B), -1, dtype=torch.int64),
        "instruction": torch.stack([s["instruction"] for s in shards]).unsqueeze(0).expand(T, -1, -1).contiguous(),
        "angle_features": torch.as_tensor(ANGLE_FEATURES).expand(T, B, *ANGLE_FEATURES.shape).contiguous(),
    }
    valid = torch.zeros(T, B, dtype=torch.bool)
    labels = {"stop": torch.ones(T, B, dtype=torch.bool), "frame": torch.full((T, B), -1, dtype=torch.int64),
              "offset": torch.zeros(T, B), "distance": torch.zeros(T, B)}
    for b, s in enumerate(shards):
        n = len(s["prev_frame"])
        for k in ("rgb", "prev_action", "prev_frame"):
            obs[k][:n, b] = s[k]
        obs["depth"][:n, b] = s["depth"].float()
        valid[:n, b] = True
        for k in labels:
            labels[k][:n, b] = s["labels"][k].to(labels[k].dtype)
    masks = torch.ones(T, B)
    masks[0] = 0.0
    flat = WaypointActionBatch(**{k: v.reshape(-1) for k, v in labels.items()})
    return obs, masks, valid, flat


# ---------------------------------------------------------------- loss


def il_loss(dist: WaypointDistribution, labels: WaypointActionBatch, valid: torch.Tensor,
            stop_weight: float = 1.0) -> tuple[torch.Tensor, dict[str, float]]:
    """Loss over the valid steps (flattened [T * B]) and its pieces (see the module docstring)."""
    valid = valid.reshape(-1).float()
    parts = dist.log_prob_components(labels)
    weights = valid * torch.where(labels.stop, torch.full_like(valid, stop_weight), torch.ones_like(valid))
    pano = -(parts["pano"] * weights).sum() / weights.sum().clamp(min=1e-8)
    moving = valid * (~labels.stop).float()
    denom = moving.sum().clamp(min=1.0)
    offset = -(parts["offset"] * moving).sum() / denom
    distance = -(parts["distance"] * moving).sum() / denom
    loss = pano + offset + distance
    with torch.no_grad():
        predicted = dist.pano_logits.argmax(-1)
        accuracy = ((predicted == labels.pano_index).float() * valid).sum() / valid.sum().clamp(min=1.0)
    stats = {"loss/total": loss.item(), "loss/pano_ce": pano.item(), "loss/offset_nll": offset.item(),
             "loss/distance_nll": distance.item(), "il/pano_accuracy": accuracy.item()}
    return loss, stats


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
    expert's label in the model's action space and keeps (compact observation, label) as the step's
    payload; the env executes the label with probability `beta`, else the policy's sampled action
    (`policy` None: always the label)."""

    def __init__(self, cfg: ExperimentConfig, policy: PolicyActor | None, beta: float, coins: np.random.Generator):
        self.model, self.expert = cfg.model, expert_for(cfg.model)
        self.policy, self.beta, self.coins = policy, beta, coins
        self.instructions: dict[str, np.ndarray] = {}
        """Instruction tokens of every episode played (by episode id), for its shard."""

    def start(self, slot: int, env) -> None:
        if self.policy is not None:
            self.policy.start(slot)

    def act(self, slots: list[int], envs: list, observations: list[dict]) -> list[tuple[WaypointAction, tuple]]:
        proposals = self.policy.actions(slots, observations) if self.policy is not None else [None] * len(slots)
        choices = []
        for env, obs, proposal in zip(envs, observations, proposals, strict=True):
            label = to_model_space(self.expert.next_waypoint(env.sim, env.goal), self.model, clear_path_check(env.sim))
            self.instructions[str(env.episode.episode_id)] = obs["instruction"]
            use_expert = proposal is None or self.coins.random() < self.beta
            choices.append((label if use_expert else proposal, (_compact(obs), label)))
        return choices


def collect_round(cfg: ExperimentConfig, envs: list, policy: WaypointPolicy, round_index: int, data_dir: Path,
                  device: torch.device, on_episode: Callable[[EpisodeResult], None] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> list[Path]:
    """Roll out the expert/policy mixture of round `round_index` and write one shard per episode
    (a stopped round writes the episodes it finished)."""
    beta = round_beta(cfg, round_index)
    coins = seeding.rng(cfg.seed, seeding.RunStream.DAGGER_COINS, round_index)
    generator = torch.Generator().manual_seed(seeding.torch_seed(cfg.seed, seeding.TorchStream.DAGGER_ACTIONS, round_index))
    ids = episode_ids_for_round(cfg, [e.episode_id for e in envs[0].episodes], round_index)
    out_dir = data_dir / f"iter{round_index:03d}"
    paths: list[Path] = []
    sampler = PolicyActor(policy, len(envs), deterministic=False, generator=generator, device=device) if beta < 1.0 else None
    actor = ExpertPolicyMixture(cfg, sampler, beta, coins)

    def finished(result: EpisodeResult) -> None:
        instruction = actor.instructions.pop(result.episode_id)
        paths.append(write_shard(out_dir / f"{result.episode_id}.pt", result, instruction, beta))
        if on_episode is not None:
            on_episode(result)

    policy.eval()
    try:
        run_episodes(envs, ids, actor, max_steps=cfg.il.max_steps, on_episode=finished, should_stop=should_stop)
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
        self.description = f"IL {cfg.il.mode}"
        self.data_dir = Path(cfg.il.data_dir) if cfg.il.data_dir else self.out_dir / "il_data"
        self.parameters = [p for p in self.policy.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(self.parameters, lr=cfg.il.lr, eps=cfg.train.adam_eps)
        self.position = {"round": 0, "collected": False, "epoch": 0, "batch": 0}
        self.counters = {"epochs": 0, "gradient_steps": 0, "samples": 0}
        self.shards: dict[int, list[str]] = {}
        self._train_envs: list | None = None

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
    def gradient_step(self, paths: list[Path]) -> dict[str, float]:
        obs, masks, valid, labels = load_sequences(paths)
        T, B = masks.shape
        obs = {k: v.to(self.device) for k, v in obs.items()}
        out = self.policy.forward_sequence(obs, self.policy.initial_state(B, self.device), masks.to(self.device))
        labels = WaypointActionBatch(**{k: getattr(labels, k).to(self.device) for k in ("stop", "frame", "offset", "distance")})
        loss, stats = il_loss(out.distribution, labels, valid.to(self.device), self.cfg.il.stop_weight)
        self.optimizer.zero_grad()
        loss.backward()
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
                while pos["batch"] < len(batches):
                    stats = self.gradient_step(batches[pos["batch"]])
                    pos["batch"] += 1
                    for key, v in stats.items():
                        sums[key] = sums.get(key, 0.0) + v
                    bar.advance(1, loss=stats["loss/total"], acc=stats["il/pano_accuracy"])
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
