"""`waypoint-vln data check | stats | generate` on the tiny benchmark and on bad input."""

from __future__ import annotations

from typer.testing import CliRunner

from waypoint_vln.cli import app
from waypoint_vln.fileio import read_json, write_json

runner = CliRunner()


def test_check_passes_on_the_tiny_benchmark(tiny_benchmark):
    result = runner.invoke(app, ["data", "check", str(tiny_benchmark)])
    assert result.exit_code == 0, result.output
    assert result.output.count(", ok") == 5


def test_check_reports_bad_episodes_and_fails(tiny_benchmark, tmp_path):
    raw = read_json(tiny_benchmark / "val_seen" / "val_seen.json.gz")
    raw["episodes"][0]["start_rotation"] = [0.0, 0.0, 0.0, 3.0]
    del raw["episodes"][1]["goals"]
    raw["episodes"][2]["scene_id"] = "procgen/missing/missing.glb"
    path = write_json(tmp_path / "data" / "val_seen" / "val_seen.json.gz", raw)
    (tmp_path / "data" / "scenes").symlink_to(tiny_benchmark / "scenes")
    result = runner.invoke(app, ["data", "check", str(path)])
    assert result.exit_code == 1
    assert "3 problem(s)" in result.output
    assert "episode 1: field 'start_rotation'" in result.output
    assert "episode 2: field 'goals'" in result.output
    assert "episode 3: field 'scene_id'" in result.output


def test_stats_prints_the_table_beside_a_reference(tiny_benchmark):
    reference = tiny_benchmark / "val_seen" / "val_seen.json.gz"
    result = runner.invoke(app, ["data", "stats", str(tiny_benchmark / "val_unseen" / "val_unseen.json.gz"),
                                 "--reference", str(reference)])
    assert result.exit_code == 0, result.output
    assert "reference: val_seen" in result.output
    assert str(len(read_json(reference)["episodes"])) in result.output
    assert "words per instruction" in result.output


def test_stats_prints_the_table_beside_the_real_val_unseen(tiny_benchmark, r2r_ce_dir):
    result = runner.invoke(app, ["data", "stats", str(tiny_benchmark / "val_unseen" / "val_unseen.json.gz"),
                                 "--reference", str(r2r_ce_dir / "val_unseen" / "val_unseen.json.gz")])
    assert result.exit_code == 0, result.output
    assert "reference: val_unseen" in result.output and "1839" in result.output
    assert "words per instruction" in result.output


def test_generate_rejects_an_unknown_profile(tmp_path):
    result = runner.invoke(app, ["data", "generate", "--profile", "huge", "--out", str(tmp_path)])
    assert result.exit_code != 0 and "unknown profile" in result.output


def test_stats_reports_language_divergences_against_the_reference(tiny_benchmark):
    reference = tiny_benchmark / "val_seen" / "val_seen.json.gz"
    result = runner.invoke(app, ["data", "stats", str(tiny_benchmark / "val_unseen" / "val_unseen.json.gz"),
                                 "--reference", str(reference)])
    assert result.exit_code == 0, result.output
    for label in ("distinct words", "top-10 openings, sentence share", "distinct 3-word phrases / all",
                  "unigram JSD to reference, bits", "bigram JSD to reference, bits"):
        assert label in result.output, label
