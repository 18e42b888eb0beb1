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
