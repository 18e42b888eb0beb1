"""Imitation learning: labels in the model's action space, the loss, shards, the expert's success,
bit-exact resume (with a SIGTERM-style stop) and overfitting a handful of episodes."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from waypoint_vln.agents.runner import EpisodeResult
from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.models.distributions import (
    BinnedCategorical,
    FixedValue,
    WaypointDistribution,
)
from waypoint_vln.models.variants import variant
from waypoint_vln.train.builders import make_envs
from waypoint_vln.train.il import (
    ILTrainer,
    collect_round,
    il_loss,
    label_batch,
    load_sequences,
    read_shard,
    to_model_space,
    write_shard,
)

from .conftest import small_config

DEG = math.pi / 180


def test_labels_follow_each_variants_action_space():
    a = WaypointAction.from_polar(3.3, 40 * DEG)  # frame 1 (30 deg) + 10 deg
    dc = to_model_space(a, variant("wpn-dc"))
    assert dc.frame == 1 and dc.r == pytest.approx(2.75) and dc.offset == pytest.approx(10 * DEG)
    dd = to_model_space(WaypointAction.from_polar(1.1, 37 * DEG), variant("wpn-dd"))
    assert dd.r == pytest.approx(0.75) and dd.offset == pytest.approx(5 * DEG)  # never beyond the point
    assert to_model_space(WaypointAction.from_polar(0.1, 0.0), variant("wpn-dd")).r == pytest.approx(0.25)
    d_ = to_model_space(a, variant("wpn-d-"))
    assert d_.offset == 0.0 and d_.theta == pytest.approx(30 * DEG)
    hpn = to_model_space(a, variant("hpn--"))
    assert hpn.r == pytest.approx(0.25) and hpn.offset == 0.0
    cc = to_model_space(WaypointAction.from_polar(9.0, 0.0), variant("wpn-cc"))
    assert cc.r == pytest.approx(4.0)
    assert to_model_space(WaypointAction.stop_action(), variant("wpn-cc")).stop


def test_il_loss_is_cross_entropy_plus_component_nll():
    logits = torch.tensor([[0.0] * 12 + [1.0], [2.0] + [0.0] * 12, [0.0] * 13])
    bins = torch.tensor([0.25, 0.75])
    dist_logits = torch.zeros(3, 12, 2)
    dist_logits[1, 0] = torch.tensor([0.0, math.log(3.0)])  # P(0.75 m | frame 0) = 0.75
    dist = WaypointDistribution(logits, FixedValue(0.0, (3, 12), torch.device("cpu"), torch.float32),
                                BinnedCategorical(dist_logits, bins))
    labels = label_batch([WaypointAction.stop_action(), WaypointAction.from_frame(0, 0.0, 0.8),
                          WaypointAction.from_frame(3, 0.0, 0.25)])
    valid = torch.tensor([True, True, False])  # the third step is padding
    loss, stats = il_loss(dist, labels, valid, stop_weight=2.0)
    lse = torch.logsumexp(logits, -1)
    ce_stop, ce_frame0 = (lse[0] - 1.0).item(), (lse[1] - 2.0).item()
    assert stats["loss/pano_ce"] == pytest.approx((2.0 * ce_stop + ce_frame0) / 3.0, rel=1e-5)
    assert stats["loss/distance_nll"] == pytest.approx(-math.log(0.75), rel=1e-5)
    assert stats["loss/offset_nll"] == 0.0
    assert loss.item() == pytest.approx(stats["loss/pano_ce"] + stats["loss/distance_nll"], rel=1e-6)
    assert stats["il/pano_accuracy"] == pytest.approx(1.0)


def _fake_result(steps: int, eid: str) -> EpisodeResult:
    rng = np.random.default_rng(steps)
    payload = []
    for t in range(steps):
        obs = {"rgb": rng.integers(0, 255, (12, 4, 4, 3), dtype=np.uint8),
               "depth": rng.random((12, 4, 4, 1), dtype=np.float32),
               "prev_action": np.full(4, t, np.float32), "prev_frame": np.array(t - 1)}
        label = WaypointAction.stop_action() if t == steps - 1 else WaypointAction.from_frame(t % 12, 0.1, 1.0)
        payload.append((obs, label))
    return EpisodeResult(eid, 1.0, 1.0, 0.5, 3.0, steps, False, payload)


def test_shards_round_trip_and_pad_into_time_major_batches(tmp_path):
    from waypoint_vln.train.il import _compact

    paths = []
    for steps, eid in ((3, "a"), (1, "b")):
        r = _fake_result(steps, eid)
        r.payload = [(_compact(o), lab) for o, lab in r.payload]
        paths.append(write_shard(tmp_path / f"{eid}.shard", r, np.arange(200), beta=1.0))
    obs, masks, valid, labels, _ = load_sequences(paths)
    assert masks.shape == (3, 2) and masks[0].eq(0).all() and masks[1:].eq(1).all()
    assert valid.tolist() == [[True, True], [True, False], [True, False]]
    assert obs["rgb"].dtype == torch.uint8 and obs["rgb"].shape == (3, 2, 12, 4, 4, 3)
    assert obs["prev_frame"][:, 1].tolist() == [-1, -1, -1]
    assert torch.equal(obs["instruction"][2, 0], torch.arange(200))
    assert labels.stop.view(3, 2)[:, 0].tolist() == [False, False, True]
    assert labels.frame.view(3, 2)[:, 0].tolist() == [0, 1, -1]


def test_shards_of_the_earlier_torch_format_still_load_and_garbage_is_refused(tmp_path):
    from waypoint_vln.fileio import DataFileError
    from waypoint_vln.train.il import (
        SHARD_ALIGNMENT,
        SHARD_SUFFIX,
        TORCH_SHARD_FORMAT,
        _compact,
        read_shard,
    )

    r = _fake_result(3, "a")
    r.payload = [(_compact(o), lab) for o, lab in r.payload]
    path = write_shard(tmp_path / f"a{SHARD_SUFFIX}", r, np.arange(200), beta=0.5, encoder="abc")
    shard = read_shard(path)
    assert (shard["episode_id"], shard["beta"], shard["encoder"], shard["action_space"]) == ("a", 0.5, "abc", "waypoint")
    base = shard["instruction"].data_ptr()   # the first array
    assert all((t.data_ptr() - base) % SHARD_ALIGNMENT == 0 for t in [*shard.values(), *shard["labels"].values()] if torch.is_tensor(t))
    torch.save({**shard, "format": TORCH_SHARD_FORMAT}, tmp_path / "old.pt")
    new, old = load_sequences([path]), load_sequences([tmp_path / "old.pt"])
    for a, b in zip(new, old, strict=True):
        if isinstance(a, dict):
            assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
        elif torch.is_tensor(a) or a is None:
            assert a is b is None or torch.equal(a, b)
        else:
            assert all(torch.equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    (tmp_path / "bad.shard").write_bytes(b"WVLN-IL\x02" + bytes(3))
    for bad in (tmp_path / "bad.shard", tmp_path / "missing.shard"):
        with pytest.raises(DataFileError, match="unreadable IL episode shard"):
            read_shard(bad)
    torch.save({"format": "something"}, tmp_path / "other.pt")
    with pytest.raises(DataFileError, match="not an IL episode shard"):
        read_shard(tmp_path / "other.pt")


def test_a_clear_label_is_one_the_navigator_executes_without_collision():
    """The line 0.6 m north-west from cell (2, 2) clips the corner of the blocked cell (1, 2): the
    motion's sub-step sample at 0.3 m lands in that sliver (collision, the agent stays put), the
    straight-segment test's samples (every 0.2 m) miss it. is_clear follows the motion."""
    import trimesh

    from waypoint_vln.env.navigators import ContinuousNavigator
    from waypoint_vln.env.records import Trajectory
    from waypoint_vln.sim.navmesh import WalkableGrid
    from waypoint_vln.sim.scene import Scene
    from waypoint_vln.sim.simulator import SimConfig, Simulator
    from waypoint_vln.train.il import clear_path_check

    walkable = np.ones((4, 4), dtype=bool)
    walkable[1, 2] = False
    grid = WalkableGrid(1.0, (0.0, 0.0), walkable, np.zeros((4, 4)))   # cell (r, c) centred at x = c, z = r
    sim = Simulator(Scene(name="corner", mesh=trimesh.creation.box()), SimConfig(render_threads=1), grid=grid)
    start = np.array([1.52, 0.0, 1.49]) + 0.3 * np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)
    sim.set_state(start, 45 * DEG)   # facing (-x, -z)
    r = 0.6
    assert grid.segment_is_walkable(start, start + r * np.array([-1.0, 0.0, -1.0]) / math.sqrt(2.0))
    for theta in (0.0, 10 * DEG, -10 * DEG, 90 * DEG):
        sim.set_state(start, 45 * DEG)
        clear = clear_path_check(sim)(theta, r)
        collided = ContinuousNavigator(allow_sliding=False).execute(sim, WaypointAction.from_polar(r, theta), Trajectory())
        assert clear == (not collided), theta
    sim.set_state(start, 45 * DEG)
    assert not clear_path_check(sim)(0.0, r)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["wpn-cc", "wpn-dc", "wpn-dd", "wpn-d-", "hpn-c", "hpn--"])
def test_expert_labels_executed_reach_every_goal(tiny_data, tmp_path, name):
    """The labels, executed (teacher forcing, beta = 1), give SR 1.0 on train and val_unseen."""
    distance, offset = {"wpn-cc": ("continuous", "continuous"), "wpn-dc": ("discrete", "continuous"),
                        "wpn-dd": ("discrete", "discrete"), "wpn-d-": ("discrete", "none"),
                        "hpn-c": ("none", "continuous"), "hpn--": ("none", "none")}[name]
    for split in ("train", "val_unseen"):
        cfg = small_config(tiny_data, tmp_path, f"model.distance={distance}", f"model.offset={offset}",
                           "il.mode=teacher_forcing", f"train.split={split}")
        envs = make_envs(cfg, split, 2)
        results = []
        policy = ILTrainer(cfg, progress=False).policy
        collect_round(cfg, envs, policy, 0, tmp_path / name / split, torch.device("cpu"), results.append)
        assert len(results) == len(envs[0].episodes)
        assert [(r.episode_id, r.steps, round(r.distance_to_goal, 2)) for r in results if r.success < 1.0] == []


def test_expert_labels_reach_goal_wpn_dc_val_unseen(tiny_data, tmp_path):
    cfg = small_config(tiny_data, tmp_path, "il.mode=teacher_forcing")
    envs = make_envs(cfg, "val_unseen", 2)
    results = []
    policy = ILTrainer(cfg, progress=False).policy
    paths = collect_round(cfg, envs, policy, 0, tmp_path / "data", torch.device("cpu"), results.append)
    assert len(paths) == len(results) == 9
    assert all(r.success == 1.0 for r in results)
    # the steps went to the shards; the results a round keeps do not hold them (memory)
    assert all(r.payload == [] for r in results)
    steps = {r.episode_id: r.steps for r in results}
    shards = [read_shard(p) for p in paths]
    assert all(shard["prev_action"].shape[0] == steps[shard["episode_id"]] for shard in shards)


def _params(trainer: ILTrainer) -> list[torch.Tensor]:
    return [p.detach().clone() for p in trainer.policy.parameters()]


@pytest.mark.slow
@pytest.mark.parametrize("encoders", [(), ("model.freeze_encoders=true", "model.allow_random_frozen_encoders=true")],
                         ids=["trained", "frozen-stored-features"])
def test_il_resume_after_stop_is_bit_exact(tiny_data, tmp_path, encoders):
    """k batches, stop (as on SIGTERM: checkpoint and return), resume, the rest == one go."""
    over = ("il.mode=dagger", "il.iterations=2", "il.episodes_per_iteration=3", "il.epochs_per_iteration=2",
            "il.batch_episodes=2", "il.beta=0.5", *encoders)
    full = ILTrainer(small_config(tiny_data, tmp_path / "full", *over), progress=False)
    full.run()

    def stop_after_3(trainer: ILTrainer) -> None:
        if trainer.counters["gradient_steps"] == 3:
            trainer.stop.request()

    part = ILTrainer(small_config(tiny_data, tmp_path / "part", *over), progress=False, on_batch=stop_after_3)
    assert part.run() == tmp_path / "part" / "latest.pt"
    assert part.counters["gradient_steps"] == 3
    resumed = ILTrainer(small_config(tiny_data, tmp_path / "part", *over), progress=False)
    resumed.run(resume=True)
    assert resumed.counters == full.counters
    for p, q in zip(_params(full), _params(resumed), strict=True):
        assert torch.equal(p, q)


def test_resume_into_a_different_config_names_the_keys(tiny_data, tmp_path):
    from waypoint_vln.config import ConfigError

    cfg = small_config(tiny_data, tmp_path, "il.episodes_per_iteration=1", "il.epochs_per_iteration=1",
                       "il.mode=teacher_forcing")
    ILTrainer(cfg, progress=False).run()
    changed = small_config(tiny_data, tmp_path, "il.episodes_per_iteration=1", "il.epochs_per_iteration=1",
                           "il.mode=teacher_forcing", "il.lr=0.5")
    with pytest.raises(ConfigError, match=r"il\.lr: 0\.001 -> 0\.5"):
        ILTrainer(changed, progress=False).run(resume=True)
    with pytest.raises(FileExistsError, match="--resume"):
        ILTrainer(cfg, progress=False).run()


@pytest.mark.slow
def test_il_overfits_a_handful_of_training_episodes(tiny_data, tmp_path):
    """Teacher forcing on 3 training episodes (WPN D/D, so the mode can match the labels exactly)
    until the policy's mode succeeds on all of them: training SR 1.0 (about 125 steps here)."""
    from waypoint_vln.train.trainer import evaluate_policy

    cfg = small_config(tiny_data, tmp_path, "train.split_episodes=3", "train.num_envs=3", "il.mode=teacher_forcing",
                       "il.batch_episodes=3", "il.lr=3e-3", "model.hidden_size=64", "model.offset=discrete")
    trainer = ILTrainer(cfg, progress=False)
    envs = make_envs(cfg, "train", 3)
    assert len(envs[0].episodes) == 3
    ids = [e.episode_id for e in envs[0].episodes]
    paths = collect_round(cfg, envs, trainer.policy, 0, tmp_path / "data", torch.device("cpu"))
    metrics = {}
    for step in range(400):
        trainer.gradient_step(paths)
        if step % 25 == 24:
            metrics = evaluate_policy(trainer.policy, envs, ids)
            if metrics["success"] == 1.0:
                break
    assert metrics["success"] == 1.0, metrics


def test_sigterm_saves_a_checkpoint_and_returns(tiny_data, tmp_path):
    import os
    import signal

    from waypoint_vln.models.checkpoint import Checkpoint

    def terminate(trainer: ILTrainer) -> None:
        os.kill(os.getpid(), signal.SIGTERM)

    cfg = small_config(tiny_data, tmp_path, "il.mode=teacher_forcing", "il.episodes_per_iteration=2",
                       "il.batch_episodes=1", "il.epochs_per_iteration=3", "train.checkpoint_interval=0")
    trainer = ILTrainer(cfg, progress=False, on_batch=terminate)
    assert trainer.run() == tmp_path / "latest.pt"
    assert trainer.stop.signal_name == "SIGTERM"
    ckpt = Checkpoint.read(tmp_path / "latest.pt")
    assert ckpt.counters["gradient_steps"] == 1
    assert ckpt.resume["position"] == {"round": 0, "collected": True, "epoch": 0, "batch": 1}
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL or callable(signal.getsignal(signal.SIGTERM))
