"""The PPO objective of the paper and its update over a recurrent rollout (Krantz et al. 2021;
docs/design.md, section 3.5).

loss = L_clip + c_v * L_value - c_e * (c_p H(Pano) + c_o H(Offset) + c_d H(Dist)) + c_r * L_offset

L_clip is the negated clipped surrogate, L_value the clipped value loss
0.5 * max((V - R)^2, (V_old + clip(V - V_old, -eps, eps) - R)^2), and L_offset the offset
regulariser on a differentiable quantity of the policy (the |mean offset| of the chosen frame,
in radians), not on stored samples as the authors' released code does (docs/design.md,
section 4.2).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from waypoint_vln.train.config import PPOConfig
from waypoint_vln.train.rollout import MiniBatch, RolloutStorage

ENTROPY_COMPONENTS = ("pano", "offset", "distance")


@dataclass
class PolicyEvaluation:
    """What the PPO loss needs from one policy pass over a mini-batch (all [B])."""

    log_probs: torch.Tensor
    values: torch.Tensor
    entropies: dict[str, torch.Tensor]  # per component: pano, offset, distance
    offset_regulariser: torch.Tensor


def ppo_loss(ev: PolicyEvaluation, mb: MiniBatch, cfg: PPOConfig,
             critic_only: bool = False) -> tuple[torch.Tensor, dict[str, float]]:
    """Total loss and its pieces (floats, for logging) for one mini-batch; with `critic_only` the
    loss is the value term c_v * L_value alone (the pieces are still logged)."""
    ratio = torch.exp(ev.log_probs - mb.old_log_probs)
    surr1 = ratio * mb.advantages
    surr2 = torch.clamp(ratio, 1.0 - cfg.clip, 1.0 + cfg.clip) * mb.advantages
    action_loss = -torch.min(surr1, surr2).mean()

    if cfg.clip_value_loss:
        clipped = mb.old_values + (ev.values - mb.old_values).clamp(-cfg.clip, cfg.clip)
        value_loss = 0.5 * torch.max((ev.values - mb.returns) ** 2, (clipped - mb.returns) ** 2).mean()
    else:
        value_loss = 0.5 * ((ev.values - mb.returns) ** 2).mean()

    coefs = {"pano": cfg.pano_entropy_coef, "offset": cfg.offset_entropy_coef, "distance": cfg.distance_entropy_coef}
    entropy_means = {k: ev.entropies[k].mean() for k in ENTROPY_COMPONENTS if k in ev.entropies}
    entropy_term = sum((coefs[k] * v for k, v in entropy_means.items()), torch.zeros(()))
    offset_loss = ev.offset_regulariser.mean()

    loss = cfg.value_loss_coef * value_loss
    if not critic_only:
        loss = action_loss + loss - cfg.entropy_coef * entropy_term + cfg.offset_reg_coef * offset_loss
    with torch.no_grad():
        clip_fraction = ((ratio - 1.0).abs() > cfg.clip).float().mean()
        approx_kl = (mb.old_log_probs - ev.log_probs).mean()
    stats = {
        "loss/total": loss.item(),
        "loss/action": action_loss.item(),
        "loss/value": value_loss.item(),
        "loss/entropy_term": float(entropy_term.detach()),
        "loss/offset_reg": offset_loss.item(),
        "ppo/clip_fraction": clip_fraction.item(),
        "ppo/approx_kl": approx_kl.item(),
        **{f"entropy/{k}": v.item() for k, v in entropy_means.items()},
    }
    return loss, stats


Evaluator = Callable[[MiniBatch], PolicyEvaluation]
GradientHook = Callable[[list[torch.nn.Parameter]], None]


def ppo_update(
    storage: RolloutStorage,
    evaluate: Evaluator,
    parameters: list[torch.nn.Parameter],
    optimizer: torch.optim.Optimizer,
    cfg: PPOConfig,
    generator: torch.Generator,
    reduce_gradients: GradientHook | None = None,
    critic_only: bool = False,
) -> dict[str, float]:
    """`cfg.epochs` passes of `cfg.num_mini_batches` gradient steps; mean stats over all steps.

    `reduce_gradients` (DD-PPO) averages gradients across ranks before clipping; every rank
    takes the same number of steps, so the collective calls match. `critic_only` (the critic
    warm-up, `PPOConfig.critic_warmup_updates`): the loss is the value term and only
    `parameters` (then the value head's) are stepped; every other parameter of the optimizer has
    its gradient dropped, so Adam leaves it and its state untouched.
    """
    stepped = {id(p) for p in parameters}
    others = [p for group in optimizer.param_groups for p in group["params"] if id(p) not in stepped]
    totals: dict[str, float] = {}
    n = 0
    for _ in range(cfg.epochs):
        for mb in storage.mini_batches(cfg.num_mini_batches, generator):
            loss, stats = ppo_loss(evaluate(mb), mb, cfg, critic_only)
            optimizer.zero_grad(set_to_none=False)
            loss.backward()
            for p in others:
                p.grad = None
            if reduce_gradients is not None:
                reduce_gradients(parameters)
            grad_norm = torch.nn.utils.clip_grad_norm_(parameters, cfg.max_grad_norm)
            optimizer.step()
            stats["ppo/grad_norm"] = float(grad_norm)
            for k, v in stats.items():
                totals[k] = totals.get(k, 0.0) + v
            n += 1
    return {k: v / n for k, v in totals.items()}
