"""Fixtures of the data tests: the real VLN-CE splits (read once; `real_data`, see
tests/conftest.py) and synthetic episodes."""

from __future__ import annotations

from pathlib import Path

import pytest

from waypoint_vln.builtin.benchmark import SPLITS
from waypoint_vln.data.episodes import Episode, Goal, Instruction
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.fileio import read_json


@pytest.fixture(scope="session")
def real_raw(r2r_ce_dir: Path) -> dict[str, dict]:
    """The raw JSON of the four real VLN-CE splits, keyed by split name."""
    return {s: read_json(r2r_ce_dir / s / f"{s}.json.gz") for s in SPLITS}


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
