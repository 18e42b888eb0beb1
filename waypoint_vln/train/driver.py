"""Run chosen episodes on a few in-process envs with the policy batched across them.

Used by IL data collection (the expert / policy mixture) and by the trainers' periodic
evaluation (mode of every distribution). Each env plays the next episode of the queue when its
current one ends (`reset(options={"episode_id": ...})`), so the episodes played, and with a
seeded generator the actions, are a deterministic function of the inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import torch

from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.env.vector import stack_observations
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.task import spl
from waypoint_vln.train.actor_critic import env_actions, observations_to_tensors


@dataclass
class EpisodeResult:
    """What an episode left behind: its id, success, SPL, NE, steps and per-step payloads."""

    episode_id: str
    success: float
    spl: float
    distance_to_goal: float
    path_length: float
    steps: int
    truncated: bool
    payload: list = field(default_factory=list)


Decide = Callable[[int, object, dict, WaypointAction | None], tuple[WaypointAction, object]]
"""decide(slot, env, obs, policy_action) -> (action to execute, per-step payload to keep)."""


def drive(
    envs: Sequence,
    episode_ids: Sequence,
    policy: WaypointPolicy | None,
    decide: Decide,
    *,
    deterministic: bool = False,
    generator: torch.Generator | None = None,
    max_steps: int | None = None,
    device: torch.device | str = "cpu",
    on_episode: Callable[[EpisodeResult], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[EpisodeResult]:
    """Play every episode of `episode_ids` once; returns their results in completion order.

    With a `policy`, each step first runs it on the active envs (recurrent state per env,
    reset at each episode start) and passes its action to `decide`; without, `decide` gets None.
    `max_steps` cuts an episode (counted as truncated) before the env's own limit. When
    `should_stop()` turns true the run is abandoned (unfinished episodes are dropped).
    """
    queue = list(episode_ids)[::-1]
    n = len(envs)
    obs: list[dict | None] = [None] * n
    start_distance = [0.0] * n
    payloads: list[list] = [[] for _ in range(n)]
    steps = [0] * n
    rnn = policy.initial_state(n, device) if policy is not None else None
    masks = torch.zeros(n, device=device)
    results: list[EpisodeResult] = []

    def start(i: int) -> None:
        if not queue:
            obs[i] = None
            return
        obs[i], info = envs[i].reset(options={"episode_id": queue.pop()})
        start_distance[i] = float(info["distance_to_goal"])
        payloads[i], steps[i] = [], 0
        masks[i] = 0.0

    for i in range(n):
        start(i)
    while any(o is not None for o in obs):
        if should_stop is not None and should_stop():
            break
        active = [i for i in range(n) if obs[i] is not None]
        proposals: list[WaypointAction | None] = [None] * n
        if policy is not None:
            batch = observations_to_tensors(stack_observations([obs[i] for i in active]), device)
            with torch.no_grad():
                action, _, _, new_rnn = policy.act(batch, rnn[active], masks[active], deterministic, generator)
            rnn[active] = new_rnn
            for i, a in zip(active, env_actions(action), strict=True):
                proposals[i] = a
        for i in active:
            action, payload = decide(i, envs[i], obs[i], proposals[i])
            payloads[i].append(payload)
            obs[i], _, terminated, truncated, info = envs[i].step(action)
            masks[i] = 1.0
            steps[i] += 1
            cut = max_steps is not None and steps[i] >= max_steps
            if terminated or truncated or cut:
                tl = float(info["trajectory"].path_length)
                d0 = start_distance[i]
                success = float(info["success"])
                result = EpisodeResult(
                    episode_id=str(info["episode_id"]), success=success,
                    spl=spl(success, d0, tl),
                    distance_to_goal=float(info["distance_to_goal"]), path_length=tl, steps=steps[i],
                    truncated=not terminated, payload=payloads[i],
                )
                results.append(result)
                if on_episode is not None:
                    on_episode(result)
                start(i)
    return results


def evaluate_policy(policy: WaypointPolicy, envs: Sequence, episode_ids: Sequence,
                    device: torch.device | str = "cpu") -> dict[str, float]:
    """Mean success (SR), SPL, NE (m), TL (m) and steps of the policy's mode on `episode_ids`."""
    was_training = policy.training
    policy.eval()
    try:
        results = drive(envs, episode_ids, policy, lambda i, env, o, a: (a, None), deterministic=True, device=device)
    finally:
        policy.train(was_training)
    n = max(len(results), 1)
    return {
        "success": sum(r.success for r in results) / n,
        "spl": sum(r.spl for r in results) / n,
        "distance_to_goal": sum(r.distance_to_goal for r in results) / n,
        "path_length": sum(r.path_length for r in results) / n,
        "steps": sum(r.steps for r in results) / n,
        "episodes": float(len(results)),
    }
