"""The PPO trainer on the toy corridor: rollout/update consistency, learning, resume, 2 gloo ranks."""

import socket

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from waypoint_vln.train.config import PPOConfig
from waypoint_vln.train.ddppo import PPOTrainer
from waypoint_vln.train.distributed import (
    DistributedContext,
    broadcast_parameters,
    context_from_group,
    shutdown_distributed,
)

from .toy import ToyActorCritic, ToyCorridor

CFG = PPOConfig(rollout_steps=16, num_mini_batches=2, lr=3e-3, entropy_coef=0.01, max_grad_norm=0.5)


def _trainer(seed: int, ctx=None, cfg=CFG, num_envs: int = 4) -> PPOTrainer:
    torch.manual_seed(seed)
    return PPOTrainer(cfg, ToyActorCritic(), ToyCorridor(num_envs, seed), ctx or DistributedContext(),
                      generator=torch.Generator().manual_seed(seed))


def test_update_pass_reproduces_rollout_log_probs_and_values():
    tr = _trainer(0)
    tr.collect()  # 16 steps over episodes of <= 8 steps: several done masks inside the rollout
    st = tr.storage
    assert (st.masks[1:17] == 0).any()
    st.compute_returns(torch.zeros(4), 0.99, 0.95, normalize=False)
    (mb,) = list(st.mini_batches(1, torch.Generator().manual_seed(0)))
    perm = torch.randperm(4, generator=torch.Generator().manual_seed(0))
    ev = tr.ac.evaluate(mb)
    torch.testing.assert_close(ev.log_probs, st.log_probs[:, perm].reshape(-1))
    torch.testing.assert_close(ev.values, st.values[:16, perm].reshape(-1))


def _mean_return(tr: PPOTrainer, updates: int) -> float:
    total, count = 0.0, 0
    for _ in range(updates):
        stats = tr.train_step()
        if "episode/return" in stats:
            total += stats["episode/return"] * stats["episode/count"]
            count += stats["episode/count"]
    return total / max(count, 1)


def test_short_ppo_run_improves_return_when_goal_is_straight_ahead():
    tr = _trainer(1)
    before = _mean_return(tr, 5)
    _mean_return(tr, 50)
    after = _mean_return(tr, 10)
    assert after > before + 1.0, (before, after)


def _run(tr: PPOTrainer, updates: int) -> list[float]:
    return [tr.train_step()["loss/total"] for _ in range(updates)]


def test_resume_between_updates_is_bit_exact():
    full = _trainer(2)
    losses_full = _run(full, 6)

    first = _trainer(2)
    losses_a = _run(first, 3)
    state = {"trainer": first.state_dict(), "model": first.ac.state_dict(), "env": first.envs.get_state(),
             "torch": torch.get_rng_state()}
    resumed = _trainer(99)  # different init; everything must come from the saved state
    resumed.ac.load_state_dict(state["model"])
    resumed.envs.set_state(state["env"])
    resumed.load_state_dict(state["trainer"], env_state_restored=True)
    torch.set_rng_state(state["torch"])
    losses_b = _run(resumed, 3)
    assert losses_a + losses_b == losses_full
    for p, q in zip(full.ac.parameters(), resumed.ac.parameters(), strict=True):
        assert torch.equal(p, q)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rank_main(rank: int, world: int, port: int, out: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=world)
    ctx = context_from_group(torch.device("cpu"))
    tr = _trainer(10 + rank, ctx, num_envs=2 + rank)  # different init, envs and speed per rank
    broadcast_parameters(tr.ac, ctx)
    for _ in range(3):
        tr.train_step()
    flat = torch.cat([p.detach().reshape(-1) for p in tr.ac.parameters()])
    torch.save({"params": flat, "steps": tr.env_steps}, f"{out}/rank{rank}.pt")
    shutdown_distributed(ctx)  # a rank that raised exits instead, and spawn ends the other


def test_two_gloo_ranks_keep_identical_parameters(tmp_path):
    port = _free_port()
    mp.spawn(_rank_main, args=(2, port, str(tmp_path)), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt") for r in (0, 1))
    assert torch.equal(r0["params"], r1["params"])
    assert r0["steps"] == r1["steps"] > 0
    torch.manual_seed(10)
    assert not torch.equal(r0["params"], torch.cat([p.detach().reshape(-1) for p in ToyActorCritic().parameters()]))


@pytest.mark.parametrize("fraction", [0.5])
def test_preemption_never_triggers_alone(fraction):
    tr = _trainer(3, cfg=PPOConfig(sync_fraction=fraction, num_mini_batches=2))
    assert tr.collect() == 16


def test_episode_tracker_sums_reward_terms_and_computes_spl():
    from types import SimpleNamespace

    from waypoint_vln.train.ddppo import EpisodeTracker

    tr = EpisodeTracker(1)
    tr.start([{"distance_to_goal": 4.0}])
    step = {"reward_success": 0.0, "reward_progress": 1.5, "reward_slack": -0.2}
    tr.record([1.3], [False], [step])
    final = {"reward_success": 2.5, "reward_progress": 0.0, "reward_slack": -0.05, "success": True,
             "trajectory": SimpleNamespace(path_length=5.0)}
    tr.record([2.45], [True], [{"final_info": final, "distance_to_goal": 7.0}])
    sums, count = tr.pop_sums()
    assert count == 1
    assert sums["return"] == pytest.approx(3.75) and sums["steps"] == 2
    assert sums["reward_progress"] == pytest.approx(1.5) and sums["reward_slack"] == pytest.approx(-0.25)
    assert sums["reward_success"] == 2.5 and sums["success"] == 1.0
    assert sums["spl"] == pytest.approx(4.0 / 5.0)
    assert tr.start_distance == [7.0]  # the next episode's d0 comes from the auto-reset info


@pytest.mark.slow
def test_ppo_run_on_the_tiny_benchmark_checkpoints_and_resumes(tiny_data, tmp_path):
    from waypoint_vln.models.checkpoint import Checkpoint
    from waypoint_vln.train.ddppo import PPORun

    from .conftest import small_config

    over = ("train.algorithm=ppo", "ppo.num_updates=2", "ppo.rollout_steps=4", "ppo.num_mini_batches=2",
            "train.eval_interval=0", "train.checkpoint_interval=1", "train.eval_episodes=1")
    run = PPORun(small_config(tiny_data, tmp_path, *over), progress=False)
    assert run.run() == tmp_path / "best.pt"
    ckpt = Checkpoint.read(tmp_path / "latest.pt")
    assert ckpt.trainer == "ppo" and ckpt.counters["update"] == 2 and ckpt.counters["env_steps"] == 16
    longer = PPORun(small_config(tiny_data, tmp_path, *over[:1], "ppo.num_updates=3", *over[2:]), progress=False)
    with pytest.raises(Exception, match=r"ppo\.num_updates: 2 -> 3"):
        longer.run(resume=True)


def _collect_on_tiny(cfg, num_envs: int) -> PPOTrainer:
    """A WPN PPO trainer of `cfg` over `num_envs` tiny train envs (seed 0) after one rollout
    (its envs closed)."""
    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.env.vector import SyncVectorEnv
    from waypoint_vln.train.actor_critic import WaypointActorCritic
    from waypoint_vln.train.builders import build_policy, env_factories

    torch.manual_seed(0)
    policy = build_policy(cfg.model, load_split(cfg.data_dir, "train", check=False))
    ac = WaypointActorCritic(policy, "cpu", store_features=True, generator=torch.Generator().manual_seed(0))
    envs = SyncVectorEnv(env_factories(cfg, "train", 0, num_envs))
    tr = PPOTrainer(cfg.ppo, ac, envs, DistributedContext())
    tr.collect()
    envs.close()
    return tr


@pytest.mark.parametrize("frozen", [False, True])
def test_waypoint_policy_update_pass_reproduces_its_rollout(tiny_data, tmp_path, frozen):
    """Real env + WPN through WaypointActorCritic: the batched update pass (forward_sequence over
    the stored rollout, with its done masks) gives the rollout's log-probs and values; with frozen
    encoders the rollout holds feature maps, not images."""
    from .conftest import small_config

    cfg = small_config(tiny_data, tmp_path, "train.algorithm=ppo", "ppo.rollout_steps=6", "ppo.num_mini_batches=1",
                       "env.max_waypoint_steps=3", f"model.freeze_encoders={frozen}",
                       "model.allow_random_frozen_encoders=true")
    tr = _collect_on_tiny(cfg, 2)
    ac, st = tr.ac, tr.storage
    assert ("rgb_features" in st.observations) == frozen and ("rgb" in st.observations) != frozen
    assert (st.masks[1:7] == 0).any()  # episodes of <= 3 steps end inside the rollout
    st.compute_returns(torch.zeros(2), 0.99, 0.95, normalize=False)
    (mb,) = list(st.mini_batches(1, torch.Generator().manual_seed(0)))
    perm = torch.randperm(2, generator=torch.Generator().manual_seed(0))
    ev = ac.evaluate(mb)
    torch.testing.assert_close(ev.log_probs, st.log_probs[:6, perm].reshape(-1), rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(ev.values, st.values[:6, perm].reshape(-1), rtol=1e-4, atol=1e-4)
    assert set(ev.entropies) == {"pano", "offset", "distance"}


def test_skipping_the_stop_panorama_leaves_the_rollout_unchanged(tiny_data, tmp_path):
    """`env.frames_after_stop: false` (the PPO configs) renders fewer panoramas but collects the
    same rollout: nothing reads the observation a STOP returns."""
    from .conftest import small_config

    storages = []
    for frames_after_stop in ("true", "false"):
        cfg = small_config(tiny_data, tmp_path, "train.algorithm=ppo", "ppo.rollout_steps=12", "ppo.num_mini_batches=1", "env.max_waypoint_steps=3",
                           f"env.frames_after_stop={frames_after_stop}")
        storages.append(_collect_on_tiny(cfg, 3).storage)
    full, skipped = storages
    assert full.terminated.any() and full.truncated.any()   # STOPs and bootstrapped truncations both occur
    for name in ("rewards", "log_probs", "values", "masks", "terminated", "truncated", "truncation_values", "rnn_states"):
        assert torch.equal(getattr(full, name), getattr(skipped, name)), name
    assert all(torch.equal(full.observations[k], skipped.observations[k]) for k in full.observations)


def test_the_critic_warm_up_trains_the_value_head_alone_then_everything():
    cfg = PPOConfig(rollout_steps=16, num_mini_batches=2, lr=3e-3, entropy_coef=0.01, max_grad_norm=0.5,
                    critic_warmup_updates=2)
    tr = _trainer(0, cfg=cfg)
    policy_before = {k: v.clone() for k, v in tr.ac.state_dict().items() if not k.startswith("v.")}
    value_before = tr.ac.v.weight.clone()
    for _ in range(2):
        assert tr.train_step()["ppo/critic_only"] == 1.0
    assert all(torch.equal(tr.ac.state_dict()[k], v) for k, v in policy_before.items())   # the policy unchanged
    assert not torch.equal(tr.ac.v.weight, value_before)
    assert all(tr.optimizer.state.get(p) in (None, {}) for p in tr.ac.pi.parameters())    # no Adam state yet
    assert tr.train_step()["ppo/critic_only"] == 0.0
    assert not torch.equal(tr.ac.pi.weight, policy_before["pi.weight"])
