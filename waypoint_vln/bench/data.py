"""`waypoint-vln bench data`: benchmark generation speed, tokenizer and embedding checks.

Fields (definitions and units in docs/data.md, section "Benchmark numbers"):
tiny_generate_s, tiny_episodes, standard_episodes_per_s, standard_sample_episodes,
standard_sample_s, standard_scenes_measured, standard_total_s_estimate, real_load_s,
real_episodes, tokenizer_match_rate, tokenize_instructions_per_s, glove_matrix_s,
glove_matches_vlnce.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from waypoint_vln.builtin.benchmark import PROFILES, generate_benchmark
from waypoint_vln.data.episodes import load_split
from waypoint_vln.data.vocab import glove_matrix, r2r_vocab
from waypoint_vln.fileio import read_json

WORKERS = 2
QUICK_STANDARD_SCENES = 4
REFERENCE_DATA_ENV = "WAYPOINT_VLN_SHARED_DATA"
"""Environment variable naming the folder that holds VLN-CE's `R2R_VLNCE_v1-3_preprocessed/` (the
same variable the `real_data` tests read); without it the real-data fields are left out."""


def real_r2r_dir() -> Path | None:
    """VLN-CE's R2R-CE folder under $WAYPOINT_VLN_SHARED_DATA, or None when unset or absent."""
    root = os.environ.get(REFERENCE_DATA_ENV)
    folder = Path(root) / "R2R_VLNCE_v1-3_preprocessed" if root else None
    return folder if folder is not None and folder.is_dir() else None


def _standard_sample(scenes: int):
    """The first `scenes` training scenes of `standard`, with their share of val_seen paths."""
    standard = PROFILES["standard"]
    return replace(standard, name=f"standard[:{scenes}]", train_scenes=scenes, val_unseen_scenes=0, test_scenes=0,
                   val_seen_paths=round(standard.val_seen_paths * scenes / standard.train_scenes))


def _episodes(summary: dict) -> int:
    return sum(s["episodes"] for s in summary["splits"].values())


def _real_checks(out: dict, real_dir: Path) -> None:
    started = time.perf_counter()
    splits = [load_split(real_dir, s) for s in ("train", "val_seen", "val_unseen", "test")]
    out["real_load_s"] = time.perf_counter() - started
    episodes = [e for s in splits for e in s.episodes]
    out["real_episodes"] = len(episodes)
    vocab = r2r_vocab()
    started = time.perf_counter()
    matches = sum(vocab.encode(e.instruction.instruction_text) == e.instruction.instruction_tokens for e in episodes)
    out["tokenize_instructions_per_s"] = len(episodes) / (time.perf_counter() - started)
    out["tokenizer_match_rate"] = matches / len(episodes)
    started = time.perf_counter()
    matrix = glove_matrix(vocab)
    out["glove_matrix_s"] = time.perf_counter() - started
    expected = np.asarray(read_json(real_dir / "embeddings.json.gz"), dtype=np.float64)
    out["glove_matches_vlnce"] = bool(np.array_equal(matrix.astype(np.float64), expected))


def run(quick: bool = False) -> dict:
    """Generation timings on WORKERS processes (full `standard` unless quick) and real-data checks."""
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="wvln-bench-data-") as tmp:
        started = time.perf_counter()
        tiny = generate_benchmark(Path(tmp) / "tiny", "tiny", seed=0, workers=WORKERS)
        out["tiny_generate_s"] = time.perf_counter() - started
        out["tiny_episodes"] = _episodes(tiny)
        profile = _standard_sample(QUICK_STANDARD_SCENES) if quick else PROFILES["standard"]
        started = time.perf_counter()
        summary = generate_benchmark(Path(tmp) / "standard", profile, seed=0, workers=WORKERS)
        seconds = time.perf_counter() - started
    episodes = _episodes(summary)
    out["standard_scenes_measured"] = profile.scene_count
    out["standard_sample_s"] = seconds
    out["standard_sample_episodes"] = episodes
    out["standard_episodes_per_s"] = episodes / seconds
    full = PROFILES["standard"]
    out["standard_total_s_estimate"] = seconds * full.scene_count / profile.scene_count
    real_dir = real_r2r_dir()
    if real_dir is not None:
        _real_checks(out, real_dir)
    return out
