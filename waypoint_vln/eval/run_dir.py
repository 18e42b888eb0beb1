"""An evaluation run directory: claiming it (new, overwrite or resume) and the episode log.

Claiming (`claim_run_dir`): a new run needs an empty or absent `--out`; `overwrite` first
removes the outputs of an earlier run (`OUTPUT_NAMES`, the report included; other files and
the RRT* cache stay); `resume` continues the run whose `run.json` describes the same evaluation
(split, agent, config, episodes) and returns the episodes it already finished. `run.json` is
written with `"status": "running"` when the run starts and rewritten when it completes.

The log (`EpisodeLog`): `episodes.jsonl` gets one JSON line per finished episode as soon as it
finishes (one write, flushed and fsynced), so a killed run loses no finished episode. A kill can
leave only the last line incomplete; `read_episode_log` drops such a line. When the run completes
the evaluator rewrites the file atomically in split order.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

from waypoint_vln.fileio import DataFileError, atomic_write_text, read_json, write_json

EPISODES_FILE = "episodes.jsonl"
RUN_FILE = "run.json"
OUTPUT_NAMES = (EPISODES_FILE, "summary.json", "summary.md", "predictions.json", RUN_FILE, "report")
"""Everything an evaluation writes into its run directory (the report folder included)."""
MODES = ("new", "overwrite", "resume")
IDENTITY_KEYS = ("split", "agent", "config", "episodes", "episode_ids_sha1")
"""The `run.json` keys that must match for `resume` to continue a run."""


class RunDirError(ValueError):
    """The run directory cannot be used as asked; the message names it and the option to pass."""


def run_identity(split: str, agent: str, config: dict, episode_ids: list[str]) -> dict:
    """What an evaluation is (`IDENTITY_KEYS`): two runs with the same identity give the same results."""
    digest = hashlib.sha1("\n".join(episode_ids).encode()).hexdigest()
    identity = {"split": split, "agent": agent, "config": config, "episodes": len(episode_ids), "episode_ids_sha1": digest}
    return json.loads(json.dumps(identity))   # as run.json will hold it (lists, not tuples)


def claim_run_dir(out_dir: str | Path, mode: str, identity: dict) -> dict[str, dict]:
    """Prepare `out_dir` for the evaluation `identity` (`mode` in MODES, module docstring) and
    write its `run.json` (status running). Returns {episode id: record} of the episodes a resumed
    run already finished ({} otherwise)."""
    if mode not in MODES:
        raise ValueError(f"run directory mode {mode!r}: expected one of {MODES}")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise RunDirError(f"--out {out_dir}: exists and is not a directory")
    finished: dict[str, dict] = {}
    if mode == "new" and out_dir.is_dir() and any(out_dir.iterdir()):
        raise RunDirError(f"--out {out_dir}: not empty (an earlier run?); pass --overwrite to replace its results "
                          "or --resume to continue it")
    if mode == "overwrite":
        for name in OUTPUT_NAMES:
            path = out_dir / name
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            elif path.exists() or path.is_symlink():
                path.unlink()
    if mode == "resume" and (out_dir / RUN_FILE).exists():
        previous = read_json(out_dir / RUN_FILE)
        differs = [k for k in IDENTITY_KEYS if not isinstance(previous, dict) or previous.get(k) != identity[k]]
        if differs:
            raise RunDirError(f"--out {out_dir}: --resume continues the same evaluation, but {', '.join(differs)} "
                              f"differ from its {RUN_FILE}; use --overwrite or another --out")
        finished = {str(r["episode_id"]): r for r in read_episode_log(out_dir / EPISODES_FILE)}
    elif mode == "resume" and out_dir.is_dir() and (out_dir / EPISODES_FILE).exists():
        raise RunDirError(f"--out {out_dir}: has {EPISODES_FILE} but no {RUN_FILE}; cannot tell what it ran "
                          "(use --overwrite or another --out)")
    # keep only complete records, so that appending starts on a fresh line
    atomic_write_text(out_dir / EPISODES_FILE, "".join(json.dumps(r) + "\n" for r in finished.values()))
    write_json(out_dir / RUN_FILE, {**identity, "status": "running"}, indent=2)
    return finished


def read_episode_log(path: str | Path) -> list[dict]:
    """Records of an `episodes.jsonl` (absent: none); an incomplete last line (a killed run) is
    dropped, any other unreadable line is a `DataFileError` naming the file and line."""
    path = Path(path)
    if not path.exists():
        return []
    lines = path.read_text(encoding="utf-8", errors="replace").split("\n")
    records = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as e:
            if number == len(lines):   # no newline after it: cut off by a kill
                break
            raise DataFileError(f"{path}: line {number}: not a JSON record ({e})") from e
        if not isinstance(record, dict) or "episode_id" not in record:
            raise DataFileError(f"{path}: line {number}: not an episode record (no episode_id)")
        records.append(record)
    return records


class EpisodeLog:
    """Appends finished episode records to `episodes.jsonl` (module docstring); a context manager."""

    def __init__(self, out_dir: str | Path):
        self.path = Path(out_dir) / EPISODES_FILE
        self._fd: int | None = None

    def __enter__(self) -> EpisodeLog:
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        return self

    def append(self, record: dict) -> None:
        data = (json.dumps(record) + "\n").encode("utf-8")
        written = 0
        while written < len(data):
            written += os.write(self._fd, data[written:])
        os.fsync(self._fd)

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
