"""`eval` and `robot` on bad input: broken data, unrunnable episodes, reused and interrupted run
directories, bad checkpoints, run directories and robot profiles."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from cli_helpers import assert_clean_error, assert_ok, invoke

from waypoint_vln.builtin.benchmark import BENCHMARK_VERSION
from waypoint_vln.data.episodes import BENCHMARK_VERSION_KEY, load_split
from waypoint_vln.eval.evaluator import EvalConfig, builtin_agent, evaluate
from waypoint_vln.eval.motion_model import MotionModel, MotionModelError
from waypoint_vln.eval.run_dir import EPISODES_FILE, read_episode_log
from waypoint_vln.eval.sct import _Tree
from waypoint_vln.fileio import DataFileError, read_json

SPLIT = "val_unseen"
FAST = ["--agent", "oracle-cn", "--no-sct"]


def eval_args(data, out, *extra):
    return ["eval", *FAST, "--data", data, "--split", SPLIT, "--out", out, *extra]


@pytest.fixture(scope="module")
def intact_run(tiny_dir, tmp_path_factory):
    """An uninterrupted `eval --agent oracle-cn --no-sct` of tiny's val_unseen."""
    out = tmp_path_factory.mktemp("intact") / "run"
    assert_ok(invoke(*eval_args(tiny_dir, out)))
    return out


def records_by_id(run_dir) -> dict[str, dict]:
    return {str(r["episode_id"]): r for r in read_episode_log(run_dir / EPISODES_FILE)}


def test_unrunnable_episodes_are_reported_and_skipped(broken_copy, intact_run, island_goal, tmp_path):
    def change(raw):
        goals = [e["goals"][0] for e in raw["episodes"][:3]]
        goals[0]["position"] = [500.0, 0.0, 500.0]      # outside the house: infinite geodesic
        goals[1]["position"][1] += 50.0                  # 50 m above the real goal
        goals[2]["position"] = island_goal               # an island the start cannot reach

    data = broken_copy(change)
    out = tmp_path / "run"
    result = assert_ok(invoke(*eval_args(data, out)))
    for episode_id, words in (("1", "off the walkable area"), ("2", "above the walkable floor"), ("3", "not reachable")):
        assert any(line.startswith(f"skipped episode {episode_id}: goals[0].position") and words in line
                   for line in result.output.splitlines()), result.output
    summary = read_json(out / "summary.json")
    assert summary["num_skipped"] == 3 and sorted(summary["skipped"]) == ["1", "2", "3"]
    assert summary["num_episodes"] == 6
    scored, intact = records_by_id(out), records_by_id(intact_run)
    assert sorted(scored) == sorted(set(intact) - {"1", "2", "3"})
    assert all(scored[i]["metrics"] == intact[i]["metrics"] for i in scored)   # the rest are scored as usual
    assert "| skipped episodes | | 3 |" in (out / "summary.md").read_text()


@pytest.mark.parametrize(("change", "words"), [
    (lambda raw: raw["episodes"][1].update(episode_id=raw["episodes"][0]["episode_id"]), ["episode 1", "'episode_id'", "duplicate"]),
    (lambda raw: raw["episodes"][0].update(scene_id="../../../outside/evil.glb"), ["episode 1", "'scene_id'"]),
    (lambda raw: raw["episodes"][0].update(scene_id="/etc/evil.glb"), ["episode 1", "'scene_id'", "absolute"]),
    (lambda raw: raw["episodes"][0].update(start_rotation=[0, 0, "a", 1]), ["episode 1", "'start_rotation'"]),
    (lambda raw: raw["episodes"][0]["goals"][0].update(radius=-3.0), ["episode 1", "'goals[0].radius'"]),
    (lambda raw: raw["episodes"][0]["info"].update(geodesic_distance=float("nan")), ["episode 1", "'info.geodesic_distance'"]),
    (lambda raw: raw.pop("instruction_vocab"), ["'instruction_vocab'", "missing"]),
])
def test_eval_refuses_broken_splits_with_one_line(broken_copy, tmp_path, change, words):
    data = broken_copy(change)
    out = tmp_path / "run"
    assert_clean_error(invoke(*eval_args(data, out)), f"{SPLIT}.json.gz", *words)
    assert not out.exists()


def test_eval_on_unparsable_split_prints_one_line(broken_copy, tmp_path):
    data = broken_copy(lambda raw: None)
    (data / SPLIT / f"{SPLIT}.json.gz").write_bytes(gzip.compress(b"{ not json"))
    assert_clean_error(invoke(*eval_args(data, tmp_path / "run")), f"{SPLIT}.json.gz", "JSON")
    (data / SPLIT / f"{SPLIT}_gt.json.gz").write_bytes(b"garbage")
    (data / SPLIT / f"{SPLIT}.json.gz").unlink()
    assert_clean_error(invoke(*eval_args(data, tmp_path / "run")), f"{SPLIT}.json.gz", "not found")


def test_eval_never_writes_outside_data_and_out(broken_copy, tiny_dir, tmp_path):
    outside = tmp_path / "a" / "outside"
    outside.mkdir(parents=True)
    (outside / "evil.glb").write_bytes(next((tiny_dir / "scenes").rglob("*.glb")).read_bytes())
    data = broken_copy(lambda raw: [e.update(scene_id="../../../outside/evil.glb") for e in raw["episodes"]])
    assert_clean_error(invoke(*eval_args(data, tmp_path / "run")), "scene_id")
    assert [p.name for p in outside.iterdir()] == ["evil.glb"]


def test_a_second_eval_into_the_same_out_is_refused(tiny_dir, intact_run, tmp_path):
    out = tmp_path / "run"
    assert_ok(invoke(*eval_args(tiny_dir, out, "--max-episodes", "2")))
    before = (out / EPISODES_FILE).read_bytes()
    assert_clean_error(invoke(*eval_args(tiny_dir, out)), str(out), "--overwrite", "--resume")
    assert (out / EPISODES_FILE).read_bytes() == before
    assert_clean_error(invoke(*eval_args(tiny_dir, out, "--overwrite", "--resume")), "not both")


def test_overwrite_clears_the_old_report(tiny_dir, intact_run, tmp_path):
    out = tmp_path / "run"
    assert_ok(invoke(*eval_args(tiny_dir, out, "--max-episodes", "2")))
    (out / "report").mkdir()
    (out / "report" / "index.html").write_text("<html>old run</html>")
    (out / "notes.txt").write_text("mine")
    assert_ok(invoke(*eval_args(tiny_dir, out, "--overwrite")))
    assert not (out / "report").exists() and (out / "notes.txt").read_text() == "mine"
    assert (out / "summary.json").read_bytes() == (intact_run / "summary.json").read_bytes()
    assert (out / EPISODES_FILE).read_bytes() == (intact_run / EPISODES_FILE).read_bytes()


class _Interrupted(KeyboardInterrupt):
    pass


class _StopsBeforeEpisode:
    """The oracle, interrupted (like a kill) when its `stop_at`-th episode starts."""

    def __init__(self, stop_at: int):
        self.agent, self.stop_at, self.started = builtin_agent("oracle-cn")[0](), stop_at, 0

    def __getattr__(self, name):
        return getattr(self.agent, name)

    def reset(self, episode, env):
        self.started += 1
        if self.started == self.stop_at:
            raise _Interrupted
        self.agent.reset(episode, env)


def test_an_interrupted_eval_keeps_its_finished_episodes_and_resumes(tiny_dir, intact_run, tmp_path):
    out = tmp_path / "run"
    split = load_split(tiny_dir, SPLIT)
    config = EvalConfig(navigator="cn", compute_sct=False)   # what `eval --agent oracle-cn --no-sct` runs
    with pytest.raises(_Interrupted):
        evaluate(lambda: _StopsBeforeEpisode(4), split, out, config, progress=False, description="oracle-cn")
    finished = read_episode_log(out / EPISODES_FILE)
    assert [str(r["episode_id"]) for r in finished] == [str(e.episode_id) for e in split.episodes[:3]]
    assert read_json(out / "run.json")["status"] == "running"
    with (out / EPISODES_FILE).open("a") as log:   # a kill in the middle of writing the 4th line
        log.write('{"episode_id": 4, "positions": [[0.1, ')
    assert_clean_error(invoke(*eval_args(tiny_dir, out)), "--resume")
    assert_clean_error(invoke(*eval_args(tiny_dir, out, "--resume", "--max-episodes", "5")), "--resume", "episodes")
    assert_ok(invoke(*eval_args(tiny_dir, out, "--resume")))
    for name in ("summary.json", EPISODES_FILE, "predictions.json"):
        assert (out / name).read_bytes() == (intact_run / name).read_bytes(), name
    assert read_json(out / "run.json")["status"] == "complete"


def test_episode_log_refuses_a_broken_middle_line(tmp_path):
    (tmp_path / EPISODES_FILE).write_text('{"episode_id": 1}\n{broken\n{"episode_id": 3}\n')
    with pytest.raises(DataFileError, match="line 2"):
        read_episode_log(tmp_path / EPISODES_FILE)


@pytest.mark.parametrize(("content", "words"), [
    (None, ["missing.pt", "not found"]),
    (b"", ["ckpt.pt"]),
    (b"garbage bytes", ["ckpt.pt"]),
])
def test_bad_checkpoints_print_one_line(tiny_dir, tmp_path, content, words):
    path = tmp_path / ("missing.pt" if content is None else "ckpt.pt")
    if content is not None:
        path.write_bytes(content)
    out = tmp_path / "run"
    assert_clean_error(invoke("eval", "--checkpoint", path, "--data", tiny_dir, "--out", out), *words)
    assert not out.exists()


def test_a_torch_file_that_is_no_checkpoint_prints_one_line(tiny_dir, tmp_path):
    import torch

    torch.save({"weights": [1, 2, 3]}, tmp_path / "other.pt")
    assert_clean_error(invoke("eval", "--checkpoint", tmp_path / "other.pt", "--data", tiny_dir, "--out", tmp_path / "run"),
                       "other.pt", "checkpoint")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_checkpoint_whose_weights_do_not_load_prints_one_line(tiny_dir, tmp_path, workers):
    import dataclasses

    import torch

    from waypoint_vln.models.checkpoint import Checkpoint
    from waypoint_vln.models.wpn import ModelConfig

    path = tmp_path / "ckpt.pt"
    Checkpoint(dataclasses.asdict(ModelConfig()), {"bogus": torch.zeros(2)}, vocab_size=10, embedding_dim=50).write(path)
    out = tmp_path / "run"
    assert_clean_error(invoke("eval", "--checkpoint", path, "--data", tiny_dir, "--out", out, "--workers", workers), "ckpt.pt")
    assert not out.exists()


def _small_checkpoint(path, benchmark: dict):
    """A loadable (untrained) 32 px policy checkpoint whose training data had `benchmark`."""
    import torch

    from waypoint_vln.data.vocab import r2r_vocab
    from waypoint_vln.models.wpn import ModelConfig, WaypointPolicy

    config = ModelConfig(rgb_size=32, depth_size=32, compact_channels=[4, 8], hidden_size=16, instruction_hidden_size=8,
                         attention_size=8, rgb_feature_size=8, depth_feature_size=8, summary_size=8, context_size=8)
    policy = WaypointPolicy(config, torch.zeros(len(r2r_vocab()), 50), load_pretrained=False)
    return policy.save(path, benchmark=benchmark)


def _without_version(raw):
    del raw[BENCHMARK_VERSION_KEY]


@pytest.mark.parametrize(("trained", "change", "refused"), [
    ({"version": "0"}, None, True),                   # trained on another version of the built-in benchmark
    ({"version": BENCHMARK_VERSION}, None, False),    # the same version
    ({}, None, False),                                # a checkpoint written before versions were recorded
    ({"version": None}, None, False),                 # trained on data without a version (real R2R-CE)
    ({"version": "0"}, _without_version, False),      # evaluated on data without a version (real R2R-CE)
])
def test_eval_refuses_a_checkpoint_of_another_benchmark_version(tiny_dir, broken_copy, tmp_path, trained, change, refused):
    data = tiny_dir if change is None else broken_copy(change)
    path = _small_checkpoint(tmp_path / "ckpt.pt", trained)
    out = tmp_path / "run"
    args = ["eval", "--checkpoint", path, "--data", data, "--split", SPLIT, "--out", out, "--no-sct", "--max-episodes", "1"]
    if refused:
        line = assert_clean_error(invoke(*args), "ckpt.pt", "benchmark version 0", f"version {BENCHMARK_VERSION}",
                                  "--allow-benchmark-mismatch")
        assert SPLIT in line
        assert not out.exists()
        args.append("--allow-benchmark-mismatch")
    assert_ok(invoke(*args))
    assert len(read_episode_log(out / EPISODES_FILE)) == 1


def test_compare_on_missing_empty_and_wrong_run_dirs(intact_run, tmp_path):
    (tmp_path / "empty").mkdir()
    assert_clean_error(invoke("eval", "--compare", intact_run, tmp_path / "missing"), "missing", "summary.json")
    assert_clean_error(invoke("eval", "--compare", tmp_path / "empty"), "empty", "summary.json")
    assert_clean_error(invoke("eval", "--compare"), "run directories")
    (tmp_path / "empty" / "summary.json").write_text("[1, 2]")
    assert_clean_error(invoke("eval", "--compare", tmp_path / "empty"), "summary.json", "not a run summary")
    (tmp_path / "empty" / "summary.json").write_text(json.dumps({"success": "high"}))
    assert_clean_error(invoke("eval", "--compare", tmp_path / "empty"), "summary.json", "'success'")
    (tmp_path / "empty" / "summary.json").write_text("{")
    assert_clean_error(invoke("eval", "--compare", tmp_path / "empty"), "summary.json", "JSON")


@pytest.mark.parametrize(("split", "words"), [("nope", ["nope.json.gz", "not found"]), ("../data/val_unseen", ["split", "not a path"]),
                                              ("", ["split"])])
def test_bad_split_names_print_one_line(tiny_dir, tmp_path, split, words):
    out = tmp_path / "run"
    assert_clean_error(invoke("eval", *FAST, "--data", tiny_dir, "--split", split, "--out", out), *words)
    assert not out.exists()


def _timings(tmp_path, rows) -> str:
    path = tmp_path / "timings.csv"
    path.write_text("command,amount,seconds\n" + "".join(f"{c},{a},{s}\n" for c, a, s in rows))
    return path


GOOD_ROTATIONS = [("rotate", a, 0.000358 * a * a + 0.108 * a + 2.23) for a in (15, 45, 90, 180)]
GOOD_TRANSLATIONS = [("translate", x, 4.2 * x + 0.362) for x in (0.25, 1.0, 2.0)]


@pytest.mark.parametrize(("rows", "words"), [
    ([("rotate", 15, -4.0)] + GOOD_ROTATIONS[1:] + GOOD_TRANSLATIONS, ["row 1", "positive"]),
    (GOOD_ROTATIONS + [("translate", 0.25, 9.0), ("translate", 1.0, 5.0), ("translate", 2.0, 1.0)], ["translation", "grow"]),
    ([("rotate", 15, 9.0), ("rotate", 45, 7.0), ("rotate", 90, 5.0), ("rotate", 180, 1.0)] + GOOD_TRANSLATIONS, ["rotation", "fall"]),
    ([("rotate", 15, 0.0)] + GOOD_ROTATIONS[1:] + GOOD_TRANSLATIONS, ["row 1", "positive"]),
])
def test_robot_fit_refuses_timings_that_give_no_motion_model(tmp_path, rows, words):
    out = tmp_path / "bot.yaml"
    assert_clean_error(invoke("robot", "fit", _timings(tmp_path, rows), "--out", out), "timings.csv", *words)
    assert not out.exists()


def test_robot_fit_accepts_exact_timings_through_the_origin(tmp_path):
    rows = [("rotate", a, 0.1 * a) for a in (10, 20, 30)] + [("translate", x, 4.0 * x) for x in (1.0, 2.0)]
    assert_ok(invoke("robot", "fit", _timings(tmp_path, rows), "--out", tmp_path / "bot.yaml"))
    model = MotionModel.load(tmp_path / "bot.yaml")
    assert model.rotate_constant == 0.0 and model.translate_constant == 0.0


def test_bad_robot_profiles_are_refused_before_anything_runs(tiny_dir, tmp_path):
    profile = tmp_path / "bot.yaml"
    profile.write_text("rotation: {quadratic: 0.0, linear: 0.1, constant: 2.0}\ntranslation: {linear: -4.2, constant: 0.3}\n")
    out = tmp_path / "run"
    assert_clean_error(invoke("eval", "--agent", "oracle-cn", "--data", tiny_dir, "--out", out, "--robot", profile),
                       "bot.yaml", "translation")
    assert not out.exists()
    assert_clean_error(invoke("robot", "show", profile), "bot.yaml")
    profile.write_text("rotation: [1, 2]\n")
    assert_clean_error(invoke("robot", "show", profile), "bot.yaml")


def test_motion_models_with_negative_times_cannot_be_built():
    with pytest.raises(MotionModelError, match="rotation"):
        MotionModel("r", -0.01, 0.1, 2.0, 4.2, 0.36)    # falls (to negative times) before 360 deg
    with pytest.raises(MotionModelError, match="translation"):
        MotionModel("t", 0.0, 0.1, 2.0, 0.0, 0.36)      # moving costs nothing
    assert MotionModel("ok", -1e-5, 0.1, 2.0, 4.2, 0.0).rotation_time(360) > 0


def test_rrt_tree_walks_stop_on_a_cycle():
    tree = _Tree(4, np.zeros(2), 0.0)
    a = tree.add(0, np.array([1.0, 0.0]), 0.0, 1.0)
    b = tree.add(a, np.array([2.0, 0.0]), 0.0, 2.0)
    tree.parent[a], tree.children[b] = b, [a]          # a <-> b: what negative costs could build
    with pytest.raises(RuntimeError, match="cycle"):
        tree.path_to(b)
    with pytest.raises(RuntimeError, match="cycle"):
        tree._shift_subtree(a, 1.0)


def test_a_corrupt_scene_skips_its_episodes_and_says_why(broken_copy, tmp_path):
    data = broken_copy(lambda raw: None)
    scene = data / "scenes" / read_json(data / SPLIT / f"{SPLIT}.json.gz")["episodes"][0]["scene_id"]
    scene.write_bytes(b"garbage")
    scene.with_suffix(".navgrid.npz").unlink()
    assert_clean_error(invoke(*eval_args(data, tmp_path / "run")), "no episode could be evaluated", "scene cannot be loaded",
                       scene.name)
    assert not (tmp_path / "run").exists()


class _FailsOnEpisode:
    """The forward-only baseline, failing with a ValueError (bad data) in one episode."""

    def __init__(self, episode_id: int):
        self.agent, self.episode_id = builtin_agent("forward")[0](), episode_id

    def __getattr__(self, name):
        return getattr(self.agent, name)

    def reset(self, episode, env):
        if episode.episode_id == self.episode_id:
            raise ValueError(f"episode {episode.episode_id}: cannot be played")
        self.agent.reset(episode, env)


def test_an_episode_failing_on_its_data_is_skipped_not_fatal(tiny_dir, tmp_path):
    split = load_split(tiny_dir, SPLIT)
    bad = split.episodes[1].episode_id
    summary = evaluate(lambda: _FailsOnEpisode(bad), split, tmp_path / "run", EvalConfig(compute_sct=False), progress=False)
    assert summary["num_episodes"] == len(split.episodes) - 1
    assert summary["skipped"] == {str(bad): f"ValueError: episode {bad}: cannot be played"}
    assert str(bad) not in records_by_id(tmp_path / "run")


def test_programmatic_splits_cannot_reach_scenes_outside_the_data_dir(tiny_dir, tmp_path):
    import dataclasses

    from waypoint_vln.env.base import EnvConfig
    from waypoint_vln.env.waypoint_env import WaypointNavEnv

    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "evil.glb").write_bytes(next((tiny_dir / "scenes").rglob("*.glb")).read_bytes())
    split = load_split(tiny_dir, SPLIT)
    evil = [dataclasses.replace(e, scene_id=str(outside / "evil.glb")) for e in split.episodes[:2]]
    with pytest.raises(ValueError, match="no episode could be evaluated.*absolute"):
        evaluate(builtin_agent("forward")[0], dataclasses.replace(split, episodes=evil), tmp_path / "run",
                 EvalConfig(compute_sct=False), progress=False)
    env = WaypointNavEnv(EnvConfig(render=False), evil, split.scenes_dir)
    with pytest.raises(ValueError, match="scene_id"):
        env.reset(options={"episode_id": evil[0].episode_id})
    assert [p.name for p in outside.iterdir()] == ["evil.glb"] and not (tmp_path / "run").exists()


def test_sigterm_during_eval_keeps_the_finished_episodes(tiny_dir, intact_run, tmp_path, monkeypatch):
    import os
    import signal

    import waypoint_vln.eval.evaluator as evaluator

    run_episode, started = evaluator._run_episode, []

    def terminated_at_the_third(runner, episode_id):
        started.append(episode_id)
        if len(started) == 3:
            os.kill(os.getpid(), signal.SIGTERM)
        return run_episode(runner, episode_id)

    monkeypatch.setattr(evaluator, "_run_episode", terminated_at_the_third)
    before = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "run"
    result = invoke(*eval_args(tiny_dir, out))
    assert result.exit_code == 0 and "Traceback" not in result.output, result.output
    assert "eval: stopped by SIGTERM; 2 finished episodes are kept" in result.output and "--resume" in result.output
    assert len(read_episode_log(out / EPISODES_FILE)) == 2 and signal.getsignal(signal.SIGTERM) == before
    monkeypatch.setattr(evaluator, "_run_episode", run_episode)
    assert_ok(invoke(*eval_args(tiny_dir, out, "--resume")))
    assert (out / "summary.json").read_bytes() == (intact_run / "summary.json").read_bytes()
