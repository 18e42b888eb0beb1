"""`waypoint-vln bench train`: training throughput on the CPU configuration (docs/training.md).

Fields: `il_samples_per_s` (IL gradient steps: valid (state, label) samples per second, batches of
8 teacher-forcing episodes), `ppo_env_steps_per_s` (DD-PPO with 8 envs in one process: env
steps per second of whole collect + update cycles), `ppo_collect_steps_per_s` (the rollout alone),
`ppo_update_s` (seconds per PPO update), `peak_memory_mb` (max resident set size of this process,
MiB; env workers are not counted: the benchmark steps its envs in-process), plus the settings used.
Targets: PPO >= 150 steps/s, IL >= 500 samples/s, peak <= 6 GB.
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import torch

from waypoint_vln.builtin.benchmark import generate_benchmark
from waypoint_vln.config import load_config
from waypoint_vln.data.episodes import load_split
from waypoint_vln.env.vector import SyncVectorEnv
from waypoint_vln.train.actor_critic import WaypointActorCritic
from waypoint_vln.train.builders import build_policy, env_factories, make_envs
from waypoint_vln.train.config import ExperimentConfig
from waypoint_vln.train.ddppo import PPOTrainer
from waypoint_vln.train.distributed import DistributedContext
from waypoint_vln.train.il import ILTrainer, collect_round


def _config(data_dir: Path, out_dir: Path, num_envs: int):
    return load_config(ExperimentConfig, None, [
        f"data_dir={data_dir}", f"out_dir={out_dir}", f"train.num_envs={num_envs}",
        "model.distance=discrete", "model.offset=continuous", "il.mode=teacher_forcing", "il.batch_episodes=8",
    ])


def _il(cfg, episodes: int, steps: int) -> dict:
    trainer = ILTrainer(cfg, progress=False)
    envs = make_envs(cfg, cfg.train.split, cfg.train.num_envs)
    for env in envs:
        env.episodes = env.episodes[:episodes]
    paths = collect_round(cfg, envs, trainer.policy, 0, Path(cfg.out_dir) / "il_data", torch.device("cpu"))
    batches = [paths[i : i + cfg.il.batch_episodes] for i in range(0, len(paths), cfg.il.batch_episodes)]
    trainer.gradient_step(batches[0])  # warm-up
    samples0, started = trainer.counters["samples"], time.perf_counter()
    for i in range(steps):
        trainer.gradient_step(batches[i % len(batches)])
    seconds = time.perf_counter() - started
    return {"il_samples_per_s": (trainer.counters["samples"] - samples0) / seconds, "il_gradient_steps": steps}


def _ppo(cfg, updates: int) -> dict:
    policy = build_policy(cfg.model, load_split(cfg.data_dir, cfg.train.split, check=False))
    envs = SyncVectorEnv(env_factories(cfg, cfg.train.split, 0, cfg.train.num_envs))
    trainer = PPOTrainer(cfg.ppo, WaypointActorCritic(policy, "cpu", True, torch.Generator().manual_seed(0)),
                         envs, DistributedContext())
    trainer.train_step()  # warm-up (scene loading)
    collect_s = update_s = 0.0
    steps = 0
    for _ in range(updates):
        t0 = time.perf_counter()
        steps += trainer.collect() * envs.num_envs
        t1 = time.perf_counter()
        trainer.update()
        t2 = time.perf_counter()
        collect_s, update_s = collect_s + (t1 - t0), update_s + (t2 - t1)
    envs.close()
    return {"ppo_env_steps_per_s": steps / (collect_s + update_s), "ppo_collect_steps_per_s": steps / collect_s,
            "ppo_update_s": update_s / updates, "ppo_updates": updates, "ppo_num_envs": envs.num_envs}


TORCH_THREADS = 1
"""torch intra-op threads while measuring: one, because the panorama renderer already uses both
cores' worth of threads and torch's own threads oversubscribe them (up to 8x slower measured here)."""


def run(quick: bool = False) -> dict:
    """Generate the tiny benchmark in a temp dir, then time IL and PPO (see the module docstring)."""
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(TORCH_THREADS)
    try:
        result = _measure(quick)
    finally:
        torch.set_num_threads(previous_threads)
    result["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return result


def _measure(quick: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_train_") as tmp:
        data = Path(tmp) / "data"
        generate_benchmark(data, "tiny", seed=0, workers=1)
        result = {"torch_threads": torch.get_num_threads()}
        result.update(_il(_config(data, Path(tmp) / "il", 8), episodes=8 if quick else 16, steps=2 if quick else 10))
        result.update(_ppo(_config(data, Path(tmp) / "ppo", 8), updates=1 if quick else 4))
    return result
