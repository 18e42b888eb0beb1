"""A trained checkpoint as an `Agent`: the policy acts with the mode of every distribution.

`policy_agent_factory(checkpoint, navigator)` returns a picklable zero-argument factory; the
evaluator calls it inside each worker, so the weights are loaded there, not pickled. The agent
is a "waypoint" agent for `WaypointNavEnv`; it reads only its observations (and, at reset, the
env's navigator setting, to refuse a mismatch).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import torch

from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.fileio import DataFileError
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.models.wpn import ModelConfig, ModelConfigError, WaypointPolicy

INSTRUCTION_MODES = ("given", "padding")


class PolicyAgent:
    """Deterministic (mode) waypoint agent of a trained `WaypointPolicy`.

    instruction: "given" (the episode's tokens) or "padding" (every token replaced by PAD: the
    language ablation, how much of the success comes from the instruction).
    """

    action_space: Literal["waypoint", "lowlevel"] = "waypoint"
    needs_observations: bool = True  # it acts on the rendered panorama

    def __init__(self, policy: WaypointPolicy, navigator: str, instruction: str = "given", device: str = "cpu"):
        self.policy, self.navigator, self.instruction, self.device = policy, navigator, instruction, device
        self._rnn = None
        self._mask = None

    def reset(self, episode: Any, env: Any) -> None:
        env_navigator = getattr(getattr(env, "config", None), "navigator", None)
        if env_navigator is not None and env_navigator != self.navigator:
            raise ValueError(f"policy agent built for navigator {self.navigator!r}, but the env uses {env_navigator!r}")
        self._rnn = self.policy.initial_state(1, self.device)
        self._mask = torch.zeros(1, device=self.device)

    @torch.no_grad()
    def act(self, observations: dict) -> WaypointAction:
        if self._rnn is None:
            raise RuntimeError("PolicyAgent.act: call reset(episode, env) first")
        obs = {k: torch.as_tensor(v).unsqueeze(0).to(self.device) for k, v in observations.items()}
        if self.instruction == "padding":
            obs["instruction"] = torch.zeros_like(obs["instruction"])
        action, _, _, self._rnn = self.policy.act(obs, self._rnn, self._mask, deterministic=True)
        self._mask = torch.ones(1, device=self.device)
        return WaypointAction(**action.to_dicts()[0])


@dataclass(frozen=True)
class PolicyAgentFactory:
    """Picklable factory of `PolicyAgent`s. `rgb_size` / `depth_size` tell the evaluator the frame
    sizes the model was trained with (its env must render at those); the checkpoint's model config
    is read when the factory is made (a bad file fails there, naming it), the weights only in
    `__call__`."""

    checkpoint: str
    navigator: str = "cn"
    instruction: str = "given"
    device: str = "cpu"
    torch_threads: int = 1
    model_config: ModelConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.navigator not in ("cn", "dn"):
            raise ValueError(f"policy agent: navigator must be 'cn' or 'dn', got {self.navigator!r}")
        if self.instruction not in INSTRUCTION_MODES:
            raise ValueError(f"policy agent: instruction must be one of {INSTRUCTION_MODES}, got {self.instruction!r}")
        if not Path(self.checkpoint).is_file():
            raise FileNotFoundError(f"{self.checkpoint}: checkpoint not found")
        try:
            config = ModelConfig.from_dict(Checkpoint.read(self.checkpoint).model_config)
        except ModelConfigError as e:
            raise DataFileError(f"{self.checkpoint}: {e}") from e
        object.__setattr__(self, "model_config", config)

    @property
    def rgb_size(self) -> int:
        return self.model_config.rgb_size

    @property
    def depth_size(self) -> int:
        return self.model_config.depth_size

    def __call__(self) -> PolicyAgent:
        if self.torch_threads > 0:
            torch.set_num_threads(self.torch_threads)
        policy = WaypointPolicy.load(self.checkpoint, self.device)
        return PolicyAgent(policy, self.navigator, self.instruction, self.device)


def policy_agent_factory(checkpoint: Path | str, navigator: str = "cn", instruction: str = "given",
                         device: str = "cpu") -> PolicyAgentFactory:
    """A picklable zero-argument factory building the checkpoint's agent in an evaluator worker."""
    return PolicyAgentFactory(str(checkpoint), navigator, instruction, device)
