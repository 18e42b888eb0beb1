"""Run any agent over a split and write a run directory of per-episode records and summaries.

`evaluate(agent_factory, split, out_dir, config, workers)` runs every episode exactly once (or a
selection, `select_episodes`: the first K, or given ids such as `spread_sample`'s) with
`workers` processes. Each worker builds one agent (`agent_factory()`, a picklable callable) and one
env (`WaypointNavEnv` with `config.navigator` for "waypoint" agents, `LowLevelNavEnv` for
"lowlevel" ones; rendering off for agents with `needs_observations = False`); an episode's result depends only on the episode, so 1 and N workers give
identical files (deterministic agents reseed per episode or carry no state across episodes).

Run directory:
- `episodes.jsonl`: one JSON object per episode in split order: episode_id, scene_id, instruction,
  geodesic_distance (the episode's start-to-goal metres, None without a goal),
  the trajectory record (positions, headings, actions, waypoints, commands, stopped, collisions)
  and `metrics` (docs/metrics.md).
- `summary.json`: mean of every metric over the episodes (VLN-CE `stats_*.json` style, flat) plus
  `num_episodes`, `success_distance` (the success radius in metres the run scored with) and
  `trace` (the pose trace of the position metrics, `EvalConfig.trace`);
  `summary.md`: the same as a markdown table; `run.json`: what was run.
- `predictions.json`: VLN-CE leaderboard format {episode_id: [{"position", "heading", "stop"}]},
  one entry per pose of the run's trace from the start state (with the step trace one per
  waypoint or low-level action, as VLN-CE's inference writes it); `stop` is true on the last entry
  of an episode that called STOP.

The position metrics (TL, NE, oracle NE, OS, SPL, nDTW, SDTW) are computed from the poses of
`EvalConfig.trace` (`env.records.TRACES`): "step" (default) or "dense"; `episodes.jsonl` keeps
every recorded pose and the step trace's indices (`step_poses`), so either can be recomputed.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import multiprocessing
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from waypoint_vln.agents.base import needs_observations
from waypoint_vln.agents.baselines import ForwardOnlyAgent, RandomWaypointAgent
from waypoint_vln.agents.oracle import OracleLowLevelAgent, OracleWaypointAgent
from waypoint_vln.agents.runner import AgentActor, run_episodes
from waypoint_vln.data.episodes import Split
from waypoint_vln.data.placement import unrunnable_episodes
from waypoint_vln.env.base import EVAL_ALLOW_SLIDING, EnvConfig
from waypoint_vln.env.lowlevel_env import LowLevelNavEnv
from waypoint_vln.env.records import DEFAULT_TRACE, TRACES, Trajectory
from waypoint_vln.env.waypoint_env import WaypointNavEnv
from waypoint_vln.eval.metrics import DTW_METHODS, episode_metrics, path_length
from waypoint_vln.eval.motion_model import MotionModel, execution_time
from waypoint_vln.eval.run_dir import RUN_FILE, EpisodeLog, claim_run_dir, run_identity
from waypoint_vln.eval.sct import RRTStarConfig, minimal_time, sct, spread_shared_plans
from waypoint_vln.fileio import DataFileError, atomic_write_text, read_json, write_json
from waypoint_vln.progress import ProgressBar
from waypoint_vln.task import SUCCESS_DISTANCE

METRICS = (
    ("path_length", "TL", "m"),
    ("distance_to_goal", "NE", "m"),
    ("oracle_distance_to_goal", "oracle NE", "m"),
    ("oracle_success", "OS", "fraction"),
    ("success", "SR", "fraction"),
    ("spl", "SPL", "fraction"),
    ("ndtw", "nDTW", "fraction"),
    ("sdtw", "SDTW", "fraction"),
    ("eet", "EET", "s"),
    ("minimal_time", "T (RRT*)", "s"),
    ("sct", "SCT", "fraction"),
    ("steps_taken", "steps", "agent steps"),
    ("collisions", "collisions", "motions"),
)
"""(key, short name, unit) of every per-episode metric, in table order."""


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """How episodes are run and scored (part of run.json)."""

    navigator: str = "cn"
    """Navigator of the waypoint env: "cn" (continuous) or "dn" (discrete); unused for low-level agents."""
    allow_sliding: bool = EVAL_ALLOW_SLIDING
    """Slide along obstacles (default: on, as VLN-CE evaluates; `env.base.EVAL_ALLOW_SLIDING`)."""
    rgb_size: int = EnvConfig.rgb_size
    """Side of each RGB frame (pixels; default: `EnvConfig`'s, 48); must match what a learned
    agent was trained with."""
    depth_size: int = EnvConfig.depth_size
    """Side of each depth frame (pixels; default: `EnvConfig`'s, 48)."""
    max_waypoint_steps: int = EnvConfig.max_waypoint_steps
    """Waypoint steps per episode before truncation (default: `EnvConfig`'s, 200)."""
    max_lowlevel_steps: int = EnvConfig.max_lowlevel_steps
    """Low-level actions per episode before truncation (default: `EnvConfig`'s, 500)."""
    success_distance: float = SUCCESS_DISTANCE
    """Success radius (metres; default `waypoint_vln.task.SUCCESS_DISTANCE`, VLN-CE's 3.0). The env's
    success, SR / SPL / SDTW, nDTW's normaliser and the RRT* goal region all use it; `summary.json`
    records it as `success_distance`."""
    dtw_method: str = "exact"
    """nDTW: "exact" DTW or VLN-CE's "fastdtw" approximation."""
    trace: str = DEFAULT_TRACE
    """Poses the position metrics and `predictions.json` use (`env.records.TRACES`): "step"
    (default: one per waypoint with CN, one per low-level action with DN / low-level agents, as
    VLN-CE's measures update once per step) or "dense" (also the poses along CN translations, at
    most 0.25 m apart, and after CN rotations)."""
    robot: str = "locobot-movebase"
    """Motion model for EET and SCT: a built-in profile name or a YAML profile path."""
    compute_sct: bool = True
    """Run RRT* for T and SCT (cached per episode and motion model)."""
    rrt_iterations: int = RRTStarConfig.iterations
    """RRT* iterations per episode."""

    def validate(self) -> None:
        if self.navigator not in ("cn", "dn"):
            raise ValueError(f"EvalConfig.navigator: expected 'cn' or 'dn', got {self.navigator!r}")
        if self.trace not in TRACES:
            raise ValueError(f"EvalConfig.trace: expected one of {TRACES}, got {self.trace!r}")
        if self.dtw_method not in DTW_METHODS:
            raise ValueError(f"EvalConfig.dtw_method: expected one of {DTW_METHODS}, got {self.dtw_method!r}")
        if not self.success_distance > 0:
            raise ValueError(f"EvalConfig.success_distance: must be > 0 metres, got {self.success_distance!r}")


# ---------------------------------------------------------------- built-in agents


BUILTIN_AGENTS = ("oracle-cn", "oracle-dn", "oracle-lowlevel", "random", "forward")


def builtin_agent(name: str, seed: int = 0) -> tuple[Callable[[], Any], str]:
    """(picklable agent factory, navigator) of a built-in agent name (see BUILTIN_AGENTS)."""
    table = {
        "oracle-cn": (functools.partial(OracleWaypointAgent, "cn"), "cn"),
        "oracle-dn": (functools.partial(OracleWaypointAgent, "dn"), "dn"),
        "oracle-lowlevel": (OracleLowLevelAgent, "cn"),
        "random": (functools.partial(RandomWaypointAgent, seed=seed), "cn"),
        "forward": (ForwardOnlyAgent, "cn"),
    }
    if name not in table:
        raise ValueError(f"unknown agent {name!r}: expected one of {', '.join(BUILTIN_AGENTS)}")
    return table[name]


# ---------------------------------------------------------------- one episode


class _EpisodeRunner:
    """One worker's agent, env, motion model and ground truth."""

    def __init__(self, agent_factory, episodes, scenes_dir, ground_truth, config: EvalConfig, sct_cache,
                 benchmark_version: str | None):
        self.agent = agent_factory()
        self.actor = AgentActor([self.agent])
        self.episodes = {str(e.episode_id): e for e in episodes}
        self.ground_truth = ground_truth
        self.config = config
        self.model = MotionModel.load(config.robot)
        self.rrt = RRTStarConfig(iterations=config.rrt_iterations, success_distance=config.success_distance)
        self.sct_cache = sct_cache
        self.benchmark_version = benchmark_version
        env_config = EnvConfig(
            navigator=config.navigator, allow_sliding=config.allow_sliding, rgb_size=config.rgb_size,
            depth_size=config.depth_size, max_waypoint_steps=config.max_waypoint_steps,
            max_lowlevel_steps=config.max_lowlevel_steps, success_distance=config.success_distance,
            render=needs_observations(self.agent), render_frames=getattr(self.agent, "render_frames", "all"),
        )
        if self.agent.action_space == "waypoint":
            env_class = WaypointNavEnv
        elif self.agent.action_space == "lowlevel":
            env_class = LowLevelNavEnv
        else:
            raise ValueError(f"agent {type(self.agent).__name__}: action_space must be 'waypoint' or 'lowlevel', got {self.agent.action_space!r}")
        self.env = env_class(env_config, episodes, scenes_dir=scenes_dir)

    def run(self, episode_id: str) -> dict:
        episode = self.episodes[episode_id]
        (played,) = run_episodes([self.env], [episode.episode_id], self.actor)
        trajectory, steps = played.trajectory, played.steps
        record = {"episode_id": episode.episode_id, "scene_id": episode.scene_id,
                  "instruction": episode.instruction.instruction_text,
                  "geodesic_distance": episode.info.get("geodesic_distance"), **trajectory.to_dict()}
        record["metrics"] = self._metrics(episode, trajectory, steps)
        return record

    def _metrics(self, episode, trajectory, steps: int) -> dict:
        eet = execution_time(trajectory.commands, self.model, low_level_actions=bool(trajectory.actions))
        positions = trajectory.trace_positions(self.config.trace)
        metrics: dict[str, float | None] = {key: None for key, _, _ in METRICS}
        metrics.update(path_length=path_length(positions), eet=eet, steps_taken=float(steps),
                       collisions=float(trajectory.collisions))
        goal = episode.goal_position
        if goal is None:  # test split: no goal, no success-based metrics
            return _finite_or_none(metrics)
        sim = self.env.sim
        distances = np.array([sim.geodesic_distance(p, goal) for p in positions])
        truth = self.ground_truth.get(str(episode.episode_id))
        reference = truth.locations if truth is not None else episode.reference_path
        metrics.update(episode_metrics(positions, distances, trajectory.stopped, float(distances[0]),
                                       reference, self.config.success_distance, self.config.dtw_method))
        if self.config.compute_sct:
            t = minimal_time(sim, episode, self.model, self.rrt, self.sct_cache, self.benchmark_version)
            metrics["minimal_time"] = t if math.isfinite(t) else None
            metrics["sct"] = sct(metrics["success"], eet, t)
        return _finite_or_none(metrics)


def _finite_or_none(metrics: dict) -> dict:
    return {k: (None if v is None or not math.isfinite(v) else float(v)) for k, v in metrics.items()}


_RUNNER: _EpisodeRunner | None = None
_SETUP_ERROR: Exception | None = None


def _init_worker(*args) -> None:
    # A failing pool initializer makes multiprocessing respawn workers forever; keep the error
    # and raise it from the first task instead, so the evaluation stops with its message.
    global _RUNNER, _SETUP_ERROR
    try:
        _RUNNER = _EpisodeRunner(*args)
    except Exception as e:  # noqa: BLE001 - re-raised in _run_in_worker
        _SETUP_ERROR = e


def _run_in_worker(episode_id: str) -> dict:
    if _SETUP_ERROR is not None:
        raise RuntimeError(f"evaluator worker setup failed: {type(_SETUP_ERROR).__name__}: {_SETUP_ERROR}") from _SETUP_ERROR
    return _run_episode(_RUNNER, episode_id)


def _run_episode(runner: _EpisodeRunner, episode_id: str) -> dict:
    """The episode's record, or {"episode_id", "skipped": why} when its data make it fail
    (`ValueError`: e.g. a start the simulator cannot place); other errors stop the run."""
    try:
        return runner.run(episode_id)
    except ValueError as e:
        return {"episode_id": episode_id, "skipped": f"{type(e).__name__}: {e}"}


# ---------------------------------------------------------------- a whole split


def summarize(records: Sequence[dict]) -> dict:
    """Mean of every metric over the episodes where it is defined, plus `num_episodes`."""
    summary: dict[str, float | int | None] = {}
    for key, _, _ in METRICS:
        values = [r["metrics"][key] for r in records if r["metrics"].get(key) is not None]
        summary[key] = float(np.mean(values)) if values else None
    summary["num_episodes"] = len(records)
    return summary


def predictions(records: Sequence[dict], trace: str = DEFAULT_TRACE) -> dict:
    """VLN-CE leaderboard predictions of the run: the poses of `trace` (see module docstring)."""
    out = {}
    for r in records:
        indices = Trajectory.from_dict(r).trace_indices(trace)
        out[str(r["episode_id"])] = [
            {"position": r["positions"][i], "heading": r["headings"][i], "stop": bool(r["stopped"] and k == len(indices) - 1)}
            for k, i in enumerate(indices)
        ]
    return out


def format_metric(value, unit: str) -> str:
    """A metric as tables show it: fractions in % (1 decimal), other units with 2 decimals, None as '-'."""
    if value is None:
        return "-"
    return f"{100 * value:.1f}" if unit == "fraction" else f"{value:.2f}"


def markdown_table(summaries: dict[str, dict]) -> str:
    """Markdown table with one column per run (fractions shown as percentages)."""
    names = list(summaries)
    lines = ["| metric | unit | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for key, short, unit in METRICS:
        shown_unit = "%" if unit == "fraction" else unit
        lines.append(f"| {short} | {shown_unit} | " + " | ".join(format_metric(s.get(key), unit) for s in summaries.values()) + " |")
    lines.append("| episodes | | " + " | ".join(str(s.get("num_episodes", "-")) for s in summaries.values()) + " |")
    lines.append("| success radius | m | " + " | ".join(format_metric(s.get("success_distance"), "m") for s in summaries.values()) + " |")
    lines.append("| pose trace | | " + " | ".join(str(s.get("trace") or "-") for s in summaries.values()) + " |")
    if any(s.get("num_skipped") for s in summaries.values()):
        lines.append("| skipped episodes | | " + " | ".join(str(s.get("num_skipped", "-")) for s in summaries.values()) + " |")
    return "\n".join(lines) + "\n"


def compare_runs(run_dirs: Sequence[str | Path]) -> str:
    """Side-by-side markdown table of the `summary.json` of several run directories."""
    summaries = {}
    for run_dir in run_dirs:
        path = Path(run_dir) / "summary.json"
        if not path.exists():
            raise FileNotFoundError(f"{path}: not a run directory (no summary.json); run `waypoint-vln eval --out {run_dir}` first")
        name = Path(run_dir).name or str(run_dir)
        while name in summaries:  # two runs with the same folder name: fall back to longer labels
            name = f"{name} ({len(summaries) + 1})"
        summaries[name] = _summary_of(path)
    return markdown_table(summaries)


def _summary_of(path: Path) -> dict:
    """A run's `summary.json`; `DataFileError` naming the file and key when it is not one."""
    summary = read_json(path)
    if not isinstance(summary, dict):
        raise DataFileError(f"{path}: not a run summary (expected a JSON object of metrics)")
    for key, _, _ in METRICS:
        value = summary.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise DataFileError(f"{path}: field {key!r}: expected a number or null, got {value!r}")
    return summary


def read_records(run_dir: str | Path) -> list[dict]:
    """The per-episode records of a run directory (`episodes.jsonl`)."""
    path = Path(run_dir) / "episodes.jsonl"
    if not path.exists():
        raise FileNotFoundError(f"{path}: not a run directory (no episodes.jsonl)")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def check_benchmark_version(checkpoint: str | Path, trained_version: str | None, split: Split) -> None:
    """Refuse (`ValueError`, one line) to score a model trained on benchmark version
    `trained_version` on `split` when the split carries another version. An unknown version
    (None: data without one such as real R2R-CE, or a checkpoint written before versions were
    recorded) conflicts with nothing."""
    data_version = split.benchmark_version
    if trained_version is not None and data_version is not None and trained_version != data_version:
        raise ValueError(f"{checkpoint}: trained on benchmark version {trained_version}, but split {split.name} "
                         f"in {split.scenes_dir.parent} is version {data_version}; evaluate on data generated by the "
                         "same version, or pass --allow-benchmark-mismatch")


def select_episodes(split: Split, max_episodes: int | None = None,
                    episode_ids: Sequence[str | int] | None = None) -> list:
    """The episodes of `split` an evaluation runs, in split order: all, the first `max_episodes`,
    or those whose id is in `episode_ids` (compared as strings). ValueError for both selections
    at once or an id the split lacks."""
    if episode_ids is None:
        return list(split.episodes[:max_episodes] if max_episodes is not None else split.episodes)
    if max_episodes is not None:
        raise ValueError("select episodes by max_episodes or by episode_ids, not both")
    wanted = {str(i) for i in episode_ids}
    chosen = [e for e in split.episodes if str(e.episode_id) in wanted]
    missing = sorted(wanted - {str(e.episode_id) for e in chosen})
    if missing:
        raise ValueError(f"split {split.name}: no episode {missing[0]}"
                         + (f" (nor {len(missing) - 1} other ids asked for)" if len(missing) > 1 else ""))
    return chosen


def _nothing_to_score(split_name: str, skipped: dict[str, str]) -> ValueError:
    episode_id, reason = next(iter(skipped.items()))
    return ValueError(f"split {split_name}: no episode could be evaluated; all {len(skipped)} were skipped "
                      f"(episode {episode_id}: {reason})")


def evaluate(
    agent_factory: Callable[[], Any],
    split,
    out_dir: str | Path,
    config: EvalConfig = EvalConfig(),
    workers: int = 1,
    max_episodes: int | None = None,
    sct_cache: str | Path | None = None,
    progress: bool = True,
    description: str = "",
    existing: str = "new",
    episode_ids: Sequence[str | int] | None = None,
) -> dict:
    """Evaluate the agent built by `agent_factory` on `split` (a `data.episodes.Split`).

    workers: processes (1 = in this process); max_episodes: the first K episodes of the split;
    episode_ids: only these episodes (`select_episodes`; e.g. `spread_sample`'s), not with
    max_episodes; sct_cache: folder of cached RRT* times (default `out_dir/sct_cache`); existing: what to do
    with an earlier run in `out_dir` ("new": refuse a non-empty folder, "overwrite", "resume":
    `eval.run_dir`). Episodes that cannot run on their scene (`data.placement`) or fail on their
    data are skipped: `summary["skipped"]` maps their ids to the reason. Writes the run directory
    (module docstring) and returns the summary dict; finished episodes are logged as they finish.
    """
    config.validate()
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    episodes = select_episodes(split, max_episodes, episode_ids)
    if not episodes:
        raise ValueError(f"split {split.name}: no episodes to evaluate")
    ids = [str(e.episode_id) for e in episodes]
    if len(set(ids)) != len(ids):
        raise ValueError(f"split {split.name}: duplicate episode ids; each episode must be evaluated exactly once")
    out_dir = Path(out_dir)
    sct_cache = Path(sct_cache) if sct_cache is not None else out_dir / "sct_cache"
    skipped: dict[str, str] = {}
    for problem in unrunnable_episodes(dataclasses.replace(split, episodes=episodes)):
        key = str(problem.episode_id)
        skipped[key] = f"{skipped[key]}; " if key in skipped else ""
        skipped[key] += f"{problem.field}: {problem.problem}"
    if len(skipped) == len(ids):
        raise _nothing_to_score(split.name, skipped)
    identity = run_identity(split.name, description, dataclasses.asdict(config), ids)
    records = claim_run_dir(out_dir, existing, identity)
    todo = [e for e in episodes if str(e.episode_id) not in records and str(e.episode_id) not in skipped]
    todo_ids = [str(e.episode_id) for e in todo]
    started = time.perf_counter()
    with ProgressBar(len(ids), description or f"eval {split.name}", progress, len(ids) - len(todo)) as bar, \
            EpisodeLog(out_dir) as log:
        def finished(result: dict) -> None:
            key = str(result["episode_id"])
            if "skipped" in result:
                skipped[key] = result["skipped"]
            else:
                records[key] = result
                log.append(result)
            bar.advance()

        if todo and workers == 1:
            runner = _EpisodeRunner(agent_factory, todo, split.scenes_dir, split.ground_truth, config, sct_cache,
                                    split.benchmark_version)
            for episode_id in todo_ids:
                finished(_run_episode(runner, episode_id))
        elif todo:
            init_args = (agent_factory, todo, split.scenes_dir, split.ground_truth, config, sct_cache,
                         split.benchmark_version)
            context = multiprocessing.get_context("forkserver")
            with context.Pool(min(workers, len(todo)), initializer=_init_worker, initargs=init_args) as pool:
                # episodes sharing a T (one path's instructions) apart, so one worker plans it, the next reuses it
                for result in pool.imap_unordered(_run_in_worker, [str(e.episode_id) for e in spread_shared_plans(todo)]):
                    finished(result)
    seconds = time.perf_counter() - started
    ordered = [records[i] for i in ids if i in records]
    if not ordered:
        raise _nothing_to_score(split.name, skipped)
    summary = {**summarize(ordered), "success_distance": config.success_distance, "trace": config.trace,
               "num_skipped": len(skipped), "skipped": {i: skipped[i] for i in ids if i in skipped}}
    atomic_write_text(out_dir / "episodes.jsonl", "".join(json.dumps(r) + "\n" for r in ordered))
    write_json(out_dir / "summary.json", summary, indent=2)
    atomic_write_text(out_dir / "summary.md", markdown_table({out_dir.name or "run": summary}))
    write_json(out_dir / "predictions.json", predictions(ordered, config.trace))
    write_json(out_dir / RUN_FILE, {**identity, "status": "complete", "workers": workers, "seconds": seconds}, indent=2)
    return summary
