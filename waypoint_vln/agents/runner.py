"""Play episodes: the one loop every caller uses (the evaluator, IL collection, periodic evaluation).

`run_episodes(envs, episode_ids, actor)` plays every episode of `episode_ids` once on a few envs
(each plays the next id of the queue when its current episode ends, `reset(options={"episode_id":
...})`), asking one `Actor` for the actions of all active envs at every step, so a policy can be
batched across envs. The episodes played, and with seeded actors the actions, are a deterministic
function of the inputs. `AgentActor` plays `agents.base.Agent`s (one per env); learned policies
batch through `agents.policy.PolicyActor`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from waypoint_vln.task import spl


class Actor(Protocol):
    """Chooses the actions of several envs at once.

    `start(slot, env)` is called after `envs[slot].reset()` began an episode; `act(slots, envs,
    observations)` returns, for each active slot (in that order), `(action, payload)`: the action
    the env executes and what to keep of this step in `EpisodeResult.payload` (None for nothing).
    """

    def start(self, slot: int, env: Any) -> None: ...

    def act(self, slots: list[int], envs: list[Any], observations: list[dict]) -> list[tuple[Any, Any]]: ...


@dataclass
class EpisodeResult:
    """What an episode left behind: id, success (0/1), SPL, NE (m), TL (m), steps taken,
    whether it was cut by a step limit, the actor's per-step payloads and the env's trajectory."""

    episode_id: str
    success: float
    spl: float
    distance_to_goal: float
    path_length: float
    steps: int
    truncated: bool
    payload: list = field(default_factory=list)
    trajectory: Any = None


class AgentActor:
    """`Agent`s as an `Actor`: agent i plays slot i (reset with the env's episode, then `act`)."""

    def __init__(self, agents: Sequence[Any]):
        self.agents = list(agents)

    def start(self, slot: int, env: Any) -> None:
        self.agents[slot].reset(env.episode, env)

    def act(self, slots: list[int], envs: list[Any], observations: list[dict]) -> list[tuple[Any, Any]]:
        return [(self.agents[slot].act(obs), None) for slot, obs in zip(slots, observations, strict=True)]


def run_episodes(
    envs: Sequence[Any],
    episode_ids: Sequence,
    actor: Actor,
    *,
    max_steps: int | None = None,
    on_episode: Callable[[EpisodeResult], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    keep_payloads: bool = True,
) -> list[EpisodeResult]:
    """Play every episode of `episode_ids` once; returns their results in completion order.

    `max_steps` cuts an episode (counted as truncated) before the env's own limit. When
    `should_stop()` turns true the run is abandoned (unfinished episodes are dropped).
    `on_episode(result)` sees each result as it finishes, with its payload; with `keep_payloads`
    False only it does: the returned results carry an empty payload, so a caller that consumes
    each payload at once (IL collection writes it to a shard) does not hold every episode's
    steps in memory until the last one ends.
    """
    queue = list(episode_ids)[::-1]
    n = len(envs)
    obs: list[dict | None] = [None] * n
    start_distance = [0.0] * n
    payloads: list[list] = [[] for _ in range(n)]
    steps = [0] * n
    results: list[EpisodeResult] = []

    def start(i: int) -> None:
        if not queue:
            obs[i] = None
            return
        obs[i], info = envs[i].reset(options={"episode_id": queue.pop()})
        start_distance[i] = float(info["distance_to_goal"])
        payloads[i], steps[i] = [], 0
        actor.start(i, envs[i])

    for i in range(n):
        start(i)
    while any(o is not None for o in obs):
        if should_stop is not None and should_stop():
            break
        active = [i for i in range(n) if obs[i] is not None]
        choices = actor.act(active, [envs[i] for i in active], [obs[i] for i in active])
        for i, (action, payload) in zip(active, choices, strict=True):
            payloads[i].append(payload)
            obs[i], _, terminated, truncated, info = envs[i].step(action)
            steps[i] += 1
            cut = max_steps is not None and steps[i] >= max_steps
            if terminated or truncated or cut:
                trajectory = info["trajectory"]
                tl, success = float(trajectory.path_length), float(info["success"])
                result = EpisodeResult(
                    episode_id=str(info["episode_id"]), success=success, spl=spl(success, start_distance[i], tl),
                    distance_to_goal=float(info["distance_to_goal"]), path_length=tl, steps=steps[i],
                    truncated=not terminated, payload=payloads[i], trajectory=trajectory,
                )
                if on_episode is not None:
                    on_episode(result)
                results.append(result if keep_payloads else replace(result, payload=[]))
                start(i)
    return results
