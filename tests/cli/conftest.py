"""Fixtures of the command-line robustness tests: the `tiny` benchmark (generated once) and
copies of it with one file changed."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from waypoint_vln.fileio import read_json, write_json


@pytest.fixture(scope="session")
def tiny_dir(tmp_path_factory) -> Path:
    """The `tiny` benchmark (seed 0) with its walkable-grid caches built; never modify it."""
    from waypoint_vln.builtin.benchmark import generate_benchmark

    out = tmp_path_factory.mktemp("cli_tiny") / "data"
    generate_benchmark(out, "tiny", seed=0, workers=1)
    return out


@pytest.fixture(scope="session")
def island_goal(tiny_dir) -> list[float]:
    """A walkable point [x, y, z] (m) of tiny's val_unseen scene on an island of the walkable grid
    that no val_unseen start is on (a goal those starts cannot reach): the middle cell of the
    largest such island."""
    import numpy as np

    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.sim.simulator import Simulator

    split = load_split(tiny_dir, "val_unseen")
    (scene_id,) = {e.scene_id for e in split.episodes}
    grid = Simulator.from_scene_file(split.scenes_dir / scene_id).grid
    starts = {grid.island_of(e.start_position) for e in split.episodes}
    ids, sizes = np.unique(grid.islands[grid.islands >= 0], return_counts=True)
    others = [(size, island) for island, size in zip(ids, sizes, strict=True) if island not in starts]
    assert others, "tiny's val_unseen scene has no island apart from its starts'"
    rows, cols = np.nonzero(grid.islands == max(others)[1])
    middle = len(rows) // 2
    return [float(v) for v in grid.cell_to_world(rows[middle], cols[middle])]


@pytest.fixture
def broken_copy(tiny_dir, tmp_path) -> Callable[..., Path]:
    """`broken_copy(change, split="val_unseen")`: a copy of `tiny_dir` at `tmp_path/<nesting>/data`
    whose split file went through `change(raw)` (raw = the file's JSON object, edited in place)."""

    def make(change: Callable[[dict], None], split: str = "val_unseen", nesting: str = "a/b") -> Path:
        out = tmp_path / nesting / "data"
        shutil.copytree(tiny_dir, out)
        path = out / split / f"{split}.json.gz"
        raw = read_json(path)
        change(raw)
        write_json(path, raw)
        return out

    return make
