"""`pretrain` and frozen-encoder configs end with one clear line on bad input (cli_helpers)."""

from __future__ import annotations

from cli_helpers import assert_clean_error, assert_ok, invoke


def test_training_frozen_encoders_without_weights_is_one_line(tiny_dir, tmp_path):
    result = invoke("train", "--config", "il-wpn-dc", "--set", f"data_dir={tiny_dir}", "--set", f"out_dir={tmp_path / 'run'}",
                    "--set", "model.depth_weights=null")
    line = assert_clean_error(result, "model.freeze_encoders", "model.depth_weights", "model.allow_random_frozen_encoders")
    assert "model.rgb_weights" not in line
    assert not (tmp_path / "run").exists()


def test_pretrain_bad_input_is_one_line(tiny_dir, tmp_path):
    out = tmp_path / "run"
    common = ("--config", "pretrain-compact", "--set", f"data_dir={tiny_dir}", "--set", f"out_dir={out}", "--no-progress")
    assert_clean_error(invoke("pretrain", *common, "--set", "model.freeze_encoders=true"), "model.freeze_encoders", "pretraining trains")
    assert_clean_error(invoke("pretrain", *common, "--resume"), "--resume", "latest.pt")
    assert_clean_error(invoke("pretrain", "--config", "pretrain-nope"), "pretrain-nope", "pretrain-compact", "pretrain-paper")
    assert_clean_error(invoke("pretrain", *common, "--set", f"data_dir={tmp_path / 'none'}"), "train", "no train episodes")
    assert not out.exists()


def test_pretrain_runs_and_writes_weight_files(tiny_dir, tmp_path):
    out = tmp_path / "run"
    result = assert_ok(invoke("pretrain", "--config", "pretrain-compact", "--set", f"data_dir={tiny_dir}", "--set", f"out_dir={out}",
                              "--set", "pretrain.poses_per_scene=1", "--set", "pretrain.epochs=1", "--no-progress"))
    assert f"rgb weights: {out / 'rgb.pt'}" in result.output and (out / "depth.json").is_file()
