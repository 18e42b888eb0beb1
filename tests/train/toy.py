"""A toy corridor task and a tiny recurrent actor-critic for trainer tests (no simulator, no model).

The goal is always straight ahead: actions are 0 STOP, 1 forward 1 m, 2 back 1 m; reward is the
decrease in distance to the goal, +2.5 for STOP within 1 m, -0.05 slack per step (the paper's shape).
"""

from __future__ import annotations

import numpy as np
import torch

from waypoint_vln.env.vector import stack_observations
from waypoint_vln.train.ppo import PolicyEvaluation
from waypoint_vln.train.rollout import MiniBatch


class ToyCorridor:
    """Auto-resetting batch of corridor envs with a state that can be saved and restored."""

    def __init__(self, num_envs: int, seed: int, max_steps: int = 8):
        self.num_envs, self.max_steps = num_envs, max_steps
        self.rngs = [np.random.default_rng([seed, i]) for i in range(num_envs)]
        self.dist = np.zeros(num_envs)
        self.t = np.zeros(num_envs, dtype=int)

    def _obs(self, i: int) -> dict:
        return {"x": np.array([self.dist[i] / 5.0, self.t[i] / self.max_steps], dtype=np.float32)}

    def _reset(self, i: int) -> dict:
        self.dist[i] = float(self.rngs[i].integers(2, 6))
        self.t[i] = 0
        return self._obs(i)

    def reset(self):
        obs = [self._reset(i) for i in range(self.num_envs)]
        return stack_observations(obs), [{"distance_to_goal": d} for d in self.dist]

    def step(self, actions: list[int]):
        obs, rewards, term, trunc, infos = [], [], [], [], []
        for i, a in enumerate(actions):
            self.t[i] += 1
            success = False
            if a == 0:
                success = bool(self.dist[i] <= 1.0)
                r, te, tr = 2.5 * success - 0.05, True, False
            else:
                before = self.dist[i]
                self.dist[i] = abs(self.dist[i] - (1.0 if a == 1 else -1.0))
                r, te, tr = before - self.dist[i] - 0.05, False, bool(self.t[i] >= self.max_steps)
            info = {"success": success, "distance_to_goal": float(self.dist[i])}
            o = self._obs(i)
            if te or tr:
                final_info = info
                info = {"final_observation": o, "final_info": final_info}
                o = self._reset(i)
                info["distance_to_goal"] = float(self.dist[i])
            obs.append(o), rewards.append(r), term.append(te), trunc.append(tr), infos.append(info)
        return stack_observations(obs), np.array(rewards, dtype=np.float32), np.array(term), np.array(trunc), infos

    def get_state(self) -> dict:
        return {"rngs": [g.bit_generator.state for g in self.rngs], "dist": self.dist.copy(), "t": self.t.copy()}

    def set_state(self, state: dict) -> None:
        for g, s in zip(self.rngs, state["rngs"], strict=True):
            g.bit_generator.state = s
        self.dist, self.t = state["dist"].copy(), state["t"].copy()


class ToyActorCritic(torch.nn.Module):
    """Linear -> GRUCell -> (3 logits, value); recurrent state reset where masks are 0."""

    def __init__(self, hidden: int = 16):
        super().__init__()
        self.hidden = hidden
        self.inp = torch.nn.Linear(2, hidden)
        self.gru = torch.nn.GRUCell(hidden, hidden)
        self.pi = torch.nn.Linear(hidden, 3)
        self.v = torch.nn.Linear(hidden, 1)

    def initial_state(self, n: int) -> torch.Tensor:
        return torch.zeros(n, self.hidden)

    def value_parameters(self):
        return self.v.parameters()

    def batch(self, observations: dict) -> dict:
        return {"x": torch.as_tensor(observations["x"])}

    def _step(self, x, h, m):
        h = self.gru(torch.relu(self.inp(x)), h * m[:, None])
        return h, torch.distributions.Categorical(logits=self.pi(h)), self.v(h).squeeze(-1)

    def act(self, obs, rnn, masks, deterministic=False):
        h, dist, v = self._step(obs["x"], rnn, masks)
        a = dist.probs.argmax(-1) if deterministic else dist.sample()
        return {"a": a}, dist.log_prob(a), v, h, a.tolist()

    def value(self, obs, rnn, masks):
        return self._step(obs["x"], rnn, masks)[2]

    def evaluate(self, mb: MiniBatch) -> PolicyEvaluation:
        n = mb.rnn_states.shape[0]
        x = mb.observations["x"].view(-1, n, 2)
        m = mb.masks.view(-1, n)
        h, logits, values = mb.rnn_states, [], []
        for t in range(x.shape[0]):
            h = self.gru(torch.relu(self.inp(x[t])), h * m[t][:, None])
            logits.append(self.pi(h)), values.append(self.v(h).squeeze(-1))
        dist = torch.distributions.Categorical(logits=torch.cat(logits))
        return PolicyEvaluation(
            log_probs=dist.log_prob(mb.actions["a"]),
            values=torch.cat(values),
            entropies={"pano": dist.entropy()},
            offset_regulariser=torch.zeros(len(mb.masks)),
        )
