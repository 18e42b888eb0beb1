"""The one interface every acting thing implements (learned policy, experts, oracles, baselines)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

if TYPE_CHECKING:
    from waypoint_vln.data.episodes import Episode
    from waypoint_vln.env.actions import WaypointAction


@runtime_checkable
class Agent(Protocol):
    """An agent acting in `WaypointNavEnv` ("waypoint") or `LowLevelNavEnv` ("lowlevel").

    `reset(episode, env)` is called after `env.reset()` and before the first `act`. Learned agents
    must not read privileged state (`env.sim`, `env.episode` goals) from `env`; oracles may.
    `act(observations)` returns a `WaypointAction` (waypoint agents) or a low-level action id
    0..3 (low-level agents) for the observation dict returned by the env's last reset/step.
    """

    action_space: Literal["waypoint", "lowlevel"]

    def reset(self, episode: Episode, env: Any) -> None: ...

    def act(self, observations: dict) -> WaypointAction | int: ...
