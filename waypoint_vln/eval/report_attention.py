"""The two cross-modal attentions of a trained waypoint policy at each waypoint step, for the
episode pages (Krantz et al., ICCV 2021: instruction attention, then pano attention over the 12
frames), recorded by replaying the episodes at report time.

`record_attention(agent_factory, split, episode_ids, eval_config, scratch_dir)` evaluates the
episodes again, in this process, with the same agent and `EvalConfig` the run used (RRT* off),
and keeps the weights the policy's `instruction_attention` and `pano_attention` modules return
for every action (forward hooks; the model is not changed). Evaluation takes the mode of every
distribution and the simulator is deterministic, so the replay takes the run's actions; an
episode whose replayed waypoints differ from the run's gets no attention. Nothing is recorded
while the run itself is evaluated, so evaluation costs the same with or without it.

Result per episode: {"tokens": instruction words (the vocabulary's, padding dropped),
"steps": [{"instruction": weight per token, "pano": weight per frame 0..11}, one per waypoint]};
each step's weights sum to 1.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from waypoint_vln.data.vocab import PAD_INDEX
from waypoint_vln.eval.evaluator import EvalConfig, evaluate, read_records


class AttentionUnavailable(ValueError):
    """The agent has no attention to record (not a trained waypoint policy)."""


class _AttentionRecorder:
    """An agent wrapper: passes `reset` / `act` through and keeps, per act, the weights of the
    policy's instruction and pano attention (batch of one)."""

    def __init__(self, agent: Any):
        policy = getattr(agent, "policy", None)
        if policy is None or not all(hasattr(policy, m) for m in ("instruction_attention", "pano_attention")):
            raise AttentionUnavailable(f"agent {type(agent).__name__} has no attention to record; "
                                       "attention needs a trained waypoint policy (eval --checkpoint)")
        self.agent = agent
        self.action_space = agent.action_space
        self.needs_observations = True
        self.steps: dict[str, list[dict]] = {}
        self._episode: str | None = None
        self._weights: dict[str, list[float]] = {}
        policy.instruction_attention.register_forward_hook(self._hook("instruction"))
        policy.pano_attention.register_forward_hook(self._hook("pano"))

    def _hook(self, key: str) -> Callable:
        def keep(module, inputs, output) -> None:
            self._weights[key] = [float(w) for w in output[1].reshape(-1).detach().cpu()]
        return keep

    def reset(self, episode: Any, env: Any) -> None:
        self._episode = str(episode.episode_id)
        self.steps[self._episode] = []
        self.agent.reset(episode, env)

    def act(self, observations: dict):
        self._weights = {}
        action = self.agent.act(observations)
        self.steps[self._episode].append(dict(self._weights))
        return action


def _same_waypoints(a: Sequence[dict], b: Sequence[dict]) -> bool:
    return len(a) == len(b) and all(math.isclose(x["r"], y["r"], abs_tol=1e-6) and math.isclose(x["theta"], y["theta"], abs_tol=1e-6)
                                    for x, y in zip(a, b, strict=True))


def record_attention(agent_factory: Callable[[], Any], split, records: Sequence[dict], eval_config: dict,
                     scratch_dir: str | Path) -> dict[str, dict]:
    """Attention of the episodes of `records` (the run's records; module docstring), replayed on
    `split` with the run's `eval_config` (run.json's `config`); `scratch_dir` holds the replay's
    run directory and is removed afterwards."""
    recorder = _AttentionRecorder(agent_factory())
    wanted = {str(r["episode_id"]): r for r in records}
    episodes = [e for e in split.episodes if str(e.episode_id) in wanted]
    if not episodes:
        return {}
    known = {f.name for f in dataclasses.fields(EvalConfig)}
    config = dataclasses.replace(EvalConfig(**{k: v for k, v in eval_config.items() if k in known}), compute_sct=False)
    scratch_dir = Path(scratch_dir)
    try:
        evaluate(lambda: recorder, dataclasses.replace(split, episodes=episodes), scratch_dir, config, workers=1,
                 progress=False, description="attention replay", existing="overwrite")
        replayed = {str(r["episode_id"]): r for r in read_records(scratch_dir)}
    finally:
        shutil.rmtree(scratch_dir, ignore_errors=True)
    out = {}
    for episode in episodes:
        key = str(episode.episode_id)
        original, again = wanted[key], replayed.get(key)
        if again is None or not _same_waypoints(original.get("waypoints", []), again.get("waypoints", [])):
            continue
        tokens = list(episode.instruction.instruction_tokens)
        kept = [i for i, t in enumerate(tokens) if t != PAD_INDEX]
        steps = []
        for weights in recorder.steps[key][: len(original["waypoints"])]:
            instruction = weights.get("instruction", [])
            # the encoder's states run to the last real token (padding at the end is not encoded)
            steps.append({"instruction": [round(instruction[i], 5) for i in kept] if kept and len(instruction) > kept[-1] else None,
                          "pano": [round(w, 5) for w in weights.get("pano", [])] or None})
        out[key] = {"tokens": [split.vocab.words[tokens[i]] if tokens[i] < len(split.vocab.words) else "<unk>" for i in kept],
                    "steps": steps}
    return out
