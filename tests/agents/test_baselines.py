"""Random and forward-only baselines."""

from __future__ import annotations

import math

import pytest
import worlds

from waypoint_vln.agents.base import Agent
from waypoint_vln.agents.baselines import ForwardOnlyAgent, RandomWaypointAgent
from waypoint_vln.agents.oracle import OracleLowLevelAgent, OracleWaypointAgent

EPISODES = [worlds.episode(i, "open", [0, 0, 0], [0, 0, -5]) for i in range(3)]


def actions(agent, episode, n=20):
    agent.reset(episode, None)
    return [agent.act({}) for _ in range(n)]


def test_random_agent_depends_only_on_seed_and_episode():
    a, b = RandomWaypointAgent(seed=1), RandomWaypointAgent(seed=1)
    forward = [actions(a, e) for e in EPISODES]
    backward = [actions(b, e) for e in reversed(EPISODES)][::-1]
    assert forward == backward
    assert actions(RandomWaypointAgent(seed=2), EPISODES[0]) != forward[0]
    for action in sum(forward, []):
        assert action.stop or (0.25 <= action.r <= 4.0 and -math.pi <= action.theta < math.pi)
    assert all(act.stop for act in actions(RandomWaypointAgent(stop_probability=1.0), EPISODES[0], 3))
    with pytest.raises(ValueError, match="stop_probability"):
        RandomWaypointAgent(stop_probability=2.0)


def test_forward_only_commands_total_distance_then_stops():
    agent = ForwardOnlyAgent(step=2.0, total_distance=9.25)
    got = actions(agent, EPISODES[0], 7)
    assert [round(a.r, 6) for a in got[:5]] == [2.0, 2.0, 2.0, 2.0, 1.25]
    assert all(a.theta == 0.0 for a in got[:5]) and got[5].stop and got[6].stop
    assert not actions(agent, EPISODES[1], 1)[0].stop  # reset starts over


def test_agents_satisfy_the_protocol():
    for agent in (RandomWaypointAgent(), ForwardOnlyAgent(), OracleWaypointAgent("cn"), OracleLowLevelAgent()):
        assert isinstance(agent, Agent)
