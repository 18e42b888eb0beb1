"""`waypoint-vln bench data`: benchmark generation speed, tokenizer and embedding checks.

Fields (definitions and units in docs/data.md, section "Benchmark numbers"):
tiny_generate_s, tiny_episodes, standard_episodes_per_s, standard_sample_episodes,
standard_sample_s, standard_scenes_measured, standard_total_s_estimate, real_load_s,
real_episodes, tokenizer_match_rate, tokenize_instructions_per_s, glove_matrix_s,
glove_matches_vlnce.
"""

from __future__ import annotations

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
REAL_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "R2R_VLNCE_v1-3_preprocessed"


def _standard_sample(scenes: int):
    """The first `scenes` training scenes of `standard`, with their share of val_seen paths."""
    standard = PROFILES["standard"]
    return replace(standard, name=f"standard[:{scenes}]", train_scenes=scenes, val_unseen_scenes=0, test_scenes=0,
                   val_seen_paths=round(standard.val_seen_paths * scenes / standard.train_scenes))


def _episodes(summary: dict) -> int:
    return sum(s["episodes"] for s in summary["splits"].values())


def _real_checks(out: dict) -> None:
    started = time.perf_counter()
    splits = [load_split(REAL_DIR, s) for s in ("train", "val_seen", "val_unseen", "test")]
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
    expected = np.asarray(read_json(REAL_DIR / "embeddings.json.gz"), dtype=np.float64)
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
    if REAL_DIR.is_dir():
        _real_checks(out)
    return out
