"""`WaypointActorCritic`: the `WaypointPolicy` seen through the interface the PPO trainer needs.

It converts stacked env observations (numpy) to tensors, optionally replacing the images by the
frozen encoders' feature maps (so the rollout stores features and the update never re-encodes
pixels), samples `WaypointActionBatch`es, stores them as tensors (`stop`, `frame`, `offset`,
`distance`) and turns them into `env.actions.WaypointAction`s for the envs.
"""

from __future__ import annotations

import numpy as np
import torch

from waypoint_vln.agents.policy import env_actions, observations_to_tensors
from waypoint_vln.models.distributions import WaypointActionBatch
from waypoint_vln.models.wpn import WaypointPolicy
from waypoint_vln.train.ppo import PolicyEvaluation
from waypoint_vln.train.rollout import MiniBatch, TensorDict

ACTION_KEYS = ("stop", "frame", "offset", "distance")


def action_tensors(action: WaypointActionBatch) -> TensorDict:
    return {k: getattr(action, k).detach().cpu() for k in ACTION_KEYS}


def action_batch(actions: TensorDict, device: torch.device | str = "cpu") -> WaypointActionBatch:
    return WaypointActionBatch(**{k: actions[k].to(device) for k in ACTION_KEYS})


class WaypointActorCritic:
    """Adapter of a `WaypointPolicy` for `ddppo.PPOTrainer` (see `ddppo.ActorCritic`).

    store_features: keep encoder feature maps instead of images in the rollout (only when the
    model's encoders are frozen; otherwise images are stored so the encoders get gradients).
    Tensors handed to the trainer live on the CPU; the policy runs on `device`.
    """

    def __init__(self, policy: WaypointPolicy, device: torch.device | str = "cpu", store_features: bool = True,
                 generator: torch.Generator | None = None):
        self.policy, self.device = policy, torch.device(device)
        self.store_features = store_features and policy.config.freeze_encoders
        self.generator = generator

    def parameters(self):
        return self.policy.parameters()

    def value_parameters(self):
        return self.policy.value_head.parameters()

    def initial_state(self, num_envs: int) -> torch.Tensor:
        return self.policy.initial_state(num_envs)

    @torch.no_grad()
    def batch(self, observations: dict[str, np.ndarray]) -> TensorDict:
        obs = observations_to_tensors(observations)
        if self.store_features:
            feats = self.policy.encode({k: obs[k].to(self.device) for k in ("rgb", "depth")})
            obs = {k: v for k, v in obs.items() if k not in ("rgb", "depth")}
            obs.update({k: v.cpu() for k, v in feats.items()})
        return obs

    def _on_device(self, obs: TensorDict) -> TensorDict:
        return {k: v.to(self.device) for k, v in obs.items()}

    @torch.no_grad()
    def act(self, obs: TensorDict, rnn: torch.Tensor, masks: torch.Tensor, deterministic: bool = False):
        action, log_probs, values, states = self.policy.act(
            self._on_device(obs), rnn.to(self.device), masks.to(self.device), deterministic, self.generator)
        return action_tensors(action), log_probs.cpu(), values.cpu(), states.cpu(), env_actions(action)

    @torch.no_grad()
    def value(self, obs: TensorDict, rnn: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
        return self.policy(self._on_device(obs), rnn.to(self.device), masks.to(self.device)).value.cpu()

    def evaluate(self, mb: MiniBatch) -> PolicyEvaluation:
        n = mb.rnn_states.shape[0]
        t = mb.masks.shape[0] // n
        obs = {k: v.view(t, n, *v.shape[1:]).to(self.device) for k, v in mb.observations.items()}
        out = self.policy.forward_sequence(obs, mb.rnn_states.to(self.device), mb.masks.view(t, n).to(self.device))
        action = action_batch(mb.actions, self.device)
        return PolicyEvaluation(
            log_probs=out.distribution.log_prob(action).cpu(),
            values=out.value.reshape(-1).cpu(),
            entropies={k: v.cpu() for k, v in out.distribution.entropy(action).items()},
            offset_regulariser=out.distribution.offset_magnitude(action).cpu(),
        )
