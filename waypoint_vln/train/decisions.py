"""Decision quality: a waypoint policy's choice at every step of the expert's own trajectories.

The episodes are played by the expert alone (teacher forcing: IL collection with beta = 1, so
every step's observation is the one the expert's path leads to) and the policy, fed those
observations in order, proposes its deterministic action (`WaypointDistribution.mode`) at each
step; nothing it proposes is executed. Against the expert's label at the same step
(`il.WaypointObjective.label`, the waypoint of `agents.expert` in the model's action space):

- `frame_accuracy`: the Pano choice (12 frames or STOP) is the expert's, over all steps;
- `heading_within_30`: over the steps where both move, the policy's heading (frame * 30 deg +
  offset) lies within 30 degrees of the expert's (one frame spacing; a neighbouring frame with
  the right offset counts, which `frame_accuracy` does not);
- `first_heading_within_30`: the same over the first step of each episode only (where the
  instruction's first sub-instruction has to be grounded from a random start heading);
- `median_heading_error_deg`: the median of that heading error (degrees) over the moving steps;
- `stop_recall`: of the steps where the expert stops (the last of each episode, within
  `ExpertConfig.stop_distance` of the goal), the share where the policy stops too;
  `stop_precision`: of the steps where the policy stops, the share where the expert does.

Each decision is measured in the expert's state, so errors do not compound: the numbers say how
good each single choice is, not how often an episode succeeds (docs/metrics.md, "Decision
quality"). Instruction `padding` replaces every token by PAD, as the evaluator's ablation.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import torch
import yaml

from waypoint_vln.config import load_config
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.train.builders import make_envs
from waypoint_vln.train.config import ExperimentConfig
from waypoint_vln.train.il import (
    SequenceBatch,
    collect_round,
    encoder_fingerprint,
    load_sequences,
    stores_features,
)

DECISION_INSTRUCTIONS = ("given", "padding")
"""What the policy reads: the episode's instruction, or every token replaced by PAD."""
HEADING_TOLERANCE_DEG = 30.0
"""Heading error (degrees) within which a move counts as the expert's direction (one frame spacing)."""


@dataclass(frozen=True)
class DecisionQuality:
    """The module docstring's numbers (fractions in [0, 1], degrees) over `episodes` episodes and
    their `steps` expert steps (`moving_steps`: those where expert and policy both move)."""

    episodes: int
    steps: int
    moving_steps: int
    frame_accuracy: float
    heading_within_30: float
    first_heading_within_30: float
    median_heading_error_deg: float
    stop_recall: float
    stop_precision: float


def _fraction(hits: torch.Tensor, of: torch.Tensor) -> float:
    n = int(of.sum())
    return float((hits & of).sum()) / n if n else math.nan


def decision_quality(experiment: dict, policy: WaypointPolicy, data_dir: str | Path, split: str, episode_ids: list,
                     instructions: tuple[str, ...] = DECISION_INSTRUCTIONS) -> dict[str, DecisionQuality]:
    """{instruction: `DecisionQuality`} of `policy` on the expert's trajectories of `episode_ids`
    of `split` of the benchmark at `data_dir` (one collection, each of `instructions` scored on
    it), the envs built as in `experiment` (the config the policy was trained with: a
    checkpoint's `experiment` record). Deterministic for the same inputs."""
    unknown = [i for i in instructions if i not in DECISION_INSTRUCTIONS]
    if unknown:
        raise ValueError(f"decision quality: instruction {unknown[0]!r} is not one of {', '.join(DECISION_INSTRUCTIONS)}")
    if not episode_ids:
        raise ValueError(f"decision quality: no episodes of {split}")
    with tempfile.TemporaryDirectory(prefix="decisions-") as tmp:
        config_file = Path(tmp) / "experiment.yaml"
        config_file.write_text(yaml.safe_dump(experiment))
        cfg = load_config(ExperimentConfig, config_file, [f"data_dir={data_dir}", f"out_dir={tmp}", "il.mode=teacher_forcing",
                                                          "train.num_envs=1", "ppo.num_mini_batches=1"])
        envs = make_envs(cfg, split, 1)
        try:
            paths = collect_round(cfg, envs, policy, 0, Path(tmp), torch.device("cpu"), episode_ids=list(episode_ids))
        finally:
            for env in envs:
                env.close()
        batch = load_sequences(paths, encoder_fingerprint(policy) if stores_features(cfg) else None, "waypoint")
    return {instruction: _score(policy, batch, instruction) for instruction in instructions}


def _score(policy: WaypointPolicy, batch: SequenceBatch, instruction: str) -> DecisionQuality:
    obs = dict(batch.obs)
    if instruction == "padding":
        obs["instruction"] = torch.zeros_like(obs["instruction"])
    T, B = batch.valid.shape
    was_training = policy.training
    policy.eval()
    with torch.no_grad():
        out = policy.forward_sequence(obs, policy.initial_state(B, "cpu"), batch.masks)
    policy.train(was_training)
    valid, labels, predicted = batch.valid.reshape(-1), batch.labels, out.distribution.mode()
    moving = valid & ~labels.stop & ~predicted.stop
    error_deg = (torch.remainder(predicted.theta - labels.theta + math.pi, 2 * math.pi) - math.pi).abs() * 180.0 / math.pi
    within = error_deg <= HEADING_TOLERANCE_DEG
    first = torch.arange(T * B) < B   # time-major: the first B rows are step 0
    return DecisionQuality(
        episodes=B, steps=int(valid.sum()), moving_steps=int(moving.sum()),
        frame_accuracy=_fraction(out.distribution.pano_logits.argmax(-1) == labels.pano_index, valid),
        heading_within_30=_fraction(within, moving),
        first_heading_within_30=_fraction(within, moving & first),
        median_heading_error_deg=float(error_deg[moving].median()) if bool(moving.any()) else math.nan,
        stop_recall=_fraction(predicted.stop, valid & labels.stop),
        stop_precision=_fraction(labels.stop, valid & predicted.stop))
