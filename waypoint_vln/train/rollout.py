"""Recurrent rollout storage and generalised advantage estimation (GAE) for PPO.

Time-major buffers, one column per environment. `masks[t]` is 0 where step t starts a new episode
(the recurrent state is reset before acting at t) and 1 otherwise, so a stored rollout can be
replayed through a recurrent policy in one batched pass. Episode ends are split in two: a
*termination* (STOP) has no future value; a *truncation* (step limit) is bootstrapped with the
value of the state the episode was cut at (docs/design.md, section 3.5).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import torch

TensorDict = dict[str, torch.Tensor]


def compute_gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    terminated: torch.Tensor,
    truncated: torch.Tensor,
    truncation_values: torch.Tensor,
    gamma: float,
    tau: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns, both [T, N].

    rewards, terminated, truncated, truncation_values: [T, N]; values: [T + 1, N] where values[t] is
    V(s_t) and values[T] bootstraps the unfinished tail. After a terminated step the next value is 0;
    after a truncated step it is `truncation_values[t]` = V(final state of that episode), not
    values[t + 1] (which belongs to the next episode). The advantage recursion is cut at both.
    """
    T = rewards.shape[0]
    term = terminated.to(rewards.dtype)
    ends = torch.clamp(term + truncated.to(rewards.dtype), max=1.0)
    next_values = torch.where(truncated.bool(), truncation_values, values[1:])
    advantages = torch.zeros_like(rewards)
    gae = torch.zeros_like(rewards[0])
    for t in reversed(range(T)):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - term[t]) - values[t]
        gae = delta + gamma * tau * (1.0 - ends[t]) * gae
        advantages[t] = gae
    return advantages, advantages + values[:T]


@dataclass
class MiniBatch:
    """One PPO mini-batch: a subset of env columns, all their steps flattened time-major ([T * n])."""

    observations: TensorDict
    rnn_states: torch.Tensor  # [n, ...] state before the first step of the chunk
    masks: torch.Tensor  # [T * n]
    actions: TensorDict
    old_log_probs: torch.Tensor
    old_values: torch.Tensor
    returns: torch.Tensor
    advantages: torch.Tensor


class RolloutStorage:
    """Fixed-capacity recurrent rollout buffer for `num_envs` environments and `num_steps` steps.

    Buffers are allocated lazily from the first inserted tensors, so the storage works for any
    observation / action dictionaries (images or precomputed encoder features alike).
    `step` counts the steps inserted since the last `after_update`; a rollout may end early
    (DD-PPO straggler preemption) and only the first `step` steps are used.
    """

    def __init__(self, num_steps: int, num_envs: int):
        if num_steps < 1 or num_envs < 1:
            raise ValueError(f"RolloutStorage needs num_steps >= 1 and num_envs >= 1, got {num_steps}, {num_envs}")
        self.num_steps, self.num_envs = num_steps, num_envs
        self.observations: TensorDict = {}
        self.actions: TensorDict = {}
        self.rnn_states: torch.Tensor | None = None
        T, N = num_steps, num_envs
        self.masks = torch.zeros(T + 1, N)
        self.values = torch.zeros(T + 1, N)
        self.rewards = torch.zeros(T, N)
        self.log_probs = torch.zeros(T, N)
        self.terminated = torch.zeros(T, N)
        self.truncated = torch.zeros(T, N)
        self.truncation_values = torch.zeros(T, N)
        self.advantages = torch.zeros(T, N)
        self.returns = torch.zeros(T, N)
        self.step = 0

    def _alloc(self, store: TensorDict, items: TensorDict, length: int) -> None:
        for key, value in items.items():
            if key not in store:
                store[key] = torch.zeros((length, *value.shape), dtype=value.dtype)

    def set_first(self, observations: TensorDict, rnn_states: torch.Tensor, masks: torch.Tensor) -> None:
        """Store the state the next rollout starts from (after a reset or a previous rollout)."""
        self._alloc(self.observations, observations, self.num_steps + 1)
        if self.rnn_states is None:
            self.rnn_states = torch.zeros((self.num_steps + 1, *rnn_states.shape), dtype=rnn_states.dtype)
        for key, value in observations.items():
            self.observations[key][0].copy_(value)
        self.rnn_states[0].copy_(rnn_states)
        self.masks[0].copy_(masks)
        self.step = 0

    def insert(
        self,
        actions: TensorDict,
        log_probs: torch.Tensor,
        values: torch.Tensor,
        rewards: torch.Tensor,
        terminated: torch.Tensor,
        truncated: torch.Tensor,
        truncation_values: torch.Tensor,
        next_observations: TensorDict,
        next_rnn_states: torch.Tensor,
        next_masks: torch.Tensor,
    ) -> None:
        """Record step `self.step` (action taken at observations[step]) and the state after it."""
        t = self.step
        if t >= self.num_steps:
            raise RuntimeError(f"RolloutStorage is full ({self.num_steps} steps); call after_update()")
        self._alloc(self.actions, actions, self.num_steps)
        for key, value in actions.items():
            self.actions[key][t].copy_(value)
        self.log_probs[t].copy_(log_probs)
        self.values[t].copy_(values)
        self.rewards[t].copy_(rewards)
        self.terminated[t].copy_(terminated)
        self.truncated[t].copy_(truncated)
        self.truncation_values[t].copy_(truncation_values)
        for key, value in next_observations.items():
            self.observations[key][t + 1].copy_(value)
        self.rnn_states[t + 1].copy_(next_rnn_states)
        self.masks[t + 1].copy_(next_masks)
        self.step = t + 1

    def current(self) -> tuple[TensorDict, torch.Tensor, torch.Tensor]:
        """Observations, recurrent states and masks at the current step (what the policy acts on)."""
        t = self.step
        return {k: v[t] for k, v in self.observations.items()}, self.rnn_states[t], self.masks[t]

    def compute_returns(self, next_value: torch.Tensor, gamma: float, tau: float, normalize: bool) -> None:
        """Fill advantages / returns for the first `step` steps; `next_value` = V(current state)."""
        T = self.step
        values = torch.cat([self.values[:T], next_value.reshape(1, -1)], dim=0)
        self.values[T].copy_(next_value.reshape(-1))
        adv, ret = compute_gae(
            self.rewards[:T], values, self.terminated[:T], self.truncated[:T], self.truncation_values[:T], gamma, tau
        )
        self.returns[:T] = ret
        if normalize:
            adv = (adv - adv.mean()) / (adv.std(unbiased=False) + 1e-5)
        self.advantages[:T] = adv

    def mini_batches(self, num_mini_batches: int, generator: torch.Generator) -> Iterator[MiniBatch]:
        """Shuffle env columns into `num_mini_batches` groups, each keeping whole sequences."""
        if num_mini_batches > self.num_envs:
            raise ValueError(
                f"ppo.num_mini_batches={num_mini_batches} exceeds the number of envs per rank "
                f"({self.num_envs}); recurrent mini-batches split by env, so lower it or add envs"
            )
        T = self.step
        perm = torch.randperm(self.num_envs, generator=generator)
        for chunk in perm.chunk(num_mini_batches):

            def flat(x: torch.Tensor, chunk=chunk) -> torch.Tensor:
                return x[:T, chunk].reshape(T * len(chunk), *x.shape[2:])

            yield MiniBatch(
                observations={k: flat(v) for k, v in self.observations.items()},
                rnn_states=self.rnn_states[0, chunk],
                masks=flat(self.masks),
                actions={k: flat(v) for k, v in self.actions.items()},
                old_log_probs=flat(self.log_probs),
                old_values=flat(self.values),
                returns=flat(self.returns),
                advantages=flat(self.advantages),
            )

    def after_update(self) -> None:
        """Carry the last state over as the first state of the next rollout."""
        T = self.step
        for value in self.observations.values():
            value[0].copy_(value[T])
        self.rnn_states[0].copy_(self.rnn_states[T])
        self.masks[0].copy_(self.masks[T])
        self.step = 0

    def state_dict(self) -> dict:
        """The carried-over first state (enough to resume between updates)."""
        return {
            "observations": {k: v[0].clone() for k, v in self.observations.items()},
            "rnn_states": None if self.rnn_states is None else self.rnn_states[0].clone(),
            "masks": self.masks[0].clone(),
        }

    def load_state_dict(self, state: dict) -> None:
        if state["rnn_states"] is not None:
            self.set_first(state["observations"], state["rnn_states"], state["masks"])
