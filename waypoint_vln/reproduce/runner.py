"""Evaluating a manifest: one `waypoint-vln eval` run directory per agent entry, split and
instruction, reused when it is finished.

Layout under the output folder: `<entry.key>/<split>` (the agent as trained),
`<entry.key>/<split>-<instruction>` (an instruction ablation) and `<entry.key>/<split>-sample<K>`
(the manifest's `fit` check: K episodes spread over the split's scenes, `data.episodes.spread_sample`,
without T / SCT), each an ordinary run directory (docs/metrics.md) plus `reproduce.json`, the
`RunKey` it was made for. A run is reused as it is when its `run.json` says complete and its key
is the same (same checkpoint bytes, navigator, instruction, data and its split file's bytes,
episodes or sample, motion model, RRT* iterations, and the same waypoint-vln version and
evaluator defaults, `EvalConfig()`, so a changed metric setting is evaluated again); an
interrupted run with the same key is resumed; any other content is replaced. The fit check's
decision quality (`train.decisions`) is no run directory but one file,
`<entry.key>/<split>-decisions<K>/decisions.json`, with its key beside the numbers
(`measure_decisions`).

Before evaluating, every entry's checkpoint is checked (`entry_problem`): a missing file is
"not trained", a checkpoint that is not the entry's variant or seed, or was trained on another
benchmark version than the data's, is "not evaluated"; an evaluation that stops on bad input is
"evaluation failed" and the others go on. Each carries its reason into the page.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from waypoint_vln import __version__
from waypoint_vln.cli.evaluate import evaluate_agent
from waypoint_vln.data.episodes import Split, load_split, split_paths, spread_sample
from waypoint_vln.eval.evaluator import EvalConfig, check_benchmark_version
from waypoint_vln.eval.run_dir import EPISODES_FILE, RUN_FILE, RunDirError, read_episode_log
from waypoint_vln.fileio import DataFileError, read_json, write_json
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.encoders import PACKAGE_WEIGHTS_PREFIX, resolve_weight_path
from waypoint_vln.models.variants import load_policy
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.pretrain.weights import file_sha256
from waypoint_vln.reproduce.breakdown import Breakdown, failure_breakdown
from waypoint_vln.reproduce.manifest import (
    LOW_LEVEL_NAVIGATOR,
    AgentEntry,
    Manifest,
    sample_run_name,
)
from waypoint_vln.reproduce.shipped import agent_name, read_agent_sidecar
from waypoint_vln.train.decisions import DECISION_INSTRUCTIONS, decision_quality

KEY_FILE = "reproduce.json"
DECISIONS_FILE = "decisions.json"
NOT_TRAINED, NOT_EVALUATED, FAILED = "not trained", "not evaluated", "evaluation failed"
GIVEN = "given"
SUMMARY_KEYS = ("path_length", "distance_to_goal", "oracle_success", "success", "spl", "ndtw", "eet",
                "minimal_time", "sct", "steps_taken", "collisions", "num_episodes", "num_skipped")
"""The `summary.json` fields the tables read (docs/metrics.md)."""


@dataclass(frozen=True)
class Measured:
    """A finished evaluation: `values` holds `SUMMARY_KEYS` from `summary.json` plus
    `waypoint_distance` (metres; mean `r` over every waypoint step of the scored episodes, STOP
    excluded; None for a low-level agent); `trainer` is the checkpoint's (`il`, `ppo`, '');
    `breakdown` how its episodes ended (`reproduce.breakdown`; None without goals)."""

    values: dict[str, float | None]
    trainer: str = ""
    breakdown: Breakdown | None = None


@dataclass(frozen=True)
class NotMeasured:
    """No numbers: `status` is `NOT_TRAINED`, `NOT_EVALUATED` (the checkpoint does not fit the
    entry or the data) or `FAILED` (the evaluation stopped on bad input); `reason` says why."""

    status: str
    reason: str


Outcome = Measured | NotMeasured


@dataclass(frozen=True)
class RunKey:
    """What a run directory was made for (its `reproduce.json`)."""

    checkpoint: str
    checkpoint_sha256: str
    navigator: str
    instruction: str
    data: str
    split: str
    split_sha256: str
    """SHA-256 of the split file (a regenerated benchmark is evaluated again)."""
    max_episodes: int | None
    robot: str
    rrt_iterations: int
    software: str
    """The waypoint-vln version."""
    evaluator: dict
    """`EvalConfig()` as a dict: the evaluator's defaults."""
    sample: int | None = None
    """Episodes of a `spread_sample` run (evaluated without T / SCT); None: the split's first
    `max_episodes` or all. Written only when set (`key_of`), so a key file of a run of a whole
    split stays what it was before samples existed."""

    def key_of(self) -> dict:
        """The key as `reproduce.json` holds it (JSON types; `sample` only when set)."""
        key = json.loads(json.dumps(asdict(self)))
        if key["sample"] is None:
            del key["sample"]
        return key


def run_folder(out_dir: str | Path, entry: AgentEntry, split: str, instruction: str = GIVEN) -> Path:
    """The run directory of `entry` on `split` (a split name, or a sample's `sample_run_name`) with
    `instruction` (module docstring)."""
    return Path(out_dir) / entry.key / (split if instruction == GIVEN else f"{split}-{instruction}")


def load_splits(data: str | Path, splits: list[str]) -> dict[str, Split]:
    """{split: the loaded split}; FileNotFoundError, one line saying how to make the data, when a
    split file is missing."""
    loaded = {}
    for split in splits:
        path, _ = split_paths(data, split)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no {split} split in {data}; generate the benchmark first, e.g. "
                                    f"`waypoint-vln data generate --profile standard --out {data}`")
        loaded[split] = load_split(data, split, check=False)
    return loaded


def entry_problem(entry: AgentEntry, split: Split) -> NotMeasured | None:
    """Why `entry` cannot be evaluated on `split`, or None."""
    path = resolve_weight_path(entry.checkpoint)
    if not path.is_file():
        return NotMeasured(NOT_TRAINED, f"{entry.checkpoint}: no such checkpoint (train the agent, then ship it with "
                                          f"`waypoint-vln export-agent RUN/best.pt NAME`)")
    try:
        ckpt = Checkpoint.read(path)
        if entry.checkpoint.startswith(PACKAGE_WEIGHTS_PREFIX):
            read_agent_sidecar(path)
        trained = agent_name(ckpt.model_config, entry.checkpoint)
    except DataFileError as e:
        return NotMeasured(NOT_EVALUATED, str(e))
    if trained != entry.variant:
        return NotMeasured(NOT_EVALUATED, f"{entry.checkpoint}: holds a {trained} model, the manifest says {entry.variant}")
    if entry.trainer and ckpt.trainer != entry.trainer:
        return NotMeasured(NOT_EVALUATED, f"{entry.checkpoint}: written by the {ckpt.trainer or 'unknown'} trainer, the manifest says {entry.trainer}")
    if ckpt.seed is not None and ckpt.seed != entry.seed:
        return NotMeasured(NOT_EVALUATED, f"{entry.checkpoint}: trained with seed {ckpt.seed}, the manifest says {entry.seed}")
    try:
        check_benchmark_version(entry.checkpoint, ckpt.benchmark.get("version"), split)
    except ValueError as e:
        return NotMeasured(NOT_EVALUATED, str(e))
    return None


def measure(manifest: Manifest, entry: AgentEntry, split: Split, instruction: str, out_dir: str | Path,
            max_episodes: int | None = None, sample: int | None = None) -> Measured:
    """Evaluate (or reuse, module docstring) `entry` on the loaded `split` with `instruction`: its
    first `max_episodes` (None: all), or with `sample` the `spread_sample` of that many episodes
    without T / SCT (`max_episodes` then unused)."""
    name = split.name if sample is None else sample_run_name(split.name, sample)
    folder = run_folder(out_dir, entry, name, instruction)
    first = max_episodes if sample is None else None
    key = RunKey(entry.checkpoint, file_sha256(resolve_weight_path(entry.checkpoint)), entry.navigator,
                 instruction, str(manifest.data), split.name, file_sha256(split_paths(manifest.data, split.name)[0]),
                 first, manifest.robot, manifest.rrt_iterations, __version__, asdict(EvalConfig()), sample).key_of()
    marker = folder / KEY_FILE
    same = marker.is_file() and read_json(marker) == key
    trainer = Checkpoint.read(resolve_weight_path(entry.checkpoint)).trainer
    if same and _complete(folder):
        return read_measured(folder, trainer, split)
    mode = "resume" if same and (folder / RUN_FILE).is_file() else "overwrite"
    folder.mkdir(parents=True, exist_ok=True)
    write_json(marker, key, indent=2)
    navigator = None if entry.navigator == LOW_LEVEL_NAVIGATOR else entry.navigator

    def run(existing: str) -> None:
        evaluate_agent(None, entry.checkpoint, navigator, instruction, Path(manifest.data), split.name, manifest.workers,
                       folder, manifest.robot, first, "exact", sample is None, manifest.rrt_iterations, None, existing,
                       False, sample=sample)

    try:
        run(mode)
    except RunDirError:
        if mode != "resume":
            raise
        run("overwrite")   # same key, but the evaluator's identity changed (a new waypoint-vln): start over
    return read_measured(folder, trainer, split)


def _complete(folder: Path) -> bool:
    run = folder / RUN_FILE
    return run.is_file() and (folder / "summary.json").is_file() and (read_json(run) or {}).get("status") == "complete"


def read_measured(folder: str | Path, trainer: str = "", split: Split | None = None) -> Measured:
    """The numbers of a finished run directory (`Measured`) of a checkpoint by `trainer`; with the
    `split` it ran, also its failure breakdown."""
    folder = Path(folder)
    summary = read_json(folder / "summary.json")
    values = {k: summary.get(k) for k in SUMMARY_KEYS}
    records = read_episode_log(folder / EPISODES_FILE)
    distances = [float(w["r"]) for r in records for w in r.get("waypoints", [])]
    values["waypoint_distance"] = math.fsum(distances) / len(distances) if distances else None
    return Measured(values, trainer, None if split is None else failure_breakdown(records, split))


def measure_decisions(manifest: Manifest, entry: AgentEntry, split: Split, out_dir: str | Path,
                      max_episodes: int | None = None) -> dict[str, Measured]:
    """The fit check's decision quality of `entry` (`train.decisions`) on its sample of the loaded
    `split`: {instruction: Measured with the `DecisionQuality` fields}; computed once and kept in
    `<entry.key>/<decision run name>/decisions.json` with its key (checkpoint and split bytes,
    episodes, waypoint-vln version), reused while the key is the same. ValueError for an agent
    that is not a waypoint policy."""
    fit = manifest.fit
    episodes = fit.decision_sample_size(max_episodes)
    path = resolve_weight_path(entry.checkpoint)
    key = {"checkpoint": entry.checkpoint, "checkpoint_sha256": file_sha256(path), "data": str(manifest.data),
           "split": split.name, "split_sha256": file_sha256(split_paths(manifest.data, split.name)[0]),
           "episodes": episodes, "software": __version__, "instructions": list(DECISION_INSTRUCTIONS)}
    file = Path(out_dir) / entry.key / fit.decision_run_name(max_episodes) / DECISIONS_FILE
    ckpt = Checkpoint.read(path)
    kept = read_json(file) if file.is_file() else None
    if isinstance(kept, dict) and kept.get("key") == key:
        qualities = kept["qualities"]
    else:
        policy = load_policy(path)
        if not isinstance(policy, WaypointPolicy):
            raise ValueError(f"{entry.checkpoint}: decision quality needs a waypoint policy, not {policy.architecture}")
        ids = [e.episode_id for e in spread_sample(split.episodes, episodes)]
        experiment = {**ckpt.experiment, "model": ckpt.model_config}   # the envs render what the model reads
        measured = decision_quality(experiment, policy, manifest.data, split.name, ids)
        qualities = {instruction: {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(q).items()}
                     for instruction, q in measured.items()}
        write_json(file, {"key": key, "qualities": qualities}, indent=2)
    return {instruction: Measured(values, ckpt.trainer) for instruction, values in qualities.items()}


def manifest_splits(manifest: Manifest) -> list[str]:
    """Every split the manifest evaluates (its tables', its ablations' and its fit check's)."""
    fit = [manifest.fit.split, *([manifest.fit.decision_split] if manifest.fit.decision_episodes else [])] \
        if manifest.fit is not None else []
    return list(dict.fromkeys([*manifest.splits, *manifest.ablations.splits, *fit]))


def run_manifest(manifest: Manifest, splits: dict[str, Split], out_dir: str | Path, max_episodes: int | None = None,
                 report=lambda line: None) -> dict[tuple[str, str, str], Outcome]:
    """Every outcome of the manifest: {(entry.key, split, instruction): Outcome} for each agent
    entry on each split (instruction `given`), each ablation and the fit check (split
    `Fit.run_name(max_episodes)`: its sample, at most `max_episodes`); `splits` holds the loaded
    `manifest_splits` (`load_splits`). `report(line)` hears one line per evaluation (run, resumed
    or reused), per entry that cannot run and per evaluation that failed on bad input (a
    `ValueError` or `OSError`: recorded as `FAILED`; the other evaluations go on)."""
    outcomes: dict[tuple[str, str, str], Outcome] = {}
    ablated, fitted = manifest.ablated_entry(), manifest.fit_entry()
    for entry in manifest.agents:
        runs = [(s, GIVEN, None) for s in manifest.splits]
        if entry == ablated:
            runs += [(s, i, None) for s in manifest.ablations.splits for i in manifest.ablations.instructions]
        if entry == fitted:
            runs.append((manifest.fit.split, GIVEN, manifest.fit.sample_size(max_episodes)))
        for split, instruction, sample in runs:
            name = split if sample is None else sample_run_name(split, sample)
            problem = entry_problem(entry, splits[split])
            if problem is not None:
                report(f"{entry.key} {name}: {problem.status}: {problem.reason}")
                outcomes[(entry.key, name, instruction)] = problem
                continue
            folder = run_folder(out_dir, entry, name, instruction)
            report(f"{entry.key} {name} (instruction {instruction}) -> {folder}")
            try:
                outcomes[(entry.key, name, instruction)] = measure(manifest, entry, splits[split], instruction, out_dir,
                                                                   max_episodes, sample)
            except (ValueError, OSError) as e:   # bad input of this run: the others still run
                outcomes[(entry.key, name, instruction)] = NotMeasured(FAILED, " ".join(str(e).split()))
                report(f"{entry.key} {name} (instruction {instruction}): {FAILED}: {e}")
        if entry == fitted and manifest.fit.decision_episodes:
            outcomes.update(_decisions(manifest, entry, splits[manifest.fit.decision_split], out_dir, max_episodes, report))
    return outcomes


def _decisions(manifest: Manifest, entry: AgentEntry, split: Split, out_dir: str | Path, max_episodes: int | None,
               report) -> dict[tuple[str, str, str], Outcome]:
    """The fit check's decision-quality outcomes, {(entry.key, decision run name, instruction): Outcome}."""
    name = manifest.fit.decision_run_name(max_episodes)
    problem = entry_problem(entry, split)
    if problem is None:
        report(f"{entry.key} {name} (decision quality) -> {Path(out_dir) / entry.key / name}")
        try:
            return {(entry.key, name, i): m for i, m in measure_decisions(manifest, entry, split, out_dir, max_episodes).items()}
        except (ValueError, OSError) as e:   # bad input: the page says so
            problem = NotMeasured(FAILED, " ".join(str(e).split()))
    report(f"{entry.key} {name}: {problem.status}: {problem.reason}")
    return {(entry.key, name, i): problem for i in DECISION_INSTRUCTIONS}
