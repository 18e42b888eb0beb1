"""The trainer skeleton both training algorithms share (`Trainer`); IL and DD-PPO fill in how they
collect experience and update the policy.

`Trainer` owns: torch threads and the initial seed, the training split, the policy (fresh GloVe
rows, or `train.init_checkpoint`'s weights), the start/resume decision (`resume_point`), restoring
a run (config and trainer-kind checks, weights, RNGs, best-so-far), the periodic evaluation on
`train.eval_split` that keeps `best.pt` by SPL (the paper's early stopping on val_unseen), logging,
checkpoints (`latest.pt`, one `models.checkpoint.Checkpoint` record with the trainer's resume state),
the final evaluation and the stop request (SIGTERM / SIGINT: save and return).

A subclass sets `kind` ("il" / "ppo") and implements the hooks below `# ---- hooks`: its loop
(`train_loop`, calling `end_of_step` after each epoch / update), its counters and its resume state.
Under torchrun every rank builds a trainer; rank 0 logs, evaluates and writes files.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import torch

from waypoint_vln import seeding
from waypoint_vln.agents.policy import PolicyActor
from waypoint_vln.agents.runner import run_episodes
from waypoint_vln.config import ConfigError, to_dict, to_yaml
from waypoint_vln.data.episodes import Split, load_split, spread_sample
from waypoint_vln.env.base import EVAL_ALLOW_SLIDING
from waypoint_vln.fileio import DataFileError, atomic_write_text, read_json
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.encoders import resolve_weight_path
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.progress import ProgressBar
from waypoint_vln.train.builders import build_policy, make_envs, resolve_out_dir
from waypoint_vln.train.config import ExperimentConfig
from waypoint_vln.train.distributed import (
    DistributedContext,
    barrier,
    gather_objects,
    sum_over_ranks,
)
from waypoint_vln.train.resume import capture_rng, check_resume_config, restore_rng, resume_point
from waypoint_vln.train.scalars import ScalarLogger
from waypoint_vln.train.signals import StopRequest


def evaluate_policy(policy: WaypointPolicy, envs: list, episode_ids: list,
                    device: torch.device | str = "cpu") -> dict[str, float]:
    """Mean success (SR), SPL, NE (m), TL (m) and steps of the policy's mode on `episode_ids`,
    played on `envs` with the policy batched across them."""
    was_training = policy.training
    policy.eval()
    try:
        results = run_episodes(envs, episode_ids, PolicyActor(policy, len(envs), deterministic=True, device=device))
    finally:
        policy.train(was_training)
    n = max(len(results), 1)
    return {
        "success": sum(r.success for r in results) / n,
        "spl": sum(r.spl for r in results) / n,
        "distance_to_goal": sum(r.distance_to_goal for r in results) / n,
        "path_length": sum(r.path_length for r in results) / n,
        "steps": sum(r.steps for r in results) / n,
        "episodes": float(len(results)),
    }


def benchmark_identity(cfg: ExperimentConfig, split: Split) -> dict[str, Any]:
    """What identifies the training data in a checkpoint (`Checkpoint.benchmark`)."""
    identity: dict[str, Any] = {"data_dir": str(cfg.data_dir), "split": split.name, "episodes": len(split.episodes),
                                "version": split.benchmark_version}
    manifest = Path(cfg.data_dir) / "benchmark.json"
    if manifest.is_file():
        info = read_json(manifest)
        identity.update(profile=info.get("profile"), seed=info.get("seed"))
    return identity


class Trainer(ABC):
    """One training run of `cfg` on this process (see the module docstring).

    `best` is the best periodic evaluation so far: `spl`, `success` and `step` (the epoch / update
    it was measured at); `best.pt` holds that policy.
    """

    counters: dict[str, int]
    """Progress counters stored in checkpoints (an attribute or a property of the subclass)."""
    kind: ClassVar[str]
    """Trainer name stored in checkpoints; a run resumes only with the same kind."""
    description: str
    """Progress-bar label (set by the subclass)."""

    def __init__(self, cfg: ExperimentConfig, ctx: DistributedContext, progress: bool = True,
                 stop: StopRequest | None = None):
        self.cfg, self.ctx = cfg, ctx
        self.stop = stop or StopRequest()
        if cfg.train.torch_threads > 0:
            torch.set_num_threads(cfg.train.torch_threads)
        self.out_dir = resolve_out_dir(cfg)
        self.progress_enabled = progress and ctx.is_main
        torch.manual_seed(seeding.torch_seed(cfg.seed, seeding.TorchStream.MODEL_INIT))
        self.train_split = load_split(cfg.data_dir, cfg.train.split, check=False)
        self.benchmark = benchmark_identity(cfg, self.train_split)
        self.policy = build_policy(cfg.model, self.train_split).to(ctx.device)
        if cfg.train.init_checkpoint:
            source = cfg.train.init_checkpoint
            self.policy.load_weights(Checkpoint.read(resolve_weight_path(source)), source)
        self.logger = ScalarLogger(self.out_dir, enabled=ctx.is_main)
        self.best: dict[str, float] = {"spl": -1.0, "success": 0.0, "step": -1}
        self._eval_envs: list | None = None

    @property
    def device(self) -> torch.device:
        return self.ctx.device

    # ---- hooks
    @property
    @abstractmethod
    def step_count(self) -> int:
        """Finished epochs (IL) / updates (PPO): the unit of the log, eval and checkpoint intervals."""

    @abstractmethod
    def total_work(self) -> int:
        """Progress-bar length."""

    @abstractmethod
    def done_work(self) -> int:
        """Progress-bar position (after a resume)."""

    @abstractmethod
    def train_loop(self, bar: ProgressBar) -> bool:
        """Collect and update to the end; True when stopped early by a stop request."""

    @abstractmethod
    def resume_state(self) -> dict[str, Any]:
        """The trainer's part of `Checkpoint.resume` (at least `optimizer`; the base adds `rng`)."""

    @abstractmethod
    def restore(self, ckpt: Checkpoint, path: Path) -> None:
        """Restore the trainer's state from a checkpoint of this kind (weights are already loaded)."""

    def named_generators(self) -> dict[str, Any]:
        """Generators saved and restored with the global RNGs (none by default)."""
        return {}

    def close(self) -> None:
        """Release the evaluation envs and the logger (subclasses add their envs, then call this)."""
        for env in self._eval_envs or []:
            env.close()
        self._eval_envs = None
        self.logger.close()

    # ---- checkpoints
    def gather_rngs(self) -> list[dict]:
        """Every rank's RNG states (a collective: all ranks call it)."""
        return gather_objects(capture_rng(self.named_generators()), self.ctx)

    def save(self, name: str = "latest.pt", rngs: list[dict] | None = None) -> Path:
        """Write `<out_dir>/<name>` from rank 0 (every rank calls it unless `rngs` is given)."""
        rngs = self.gather_rngs() if rngs is None else rngs
        path = self.out_dir / name
        if self.ctx.is_main:
            self.policy.save(
                path, trainer=self.kind, experiment=to_dict(self.cfg), seed=self.cfg.seed, benchmark=self.benchmark,
                counters=dict(self.counters), metrics={f"best_{k}": v for k, v in self.best.items()},
                resume={**self.resume_state(), "rng": rngs},
            )
        return path

    def load(self, path: Path) -> None:
        """Continue the run saved at `path` (same config except `resume.RESUME_TOLERATED`, same kind)."""
        ckpt = Checkpoint.read(path)  # on the CPU: RNG states must stay CPU tensors; weights and
        # optimiser state are copied to the parameters' device when loaded
        check_resume_config(ckpt.experiment, self.cfg, path)
        if ckpt.trainer != self.kind:
            raise ConfigError(f"{path}: written by the {ckpt.trainer!r} trainer, cannot resume it with "
                              f"{self.kind!r}; use it as train.init_checkpoint to start from its weights")
        if not ckpt.resume:
            raise DataFileError(f"{path}: holds no resume state (an older checkpoint format); "
                                f"use it as train.init_checkpoint to start from its weights")
        self.policy.load_weights(ckpt, path)
        self.restore(ckpt, path)
        restore_rng(ckpt.resume["rng"][self.ctx.rank], self.named_generators())
        self.best = {k: ckpt.metrics[f"best_{k}"] for k in self.best}

    # ---- evaluation
    def evaluate(self) -> dict[str, float]:
        """Mode of every distribution on `train.eval_split` (`train.eval_episodes` of it spread over
        its scenes, `data.episodes.spread_sample`; all when 0), sliding on (`EVAL_ALLOW_SLIDING`);
        the eval envs are built once and kept."""
        if self._eval_envs is None:
            self._eval_envs = make_envs(self.cfg, self.cfg.train.eval_split, self.cfg.train.num_envs, sliding=EVAL_ALLOW_SLIDING)
        episodes = self._eval_envs[0].episodes
        if self.cfg.train.eval_episodes > 0:
            episodes = spread_sample(episodes, self.cfg.train.eval_episodes)
        return evaluate_policy(self.policy, self._eval_envs, [e.episode_id for e in episodes], self.device)

    def evaluate_and_keep_best(self) -> None:
        """Rank 0 evaluates, logs and keeps `best.pt` on a new best SPL; the others wait."""
        rngs = self.gather_rngs()
        if self.ctx.is_main:
            metrics = self.evaluate()
            step = self.step_count
            self.logger.log({f"eval/{k}": v for k, v in metrics.items()}, step)
            if metrics["spl"] > self.best["spl"]:
                self.best = {"spl": metrics["spl"], "success": metrics["success"], "step": step}
                self.save("best.pt", rngs)
        barrier(self.ctx)

    # ---- the run
    def end_of_step(self, stats: dict[str, float]) -> None:
        """After each epoch / update: log, evaluate and checkpoint at their `train.*_interval`."""
        cfg, step = self.cfg.train, self.step_count
        if cfg.log_interval > 0 and step % cfg.log_interval == 0:
            self.logger.log(stats, step)
        if self._evaluated_now():
            self.evaluate_and_keep_best()
        if cfg.checkpoint_interval > 0 and step % cfg.checkpoint_interval == 0:
            self.save()

    def _evaluated_now(self) -> bool:
        return self.cfg.train.eval_interval > 0 and self.step_count % self.cfg.train.eval_interval == 0

    def stop_agreed(self) -> bool:
        """True on every rank once any rank was asked to stop (one all-reduce when distributed)."""
        return sum_over_ranks([1.0 if self.stop.requested else 0.0], self.ctx)[0] > 0

    def run(self, resume: bool = False) -> Path:
        """Train to the end and return `best.pt`; on a stop request save and return `latest.pt`."""
        latest = resume_point(self.out_dir, resume)
        if latest is not None:
            self.load(latest)
        if self.ctx.is_main:
            atomic_write_text(self.out_dir / "config.yaml", to_yaml(self.cfg))
        try:
            with self.stop, ProgressBar(self.total_work(), self.description, self.progress_enabled,
                                        self.done_work()) as bar:
                stopped = self.train_loop(bar)
            if not stopped and not self._evaluated_now():
                self.evaluate_and_keep_best()
            self.save()
        finally:
            self.close()
        return self.out_dir / ("latest.pt" if stopped else "best.pt")
