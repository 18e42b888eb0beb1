"""torch.distributed plumbing for DD-PPO: process group, gradient averaging, straggler preemption.

A run launched by `torchrun` (env vars RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT) joins a
process group (NCCL on GPU, gloo on CPU); a plain `python` / `waypoint-vln train` run is rank 0 of
a world of 1 and never touches torch.distributed, so the same code runs unchanged either way.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from datetime import timedelta
from typing import Any

import torch
import torch.distributed as dist


@dataclass
class DistributedContext:
    """This process's place in the run."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))
    store: Any = None  # a torch.distributed Store shared by all ranks (None when world_size == 1)

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def resolve_device(preference: str, local_rank: int = 0) -> torch.device:
    """`cpu`, `cuda` or `auto` -> a device; cuda ranks use their local rank's GPU."""
    if preference == "auto":
        preference = "cuda" if torch.cuda.is_available() else "cpu"
    if preference == "cuda":
        if not torch.cuda.is_available():
            raise RuntimeError("train.device=cuda but no CUDA device is visible; use train.device=cpu")
        return torch.device("cuda", local_rank % torch.cuda.device_count())
    return torch.device("cpu")


def init_distributed(device_preference: str = "cpu", timeout_s: float = 1800.0) -> DistributedContext:
    """Join the torchrun process group when launched by torchrun; else a world of one."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    device = resolve_device(device_preference, local_rank)
    if world_size <= 1:
        return DistributedContext(device=device)
    if not dist.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group(backend=backend, timeout=timedelta(seconds=timeout_s))
    return context_from_group(device, local_rank)


def context_from_group(device: torch.device, local_rank: int = 0) -> DistributedContext:
    """Context for an already initialised process group (tests initialise their own)."""
    store = dist.PrefixStore("waypoint_vln/", dist.distributed_c10d._get_default_store())
    return DistributedContext(dist.get_rank(), dist.get_world_size(), local_rank, device, store)


def broadcast_parameters(module: torch.nn.Module, ctx: DistributedContext) -> None:
    """Make every rank start from rank 0's weights."""
    if ctx.distributed:
        for tensor in list(module.parameters()) + list(module.buffers()):
            dist.broadcast(tensor.data, src=0)


def all_reduce_gradients(parameters: list[torch.nn.Parameter], ctx: DistributedContext) -> None:
    """Average gradients over ranks in one flat all-reduce; missing gradients count as zero."""
    if not ctx.distributed:
        return
    grads = []
    for p in parameters:
        if p.grad is None:
            p.grad = torch.zeros_like(p)
        grads.append(p.grad)
    flat = torch.cat([g.reshape(-1) for g in grads])
    dist.all_reduce(flat)
    flat /= ctx.world_size
    offset = 0
    for g in grads:
        g.copy_(flat[offset : offset + g.numel()].view_as(g))
        offset += g.numel()


def mean_over_ranks(stats: dict[str, float], ctx: DistributedContext) -> dict[str, float]:
    """Average scalar stats over ranks (same keys on every rank)."""
    if not ctx.distributed or not stats:
        return stats
    keys = sorted(stats)
    t = torch.tensor([float(stats[k]) for k in keys], dtype=torch.float64)
    dist.all_reduce(t)
    return {k: v / ctx.world_size for k, v in zip(keys, t.tolist(), strict=True)}


def sum_over_ranks(values: list[float], ctx: DistributedContext) -> list[float]:
    if not ctx.distributed:
        return values
    t = torch.tensor(values, dtype=torch.float64)
    dist.all_reduce(t)
    return t.tolist()


def gather_objects(obj: Any, ctx: DistributedContext) -> list[Any]:
    """Every rank's `obj`, in rank order (picklable objects)."""
    if not ctx.distributed:
        return [obj]
    out: list[Any] = [None] * ctx.world_size
    dist.all_gather_object(out, obj)
    return out


def barrier(ctx: DistributedContext) -> None:
    if ctx.distributed:
        dist.barrier()


def shutdown_distributed(ctx: DistributedContext) -> None:
    """Leave the process group once every rank has arrived (idempotent; a no-op for a world of 1).

    The barrier keeps rank 0, which hosts the rendezvous store, from tearing the group down while
    another rank still talks to it; destroying the group before exit lets gloo join its threads
    instead of aborting the process at interpreter shutdown. Rank 0 leaves last: each other rank
    counts itself out in the store once its group is gone, and rank 0 waits (at most
    `SHUTDOWN_WAIT_S`) for all of them, so the store outlives every other rank's teardown.
    """
    if ctx.distributed and dist.is_initialized():
        dist.barrier()
        if ctx.rank != 0:
            dist.destroy_process_group()
            ctx.store.add(SHUTDOWN_KEY, 1)
            return
        deadline = time.monotonic() + SHUTDOWN_WAIT_S
        while int(ctx.store.add(SHUTDOWN_KEY, 0)) < ctx.world_size - 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        dist.destroy_process_group()


SHUTDOWN_KEY = "shutdown/left"
"""Store counter of the ranks other than 0 that have left the process group."""
SHUTDOWN_WAIT_S = 30.0
"""How long rank 0 waits for the other ranks to leave before it leaves anyway (seconds)."""


class StragglerPreemption:
    """DD-PPO's preemption (habitat's scheme): a shared counter per update in the rank store.

    A rank that finishes its rollout calls `finished(update)`; a rank still collecting stops early
    once `should_stop(update, step)` says that at least `sync_fraction * world_size` ranks are done
    and it has collected at least `min_steps`. One key per update, so no counter reset is needed.
    """

    def __init__(self, ctx: DistributedContext, sync_fraction: float, min_steps: int):
        self.ctx, self.sync_fraction, self.min_steps = ctx, sync_fraction, min_steps

    def _key(self, update: int) -> str:
        return f"rollout_done/{update}"

    def finished(self, update: int) -> None:
        if self.ctx.distributed:
            self.ctx.store.add(self._key(update), 1)

    def should_stop(self, update: int, step: int) -> bool:
        if not self.ctx.distributed or step < self.min_steps:
            return False
        done = int(self.ctx.store.add(self._key(update), 0))
        return done >= self.sync_fraction * self.ctx.world_size
