"""`waypoint-vln eval`: run an agent over a split (metrics, EET, SCT, report) or compare runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from waypoint_vln.cli.stopping import Stopped, stop_on_sigterm
from waypoint_vln.env.records import DEFAULT_TRACE

AGENT_HELP = "Built-in agent: oracle-cn, oracle-dn, oracle-lowlevel, random, forward (ignored with --checkpoint)."


def register(app: typer.Typer) -> None:
    """Attach this module's commands to the main app."""

    @app.command("eval")
    def eval_command(
        runs: Annotated[list[Path], typer.Argument(help="Run directories to compare (with --compare).")] = None,
        agent: Annotated[str, typer.Option(help=AGENT_HELP)] = "oracle-cn",
        checkpoint: Annotated[str, typer.Option(help="Evaluate a trained model checkpoint instead of a built-in agent: a path, or pkg:agents/NAME.pt for a shipped agent.")] = None,
        navigator: Annotated[str, typer.Option(help="Navigator for --checkpoint: cn or dn (default cn).")] = None,
        instruction: Annotated[str, typer.Option(help="For --checkpoint: given, padding (language ablation: every token PAD) or other-path (the instruction of another path in the same scene); eval/ablation.py.")] = "given",
        data: Annotated[Path, typer.Option(help="Dataset directory holding <split>/<split>.json.gz and scenes/.")] = None,
        split: Annotated[str, typer.Option(help="Split to evaluate.")] = "val_unseen",
        workers: Annotated[int, typer.Option(min=1, help="Worker processes (results do not depend on it).")] = 1,
        out: Annotated[Path, typer.Option(help="Run directory to write.")] = None,
        report: Annotated[bool, typer.Option("--report", help="Also write <out>/report/: episode browser, episode pages, plots (docs/report.md).")] = False,
        report_frames: Annotated[int, typer.Option(min=0, help="With --report: episodes that get the 12 frames of each waypoint (0: none; default eval.report.DEFAULT_FRAME_EPISODES, 300).")] = None,
        report_frames_of: Annotated[str, typer.Option(help="With --report: frames for 'all' episodes or only 'failures' (the first --report-frames of them).")] = "all",
        report_attention: Annotated[bool, typer.Option("--report-attention", help="With --report and --checkpoint: show the model's instruction and pano attention per waypoint (replays the episodes with frames).")] = False,
        serve: Annotated[bool, typer.Option("--serve", help="After --report / --compare, serve the page on http://127.0.0.1:8000 until Ctrl-C (standard library http.server).")] = False,
        robot: Annotated[str, typer.Option(help="Motion model for EET/SCT: built-in profile name or YAML file.")] = "locobot-movebase",
        max_episodes: Annotated[int, typer.Option(min=1, help="Evaluate only the first K episodes.")] = None,
        sample: Annotated[int, typer.Option(min=1, help="Evaluate K episodes spread over the split's scenes: the middle one of each of K equal stretches of the split grouped by scene (eval.evaluator.spread_sample); not with --max-episodes.")] = None,
        dtw: Annotated[str, typer.Option(help="nDTW method: exact or fastdtw (VLN-CE's approximation).")] = "exact",
        trace: Annotated[str, typer.Option(help="Poses of TL/OS/nDTW and predictions.json: step (one per env step, the paper's) or dense (also every <= 0.25 m along CN moves).")] = DEFAULT_TRACE,
        sct: Annotated[bool, typer.Option("--sct/--no-sct", help="Compute T by RRT* and SCT.")] = True,
        rrt_iterations: Annotated[int, typer.Option(min=1, help="RRT* iterations per episode.")] = 1500,
        sct_cache: Annotated[Path, typer.Option(help="Folder caching RRT* times (default <data>/sct_cache, or <out>/sct_cache if not writable).")] = None,
        compare: Annotated[bool, typer.Option("--compare", help="Print a side-by-side table of the RUNS directories and write its HTML page to --out (default <RUN1>/report/compare/).")] = False,
        overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace the results of an earlier run in --out (its report included).")] = False,
        resume: Annotated[bool, typer.Option("--resume", help="Continue an interrupted run in --out (same options): finished episodes are kept.")] = False,
        allow_benchmark_mismatch: Annotated[bool, typer.Option("--allow-benchmark-mismatch", help="With --checkpoint: evaluate even when the checkpoint was trained on another benchmark version than --data's split.")] = False,
    ) -> None:
        """Evaluate an agent on a split: writes episodes.jsonl, summary.json/.md, predictions.json."""
        from rich.console import Console

        from waypoint_vln.eval.evaluator import compare_runs

        console = Console()
        if compare:
            if not runs:
                raise typer.BadParameter("give the run directories to compare, e.g. `eval --compare RUN1 RUN2`")
            console.print(compare_runs(runs), markup=False)
            from waypoint_vln.eval.report import serve_folder, write_comparison

            page = write_comparison(runs, out)
            console.print(f"comparison page: {page}")
            if serve:
                serve_folder(page.parent, lambda url: console.print(f"serving {url} (Ctrl-C stops)"))
            return
        if runs:
            raise typer.BadParameter("run directories are only accepted with --compare")
        if data is None or out is None:
            raise typer.BadParameter("--data and --out are required to evaluate (or use --compare RUN...)")
        if overwrite and resume:
            raise typer.BadParameter("give --overwrite or --resume, not both")
        if max_episodes is not None and sample is not None:
            raise typer.BadParameter("give --max-episodes or --sample, not both")
        existing = "overwrite" if overwrite else "resume" if resume else "new"
        from waypoint_vln.eval.report import FRAMES_OF

        if report_frames_of not in FRAMES_OF:
            raise typer.BadParameter(f"--report-frames-of {report_frames_of}: expected one of {', '.join(FRAMES_OF)}")
        if report_attention and (not report or checkpoint is None):
            raise typer.BadParameter("--report-attention shows a trained model's attention: give --report and --checkpoint")
        if serve and not report:
            raise typer.BadParameter("--serve serves the report: give --report too (or use --compare RUN...)")
        with stop_on_sigterm("eval") as stop:
            try:
                summary = evaluate_agent(agent, checkpoint, navigator, instruction, data, split, workers, out, robot, max_episodes,
                                         dtw, sct, rrt_iterations, sct_cache, existing, allow_benchmark_mismatch, trace=trace,
                                         sample=sample)
            except Stopped:
                from waypoint_vln.eval.run_dir import EPISODES_FILE, read_episode_log

                kept = len(read_episode_log(out / EPISODES_FILE)) if (out / EPISODES_FILE).is_file() else 0
                raise stop.exit(f"{kept} finished episodes are kept in {out / EPISODES_FILE}; continue with the same "
                                "command and --resume") from None
        for episode_id, reason in summary["skipped"].items():
            typer.echo(f"skipped episode {episode_id}: {reason}", err=True)
        index = None
        if report:
            from waypoint_vln.eval.report import write_report

            attention_agent = None
            if report_attention:
                from waypoint_vln.agents.policy import policy_agent_factory
                from waypoint_vln.eval.ablation import actor_instruction
                from waypoint_vln.models.encoders import resolve_weight_path

                attention_agent = policy_agent_factory(resolve_weight_path(checkpoint), navigator or "cn", actor_instruction(instruction))
            frames = {} if report_frames is None else {"frame_episodes": report_frames}
            index = write_report(out, data, split, frames_of=report_frames_of, attention_agent=attention_agent, progress=True, **frames)
            console.print(f"report: {index}")
        console.print(compare_runs([out]), markup=False)
        skipped = f" ({summary['num_skipped']} skipped: summary.json lists them)" if summary["num_skipped"] else ""
        console.print(f"{summary['num_episodes']} episodes{skipped} -> {out}")
        if serve and index is not None:
            from waypoint_vln.eval.report import serve_folder

            serve_folder(index.parent, lambda url: console.print(f"serving {url} (Ctrl-C stops)"))


def evaluate_agent(agent, checkpoint, navigator, instruction, data, split, workers, out, robot, max_episodes, dtw, sct,
                   rrt_iterations, sct_cache, existing, allow_benchmark_mismatch, trace=DEFAULT_TRACE,
                   sample=None) -> dict:
    """What `eval` runs (its options, same names): a built-in `agent`, or `checkpoint` (a path or
    `pkg:agents/NAME.pt`) with `navigator` and `instruction` (eval/ablation.py), on `split` of
    `data` (its first `max_episodes`, or the `spread_sample` of `sample` episodes), into the run
    directory `out`; returns the summary. `waypoint-vln reproduce` evaluates through it too."""
    import os

    from waypoint_vln.data.episodes import load_split, spread_sample
    from waypoint_vln.eval.ablation import ablated_split, actor_instruction
    from waypoint_vln.eval.evaluator import (
        EvalConfig,
        builtin_agent,
        check_benchmark_version,
        evaluate,
    )

    if checkpoint is not None:
        from waypoint_vln.agents.policy import policy_agent_factory
        from waypoint_vln.models.encoders import resolve_weight_path

        navigator = navigator or "cn"
        factory = policy_agent_factory(resolve_weight_path(checkpoint), navigator, actor_instruction(instruction))
        description = f"{checkpoint} ({navigator}, instruction {instruction})"
    else:
        factory, default_navigator = builtin_agent(agent)
        if navigator is not None and navigator != default_navigator:
            raise typer.BadParameter(f"--navigator {navigator}: agent {agent} runs with the {default_navigator} navigator")
        navigator, description = default_navigator, agent
    if sct_cache is None:
        sct_cache = data / "sct_cache" if os.access(data, os.W_OK) else out / "sct_cache"
    # a trained model's factory says which frame sizes it was trained with
    sizes = {k: int(getattr(factory, k)) for k in ("rgb_size", "depth_size") if hasattr(factory, k)}
    config = EvalConfig(navigator=navigator, dtw_method=dtw, trace=trace, robot=robot, compute_sct=sct,
                        rrt_iterations=rrt_iterations, **sizes)
    config.validate()
    trained = getattr(factory, "trained_success_distance", None)
    if trained is not None and trained != config.success_distance:
        typer.echo(f"note: {checkpoint} was trained with env.success_distance={trained:g} m; this evaluation scores "
                   f"success within {config.success_distance:g} m (summary.json records success_distance)", err=True)
    from waypoint_vln.eval.motion_model import MotionModel

    MotionModel.load(robot)
    episodes = load_split(data, split)
    if checkpoint is not None and not allow_benchmark_mismatch:
        check_benchmark_version(checkpoint, factory.trained_benchmark_version, episodes)
    if checkpoint is not None:
        episodes = ablated_split(episodes, instruction)
    ids = None if sample is None else [e.episode_id for e in spread_sample(episodes.episodes, sample)]
    factory()   # a checkpoint whose weights do not load fails here, before --out is touched
    return evaluate(factory, episodes, out, config, workers=workers, max_episodes=max_episodes,
                    sct_cache=sct_cache, description=description, existing=existing, episode_ids=ids)
