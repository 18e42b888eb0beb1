"""Decentralised distributed PPO (DD-PPO): every rank collects its own rollout, gradients are averaged.

`PPOTrainer` is independent of the concrete env and model: it needs an `EnvBatch` (auto-resetting
batch of envs) and an `ActorCritic` (policy adapter, see `waypoint_vln.train.actor_critic`). With
one process it is plain PPO; under torchrun every rank runs the same loop, preempting its rollout
once `ppo.sync_fraction` of the ranks have finished theirs, and all-reducing gradients.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from waypoint_vln import seeding
from waypoint_vln.config import ConfigError
from waypoint_vln.env.vector import SyncVectorEnv, VectorEnv, stack_observations
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.progress import ProgressBar
from waypoint_vln.task import spl
from waypoint_vln.train.actor_critic import WaypointActorCritic
from waypoint_vln.train.builders import env_factories
from waypoint_vln.train.config import ExperimentConfig, PPOConfig
from waypoint_vln.train.distributed import (
    DistributedContext,
    StragglerPreemption,
    all_reduce_gradients,
    broadcast_parameters,
    init_distributed,
    mean_over_ranks,
    shutdown_distributed,
    sum_over_ranks,
)
from waypoint_vln.train.ppo import PolicyEvaluation, ppo_update
from waypoint_vln.train.rollout import MiniBatch, RolloutStorage, TensorDict
from waypoint_vln.train.signals import StopRequest
from waypoint_vln.train.trainer import Trainer


class EnvBatch(Protocol):
    """A batch of auto-resetting envs with `env.vector.VectorEnv`'s API: observations are dicts of
    arrays stacked over envs; after an episode ends, `step` returns the next episode's first
    observation and puts the last observation / info in `infos[i]["final_observation"]` /
    `["final_info"]`. Infos may carry `success`, `distance_to_goal`, `trajectory` and the reward
    terms `reward_success`, `reward_progress`, `reward_slack` (WaypointNavEnv does)."""

    num_envs: int

    def reset(self) -> tuple[dict, list[dict]]: ...

    def step(self, actions: list) -> tuple[dict, Any, Any, Any, list[dict]]: ...


class ActorCritic(Protocol):
    """What the trainer needs of a policy (recurrent, batched over envs; see `actor_critic.py`)."""

    def parameters(self): ...

    def value_parameters(self):
        """The value head's parameters (the only ones the critic warm-up trains)."""

    def initial_state(self, num_envs: int) -> torch.Tensor:
        """Zero recurrent state [num_envs, ...]."""

    def batch(self, observations: dict) -> TensorDict:
        """Env observations (stacked arrays) -> the tensors the rollout stores (images or features)."""

    def act(
        self, obs: TensorDict, rnn: torch.Tensor, masks: torch.Tensor, deterministic: bool = False
    ) -> tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, list]:
        """(stored actions, log_probs [N], values [N], new rnn states, env actions)."""

    def value(self, obs: TensorDict, rnn: torch.Tensor, masks: torch.Tensor) -> torch.Tensor: ...

    def evaluate(self, mb: MiniBatch) -> PolicyEvaluation: ...


REWARD_TERMS = ("reward_success", "reward_progress", "reward_slack")


class EpisodeTracker:
    """Per-env sums of the reward and its terms, and the metrics of finished training episodes.

    Finished-episode metrics: `return` (sum of rewards), the summed reward terms, `success` (0/1),
    `spl` (`waypoint_vln.task.spl`; d0 from the reset info's `distance_to_goal`) and
    `steps` (waypoint steps), each when the env reports what it needs.
    """

    def __init__(self, num_envs: int):
        self.sums = [dict.fromkeys(("return", "steps", *REWARD_TERMS), 0.0) for _ in range(num_envs)]
        self.start_distance = [float("nan")] * num_envs
        self.finished: list[dict[str, float]] = []

    def start(self, infos: list[dict]) -> None:
        for i, info in enumerate(infos):
            self.start_distance[i] = float(info.get("distance_to_goal", float("nan")))

    def record(self, rewards, dones, infos: list[dict]) -> None:
        for i, (r, done, info) in enumerate(zip(rewards, dones, infos, strict=True)):
            last = info.get("final_info", info) if done else info
            acc = self.sums[i]
            acc["return"] += float(r)
            acc["steps"] += 1.0
            for term in REWARD_TERMS:
                acc[term] += float(last.get(term, 0.0))
            if not done:
                continue
            episode = dict(acc)
            if "success" in last:
                episode["success"] = float(last["success"])
                d0, traj = self.start_distance[i], last.get("trajectory")
                if traj is not None and d0 == d0:
                    tl = float(traj.path_length)
                    episode["spl"] = spl(episode["success"], d0, tl)
            self.finished.append(episode)
            self.sums[i] = dict.fromkeys(acc, 0.0)
            self.start_distance[i] = float(info.get("distance_to_goal", float("nan")))

    def pop_sums(self) -> tuple[dict[str, float], int]:
        """(summed metrics, count) of the episodes finished since the last call."""
        done, self.finished = self.finished, []
        sums: dict[str, float] = {}
        for ep in done:
            for k, v in ep.items():
                sums[k] = sums.get(k, 0.0) + v
        return sums, len(done)

    def state_dict(self) -> dict:
        return {"sums": [dict(s) for s in self.sums], "start_distance": list(self.start_distance)}

    def load_state_dict(self, state: dict) -> None:
        self.sums = [dict(s) for s in state["sums"]]
        self.start_distance = list(state["start_distance"])


class PPOTrainer:
    """Rollout collection + PPO update for one rank. State for checkpoints: `state_dict()`."""

    def __init__(
        self,
        cfg: PPOConfig,
        actor_critic: ActorCritic,
        envs: EnvBatch,
        ctx: DistributedContext,
        adam_eps: float = 1e-5,
        generator: torch.Generator | None = None,
    ):
        self.cfg, self.ac, self.envs, self.ctx = cfg, actor_critic, envs, ctx
        self.parameters = [p for p in actor_critic.parameters() if p.requires_grad]
        # foreach: one call per step for all parameters (bit for bit the per-tensor loop's result)
        self.optimizer = torch.optim.Adam(self.parameters, lr=cfg.lr, eps=adam_eps, foreach=True)
        self.generator = generator or torch.Generator().manual_seed(0)
        self.storage = RolloutStorage(cfg.rollout_steps, envs.num_envs)
        self.preemption = StragglerPreemption(ctx, cfg.sync_fraction, max(1, int(cfg.min_rollout_fraction * cfg.rollout_steps)))
        self.tracker = EpisodeTracker(envs.num_envs)
        self.update_count = 0
        self.env_steps = 0
        self._started = False

    def start(self) -> None:
        """Reset all envs (the first rollout starts from fresh episodes)."""
        obs, infos = self.envs.reset()
        self.tracker.start(infos)
        obs = self.ac.batch(obs)
        n = self.envs.num_envs
        self.storage.set_first(obs, self.ac.initial_state(n), torch.zeros(n))
        self._started = True

    @torch.no_grad()
    def collect(self) -> int:
        """Fill the rollout (or stop early when preempted); returns the steps collected per env."""
        if not self._started:
            self.start()
        for step in range(self.cfg.rollout_steps):
            if self.preemption.should_stop(self.update_count, step):
                break
            obs, rnn, masks = self.storage.current()
            actions, log_probs, values, new_rnn, env_actions = self.ac.act(obs, rnn, masks)
            next_obs, rewards, terminated, truncated, infos = self.envs.step(env_actions)
            terminated = [bool(t) for t in terminated]
            truncated = [bool(t) and not terminated[i] for i, t in enumerate(truncated)]
            trunc_values = torch.zeros(self.envs.num_envs)
            cut = [i for i, t in enumerate(truncated) if t]
            if cut:
                final = self.ac.batch(stack_observations([infos[i]["final_observation"] for i in cut]))
                trunc_values[cut] = self.ac.value(final, new_rnn[cut], torch.ones(len(cut)))
            dones = [a or b for a, b in zip(terminated, truncated, strict=True)]
            self.tracker.record(rewards, dones, infos)
            self.storage.insert(
                actions,
                log_probs,
                values,
                torch.as_tensor(np.asarray(rewards, dtype=np.float32)),
                torch.tensor(terminated, dtype=torch.float32),
                torch.tensor(truncated, dtype=torch.float32),
                trunc_values,
                self.ac.batch(next_obs),
                new_rnn,
                torch.tensor([0.0 if d else 1.0 for d in dones]),
            )
        self.preemption.finished(self.update_count)
        return self.storage.step

    def update(self) -> dict[str, float]:
        """Advantages, PPO epochs with all-reduced gradients; returns stats averaged over ranks."""
        with torch.no_grad():
            obs, rnn, masks = self.storage.current()
            next_value = self.ac.value(obs, rnn, masks)
        self.storage.compute_returns(next_value, self.cfg.gamma, self.cfg.tau, self.cfg.normalize_advantage)
        critic_only = self.update_count < self.cfg.critic_warmup_updates
        stepped = [p for p in self.ac.value_parameters() if p.requires_grad] if critic_only else self.parameters
        stats = ppo_update(
            self.storage,
            self.ac.evaluate,
            stepped,
            self.optimizer,
            self.cfg,
            self.generator,
            reduce_gradients=lambda params: all_reduce_gradients(params, self.ctx),
            critic_only=critic_only,
        )
        stats["ppo/critic_only"] = float(critic_only)
        self.storage.after_update()
        return mean_over_ranks(stats, self.ctx)

    def train_step(self) -> dict[str, float]:
        """One collect + update; stats include env steps of all ranks and training-episode means."""
        steps = self.collect()
        local_steps = steps * self.envs.num_envs
        sums, count = self.tracker.pop_sums()
        stats = self.update()
        keys = sorted(sums)
        totals = sum_over_ranks([float(local_steps), float(count)] + [sums[k] for k in keys], self.ctx)
        self.env_steps += int(totals[0])
        self.update_count += 1
        stats["rollout/steps_per_env"] = float(steps)
        stats["rollout/env_steps"] = totals[0]
        if totals[1] > 0:
            stats.update({f"episode/{k}": v / totals[1] for k, v in zip(keys, totals[2:], strict=True)})
            stats["episode/count"] = totals[1]
        return stats

    def state_dict(self) -> dict[str, Any]:
        """Optimizer, counters, generator and the carried-over rollout start (env state excluded)."""
        return {
            "optimizer": self.optimizer.state_dict(),
            "update": self.update_count,
            "env_steps": self.env_steps,
            "generator": self.generator.get_state(),
            "storage": self.storage.state_dict() if self._started else None,
            "tracker": self.tracker.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any], env_state_restored: bool) -> None:
        """Restore; with `env_state_restored` the rollout continues exactly, else episodes restart."""
        self.optimizer.load_state_dict(state["optimizer"])
        self.update_count, self.env_steps = state["update"], state["env_steps"]
        self.generator.set_state(state["generator"])
        if env_state_restored and state["storage"] is not None:
            self.storage.load_state_dict(state["storage"])
            self.tracker.load_state_dict(state["tracker"])
            self._started = True


# ---------------------------------------------------------------- the DD-PPO run


class PPORun(Trainer):
    """`waypoint-vln train` with `train.algorithm: ppo`, on one process or every torchrun rank
    (the skeleton is `trainer.Trainer`).

    Rank r steps `train.num_envs` envs (worker processes when `train.vector_workers` > 0) seeded
    from (seed, rank, env); rank 0 logs, evaluates on `train.eval_split` and writes checkpoints
    (`latest.pt` holding every rank's RNG states, `best.pt` by eval SPL). Resuming restores weights,
    optimiser, counters and RNGs; the envs start fresh episodes (their simulator state is not saved).
    """

    kind = "ppo"

    def __init__(self, cfg: ExperimentConfig, progress: bool = True, stop: StopRequest | None = None):
        super().__init__(cfg, init_distributed(cfg.train.device), progress, stop)
        self.description = "DD-PPO"
        broadcast_parameters(self.policy, self.ctx)
        rank = self.ctx.rank
        sampler = torch.Generator().manual_seed(seeding.torch_seed(cfg.seed, seeding.TorchStream.PPO_ACTIONS, rank))
        self.actor_critic = WaypointActorCritic(self.policy, self.ctx.device, cfg.ppo.store_features, sampler)
        self.envs = self._make_envs()
        self.trainer = PPOTrainer(cfg.ppo, self.actor_critic, self.envs, self.ctx, cfg.train.adam_eps,
                                  torch.Generator().manual_seed(seeding.torch_seed(cfg.seed, seeding.TorchStream.PPO_MINIBATCHES, rank)))

    def _make_envs(self) -> EnvBatch:
        fns = env_factories(self.cfg, self.cfg.train.split, self.ctx.rank, self.cfg.train.num_envs)
        if self.cfg.train.vector_workers > 0:
            return VectorEnv(fns, min(self.cfg.train.vector_workers, len(fns)))
        return SyncVectorEnv(fns)

    # ---- the skeleton's hooks
    @property
    def step_count(self) -> int:
        return self.trainer.update_count

    @property
    def counters(self) -> dict[str, int]:
        return {"update": self.trainer.update_count, "env_steps": self.trainer.env_steps,
                "world_size": self.ctx.world_size}

    def total_work(self) -> int:
        return self.cfg.ppo.num_updates

    def done_work(self) -> int:
        return self.trainer.update_count

    def named_generators(self) -> dict[str, torch.Generator]:
        return {"sampler": self.actor_critic.generator}

    def resume_state(self) -> dict:
        state = self.trainer.state_dict()
        return {"optimizer": state["optimizer"], "generator": state["generator"]}

    def restore(self, ckpt: Checkpoint, path: Path) -> None:
        if ckpt.counters["world_size"] != self.ctx.world_size:
            raise ConfigError(f"{path}: written by {ckpt.counters['world_size']} rank(s), resumed with "
                              f"{self.ctx.world_size}; launch the same number of processes")
        self.trainer.load_state_dict(
            {"optimizer": ckpt.resume["optimizer"], "update": ckpt.counters["update"],
             "env_steps": ckpt.counters["env_steps"], "generator": ckpt.resume["generator"], "storage": None},
            env_state_restored=False)

    def close(self) -> None:
        self.envs.close()
        super().close()

    def run(self, resume: bool = False) -> Path:
        """The skeleton's run; a run that ends cleanly then leaves the process group on every rank."""
        result = super().run(resume)
        shutdown_distributed(self.ctx)
        return result

    def train_loop(self, bar: ProgressBar) -> bool:
        """`ppo.num_updates` collect + update steps; True when stopped (agreed by all ranks)."""
        while self.trainer.update_count < self.cfg.ppo.num_updates:
            started = time.perf_counter()
            stats = self.trainer.train_step()
            stats["perf/env_steps_per_s"] = stats["rollout/env_steps"] / max(time.perf_counter() - started, 1e-9)
            bar.advance(1, loss=stats["loss/total"], sr=stats.get("episode/success", float("nan")))
            self.end_of_step(stats)
            if self.stop_agreed():
                return True
        return False


def train_ppo(cfg: ExperimentConfig, progress: bool = True, resume: bool = False) -> Path:
    """DD-PPO-train `cfg` (one process, or each torchrun rank); returns the best checkpoint's path."""
    return PPORun(cfg, progress).run(resume)
