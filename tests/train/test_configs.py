"""Every shipped experiment config loads, validates, and names a paper variant; mismatches are clear.

The shipped configs are one base per family (`base-ppo.yaml`, `base-il.yaml`) and small overlays;
the pinned values below are what each config gave when it was a flat 65-line file.
"""

from pathlib import Path

import pytest

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.models.variants import variant_name
from waypoint_vln.train.config import (
    SHIPPED_CONFIGS_DIR,
    ExperimentConfig,
    config_path,
    load_experiment,
    shipped_configs,
)

CONFIGS = sorted(SHIPPED_CONFIGS_DIR.glob("*.yaml"))
BASES = ("base-ppo", "base-il")
PAPER_VARIANTS = ("wpn-cc", "wpn-dc", "wpn-dd", "wpn-d-", "hpn-c", "hpn--")


def test_the_paper_variants_and_recipes_are_shipped():
    names = {p.stem for p in CONFIGS}
    assert {"wpn-cc", "wpn-dc", "wpn-dd", "wpn-d-", "hpn-c", "hpn--", "il-wpn-dc", "il-hpn-c", "demo"} <= names
    assert set(shipped_configs()) == names


def test_the_clone_s_configs_folder_is_the_shipped_one():
    clone = Path(__file__).resolve().parents[2] / "configs"
    assert sorted(p.name for p in clone.glob("*.yaml")) == [p.name for p in CONFIGS]


@pytest.mark.parametrize("path", [p for p in CONFIGS if p.stem not in BASES], ids=lambda p: p.stem)
def test_config_loads(path):
    cfg = load_config(ExperimentConfig, path)
    stem = path.stem.removeprefix("il-").removeprefix("ppo-")
    if stem != "demo":
        variant = variant_name(cfg.model)   # a recipe of a variant may add a suffix: il-wpn-dc-wide
        assert stem == variant or stem.startswith(f"{variant}-")
        assert cfg.train.algorithm == ("il" if path.stem.startswith("il-") else "ppo")
        assert (cfg.name, cfg.out_dir) == (path.stem, f"runs/{path.stem}")
    if cfg.train.algorithm == "ppo":
        assert (cfg.ppo.lr, cfg.ppo.entropy_coef, cfg.ppo.offset_reg_coef, cfg.ppo.sync_fraction) == (2e-4, 0.1, 0.1146, 0.6)


@pytest.mark.parametrize("name", BASES)
def test_bases_load_and_validate_on_their_own(name):
    cfg = load_experiment(name)
    assert cfg.train.algorithm == name.removeprefix("base-")


@pytest.mark.parametrize("name", PAPER_VARIANTS)
def test_paper_variants_keep_the_paper_scale_and_hyperparameters(name):
    cfg = load_experiment(name)
    m, t, p = cfg.model, cfg.train, cfg.ppo
    assert (m.encoder, m.rgb_size, m.depth_size, m.freeze_encoders, m.hidden_size) == ("resnet", 224, 256, True, 512)
    assert (m.instruction_hidden_size, m.attention_size, m.rgb_feature_size, m.depth_feature_size) == (128, 128, 256, 128)
    assert (cfg.env.rgb_size, cfg.env.depth_size, cfg.sim.rgb_size, cfg.sim.depth_size) == (224, 256, 224, 256)
    assert (cfg.env.navigator, cfg.env.allow_sliding, cfg.sim.allow_sliding, cfg.data_dir) == ("cn", False, False, "data/standard")
    assert (t.num_envs, t.vector_workers, t.eval_interval, t.checkpoint_interval, t.device) == (4, 4, 100, 50, "auto")
    assert (p.num_updates, p.rollout_steps, p.epochs, p.num_mini_batches, p.clip, p.gamma, p.tau) == (12200, 16, 2, 4, 0.2, 0.99, 0.95)
    assert (p.value_loss_coef, p.pano_entropy_coef, p.offset_entropy_coef, p.distance_entropy_coef, p.max_grad_norm) == (0.5, 1.5, 1.0, 1.0, 0.2)
    assert t.adam_eps == 1e-5 and p.normalize_advantage and p.store_features


@pytest.mark.parametrize("name, distance, offset", [("il-wpn-dc", "discrete", "continuous"), ("il-hpn-c", "none", "continuous")])
def test_il_recipes(name, distance, offset):
    cfg = load_experiment(name)
    assert (cfg.model.distance, cfg.model.offset, cfg.model.encoder, cfg.model.rgb_size, cfg.model.depth_size) == (distance, offset, "compact", 48, 48)
    assert (cfg.model.hidden_size, cfg.env.rgb_size, cfg.sim.depth_size) == (128, 48, 48)
    assert (cfg.train.num_envs, cfg.train.eval_episodes, cfg.train.eval_interval, cfg.train.checkpoint_interval) == (8, 200, 2, 1)
    il = cfg.il
    assert (il.mode, il.iterations, il.episodes_per_iteration, il.epochs_per_iteration, il.batch_episodes, il.lr) == ("dagger", 4, 2000, 2, 8, 1e-3)


@pytest.mark.parametrize("name", ["ppo-wpn-dc", "ppo-hpn-c"])
def test_ppo_fine_tuning_recipes_start_from_the_shipped_il_agent_of_their_il_recipe(name):
    cfg, il = load_experiment(name), load_experiment(name.replace("ppo-", "il-"))
    assert cfg.model == il.model   # the IL checkpoint's weights fit
    assert cfg.train.init_checkpoint == f"pkg:agents/{name.removeprefix('ppo-')}.pt"
    assert (cfg.train.algorithm, cfg.train.num_envs, cfg.env.frames_after_stop, cfg.data_dir) == ("ppo", 8, False, "data/standard")
    assert (cfg.ppo.num_updates, cfg.ppo.rollout_steps, cfg.ppo.lr, cfg.ppo.entropy_coef) == (2000, 16, 2e-4, 0.1)


def test_demo_recipe():
    cfg = load_experiment("demo")
    assert (cfg.name, cfg.data_dir, cfg.out_dir) == ("demo", "demo_out/data", "demo_out/train")
    assert (variant_name(cfg.model), cfg.model.encoder, cfg.model.rgb_size, cfg.model.hidden_size, cfg.model.depth_feature_size) == ("wpn-dc", "compact", 48, 64, 16)
    assert (cfg.train.algorithm, cfg.train.num_envs, cfg.train.eval_episodes, cfg.train.eval_interval, cfg.train.device) == ("il", 4, 0, 25, "cpu")
    assert (cfg.il.iterations, cfg.il.episodes_per_iteration, cfg.il.epochs_per_iteration, cfg.il.batch_episodes, cfg.il.lr) == (3, 0, 25, 4, 0.002)


def test_configs_are_found_by_name_or_path(tmp_path, monkeypatch):
    assert config_path("wpn-dc") == config_path("wpn-dc.yaml") == SHIPPED_CONFIGS_DIR / "wpn-dc.yaml"
    own = tmp_path / "wpn-dc.yaml"
    own.write_text("name: mine\n")
    monkeypatch.chdir(tmp_path)
    assert config_path("wpn-dc.yaml") == Path("wpn-dc.yaml")  # a file that exists wins over the shipped name
    assert load_experiment("wpn-dc.yaml").name == "mine"
    with pytest.raises(ConfigError, match="no shipped config of that name; shipped: base-il, base-ppo, demo"):
        config_path("wpn-xx")
    with pytest.raises(ConfigError, match="no shipped config"):
        config_path("elsewhere/wpn-dc.yaml")


def test_an_overlay_is_merged_over_its_base_chain(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "root.yaml").write_text("seed: 3\nmodel:\n  hidden_size: 32\n  offset: none\n")
    (tmp_path / "sub" / "middle.yaml").write_text("base: ../root.yaml\nseed: 4\nmodel:\n  distance: discrete\n")
    (tmp_path / "top.yaml").write_text("base: sub/middle.yaml\nname: top\n")
    cfg = load_config(ExperimentConfig, tmp_path / "top.yaml", ["model.hidden_size=16"])
    assert (cfg.name, cfg.seed, cfg.model.distance, cfg.model.offset, cfg.model.hidden_size) == ("top", 4, "discrete", "none", 16)


def test_base_chain_errors_name_the_file(tmp_path):
    (tmp_path / "a.yaml").write_text("base: b.yaml\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\n")
    with pytest.raises(ConfigError, match="chain comes back"):
        load_config(ExperimentConfig, tmp_path / "a.yaml")
    (tmp_path / "c.yaml").write_text("base: missing.yaml\n")
    with pytest.raises(ConfigError, match=r"missing.yaml \(the base of .*c.yaml\): config file not found"):
        load_config(ExperimentConfig, tmp_path / "c.yaml")
    (tmp_path / "root.yaml").write_text("model:\n  no_such_key: 1\n")
    (tmp_path / "d.yaml").write_text("base: root.yaml\nseed: 1\n")
    with pytest.raises(ConfigError, match=r"root.yaml: Key 'no_such_key' not in 'ModelConfig'"):
        load_config(ExperimentConfig, tmp_path / "d.yaml")
    (tmp_path / "e.yaml").write_text("seed: [1\n")
    with pytest.raises(ConfigError, match="e.yaml: not a valid YAML config"):
        load_config(ExperimentConfig, tmp_path / "e.yaml")
    (tmp_path / "f.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="f.yaml: expected a mapping"):
        load_config(ExperimentConfig, tmp_path / "f.yaml")


def test_frame_sizes_are_declared_once_under_model(tmp_path):
    cfg = load_config(ExperimentConfig, None, ["model.rgb_size=32", "model.depth_size=64"])
    assert (cfg.env.rgb_size, cfg.env.depth_size, cfg.sim.rgb_size, cfg.sim.depth_size) == (32, 64, 32, 64)
    same = tmp_path / "same.yaml"  # e.g. the config.yaml a run writes: repeats the derived values
    same.write_text("model:\n  rgb_size: 32\nenv:\n  rgb_size: 32\nsim:\n  rgb_size: 32\n  allow_sliding: false\n")
    assert load_config(ExperimentConfig, same).sim.rgb_size == 32
    stale = tmp_path / "stale.yaml"
    stale.write_text("sim:\n  rgb_size: 64\n")
    with pytest.raises(ConfigError, match="stale.yaml: sim.rgb_size=64 but model.rgb_size=48"):
        load_config(ExperimentConfig, stale)
    with pytest.raises(ConfigError, match="sim.allow_sliding=True but env.allow_sliding=False"):
        load_config(ExperimentConfig, None, ["sim.allow_sliding=true"])


def test_frame_size_mismatch_and_bad_values_are_named():
    with pytest.raises(ConfigError, match="env.rgb_size=64 but model.rgb_size=48"):
        load_config(ExperimentConfig, None, ["env.rgb_size=64"])
    with pytest.raises(ConfigError, match="train.algorithm"):
        load_config(ExperimentConfig, None, ["train.algorithm=sac"])
    with pytest.raises(ConfigError, match="ppo.num_mini_batches=8"):
        load_config(ExperimentConfig, None, ["ppo.num_mini_batches=8"])


@pytest.mark.parametrize("weights", [[], ["model.rgb_weights=pkg:encoders/compact-rgb.pt"]])
def test_frozen_encoders_without_weight_files_are_refused(weights):
    frozen = ["model.freeze_encoders=true", *weights]
    with pytest.raises(ConfigError, match=r"model\.freeze_encoders .*model\.depth_weights.*model\.allow_random_frozen_encoders") as e:
        load_config(ExperimentConfig, None, frozen)
    assert "\n" not in str(e.value) and ("model.rgb_weights" in str(e.value)) == (not weights)
    assert load_config(ExperimentConfig, None, [*frozen, "model.allow_random_frozen_encoders=true"]).model.freeze_encoders
    assert load_config(ExperimentConfig, None, [*frozen, "train.init_checkpoint=runs/x/best.pt"]).model.freeze_encoders


def test_the_shipped_configs_name_their_encoder_weights():
    from waypoint_vln.pretrain.config import load_pretrain_config

    paper = load_pretrain_config("pretrain-paper")
    for name in PAPER_VARIANTS:
        m = load_experiment(name).model
        assert (m.rgb_weights, m.depth_weights) == (f"{paper.out_dir}/rgb.pt", f"{paper.out_dir}/depth.pt")
    for name in ("il-wpn-dc", "il-hpn-c", "demo"):
        m = load_experiment(name).model
        assert (m.rgb_weights, m.depth_weights, m.freeze_encoders) == ("pkg:encoders/compact-rgb.pt", "pkg:encoders/compact-depth.pt", True)


def test_low_level_configs_render_the_forward_frame_only_and_waypoint_ones_refuse_it():
    clone = Path(__file__).resolve().parents[2] / "configs"
    for name in ("il-cma", "il-seq2seq"):
        assert load_config(ExperimentConfig, clone / f"{name}.yaml").env.render_frames == "forward"
    with pytest.raises(ConfigError, match="env.render_frames=forward with model.architecture='wpn'"):
        load_config(ExperimentConfig, None, ["env.render_frames=forward"])
