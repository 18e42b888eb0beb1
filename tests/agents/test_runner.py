"""agents.runner.run_episodes: the payloads a caller keeps."""

from waypoint_vln.agents.runner import run_episodes


class _Trajectory:
    path_length = 1.0


class _CountdownEnv:
    """An episode of `episode_id` steps: it ends by itself after that many actions."""

    def reset(self, options):
        self.episode_id, self.left = options["episode_id"], options["episode_id"]
        return {}, {"distance_to_goal": 2.0}

    def step(self, action):
        self.left -= 1
        info = {"trajectory": _Trajectory(), "success": 1.0, "episode_id": self.episode_id, "distance_to_goal": 0.0}
        return {}, 0.0, self.left == 0, False, info


class _StepActor:
    def start(self, slot, env):
        pass

    def act(self, slots, envs, observations):
        return [(None, (slot, env.left)) for slot, env in zip(slots, envs, strict=True)]


def test_payloads_are_kept_or_only_handed_to_on_episode():
    kept = run_episodes([_CountdownEnv(), _CountdownEnv()], [3, 1, 2], _StepActor())
    assert sorted((r.episode_id, len(r.payload)) for r in kept) == [("1", 1), ("2", 2), ("3", 3)]

    seen = []
    dropped = run_episodes([_CountdownEnv(), _CountdownEnv()], [3, 1, 2], _StepActor(),
                           on_episode=lambda r: seen.append(len(r.payload)), keep_payloads=False)
    assert sorted(seen) == [1, 2, 3]
    assert [r.payload for r in dropped] == [[], [], []]
    assert [(r.episode_id, r.steps) for r in dropped] == [(r.episode_id, r.steps) for r in kept]
