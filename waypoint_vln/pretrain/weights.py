"""Encoder weight files and their sidecars.

`<name>.pt` holds one encoder's state dict in its kind's format (`models.encoders.encoder_file_state`;
it loads as `model.rgb_weights` / `model.depth_weights`). `<name>.json` beside it records what made
it: `format`, `modality`, the encoder shape keys (`model`), `sha256` of the .pt bytes, `seed`, the
pretraining `config`, the `benchmark` (data_dir, profile, benchmark seed, number and digest of
the train scenes), the label vocabulary, frames and epochs, and the final losses.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path
from typing import Any

import torch
from torch import nn

from waypoint_vln.fileio import DataFileError, atomic_write_bytes, read_json, write_json
from waypoint_vln.models.encoders import encoder_file_state, resolve_weight_path

SIDECAR_FORMAT = "waypoint-vln-encoder-weights"
SIDECAR_VERSION = 1
ENCODER_SHAPE_KEYS = ("encoder", "rgb_size", "depth_size", "compact_channels", "compact_patch")
"""The `model` keys an encoder weight file fits (the sidecar's `model`)."""


def sidecar_path(weights: str | Path) -> Path:
    """The `.json` beside a weight file (`pkg:` names resolved)."""
    return resolve_weight_path(weights).with_suffix(".json")


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_encoder_file(encoder: nn.Module, path: str | Path, identity: dict[str, Any]) -> Path:
    """Write `encoder`'s weight file at `path` and its sidecar (`identity` plus format and sha256)."""
    buffer = io.BytesIO()
    torch.save(encoder_file_state(encoder), buffer)
    data = buffer.getvalue()
    path = atomic_write_bytes(path, data)
    write_json(path.with_suffix(".json"), {"format": SIDECAR_FORMAT, "version": SIDECAR_VERSION,
                                           "sha256": hashlib.sha256(data).hexdigest(), **identity}, indent=1)
    return path


def read_sidecar(weights: str | Path, check_bytes: bool = True) -> dict[str, Any]:
    """The sidecar of a weight file; with `check_bytes`, DataFileError unless the file's sha256
    is the recorded one."""
    side = sidecar_path(weights)
    if not side.is_file():
        raise DataFileError(f"{side}: no sidecar beside the weight file {weights}")
    meta = read_json(side)
    if not isinstance(meta, dict) or meta.get("format") != SIDECAR_FORMAT:
        raise DataFileError(f"{side}: not an encoder weight sidecar (format {SIDECAR_FORMAT!r} expected)")
    if check_bytes and file_sha256(resolve_weight_path(weights)) != meta.get("sha256"):
        raise DataFileError(f"{side}: the weight file's bytes do not match its recorded sha256 (file replaced or damaged)")
    return meta


SHIPPED_COMPACT_WEIGHTS = {"rgb": "pkg:encoders/compact-rgb.pt", "depth": "pkg:encoders/compact-depth.pt"}
"""The compact encoders shipped with the package (pretrained on `standard`'s train scenes by
`pretrain-compact.yaml`; `checkpoints/encoders/` in a clone)."""
