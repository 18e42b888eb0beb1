"""Training tests are tiny; one torch thread avoids oversubscribing the cores (8x faster on a 2-core machine)."""

import pytest
import torch


@pytest.fixture(autouse=True)
def _one_torch_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory):
    """The `tiny` benchmark (2 + 1 + 1 procedural houses), generated once per session (~10 s)."""
    from waypoint_vln.builtin.benchmark import generate_benchmark

    out = tmp_path_factory.mktemp("tiny_benchmark")
    generate_benchmark(out, "tiny", seed=0, workers=1)
    return out


def small_config(data_dir, out_dir, *overrides: str):
    """A fast experiment on the tiny benchmark: 32 px frames, a very small WPN D/C, IL."""
    from waypoint_vln.config import load_config
    from waypoint_vln.train.config import ExperimentConfig

    base = [
        f"data_dir={data_dir}", f"out_dir={out_dir}",
        "env.rgb_size=32", "env.depth_size=32", "model.rgb_size=32", "model.depth_size=32",
        "model.distance=discrete", "model.offset=continuous",
        "model.compact_channels=[4,8,8]", "model.hidden_size=32", "model.instruction_hidden_size=8",
        "model.attention_size=16", "model.rgb_feature_size=8", "model.depth_feature_size=8",
        "model.summary_size=8", "model.context_size=8",
        "train.algorithm=il", "train.num_envs=2", "train.eval_interval=0", "train.checkpoint_interval=1",
        "train.eval_episodes=2",
    ]
    return load_config(ExperimentConfig, None, base + list(overrides))
