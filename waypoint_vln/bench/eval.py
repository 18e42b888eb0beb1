"""`waypoint-vln bench eval`: evaluator throughput, RRT* cost and the continuous-navigator oracle's
scores on the `tiny` benchmark (generated into a temporary folder). Fields: docs/metrics.md."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from waypoint_vln.builtin.benchmark import Profile, generate_benchmark
from waypoint_vln.data.episodes import load_split
from waypoint_vln.eval.evaluator import EvalConfig, builtin_agent, evaluate
from waypoint_vln.eval.motion_model import MotionModel
from waypoint_vln.eval.report import write_report
from waypoint_vln.eval.sct import RRTStarConfig, plan_episode, plot_convergence
from waypoint_vln.sim.simulator import Simulator

CONVERGENCE_PLOT = Path("bench_results") / "eval_rrt_convergence.png"
"""Where the RRT* convergence plot (T against iterations, a few episodes) is written."""

CHECKPOINTS = (100, 250, 500, 1000, 1500)
REPORT_PROFILE = Profile("report-bench", train_scenes=0, val_unseen_scenes=1, test_scenes=0, train_paths=0,
                         val_seen_paths=0, val_unseen_paths=100, test_paths=0)
"""One house, 100 paths x 3 instructions = 300 val_unseen episodes: the report benchmark's run."""


def run(quick: bool = False) -> dict:
    result: dict = {"quick": quick}
    with tempfile.TemporaryDirectory(prefix="bench_eval_") as tmp:
        data = Path(tmp) / "tiny"
        started = time.perf_counter()
        generate_benchmark(data, "tiny", seed=0, workers=2)
        result["benchmark_generation_s"] = time.perf_counter() - started
        factory, navigator = builtin_agent("oracle-cn")
        config = EvalConfig(navigator=navigator, compute_sct=False)
        split = load_split(data, "val_unseen")
        started = time.perf_counter()
        summary = evaluate(factory, split, Path(tmp) / "run_cn", config, workers=2, progress=False)
        seconds = time.perf_counter() - started
        result["oracle_cn_episodes"] = summary["num_episodes"]
        result["oracle_cn_episodes_per_s"] = summary["num_episodes"] / seconds
        for key in ("success", "spl", "ndtw", "path_length", "eet"):
            result[f"oracle_cn_{key}"] = summary[key]
        if not quick:
            for other in ("train", "val_seen"):
                other_summary = evaluate(factory, load_split(data, other), Path(tmp) / f"run_{other}", config, workers=2, progress=False)
                result[f"oracle_cn_success_{other}"] = other_summary["success"]
                result[f"oracle_cn_spl_{other}"] = other_summary["spl"]

        model = MotionModel.load("locobot-movebase")
        rrt = RRTStarConfig(iterations=CHECKPOINTS[-1])
        episodes = split.episodes[::3][: 2 if quick else 3]  # one instruction per path
        sims: dict[str, Simulator] = {}
        times, curves = [], {}
        for episode in episodes:
            sim = sims.get(episode.scene_id) or sims.setdefault(episode.scene_id, Simulator.from_scene_file(split.scenes_dir / episode.scene_id))
            sim.geodesic.distance_field(episode.goal_position)  # the field is shared with the evaluator's metrics
            started = time.perf_counter()
            plan = plan_episode(sim, episode, model, rrt)
            times.append(time.perf_counter() - started)
            curves[str(episode.episode_id)] = plan.curve
        result["rrt_star_iterations"] = rrt.iterations
        result["rrt_star_s_per_episode"] = float(np.mean(times))
        result["rrt_star_T_s_mean"] = float(np.mean([c[-1] for c in curves.values()]))
        for k in CHECKPOINTS[:-1]:
            result[f"rrt_star_T_ratio_at_{k}"] = float(np.mean([c[k - 1] / c[-1] for c in curves.values()]))
        result["rrt_convergence_plot"] = str(plot_convergence(curves, CONVERGENCE_PLOT))

        # the HTML report of 300 episodes (one house, CN oracle), frames of every waypoint included
        report_data = Path(tmp) / "report_bench"
        generate_benchmark(report_data, REPORT_PROFILE, seed=0, workers=2)
        report_run = Path(tmp) / "run_report"
        evaluate(factory, load_split(report_data, "val_unseen"), report_run, config, workers=2, progress=False)
        started = time.perf_counter()
        write_report(report_run, report_data, "val_unseen", frame_episodes=None)
        result["report_300_episodes_s"] = time.perf_counter() - started
    return result
