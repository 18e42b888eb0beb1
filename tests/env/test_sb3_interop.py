"""A real RL client: Stable-Baselines3's PPO trains on LowLevelNav-v0 of `tiny` (interop, not a result)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from waypoint_vln.builtin.benchmark import generate_benchmark

pytest.importorskip("stable_baselines3")
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "train_sb3_lowlevel.py"


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("sb3_tiny")
    generate_benchmark(out, "tiny", seed=0, workers=1)
    return out


def load_example():
    spec = importlib.util.spec_from_file_location("train_sb3_lowlevel", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_sb3_ppo_trains_a_multi_input_policy_on_lowlevel_nav(tiny_data):
    from stable_baselines3 import PPO

    env = load_example().make_env(str(tiny_data), "train", image_size=16, max_steps=40)
    model = PPO("MultiInputPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=384)
    assert model.num_timesteps == 384
    obs, _ = env.reset(seed=1)
    for _ in range(5):
        action, _ = model.predict(obs, deterministic=True)
        assert env.action_space.contains(int(action))
        obs, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            obs, _ = env.reset()


@pytest.mark.slow
def test_the_example_script_trains_and_saves(tiny_data, tmp_path):
    out = tmp_path / "model.zip"
    result = subprocess.run(
        [sys.executable, str(EXAMPLE), "--data", str(tiny_data), "--timesteps", "256", "--image-size", "16",
         "--max-steps", "40", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert out.is_file() and "after 256 steps" in result.stdout
