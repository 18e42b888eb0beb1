"""The report's data and plots without a browser: waypoint commands and their seconds, floors,
episode phases, frame selection, and plots that skip what a run lacks."""

from types import SimpleNamespace

import pytest

from waypoint_vln.data.episodes import load_split
from waypoint_vln.eval.evaluator import EvalConfig, builtin_agent, evaluate, read_records
from waypoint_vln.eval.motion_model import MotionModel
from waypoint_vln.eval.report import ReportError, episodes_with_frames
from waypoint_vln.eval.report_data import (
    phase_distances,
    speeds_cm_per_s,
    table_row,
    waypoint_steps,
)
from waypoint_vln.eval.report_plots import write_plots
from waypoint_vln.eval.report_scenes import PANORAMA_ORDER, point_levels, scene_levels


@pytest.fixture(scope="module")
def oracle_records(mini_data, tmp_path_factory):
    """{navigator: records} of the CN and DN oracles on 2 episodes (no RRT*)."""
    out = {}
    for agent in ("oracle-cn", "oracle-dn"):
        factory, navigator = builtin_agent(agent)
        run = tmp_path_factory.mktemp(agent)
        evaluate(factory, load_split(mini_data, "val_unseen"), run, EvalConfig(navigator=navigator, compute_sct=False),
                 max_episodes=2, progress=False, description=agent)
        out[navigator] = read_records(run)
    return out


def test_cn_waypoint_seconds_add_up_to_the_episode_eet(oracle_records):
    model = MotionModel.load("locobot-movebase")
    for record in oracle_records["cn"]:
        steps = waypoint_steps(record, model)
        assert len(steps) == len(record["waypoints"]) > 0
        assert all(len(s["commands"]) == 2 and s["has_pose"] for s in steps)   # one rotation, one translation
        assert sum(s["seconds"] for s in steps) == pytest.approx(record["metrics"]["eet"], abs=0.01 * len(steps))


def test_dn_commands_are_split_among_the_waypoints(oracle_records):
    model = MotionModel.load("locobot-movebase")
    for record in oracle_records["dn"]:
        steps = waypoint_steps(record, model)
        assert sum(len(s["commands"]) for s in steps) == len(record["commands"])
        assert [s["k"] for s in steps] == list(range(1, len(steps) + 1))


def test_records_without_command_indices_get_no_per_waypoint_commands(oracle_records):
    record = dict(oracle_records["cn"][0])
    record["waypoints"] = [{k: v for k, v in w.items() if k not in ("first_command", "position", "heading")} for w in record["waypoints"]]
    steps = waypoint_steps(record, MotionModel.load("locobot-movebase"))
    assert all(s["commands"] is None and not s["has_pose"] for s in steps)


def test_table_row_keeps_raw_metrics(oracle_records):
    record = oracle_records["cn"][0]
    row = table_row(3, record)
    assert row["n"] == 3 and row["id"] == str(record["episode_id"]) and row["success"] == 1
    assert row["distance_to_goal"] == pytest.approx(record["metrics"]["distance_to_goal"], abs=1e-4)
    assert row["sct"] is None   # no RRT* in this run


def test_floors_and_the_level_of_points():
    rooms = [SimpleNamespace(level=1, floor_y=3.0), SimpleNamespace(level=0, floor_y=0.0), SimpleNamespace(level=1, floor_y=3.1)]
    levels = scene_levels(SimpleNamespace(rooms=rooms))
    assert levels == [(0, 0.0), (1, 3.0)]
    assert point_levels(levels, [[0, 0.0, 0], [0, 2.6, 0], [0, 3.0, 0], [0, -1.0, 0]]) == [0, 1, 1, 0]


def test_panorama_order_puts_the_frame_ahead_in_the_middle():
    assert sorted(PANORAMA_ORDER) == list(range(12))
    assert PANORAMA_ORDER[0] == 6 and PANORAMA_ORDER[6] == 0 and PANORAMA_ORDER[5] == 1   # frame 1 (30 deg left) left of ahead


def test_phases_are_quarters_of_each_episode():
    record = {"waypoints": [{"r": float(r)} for r in range(1, 9)]}
    assert phase_distances([record]) == [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]]
    assert phase_distances([{"waypoints": [{"r": 2.0}]}]) == [[2.0], [], [], []]


def test_speed_is_tl_over_eet_in_cm_per_s():
    records = [{"metrics": {"path_length": 1.0, "eet": 10.0}}, {"metrics": {"path_length": 1.0, "eet": 0.0}}]
    assert speeds_cm_per_s(records) == [10.0]


def test_frames_go_to_the_first_episodes_or_the_first_failures():
    records = [{"metrics": {"success": s}} for s in (1.0, 0.0, 1.0, 0.0, 0.0)]
    assert episodes_with_frames(records, 2, "all") == {0, 1}
    assert episodes_with_frames(records, 2, "failures") == {1, 3}
    assert episodes_with_frames(records, None, "failures") == {1, 3, 4}
    with pytest.raises(ReportError, match="frames_of"):
        episodes_with_frames(records, 2, "some")


def test_plots_skip_what_the_runs_lack(oracle_records, tmp_path):
    shown = {p["file"] for p in write_plots({"cn": oracle_records["cn"], "dn": oracle_records["dn"]}, tmp_path)}
    assert shown == {"sr_spl_by_length.png", "ne_histogram.png", "speed_histogram.png", "waypoint_distance_by_phase.png"}
    assert all((tmp_path / name).read_bytes()[:4] == b"\x89PNG" for name in shown)   # no T without RRT*: no EET-vs-T plot
    test_split = [{"metrics": {"path_length": 2.0, "eet": 20.0}, "waypoints": []}]
    assert {p["file"] for p in write_plots({"run": test_split}, tmp_path / "test")} == {"speed_histogram.png"}
