"""Shared fixtures of the data tests: the real VLN-CE files (read once) and synthetic episodes."""

from __future__ import annotations

from pathlib import Path

import pytest

from waypoint_vln.data.episodes import Episode, Goal, Instruction
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.fileio import read_json

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
REAL_DIR = SHARED / "data" / "R2R_VLNCE_v1-3_preprocessed"
REAL_SPLITS = ("train", "val_seen", "val_unseen", "test")


@pytest.fixture(scope="session")
def real_raw() -> dict[str, dict]:
    """The raw JSON of the four real splits, keyed by split name."""
    return {s: read_json(REAL_DIR / s / f"{s}.json.gz") for s in REAL_SPLITS}


@pytest.fixture(scope="session")
def real_dir() -> Path:
    return REAL_DIR


@pytest.fixture
def make_episode():
    """A factory of small valid train episodes in the R2R vocabulary."""
    return _make_episode


def _make_episode(episode_id: int = 1, text: str = "Walk past the couch and stop at the door.") -> Episode:
    vocab = r2r_vocab()
    return Episode(
        episode_id=episode_id,
        trajectory_id=7,
        scene_id="procgen/house_0/house_0.glb",
        start_position=[1.0, 0.0, -2.5],
        start_rotation=[0.0, 0.5, 0.0, 0.8660254037844387],
        instruction=Instruction(text, vocab.encode(text)),
        goals=[Goal([4.0, 0.0, 3.25], 3.0)],
        reference_path=[[1.0, 0.0, -2.5], [2.5, 0.0, 0.0], [4.0, 0.0, 3.25]],
        info={"geodesic_distance": 6.5},
    )


@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory) -> Path:
    """The tiny built-in benchmark, generated once per session (2 workers, seed 0)."""
    from waypoint_vln.data.benchmark import generate_benchmark

    out = tmp_path_factory.mktemp("tiny_benchmark")
    generate_benchmark(out, "tiny", seed=0, workers=2)
    return out
