"""The checkpoint file: one typed record (`Checkpoint`) of a policy and what its trainer adds.

A checkpoint is one `torch.save` file, written atomically, holding a plain dict that
`torch.load(weights_only=True)` can read (only tensors, numbers, strings, lists and dicts):
`"format": CHECKPOINT_FORMAT`, `"format_version": FORMAT_VERSION` and one key per `Checkpoint`
field. `Checkpoint.read` accepts exactly the versions it knows (`FORMAT_VERSION`, and version 1,
the flat dict used before the record, upgraded on read without resume state) and raises
`DataFileError` naming the file for anything else.

Extending the record: add a field with a default (old files then read with the default) and bump
`FORMAT_VERSION` when a field is removed or changes meaning (e.g. a benchmark-version field that a
reader checks), adding the old version's upgrade to `_upgrade`.

`WaypointPolicy.save` / `WaypointPolicy.load` (models/wpn.py) write and read the policy part;
trainers add their fields (see `Checkpoint`).
"""

from __future__ import annotations

import dataclasses
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from waypoint_vln.fileio import DataFileError, atomic_write_bytes

CHECKPOINT_FORMAT = "waypoint-vln-checkpoint"
FORMAT_VERSION = 2
_VERSION_1_FORMAT = "waypoint-vln-checkpoint-1"


@dataclass
class Checkpoint:
    """A policy (config, weights, vocabulary shape) plus what the trainer that wrote it records."""

    model_config: dict[str, Any]
    """The `ModelConfig` as a plain dict (`ModelConfig.from_dict` rebuilds it)."""
    model_state: dict[str, torch.Tensor]
    """`WaypointPolicy.state_dict()`."""
    vocab_size: int
    """Rows of the instruction embedding matrix (the training split's vocabulary size)."""
    embedding_dim: int
    """Columns of that matrix (50: GloVe 6B-50d)."""
    trainer: str = ""
    """Trainer that wrote it: `il` or `ppo` ('' when saved outside a trainer)."""
    experiment: dict[str, Any] = field(default_factory=dict)
    """The trainer's `ExperimentConfig` as a plain dict (its `model` equals `model_config`)."""
    seed: int | None = None
    """Root of the run's seed tree."""
    benchmark: dict[str, Any] = field(default_factory=dict)
    """Identity of the training data: `data_dir`, `split`, `episodes`, `version` (the split file's
    benchmark version; None for data without one, e.g. real R2R-CE; absent in checkpoints written
    before versions were recorded) and, when the data directory has a `benchmark.json` (a
    generated benchmark), its `profile` (dict) and `seed`."""
    counters: dict[str, int] = field(default_factory=dict)
    """Training progress, e.g. `epochs`, `gradient_steps`, `samples` (IL); `update`, `env_steps`,
    `world_size` (PPO)."""
    metrics: dict[str, float] = field(default_factory=dict)
    """The best periodic evaluation so far: `best_spl`, `best_success`, `best_step`."""
    resume: dict[str, Any] = field(default_factory=dict)
    """What continues the run exactly (`train/resume.py`): `optimizer` state, `rng` (one entry per
    rank) and `position` (the trainer's place in its data); empty when there is none."""

    def to_dict(self) -> dict[str, Any]:
        """The file's dict (format name, version and every field; tensors are not copied)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {"format": CHECKPOINT_FORMAT, "format_version": FORMAT_VERSION, **fields}

    def write(self, path: str | Path) -> Path:
        """Write atomically (the file is the old one or the complete new one); returns `path`."""
        buffer = io.BytesIO()
        torch.save(self.to_dict(), buffer)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def read(cls, path: str | Path, map_location: str | torch.device = "cpu") -> Checkpoint:
        """Read a checkpoint file; errors name the file and what is wrong with it."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: checkpoint not found")
        try:
            raw = torch.load(path, map_location=map_location, weights_only=True)
        except Exception as e:  # noqa: BLE001 - torch raises many types for corrupt or foreign files
            detail = (str(e).strip().splitlines() or [""])[0][:160]
            raise DataFileError(f"{path}: not a readable torch checkpoint: corrupt, truncated or another kind "
                                f"of file ({type(e).__name__}: {detail})") from e
        return cls.from_dict(raw, path)

    @classmethod
    def from_dict(cls, raw: Any, path: str | Path) -> Checkpoint:
        """The record of a loaded file dict (`path` names it in errors)."""
        raw = _upgrade(raw, path)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(raw) - names - {"format", "format_version"})
        if unknown:
            raise DataFileError(f"{path}: checkpoint has unknown field(s) {', '.join(unknown)}")
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.name not in raw and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            raise DataFileError(f"{path}: checkpoint lacks {', '.join(missing)}")
        return cls(**{k: v for k, v in raw.items() if k in names})


def _upgrade(raw: Any, path: str | Path) -> dict[str, Any]:
    """The dict of a known format version in the current layout; DataFileError otherwise."""
    if isinstance(raw, dict) and raw.get("format") == _VERSION_1_FORMAT:
        return _from_version_1(raw, path)
    if not isinstance(raw, dict) or raw.get("format") != CHECKPOINT_FORMAT:
        raise DataFileError(f"{path}: not a waypoint-vln checkpoint (no format {CHECKPOINT_FORMAT!r})")
    version = raw.get("format_version")
    if version != FORMAT_VERSION:
        raise DataFileError(f"{path}: checkpoint format version {version!r} is not supported (this version of "
                            f"waypoint-vln reads versions 1 and {FORMAT_VERSION}); use the waypoint-vln that wrote it")
    return raw


def _from_version_1(raw: dict, path: str | Path) -> dict[str, Any]:
    """Version 1 (flat keys config, model, vocab_size, trainer, counters, metrics, ...): the policy,
    config and counters carry over; its resume state does not (a v1 run cannot be resumed)."""
    try:
        embedding = raw["model"]["instruction_encoder.embedding.weight"]
        return {
            "model_config": raw["config"]["model"], "model_state": raw["model"],
            "vocab_size": int(raw["vocab_size"]), "embedding_dim": int(embedding.shape[1]),
            "trainer": str(raw.get("trainer", "")), "experiment": raw["config"], "seed": raw["config"].get("seed"),
            "counters": dict(raw.get("counters", {})), "metrics": dict(raw.get("metrics", {})),
        }
    except (KeyError, TypeError, AttributeError, IndexError) as e:
        raise DataFileError(f"{path}: incomplete version-1 checkpoint (missing {e})") from e
