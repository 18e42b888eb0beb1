"""`waypoint-vln bench model`: policy forward latency (CPU and paper configurations), training
throughput of the CPU configuration, parameters per variant, and `WaypointNavEnv` steps/s with
random waypoint actions. Every field is defined in docs/models.md ("Benchmark fields")."""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np
import torch

from waypoint_vln.agents.baselines import RandomWaypointAgent
from waypoint_vln.builtin.layout import generate_house
from waypoint_vln.data.episodes import Episode, Goal, Instruction
from waypoint_vln.env.waypoint_env import EnvConfig, WaypointNavEnv
from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES
from waypoint_vln.models.variants import VARIANTS, paper_variant, variant
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.sim.simulator import SimConfig, Simulator

THREADS = 2
NUM_ENVS = 8
ROLLOUT_STEPS = 16
BENCH_SEED = 0
VOCAB_SIZE = 2504
"""R2R's vocabulary size (the embedding matrix is random here: only its shape matters)."""


def _observations(num_envs: int, rgb_size: int, depth_size: int, lead: tuple[int, ...] = ()):
    g = torch.Generator().manual_seed(BENCH_SEED)
    shape = (*lead, num_envs)
    tokens = torch.randint(1, VOCAB_SIZE, (*shape, 200), generator=g)
    tokens[..., 27:] = 0  # R2R's mean instruction length is 26.6 tokens
    angles = torch.arange(NUM_FRAMES) * FRAME_SPACING_RAD
    return {
        "rgb": torch.randint(0, 256, (*shape, NUM_FRAMES, rgb_size, rgb_size, 3), generator=g, dtype=torch.uint8),
        "depth": torch.rand((*shape, NUM_FRAMES, depth_size, depth_size, 1), generator=g),
        "instruction": tokens,
        "angle_features": torch.stack([angles.sin(), angles.cos()], -1).expand(*shape, NUM_FRAMES, 2).contiguous(),
        "prev_action": torch.rand((*shape, 4), generator=g),
        "prev_frame": torch.randint(0, NUM_FRAMES, shape, generator=g),
    }


def _median_ms(fn, reps: int, warmup: int = 1) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000.0 * statistics.median(times)


def _process_ms(fn, reps: int, warmup: int = 1) -> float:
    """Mean process CPU time (ms) per call: less sensitive to other processes than wall time."""
    for _ in range(warmup):
        fn()
    start = time.process_time()
    for _ in range(reps):
        fn()
    return 1000.0 * (time.process_time() - start) / reps


def _one_thread_cpu_ms(config, reps: int) -> float:
    """Process CPU ms of one rollout step (8 envs) with a single torch thread."""
    policy = _policy(config)
    obs = _observations(NUM_ENVS, config.rgb_size, config.depth_size)
    state, masks = policy.initial_state(NUM_ENVS), torch.ones(NUM_ENVS)
    torch.set_num_threads(1)
    try:
        with torch.inference_mode():
            return _process_ms(lambda: policy.act(obs, state, masks), reps)
    finally:
        torch.set_num_threads(THREADS)


def _policy(config):
    torch.manual_seed(BENCH_SEED)
    return WaypointPolicy(config, torch.randn(VOCAB_SIZE, 50)).eval()


def _forward_times(config, num_envs: int, reps: int, breakdown: bool = True) -> dict[str, float]:
    """Median ms of one rollout step for `num_envs` envs: whole forward, and with `breakdown` the
    encoders alone and everything else (cached features)."""
    policy = _policy(config)
    obs = _observations(num_envs, config.rgb_size, config.depth_size)
    state, masks = policy.initial_state(num_envs), torch.ones(num_envs)
    with torch.inference_mode():
        out = {"forward_ms": _median_ms(lambda: policy.act(obs, state, masks), reps)}
        if breakdown:
            out["encode_ms"] = _median_ms(lambda: policy.encode(obs), reps)
            cached = {k: v for k, v in obs.items() if k not in ("rgb", "depth")} | policy.encode(obs)
            out["core_ms"] = _median_ms(lambda: policy.act(cached, state, masks), reps)
    return out


def _train_samples_per_s(config, reps: int) -> float:
    """(ROLLOUT_STEPS x NUM_ENVS) samples through forward_sequence + log-prob / entropy / value
    loss + backward + Adam step, per second."""
    policy = _policy(config).train()
    obs = _observations(NUM_ENVS, config.rgb_size, config.depth_size, lead=(ROLLOUT_STEPS,))
    masks = torch.ones(ROLLOUT_STEPS, NUM_ENVS)
    optimizer = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=1e-4)
    with torch.no_grad():
        dist, _, _ = policy.forward_sequence(obs, policy.initial_state(NUM_ENVS), masks)
        actions = dist.sample(torch.Generator().manual_seed(BENCH_SEED))

    def update():
        dist, value, _ = policy.forward_sequence(obs, policy.initial_state(NUM_ENVS), masks)
        ent = dist.entropy(actions)
        loss = -dist.log_prob(actions).mean() + value.pow(2).mean() - 0.01 * sum(e.mean() for e in ent.values())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    ms = _median_ms(update, reps)
    return ROLLOUT_STEPS * NUM_ENVS / (ms / 1000.0)


def _parameter_counts() -> dict[str, int]:
    out: dict[str, int] = {}
    for name in VARIANTS:
        for prefix, config in (("params", variant(name)), ("paper_params", paper_variant(name))):
            policy = _policy(config)
            out[f"{prefix}_{name}"] = sum(p.numel() for p in policy.parameters())
            out[f"{prefix}_trainable_{name}"] = sum(p.numel() for p in policy.parameters() if p.requires_grad)
    return out


def _env_steps_per_s(size: int, steps: int) -> float:
    """Random waypoint actions in `WaypointNavEnv` (continuous navigator) on a procedural house at
    `size` x `size` px."""
    sim = Simulator(generate_house(BENCH_SEED), SimConfig(rgb_size=size, depth_size=size))
    rng = np.random.default_rng(BENCH_SEED)
    episodes = []
    while len(episodes) < 8:
        start, goal = sim.grid.sample_navigable_point(rng), sim.grid.sample_navigable_point(rng)
        if math.isfinite(sim.geodesic_distance(start, goal)):
            h = float(rng.uniform(-math.pi, math.pi))
            episodes.append(Episode(
                episode_id=len(episodes), trajectory_id=len(episodes), scene_id="bench",
                start_position=[float(v) for v in start], start_rotation=[0.0, math.sin(h / 2), 0.0, math.cos(h / 2)],
                instruction=Instruction("walk", [5] * 20 + [0] * 180), goals=[Goal([float(v) for v in goal])],
                reference_path=[[float(v) for v in start], [float(v) for v in goal]]))
    env = WaypointNavEnv(EnvConfig(rgb_size=size, depth_size=size), episodes, sim_factory=lambda _: sim, rng=rng)
    agent = RandomWaypointAgent(seed=BENCH_SEED)
    obs, _ = env.reset(seed=BENCH_SEED)
    start_t = time.perf_counter()
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        if terminated or truncated:
            obs, _ = env.reset()
    return steps / (time.perf_counter() - start_t)


def run(quick: bool = False) -> dict:
    """Flat dict of the model benchmark fields (docs/models.md defines each)."""
    torch.set_num_threads(THREADS)
    cpu = variant("wpn-cc")
    reps = 5 if quick else 30
    cpu_times = _forward_times(cpu, NUM_ENVS, reps)
    hpn_times = _forward_times(variant("hpn--"), NUM_ENVS, reps, breakdown=False)
    paper_envs = 1 if quick else NUM_ENVS
    paper_times = _forward_times(paper_variant("wpn-cc"), paper_envs, 1 if quick else 2, breakdown=False)
    result: dict = {
        "cpu_rgb_size": cpu.rgb_size,
        "cpu_depth_size": cpu.depth_size,
        "cpu_encoder": cpu.encoder,
        "num_envs": NUM_ENVS,
        "cpu_forward_ms": cpu_times["forward_ms"],
        "cpu_encode_ms": cpu_times["encode_ms"],
        "cpu_core_ms": cpu_times["core_ms"],
        "cpu_forward_ms_hpn": hpn_times["forward_ms"],
        "cpu_forward_cpu_ms_1thread": _one_thread_cpu_ms(cpu, reps),
        "cpu_forward_target_ms": 20.0,
        "cpu_forward_meets_target": cpu_times["forward_ms"] <= 20.0,
        "paper_num_envs": paper_envs,
        "paper_forward_ms": paper_times["forward_ms"],
        "paper_forward_ms_per_env": paper_times["forward_ms"] / paper_envs,
        "cpu_train_samples_per_s": _train_samples_per_s(cpu, 2 if quick else 5),
    }
    result.update(_parameter_counts())
    result["env_steps_per_s"] = _env_steps_per_s(cpu.rgb_size, 50 if quick else 400)
    result["env_steps_target_per_s"] = 150.0
    result.update({"torch_threads": THREADS, "cpu_count": os.cpu_count() or 0,
                   "load_avg_1min": os.getloadavg()[0], "quick": bool(quick)})
    return result
