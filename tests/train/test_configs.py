"""Every shipped experiment config loads, validates, and names a paper variant; mismatches are clear."""

from pathlib import Path

import pytest

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.models.variants import variant_name
from waypoint_vln.train.config import ExperimentConfig

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.yaml"))


def test_the_paper_variants_and_recipes_are_shipped():
    names = {p.stem for p in CONFIGS}
    assert {"wpn-cc", "wpn-dc", "wpn-dd", "wpn-d-", "hpn-c", "hpn--", "il-wpn-dc", "il-hpn-c", "demo"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_config_loads(path):
    cfg = load_config(ExperimentConfig, path)
    stem = path.stem.removeprefix("il-")
    if stem != "demo":
        assert variant_name(cfg.model) == stem
        assert cfg.train.algorithm == ("il" if path.stem.startswith("il-") else "ppo")
    if cfg.train.algorithm == "ppo":
        assert (cfg.ppo.lr, cfg.ppo.entropy_coef, cfg.ppo.offset_reg_coef, cfg.ppo.sync_fraction) == (2e-4, 0.1, 0.1146, 0.6)


def test_frame_size_mismatch_and_bad_values_are_named():
    with pytest.raises(ConfigError, match="env.rgb_size=64 but model.rgb_size=48"):
        load_config(ExperimentConfig, None, ["env.rgb_size=64"])
    with pytest.raises(ConfigError, match="train.algorithm"):
        load_config(ExperimentConfig, None, ["train.algorithm=sac"])
    with pytest.raises(ConfigError, match="ppo.num_mini_batches=8"):
        load_config(ExperimentConfig, None, ["ppo.num_mini_batches=8"])
