"""`waypoint-vln reproduce` and `waypoint-vln export-agent` on the tiny benchmark with a small
untrained checkpoint: the page is written, a rerun reuses every evaluation and writes the same
bytes, missing checkpoints and data give a row or one line, shipped agents are found through
`pkg:agents/` and refused on another benchmark version."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from cli_helpers import assert_clean_error, assert_ok, invoke

from waypoint_vln.builtin.benchmark import BENCHMARK_VERSION
from waypoint_vln.data.episodes import BENCHMARK_VERSION_KEY
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.pretrain.weights import file_sha256

EPISODES = 2


def small_checkpoint(path: Path, data_dir: Path, version=BENCHMARK_VERSION, init_seed: int = 0) -> Path:
    """An untrained 32 px WPN C/C trained (nominally) on `data_dir`'s train split with seed 0,
    with a resume state, as `waypoint-vln train` writes."""
    import torch

    from waypoint_vln.data.vocab import r2r_vocab
    from waypoint_vln.models.wpn import ModelConfig, WaypointPolicy

    torch.manual_seed(init_seed)
    config = ModelConfig(rgb_size=32, depth_size=32, compact_channels=[4, 8], hidden_size=16, instruction_hidden_size=8,
                         attention_size=8, rgb_feature_size=8, depth_feature_size=8, summary_size=8, context_size=8)
    policy = WaypointPolicy(config, torch.zeros(len(r2r_vocab()), 50), load_pretrained=False)
    benchmark = {"data_dir": str(data_dir), "split": "train", "episodes": 12, "version": version}
    experiment = {"name": "small", "seed": 0, "data_dir": str(data_dir), "out_dir": str(path.parent)}
    return policy.save(path, trainer="il", seed=0, benchmark=benchmark, counters={"epochs": 1}, experiment=experiment,
                       resume={"optimizer": {"state": torch.ones(3)}})


def write_manifest(path: Path, data: Path, agents: list[dict], ablations: list[str], fit: dict | None = None) -> Path:
    manifest = {"data": str(data), "splits": ["val_seen", "val_unseen"], "workers": 1, "rrt_iterations": 30,
                "agents": agents, "ablations": {"variant": "wpn-cc", "navigator": "cn", "seed": 0,
                                                "splits": ["val_unseen"], "instructions": ablations}}
    if fit is not None:
        manifest["fit"] = fit
    path.write_text(yaml.safe_dump(manifest))
    return path


def run_files(out: Path) -> dict[str, int]:
    """{run file: mtime in ns} of every evaluation under `out`."""
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in sorted(out.rglob("episodes.jsonl"))}


@pytest.fixture(scope="module")
def reproduced(tiny_dir, tmp_path_factory):
    """A first `reproduce` run: (manifest, out folder, results page, checkpoint, CLI output)."""
    root = tmp_path_factory.mktemp("reproduce")
    ckpt = small_checkpoint(root / "wpn-cc.pt", tiny_dir)
    agents = [{"variant": "wpn-cc", "checkpoint": str(ckpt), "navigator": "cn", "seed": 0},
              {"variant": "wpn-cc", "checkpoint": str(ckpt), "navigator": "dn", "seed": 0},
              {"variant": "hpn-c", "checkpoint": str(root / "missing.pt"), "navigator": "cn", "seed": 0},
              {"variant": "wpn-dc", "checkpoint": str(ckpt), "navigator": "cn", "seed": 0},
              {"variant": "wpn-cc", "checkpoint": str(ckpt), "navigator": "cn", "seed": 0, "trainer": "ppo"}]
    fit = {"variant": "wpn-cc", "navigator": "cn", "seed": 0, "split": "train", "episodes": 600}
    manifest = write_manifest(root / "manifest.yaml", tiny_dir, agents, ["padding", "other-path"], fit)
    out, page = root / "out", root / "results.md"
    result = assert_ok(invoke("reproduce", "--manifest", manifest, "--out", out, "--results", page, "--episodes", EPISODES))
    return manifest, out, page, ckpt, result.output


def row_cells(section: str, label: str) -> dict[str, str]:
    """The cells of the table row starting with `label` in `section`, keyed by its header."""
    lines = section.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith(f"| {label} |"))
    header = next(lines[i] for i in range(at, -1, -1) if lines[i].startswith("| agent |"))
    split = lambda line: [c.strip() for c in line.strip().strip("|").split("|")]  # noqa: E731
    return dict(zip(split(header), split(lines[at]), strict=True))


def test_reproduce_writes_the_tables(reproduced):
    _, out, page, _, output = reproduced
    text = page.read_text()
    table1 = text.split("## Table 1")[1].split("## Table 2")[0]
    cells = row_cells(table1.split("**val_unseen**")[1], "WPN C/C")
    ours = {k: v for k, v in cells.items() if not k.startswith("paper ")}
    assert len(ours) == 11 and ours["episodes"] == str(EPISODES) and all(c not in ("", "not trained") for c in ours.values())
    assert cells["paper SR"] == "34"   # the paper's Table 1, val-unseen, beside ours
    assert "| HPN -/C | not trained | - |" in table1 and "| WPN D/C | not evaluated |" in table1
    unmeasured = text.split("## Agents without numbers")[1]
    assert "- `hpn-c-cn-seed0` (val_seen, val_unseen): not trained: " in unmeasured and "missing.pt: no such checkpoint" in unmeasured
    assert "- `wpn-dc-cn-seed0` (val_seen, val_unseen): not evaluated: " in unmeasured
    assert "holds a wpn-cc model, the manifest says wpn-dc" in unmeasured
    assert "- `wpn-cc-cn-seed0-ppo` (val_seen, val_unseen): not evaluated: " in unmeasured
    assert "written by the il trainer, the manifest says ppo" in unmeasured
    table2 = text.split("## Table 2")[1].split("## Table 3")[0]
    assert "| WPN C/C + DN | " in table2 and "| WPN C/C + DN | not" not in table2
    assert "CMA" not in text.split("## Table 3")[1].split("## The paper")[0].split("**val_seen**")[1]   # not in the manifest
    for instruction in ("given", "padding", "other-path"):
        assert f"| val_unseen | {instruction} | " in text.split("## Instruction ablations of WPN C/C + CN")[1]
    summary = json.loads((out / "wpn-cc-cn-seed0" / "val_unseen-other-path" / "summary.json").read_text())
    assert summary["num_episodes"] == EPISODES
    assert f"--episodes {EPISODES}" in text and "(benchmark version" in text
    assert "hpn-c-cn-seed0 val_seen: not trained" in output


def test_a_rerun_reuses_every_evaluation_and_writes_the_same_page(reproduced):
    manifest, out, page, _, _ = reproduced
    before, files = page.read_bytes(), run_files(out)
    assert len(files) == 7   # WPN C/C with CN and DN on two splits, two ablations and the train sample
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", out, "--results", page, "--episodes", EPISODES))
    assert page.read_bytes() == before
    assert run_files(out) == files



def test_split_evaluates_one_of_the_manifests_splits(reproduced, tmp_path):
    manifest, out, _, _, _ = reproduced
    files, page = run_files(out), tmp_path / "val_unseen.md"
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", out, "--results", page, "--episodes", EPISODES,
                     "--split", "val_unseen"))
    assert run_files(out) == files                                   # its evaluations are reused
    text = page.read_text()
    assert "**val_unseen**" in text and "**val_seen**" not in text
    assert_clean_error(invoke("reproduce", "--manifest", manifest, "--out", out, "--split", "test"), "--split test", "val_seen")

def test_the_fit_check_evaluates_a_train_sample_without_sct(reproduced, tiny_dir):
    from waypoint_vln.data.episodes import load_split, spread_sample

    _, out, page, _, output = reproduced
    folder = out / "wpn-cc-cn-seed0" / f"train-sample{EPISODES}"      # the sample, at most --episodes
    run = json.loads((folder / "run.json").read_text())
    assert run["split"] == "train" and run["episodes"] == EPISODES and run["config"]["compute_sct"] is False
    logged = [json.loads(line)["episode_id"] for line in (folder / "episodes.jsonl").read_text().splitlines()]
    train = load_split(tiny_dir, "train")
    assert logged == [e.episode_id for e in spread_sample(train.episodes, EPISODES)]
    assert len({json.loads(line)["scene_id"] for line in (folder / "episodes.jsonl").read_text().splitlines()}) == 2
    assert json.loads((folder / "reproduce.json").read_text())["sample"] == EPISODES
    assert "sample" not in json.loads((out / "wpn-cc-cn-seed0" / "val_seen" / "reproduce.json").read_text())
    section = page.read_text().split("## What limits WPN C/C + CN")[1].split("## ")[0]
    assert f"| train sample | {EPISODES} | " in section and "| not computed |" in section
    assert f"| val_unseen | {EPISODES} | " in section and "Verdict: train sample SR " in section
    assert f"wpn-cc-cn-seed0 train-sample{EPISODES} (instruction given)" in output


def test_the_fit_check_measures_decision_quality_once(reproduced):
    manifest, out, page, _, _ = reproduced
    file = out / "wpn-cc-cn-seed0" / f"val_unseen-decisions{EPISODES}" / "decisions.json"   # at most --episodes
    kept = json.loads(file.read_text())
    assert set(kept["qualities"]) == {"given", "padding"} and kept["key"]["episodes"] == EPISODES
    assert kept["qualities"]["given"]["episodes"] == EPISODES
    decisions = page.read_text().split("### Each decision on the expert's own trajectories")[1].split("## ")[0]
    assert f"| given | {EPISODES} | " in decisions and f"| padding | {EPISODES} | " in decisions
    assert "The instruction changes the first step's heading" in decisions
    before = file.stat().st_mtime_ns
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", out, "--results", page, "--episodes", EPISODES))
    assert file.stat().st_mtime_ns == before                                 # same key: reused


def test_eval_sample_runs_episodes_spread_over_the_scenes(tiny_dir, tmp_path):
    out = tmp_path / "run"
    assert_ok(invoke("eval", "--agent", "forward", "--data", tiny_dir, "--split", "train", "--sample", 4, "--no-sct",
                     "--out", out))
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 4 and len({r["scene_id"] for r in records}) == 2
    assert_clean_error(invoke("eval", "--agent", "forward", "--data", tiny_dir, "--sample", 2, "--max-episodes", 2,
                              "--out", tmp_path / "other"), "--max-episodes or --sample")


def test_a_changed_checkpoint_is_evaluated_again(reproduced, tiny_dir, tmp_path):
    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.reproduce.manifest import load_manifest
    from waypoint_vln.reproduce.runner import measure, run_folder

    manifest_path, out, _, ckpt, _ = reproduced
    manifest = load_manifest(manifest_path)
    entry, split = manifest.agents[1], load_split(tiny_dir, "val_seen")   # WPN C/C with DN
    folder = run_folder(out, entry, "val_seen")
    first = (folder / "episodes.jsonl").stat().st_mtime_ns
    assert measure(manifest, entry, split, "given", out, EPISODES) is not None
    assert (folder / "episodes.jsonl").stat().st_mtime_ns == first            # same bytes: reused
    small_checkpoint(ckpt, tiny_dir, init_seed=1)                              # retrained: other weights
    measure(manifest, entry, split, "given", out, EPISODES)
    assert (folder / "episodes.jsonl").stat().st_mtime_ns != first
    assert json.loads((folder / "reproduce.json").read_text())["checkpoint_sha256"] == file_sha256(ckpt)


def test_missing_data_and_bad_manifests_give_one_line(tmp_path, tiny_dir):
    ckpt = small_checkpoint(tmp_path / "a.pt", tiny_dir)
    agent = {"variant": "wpn-cc", "checkpoint": str(ckpt), "navigator": "cn", "seed": 0}
    missing = write_manifest(tmp_path / "m1.yaml", tmp_path / "nowhere", [agent], [])
    assert_clean_error(invoke("reproduce", "--manifest", missing, "--out", tmp_path / "o", "--quick"),
                       "nowhere", "no val_seen split", "data generate")
    bad = write_manifest(tmp_path / "m2.yaml", tiny_dir, [{**agent, "variant": "wpn-xx"}], [])
    assert_clean_error(invoke("reproduce", "--manifest", bad, "--out", tmp_path / "o", "--quick"), "agents[0]", "wpn-xx")
    lowlevel = write_manifest(tmp_path / "m3.yaml", tiny_dir, [{**agent, "navigator": "lowlevel"}], [])
    assert_clean_error(invoke("reproduce", "--manifest", lowlevel, "--out", tmp_path / "o", "--quick"), "navigator", "cn or dn")
    assert_clean_error(invoke("reproduce", "--manifest", tmp_path / "none.yaml"), "none.yaml")
    assert not (tmp_path / "o").exists()


def test_the_shipped_manifest_loads():
    from waypoint_vln.reproduce.manifest import load_manifest

    manifest = load_manifest("reproduce")
    assert {e.variant for e in manifest.agents} == {"wpn-cc", "wpn-dc", "wpn-dd", "wpn-d-", "hpn-c", "hpn--", "cma", "seq2seq"}
    assert all(e.checkpoint.startswith("pkg:agents/") for e in manifest.agents)
    assert manifest.ablated_entry().key == "wpn-dc-cn-seed0"
    assert manifest.fit_entry().key == "wpn-dc-cn-seed0" and (manifest.fit.split, manifest.fit.episodes) == ("train", 600)


@pytest.fixture
def agents_dir(tmp_path, monkeypatch) -> Path:
    """A stand-in for the package's resources folder: `pkg:agents/NAME.pt` resolves into it."""
    import waypoint_vln.models.encoders as encoders

    monkeypatch.setattr(encoders, "SHIPPED_WEIGHTS_DIR", tmp_path / "resources")
    return tmp_path / "resources" / "agents"


def test_export_agent_writes_the_checkpoint_and_its_sidecar(tiny_dir, tmp_path, agents_dir):
    ckpt = small_checkpoint(tmp_path / "run" / "best.pt", tiny_dir)
    assert_clean_error(invoke("export-agent", ckpt, "wpn-cc", "--agents-dir", agents_dir), "TensorBoard", "--training-seconds")
    assert_ok(invoke("export-agent", ckpt, "wpn-cc", "--agents-dir", agents_dir, "--training-seconds", 61.25))
    shipped = agents_dir / "wpn-cc.pt"
    meta = json.loads(shipped.with_suffix(".json").read_text())
    assert meta["sha256"] == file_sha256(shipped) and meta["name"] == "wpn-cc" and meta["variant"] == "wpn-cc"
    assert (meta["seed"], meta["trainer"], meta["training"]["seconds"]) == (0, "il", 61.2)
    assert meta["benchmark"]["version"] == BENCHMARK_VERSION
    assert meta["benchmark"]["split_sha256"] == file_sha256(tiny_dir / "train" / "train.json.gz")
    # the training machine's folders are not shipped: data/<profile or folder name>, runs/<agent>
    assert meta["config"] == {**Checkpoint.read(ckpt).experiment, "data_dir": "data/data", "out_dir": "runs/wpn-cc"}
    assert meta["benchmark"]["data_dir"] == Checkpoint.read(shipped).benchmark["data_dir"] == "data/data"
    assert str(tmp_path) not in shipped.with_suffix(".json").read_text()
    original, exported = Checkpoint.read(ckpt), Checkpoint.read(shipped)
    assert exported.resume == {} and original.resume
    assert all((exported.model_state[k] == v).all() for k, v in original.model_state.items())
    assert shipped.stat().st_size < ckpt.stat().st_size
    assert_clean_error(invoke("export-agent", ckpt, "wpn-cc", "--agents-dir", agents_dir, "--training-seconds", 1), "--overwrite")
    assert_clean_error(invoke("export-agent", ckpt, "WPN CC", "--agents-dir", agents_dir, "--training-seconds", 1), "agent name")
    out = tmp_path / "eval"
    assert_ok(invoke("eval", "--checkpoint", "pkg:agents/wpn-cc.pt", "--data", tiny_dir, "--split", "val_unseen",
                     "--out", out, "--no-sct", "--max-episodes", 1))
    assert json.loads((out / "run.json").read_text())["agent"].startswith("pkg:agents/wpn-cc.pt")


def _old_version(raw):
    raw[BENCHMARK_VERSION_KEY] = "0"


def test_a_shipped_agent_of_another_benchmark_version_is_refused(tiny_dir, broken_copy, tmp_path, agents_dir):
    old_data = broken_copy(_old_version, split="train")
    ckpt = small_checkpoint(tmp_path / "run" / "best.pt", old_data, version="0")
    assert_clean_error(invoke("export-agent", ckpt, "old", "--agents-dir", agents_dir, "--data", tiny_dir,
                              "--training-seconds", 5), "benchmark version", "trained on version 0")
    assert_ok(invoke("export-agent", ckpt, "old", "--agents-dir", agents_dir, "--training-seconds", 5))
    assert json.loads((agents_dir / "old.json").read_text())["benchmark"]["version"] == "0"
    out = tmp_path / "eval"
    assert_clean_error(invoke("eval", "--checkpoint", "pkg:agents/old.pt", "--data", tiny_dir, "--out", out, "--no-sct"),
                       "pkg:agents/old.pt", "trained on benchmark version 0", f"version {BENCHMARK_VERSION}")
    assert not out.exists()
    manifest = write_manifest(tmp_path / "m.yaml", tiny_dir,
                              [{"variant": "wpn-cc", "checkpoint": "pkg:agents/old.pt", "navigator": "cn", "seed": 0}], [])
    page = tmp_path / "results.md"
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", tmp_path / "o", "--results", page, "--quick"))
    assert "| WPN C/C | not evaluated |" in page.read_text()
    assert "pkg:agents/old.pt: trained on benchmark version 0" in page.read_text()
    (agents_dir / "old.pt").write_bytes((agents_dir / "old.pt").read_bytes() + b"x")   # replaced without a new sidecar
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", tmp_path / "o", "--results", page, "--quick"))
    assert "do not match the recorded sha256" in page.read_text()


def test_a_failing_evaluation_is_listed_and_the_others_still_run(tiny_dir, tmp_path):
    ckpt = small_checkpoint(tmp_path / "a.pt", tiny_dir)
    manifest = {"data": str(tiny_dir), "splits": ["val_seen"], "workers": 1, "rrt_iterations": 30,
                "agents": [{"variant": "wpn-cc", "checkpoint": str(ckpt), "navigator": "cn", "seed": 0}],
                "ablations": {"variant": "wpn-cc", "splits": ["val_seen"], "instructions": ["other-path"]}}
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(manifest))
    page = tmp_path / "results.md"
    assert_clean_error(invoke("reproduce", "--manifest", tmp_path / "m.yaml", "--out", tmp_path / "o", "--results", page,
                              "--episodes", 1), "1 evaluation(s) failed", "wpn-cc-cn-seed0 val_seen other-path")
    text = page.read_text()
    assert "| val_seen | other-path | evaluation failed |" in text     # tiny's val_seen scenes hold one path each
    assert "holds only path" in text.split("## Agents without numbers")[1]
    assert "| WPN C/C | evaluation failed |" not in text and (tmp_path / "o" / "wpn-cc-cn-seed0" / "val_seen" / "summary.json").is_file()


def test_the_low_level_baseline_gets_its_row(tiny_dir, tmp_path):
    pytest.importorskip("waypoint_vln.models.cma", reason="the CMA baseline model (models/cma.py) is not in this tree")
    import torch

    from waypoint_vln.data.vocab import r2r_vocab
    from waypoint_vln.models.variants import build_policy, variant

    config = variant("cma", rgb_size=32, depth_size=32, compact_channels=[4, 8], hidden_size=16, instruction_hidden_size=8,
                     attention_size=8, rgb_feature_size=8, depth_feature_size=8, summary_size=8, context_size=8,
                     rgb_weights=None, depth_weights=None, freeze_encoders=False)
    policy = build_policy(config, torch.zeros(len(r2r_vocab()), 50), load_pretrained=False)
    ckpt = policy.save(tmp_path / "cma.pt", trainer="il", seed=0,
                       benchmark={"data_dir": str(tiny_dir), "split": "train", "episodes": 12, "version": BENCHMARK_VERSION})
    manifest = write_manifest(tmp_path / "m.yaml", tiny_dir,
                              [{"variant": "cma", "checkpoint": str(ckpt), "navigator": "lowlevel", "seed": 0}], [])
    page = tmp_path / "results.md"
    assert_ok(invoke("reproduce", "--manifest", manifest, "--out", tmp_path / "o", "--results", page, "--episodes", 1))
    table3 = page.read_text().split("## Table 3")[1].split("**val_unseen**")[1]
    cells = row_cells(table3, "CMA (low-level)")
    assert list(cells.values())[1] not in ("not trained", "not evaluated", "-") and cells["episodes"] == "1"
    run = json.loads((tmp_path / "o" / "cma-lowlevel-seed0" / "val_unseen" / "episodes.jsonl").read_text().splitlines()[0])
    assert run["waypoints"] == [] and all(isinstance(a, int) for a in run["actions"])   # low-level actions, no waypoints
