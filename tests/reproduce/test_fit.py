"""The fit check of `waypoint-vln reproduce`: the manifest's `fit` section, the spread sample of
a split, the failure breakdown of an episode log and the page's "What limits" section, from
hand-made episodes and numbers (reproduce/manifest.py, eval/evaluator.py, reproduce/breakdown.py,
reproduce/tables.py)."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

import pytest
import yaml

from waypoint_vln.builtin.benchmark import STOREY_APART
from waypoint_vln.config import ConfigError
from waypoint_vln.data.episodes import spread_sample
from waypoint_vln.eval.evaluator import select_episodes
from waypoint_vln.reproduce.breakdown import Breakdown, failure_breakdown
from waypoint_vln.reproduce.manifest import Fit, load_manifest
from waypoint_vln.reproduce.paper import PaperNumbers
from waypoint_vln.reproduce.runner import Measured, NotMeasured
from waypoint_vln.reproduce.tables import (
    FIT_GAP_POINTS,
    UNMEASURED,
    Context,
    Numbers,
    fit_section,
    render_results,
)

AGENT = {"variant": "wpn-dc", "checkpoint": "pkg:agents/wpn-dc.pt", "navigator": "cn", "seed": 0}
FIT = {"variant": "wpn-dc", "navigator": "cn", "seed": 0, "split": "train", "episodes": 600}


def manifest_with(tmp_path, fit: dict | None, agents=(AGENT,)):
    path = tmp_path / "m.yaml"
    raw = {"data": "data/x", "agents": list(agents), "ablations": {"instructions": []}}
    if fit is not None:
        raw["fit"] = fit
    path.write_text(yaml.safe_dump(raw))
    return load_manifest(path)


def test_the_fit_section_loads_and_names_its_agent_entry(tmp_path):
    ppo = {**AGENT, "trainer": "ppo", "checkpoint": "pkg:agents/wpn-dc-ppo.pt"}
    manifest = manifest_with(tmp_path, FIT, agents=(ppo, AGENT))
    assert manifest.fit == Fit(**FIT) and manifest.fit_entry() == manifest.agents[1]   # the one without a trainer
    assert manifest.fit.run_name() == "train-sample600" and manifest.fit.run_name(3) == "train-sample3"
    assert manifest.fit.decision_run_name() == "val_unseen-decisions300" and manifest.fit.decision_run_name(3) == "val_unseen-decisions3"
    assert manifest_with(tmp_path, None).fit is None and manifest_with(tmp_path, None).fit_entry() is None


@pytest.mark.parametrize(("change", "field"), [
    ({"split": "test"}, "fit.split"), ({"split": "nowhere"}, "fit.split"), ({"variant": "wpn-xx"}, "fit.variant"),
    ({"episodes": 0}, "fit.episodes"), ({"episodes": -3}, "fit.episodes"), ({"episodes": "many"}, "fit.episodes"),
    ({"seed": 7}, "fit:"), ({"navigator": "dn"}, "fit:"), ({"decision_split": "test"}, "fit.decision_split"),
    ({"decision_episodes": -1}, "fit.decision_episodes"), ({"recipe": "il-wpn-dc-wide"}, "fit:"),
])
def test_a_bad_fit_section_is_a_config_error_naming_the_field(tmp_path, change, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        manifest_with(tmp_path, {**FIT, **change})


def test_fit_and_ablations_name_the_entry_of_their_recipe(tmp_path):
    wide = {**AGENT, "checkpoint": "pkg:agents/wpn-dc-wide.pt", "recipe": "il-wpn-dc-wide"}
    manifest = manifest_with(tmp_path, {**FIT, "recipe": "il-wpn-dc-wide"}, agents=(AGENT, wide))
    assert manifest.fit_entry() == manifest.agents[1] and manifest.ablated_entry() == manifest.agents[0]
    assert manifest.agents[1].key == "wpn-dc-il-wpn-dc-wide-cn-seed0"


@pytest.mark.parametrize("recipe", ["Wide", "il wide", "-wide", "wide/../x"])
def test_a_recipe_that_is_no_config_name_is_refused(tmp_path, recipe):
    with pytest.raises(ConfigError, match=r"agents\[1\]: recipe"):
        manifest_with(tmp_path, None, agents=(AGENT, {**AGENT, "recipe": recipe}))


def episodes_of(scene_sizes: dict[str, int], interleave: bool = False) -> list:
    """Hand-made episodes: `size` of each scene, ids 1.., in scene order (or round robin)."""
    per_scene = [[scene] * size for scene, size in scene_sizes.items()]
    if interleave:
        order = [s for rank in range(max(scene_sizes.values())) for group in per_scene if rank < len(group) for s in [group[rank]]]
    else:
        order = [s for group in per_scene for s in group]
    return [SimpleNamespace(episode_id=i + 1, scene_id=scene) for i, scene in enumerate(order)]


def test_the_spread_sample_is_deterministic_has_k_episodes_and_covers_every_scene():
    sizes = {"a": 177, "b": 177, "c": 40, "d": 300, "e": 12}
    episodes = episodes_of(sizes)
    n, k = len(episodes), 60
    sample = spread_sample(episodes, k)
    assert len(sample) == k and len({e.episode_id for e in sample}) == k
    assert sample == spread_sample(list(episodes), k)                                  # no randomness
    assert [e.episode_id for e in sample] == sorted(e.episode_id for e in sample)       # in the split's order
    counts = Counter(e.scene_id for e in sample)
    assert set(counts) == set(sizes)                                                    # every scene (each >= n / k)
    assert all(abs(counts[s] - size * k / n) < 1 for s, size in sizes.items())          # in proportion
    # the same episodes however the split orders its scenes
    mixed = episodes_of(sizes, interleave=True)
    assert Counter(e.scene_id for e in spread_sample(mixed, k)) == counts
    # not the first k: each scene's picks spread over its episodes
    firsts = {s: min(i for i, e in enumerate(episodes) if e.scene_id == s) for s in sizes}
    picked_d = [episodes.index(e) - firsts["d"] for e in sample if e.scene_id == "d"]
    assert min(picked_d) < 300 / counts["d"] and max(picked_d) > 300 - 300 / counts["d"]
    assert spread_sample(episodes, n + 5) == episodes
    with pytest.raises(ValueError, match="sample of 0"):
        spread_sample(episodes, 0)


def test_an_evaluation_selects_episodes_by_id_in_split_order():
    split = SimpleNamespace(name="train", episodes=episodes_of({"a": 5, "b": 5}))
    assert [e.episode_id for e in select_episodes(split, episode_ids=["7", 2, 9])] == [2, 7, 9]
    assert [e.episode_id for e in select_episodes(split, max_episodes=3)] == [1, 2, 3]
    assert len(select_episodes(split)) == 10
    with pytest.raises(ValueError, match="split train: no episode 11"):
        select_episodes(split, episode_ids=[1, 11])
    with pytest.raises(ValueError, match="not both"):
        select_episodes(split, max_episodes=3, episode_ids=[1])


def logged(episode_id, success, oracle, stopped=True):
    return {"episode_id": episode_id, "stopped": stopped, "metrics": {"success": success, "oracle_success": oracle}}


def test_the_breakdown_of_a_hand_made_log():
    up = 2 * STOREY_APART   # a goal on the storey above
    heights = {1: 0.0, 2: 0.0, 3: up, 4: 0.0, 5: up, 6: 0.0, 7: 0.0, 8: -up, 9: 0.0, 10: STOREY_APART}
    split = SimpleNamespace(name="val_unseen", episodes=[
        SimpleNamespace(episode_id=i, start_position=[1.0, 0.2, 3.0], goal_position=[4.0, 0.2 + dy, 5.0])
        for i, dy in heights.items()])
    records = [logged(1, 1.0, 1.0), logged(2, 1.0, 1.0), logged(3, 1.0, 1.0), logged(4, 0.0, 1.0),
               logged(5, 0.0, 1.0, stopped=False), logged(6, 0.0, 0.0), logged(7, 0.0, 0.0), logged(8, 0.0, 0.0),
               logged(9, 0.0, 0.0, stopped=False), logged(10, 1.0, 1.0)]
    b = failure_breakdown(records, split)
    assert (b.episodes, b.succeeded, b.near_miss, b.never_within, b.step_limit) == (10, 0.4, 0.2, 0.4, 0.2)
    # cross-floor: 3, 5, 8 (10 is exactly STOREY_APART apart: the same storey)
    assert (b.cross_floor, b.same_floor) == (3, 7)
    assert b.cross_floor_sr == pytest.approx(1 / 3) and b.same_floor_sr == pytest.approx(3 / 7)
    test_records = [{**r, "metrics": {"success": None, "oracle_success": None}} for r in records]
    assert failure_breakdown(test_records, split) is None            # no goals: nothing to break down
    with pytest.raises(ValueError, match="episode 99 of the run is not in split val_unseen"):
        failure_breakdown([logged(99, 1.0, 1.0)], split)


def run(sr, near, never, spl=0.2, breakdown=True):
    values = {"success": sr, "spl": spl, "oracle_success": sr + near, "distance_to_goal": 7.0, "sct": 0.1,
              "num_episodes": 100, "num_skipped": 0}
    b = Breakdown(100, sr, near, never, 0.01, 10, sr / 2, 90, sr) if breakdown else None
    return Measured(values, "ppo", b)


def numbers(tmp_path, outcomes: dict):
    manifest = manifest_with(tmp_path, FIT)
    entry = manifest.fit_entry()
    return Numbers(manifest, {(entry.key, split, "given"): o for split, o in outcomes.items()})


def section(tmp_path, outcomes: dict, max_episodes=None) -> str:
    return "\n".join(fit_section(numbers(tmp_path, outcomes), max_episodes))


def test_the_section_gives_each_run_its_row_and_a_verdict_from_the_numbers(tmp_path):
    text = section(tmp_path, {"train-sample600": run(0.28, 0.19, 0.53), "val_seen": run(0.30, 0.2, 0.5),
                              "val_unseen": run(0.268, 0.185, 0.547)})
    assert text.startswith("## What limits WPN D/C + CN")
    assert "| train sample | 100 | 28.0 | 20.0 | 47.0 | 7.00 | not computed | 19.0 | 53.0 | 1.0 | 14.0 (10) | 28.0 (90) |" in text
    assert "| val_unseen | 100 | 26.8 | 20.0 | 45.3 | 7.00 | 10.0 | 18.5 | 54.7 | 1.0 | 13.4 (10) | 26.8 (90) |" in text
    assert "| val_seen | 100 | 30.0 |" in text
    verdict = next(line for line in text.splitlines() if line.startswith("Verdict:"))
    assert "train sample SR 28.0% against val_unseen SR 26.8% (+1.2 points" in verdict and "underfits" in verdict
    assert "54.7% of the episodes never come within" in verdict and "SR is 13.4% across storeys against 26.8%" in verdict
    gap = FIT_GAP_POINTS / 100 + 0.1
    overfit = section(tmp_path, {"train-sample600": run(0.268 + gap, 0.1, 0.3), "val_unseen": run(0.268, 0.185, 0.547)})
    verdict = next(line for line in overfit.splitlines() if line.startswith("Verdict:"))
    assert f"(+{100 * gap:.1f} points" in verdict and "overfits" in verdict and "underfits" not in verdict


def test_a_missing_run_renders_not_measured(tmp_path):
    text = section(tmp_path, {"val_unseen": run(0.268, 0.185, 0.547),
                              "val_seen": NotMeasured("evaluation failed", "bad input")})
    assert f"| train sample | {UNMEASURED} |" + " - |" * 10 in text
    assert "| val_seen | evaluation failed |" + " - |" * 10 in text
    assert f"Verdict: {UNMEASURED} (no numbers for the train sample run)." in text
    fit_table, decisions = text.split("### Each decision on the expert's own trajectories")
    for table in (fit_table, decisions):
        rows = [line for line in table.splitlines() if line.startswith("| ")]
        assert len({line.count("|") for line in rows}) == 1                 # every row as wide as its header
    assert f"| given | {UNMEASURED} |" in decisions and "The instruction changes" not in decisions
    # --episodes 3: the sample of 3 is looked up, not the 600 one
    assert "| train sample | 100 |" in section(tmp_path, {"train-sample3": run(0.2, 0.1, 0.7)}, max_episodes=3)
    assert "Verdict: not measured (no numbers for the val_unseen run)." in section(
        tmp_path, {"train-sample600": run(0.2, 0.1, 0.7)})


def test_the_decision_table_gives_both_instructions_and_what_the_instruction_changes(tmp_path):
    fields = {"episodes": 300, "steps": 1944, "moving_steps": 1500, "frame_accuracy": 0.5, "heading_within_30": 0.85,
              "median_heading_error_deg": 14.4, "stop_recall": 0.667, "stop_precision": 0.758}
    given = Measured({**fields, "first_heading_within_30": 0.787})
    padding = Measured({**fields, "heading_within_30": 0.758, "first_heading_within_30": 0.5, "stop_recall": 0.78,
                        "stop_precision": 0.565, "median_heading_error_deg": None})
    table = numbers(tmp_path, {"val_unseen": run(0.3, 0.2, 0.5)})
    key = table.manifest.fit_entry().key
    table.outcomes.update({(key, "val_unseen-decisions300", "given"): given, (key, "val_unseen-decisions300", "padding"): padding})
    text = "\n".join(fit_section(table, None)).split("### Each decision on the expert's own trajectories")[1]
    assert "| given | 300 | 1944 | 50.0 | 85.0 | 78.7 | 14.4 | 66.7 | 75.8 |" in text
    assert "| padding | 300 | 1944 | 50.0 | 75.8 | 50.0 | - | 78.0 | 56.5 |" in text
    assert ("first step's heading within 30 deg by +28.7 points, every moving step's by +9.2, STOP recall by -11.3 "
            "and STOP precision by +19.3") in text
    assert "val_unseen-decisions3" in "\n".join(fit_section(table, 3))          # --episodes 3 caps the check too
    no_check = manifest_with(tmp_path, {**FIT, "decision_episodes": 0})
    assert "Each decision" not in "\n".join(fit_section(Numbers(no_check, table.outcomes), None))


def test_the_page_has_the_section_only_with_a_fit_check(tmp_path):
    context = Context("data/x", "tiny", "5", None, "waypoint-vln reproduce", "reproduce.yaml")
    paper = PaperNumbers({"table1": {}, "table3": {}})
    with_fit = numbers(tmp_path, {"val_unseen": run(0.3, 0.2, 0.5)})
    assert "## What limits WPN D/C + CN" in render_results(with_fit.manifest, with_fit.outcomes, paper, context)
    without = manifest_with(tmp_path, None)
    assert "What limits" not in render_results(without, with_fit.outcomes, paper, context)
