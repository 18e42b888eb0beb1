"""HTML report of a run directory (`report/`) and of a comparison of runs; docs/report.md.

Static files opened from disk (no server, no network, relative links only, so a run directory
copied elsewhere keeps a working report):
- `index.html`: the summary table, the plots (`eval.report_plots`) and the episode browser (every
  episode; sort by any column, filter by outcome / scene / instruction text, pages of `PAGE_SIZE`).
- `episode.html#<n>`: the n-th episode (0-based, split order): map of each floor with rooms,
  objects, doors, reference and agent path, numbered waypoints, start, goal and success radius;
  the instruction; per waypoint the 12 frames seen there with the chosen one marked, r, theta,
  frame, offset, the motion commands and their EET seconds; previous / next links.
- `data/run.js`, `data/episodes/<n>.js`: the data, as JavaScript (a page opened from disk may
  load scripts but not fetch JSON); `maps/`, `frames/<n>/<k>.jpg`, `plots/`, `assets/`.
The report is built in a staging folder beside it and swapped in when complete.

Frames cost time (one panorama render per waypoint): `frame_episodes` bounds how many episodes
get them (`frames_of="failures"`: failures only), at `frame_size` pixels per frame. With an
`attention_agent` those episodes also show the model's attention (`eval.report_attention`).

`write_comparison` writes the comparison page of several runs (`compare.html` as `index.html`,
`data/compare.js`, `plots/`, `assets/`); `serve_folder` serves either over HTTP.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from waypoint_vln.eval.evaluator import METRICS, read_records
from waypoint_vln.eval.motion_model import MotionModel
from waypoint_vln.eval.report_attention import AttentionUnavailable, record_attention
from waypoint_vln.eval.report_data import (
    PAPER_TABLE,
    TABLE_COLUMNS,
    command_list,
    summary_rows,
    table_row,
    waypoint_steps,
    xz,
)
from waypoint_vln.eval.report_plots import write_plots
from waypoint_vln.eval.report_scenes import (
    PANORAMA_ORDER,
    FrameRenderer,
    draw_floor_maps,
    point_levels,
)
from waypoint_vln.eval.run_dir import RUN_FILE
from waypoint_vln.fileio import read_json
from waypoint_vln.task import SUCCESS_DISTANCE

REPORT_DIR = "report"
COMPARE_DIR = "compare"
"""`eval --compare` without `--out` writes `<first run>/report/compare/index.html`."""
PAGE_SIZE = 50
"""Episode browser rows per page."""
DEFAULT_FRAME_EPISODES = 300
"""Episodes that get frame strips by default (the first ones of the selection, split order)."""
MAX_FRAME_SIZE = 96
"""Default frame side (pixels): the run's rgb_size, at most this."""
FRAME_DISPLAY_PX = 72
"""Frames smaller than this are shown enlarged to it (pixels per frame side on the page)."""
FRAMES_OF = ("all", "failures")
ASSETS = Path(__file__).resolve().parents[1] / "resources" / "report"


class ReportError(ValueError):
    """The report cannot be written as asked; the message names the run, file or episode."""


def _js_call(function: str, value) -> str:
    """A data file that hands `value` to the page's `function` (loaded on demand)."""
    return f"{function}({json.dumps(value, separators=(',', ':'))});\n"


def _js_global(name: str, value) -> str:
    """A data file that sets `window.<name>` (loaded by the page's <script> tags)."""
    return f"window.{name} = {json.dumps(value, separators=(',', ':'))};\n"


def _write(path: Path, text: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)


def _file_stem(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", Path(name).stem) or "scene"


def _stage(final: Path) -> Path:
    staging = final.with_name(f".{final.name}.partial")
    if staging.exists():
        shutil.rmtree(staging)
    (staging / "assets").mkdir(parents=True)
    return staging


def _swap_in(staging: Path, final: Path) -> None:
    """Replace `final` by the finished `staging` folder (the old report is removed only then)."""
    old = final.with_name(f".{final.name}.old")
    if old.exists():
        shutil.rmtree(old)
    if final.exists():
        os.replace(final, old)
    os.replace(staging, final)
    if old.exists():
        shutil.rmtree(old)


def _run_info(run_dir: Path) -> dict:
    path = run_dir / RUN_FILE
    return read_json(path) if path.exists() else {}


def episodes_with_frames(records: Sequence[dict], frame_episodes: int | None, frames_of: str) -> set[int]:
    """Indices of the records that get frame strips: the first `frame_episodes` (None: all) of
    all records or, with `frames_of="failures"`, of the failed ones, in split order."""
    if frames_of not in FRAMES_OF:
        raise ReportError(f"frames_of {frames_of!r}: expected one of {FRAMES_OF}")
    if frame_episodes is not None and frame_episodes < 0:
        raise ReportError(f"frame_episodes must be >= 0 (or None for all), got {frame_episodes}")
    chosen = [i for i, r in enumerate(records) if frames_of == "all" or r["metrics"].get("success") == 0.0]
    return set(chosen if frame_episodes is None else chosen[:frame_episodes])


def _episode_page(n: int, record: dict, episode, reference, floors: list[dict], model: MotionModel,
                  success_distance: float, attention: dict | None) -> dict:
    levels = [(f["level"], f["floor_y"]) for f in floors]
    steps = waypoint_steps(record, model)
    page = {
        "n": n, "id": str(record["episode_id"]), "scene": episode.scene_id, "instruction": record.get("instruction", ""),
        "success": None if record["metrics"].get("success") is None else int(record["metrics"]["success"]),
        "stopped": bool(record.get("stopped")), "metrics": summary_rows(record["metrics"]),
        "eet": record["metrics"].get("eet"), "num_commands": len(record.get("commands", [])),
        "levels": floors, "positions": xz(record["positions"]), "reference": xz(reference),
        "goal": None if episode.goal_position is None else xz([episode.goal_position])[0], "radius": success_distance,
        "waypoints": steps, "commands": None if record.get("waypoints") else command_list(record.get("commands", []), model),
        "has_attention": attention is not None,
        "frames_rendered": False, "frames_reason": "",
    }
    if attention is not None:
        page["tokens"] = attention["tokens"]
        for step, weights in zip(steps, attention["steps"], strict=False):
            step["instruction_attention"], step["pano_attention"] = weights["instruction"], weights["pano"]
    if len(levels) > 1:
        page["position_levels"] = point_levels(levels, record["positions"])
        page["reference_level"] = point_levels(levels, reference[:1])[0] if len(reference) else 0
        page["goal_level"] = point_levels(levels, [episode.goal_position])[0] if episode.goal_position is not None else 0
        targets = point_levels(levels, [w["target"] for w in record.get("waypoints", [])]) if steps else []
        for step, level in zip(steps, targets, strict=True):
            step["level"] = level
    return page


def write_report(run_dir: str | Path, data_dir: str | Path, split_name: str, frame_episodes: int | None = DEFAULT_FRAME_EPISODES,
                 frames_of: str = "all", frame_size: int | None = None, attention_agent: Callable[[], Any] | None = None,
                 progress: bool = False) -> Path:
    """Write `run_dir/report/` (module docstring) and return the path of its `index.html`.

    data_dir / split_name: the dataset the run evaluated (scenes, goals, reference paths);
    frame_episodes: episodes that get frame strips (None: all, 0: none), chosen among all
    episodes or only the failures (`frames_of`), in split order; frame_size: pixels per frame side
    (default: the run's rgb_size, at most `MAX_FRAME_SIZE`); attention_agent: the factory of the
    run's trained agent, to show its attention on the pages of the episodes with frames
    (`eval.report_attention`: the episodes are replayed); progress: a progress bar.
    """
    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.progress import ProgressBar
    from waypoint_vln.sim.simulator import SimConfig, Simulator

    run_dir = Path(run_dir)
    records = read_records(run_dir)
    if not records:
        raise ReportError(f"{run_dir / 'episodes.jsonl'}: no episode records to report")
    summary = read_json(run_dir / "summary.json")
    run = _run_info(run_dir)
    config = run.get("config", {})
    success_distance = float(summary.get("success_distance") or config.get("success_distance") or SUCCESS_DISTANCE)
    size = int(frame_size or min(int(config.get("rgb_size", MAX_FRAME_SIZE)), MAX_FRAME_SIZE))
    if size < 1:
        raise ReportError(f"frame_size must be >= 1 pixel, got {frame_size}")
    try:
        model = MotionModel.load(config.get("robot", "locobot-movebase"))
    except ValueError as e:
        raise ReportError(f"{run_dir / RUN_FILE}: robot: {e}") from e
    split = load_split(data_dir, split_name, check=False)
    episodes = {str(e.episode_id): e for e in split.episodes}
    for record in records:
        if str(record["episode_id"]) not in episodes:
            raise ReportError(f"{run_dir}: episode {record['episode_id']} is not in split {split_name} of {data_dir}; "
                              "pass the dataset the run used")
    with_frames = episodes_with_frames(records, frame_episodes, frames_of)

    final = run_dir / REPORT_DIR
    staging = _stage(final)
    attention: dict[str, dict] = {}
    if attention_agent is not None:
        try:
            attention = record_attention(attention_agent, split, [records[n] for n in sorted(with_frames)], config,
                                         staging / "attention_replay")
        except AttentionUnavailable as e:
            raise ReportError(str(e)) from e
    by_scene: dict[str, list[int]] = {}
    for n, record in enumerate(records):
        by_scene.setdefault(episodes[str(record["episode_id"])].scene_id, []).append(n)
    rows = [table_row(n, r) for n, r in enumerate(records)]
    with ProgressBar(len(records), "report", progress) as bar:
        for scene_id, indices in by_scene.items():
            sim = Simulator.from_scene_file(split.scenes_dir / scene_id, SimConfig(rgb_size=size, depth_size=size))
            floors = draw_floor_maps(sim.scene, sim.grid, staging / "maps", _file_stem(scene_id))
            renderer = FrameRenderer(sim, size) if any(n in with_frames for n in indices) else None
            try:
                for n in indices:
                    record = records[n]
                    episode = episodes[str(record["episode_id"])]
                    truth = split.ground_truth.get(str(record["episode_id"]))
                    reference = truth.locations if truth is not None else episode.reference_path
                    page = _episode_page(n, record, episode, reference, floors, model, success_distance,
                                         attention.get(str(record["episode_id"])))
                    _add_frames(page, record, renderer if n in with_frames else None, staging, frame_episodes, frames_of)
                    _write(staging / "data" / "episodes" / f"{n}.js", _js_call("reportEpisode", page))
                    bar.advance()
            finally:
                if renderer is not None:
                    renderer.close()
    name = run.get("agent") or run_dir.name
    plots = [dict(p, file=f"plots/{p['file']}") for p in write_plots({name: records}, staging / "plots", success_distance)]
    skipped = summary.get("num_skipped") or 0
    data = {
        "title": f"{name} on {split_name}",
        "subtitle": f"{len(records)} episodes" + (f" ({skipped} skipped: summary.json lists them)" if skipped else "")
                    + f" · navigator {config.get('navigator', '-')} · robot {config.get('robot', '-')} · success radius {success_distance:g} m",
        "summary": summary_rows(summary),
        "summary_note": "Means over the episodes where each metric is defined; fractions in %, lengths in metres, times in "
                        "seconds (definitions: docs/metrics.md of the waypoint-vln project).",
        "plots": plots, "columns": [list(c) for c in TABLE_COLUMNS], "episodes": rows, "page_size": PAGE_SIZE,
        "panorama_order": list(PANORAMA_ORDER), "frame_size": size, "frame_display": max(size, FRAME_DISPLAY_PX),
        "depth_max": SimConfig().depth_max,
    }
    _write(staging / "data" / "run.js", _js_global("REPORT_RUN", data))
    _copy_assets(staging, ("index.html", "episode.html"))
    if (final / COMPARE_DIR).is_dir():   # a comparison page written into this report stays
        os.replace(final / COMPARE_DIR, staging / COMPARE_DIR)
    _swap_in(staging, final)
    return final / "index.html"


def _add_frames(page: dict, record: dict, renderer: FrameRenderer | None, staging: Path, frame_episodes, frames_of) -> None:
    """Render the frame strips of the episode's waypoints (when it is among the chosen episodes)
    into `frames/<n>/<k>.jpg` and link them from its page data."""
    waypoints = record.get("waypoints", [])
    if not waypoints:
        return
    if renderer is None:
        limit = "all" if frame_episodes is None else f"the first {frame_episodes}"
        page["frames_reason"] = (f"Frames were rendered for {limit} {'failed ' if frames_of == 'failures' else ''}episodes only "
                                 "(eval --report-frames N / --report-frames-of).")
        return
    if not all("position" in w and "heading" in w for w in waypoints):
        page["frames_reason"] = "This run's records predate decision poses, so its frames cannot be rendered."
        return
    for step, w in zip(page["waypoints"], waypoints, strict=True):
        name = f"frames/{page['n']}/{step['k']}.jpg"
        renderer.strip(w["position"], float(w["heading"]), staging / name)
        step["frames"] = name
    page["frames_rendered"] = True


def _copy_assets(staging: Path, pages: Sequence[str], rename: dict[str, str] | None = None) -> None:
    for page in pages:
        shutil.copyfile(ASSETS / page, staging / (rename or {}).get(page, page))
    for asset in ("report.css", "report.js"):
        shutil.copyfile(ASSETS / asset, staging / "assets" / asset)


# ---------------------------------------------------------------- comparison of runs


def _run_name(run_dir: Path, taken: set[str]) -> str:
    name = run_dir.resolve().name or str(run_dir)
    while name in taken:
        name = f"{name} ({len(taken) + 1})"
    return name


def write_comparison(run_dirs: Sequence[str | Path], out_dir: str | Path | None = None) -> Path:
    """Write the comparison page of several run directories into `out_dir` (default
    `<first run>/report/compare/`) and return its `index.html`: the paper's Table 1 columns per
    run, the plots with the runs overlaid, and the episodes (matched by id) that some runs
    solve and others do not, linked to each run's episode page when the run has a report."""
    runs: dict[str, list[dict]] = {}
    summaries: dict[str, dict] = {}
    dirs: dict[str, Path] = {}
    for run_dir in map(Path, run_dirs):
        if not (run_dir / "summary.json").exists():
            raise ReportError(f"{run_dir / 'summary.json'}: not a run directory; run `waypoint-vln eval --out {run_dir}` first")
        name = _run_name(run_dir, set(runs))
        runs[name], summaries[name], dirs[name] = read_records(run_dir), read_json(run_dir / "summary.json"), run_dir
    out_dir = Path(out_dir) if out_dir is not None else Path(run_dirs[0]) / REPORT_DIR / COMPARE_DIR
    if out_dir.exists() and not out_dir.is_dir():
        raise ReportError(f"--out {out_dir}: exists and is not a directory")
    staging = _stage(out_dir)
    radius = float(next(iter(summaries.values())).get("success_distance") or SUCCESS_DISTANCE)
    plots = [dict(p, file=f"plots/{p['file']}") for p in write_plots(runs, staging / "plots", radius)]
    header = ["run"] + [f"{short} ({'%' if unit == 'fraction' else unit})" if unit else short
                        for key in PAPER_TABLE for k, short, unit in METRICS if k == key] + ["episodes"]
    table_rows = [[name] + [value for _, _, value in summary_rows(s, PAPER_TABLE)] + [str(s.get("num_episodes", "-"))]
                  for name, s in summaries.items()]

    def report_page(name: str, page: str) -> str | None:
        """Relative link from the comparison page to a page of the run's report (None without one)."""
        target = dirs[name] / REPORT_DIR / page
        return os.path.relpath(target.resolve(), out_dir.resolve()).replace(os.sep, "/") if target.exists() else None

    links = {name: report_page(name, "episode.html") for name in runs}
    indexed = {name: {str(r["episode_id"]): (n, r) for n, r in enumerate(records)} for name, records in runs.items()}
    names = list(runs)
    common = [i for i in indexed[names[0]] if all(i in indexed[n] for n in names[1:])]
    columns = [["id", "episode", "id"], ["scene", "scene", "scene"], ["instruction", "instruction", "text"]]
    for k, name in enumerate(names):
        columns += [[f"success_{k}", f"{name} success", "flag"], [f"ne_{k}", f"{name} NE", "m"]]
    columns.append(["pages", "episode pages", "links"])
    diff_rows = []
    for episode_id in common:
        outcomes = [indexed[name][episode_id][1]["metrics"].get("success") for name in names]
        if None in outcomes or len(set(outcomes)) < 2:
            continue
        first = indexed[names[0]][episode_id][1]
        row = {"id": episode_id, "scene": first.get("scene_id", ""), "instruction": first.get("instruction", ""), "pages": []}
        for k, name in enumerate(names):
            n, record = indexed[name][episode_id]
            row[f"success_{k}"] = int(record["metrics"]["success"])
            row[f"ne_{k}"] = record["metrics"].get("distance_to_goal")
            if links[name]:
                row["pages"].append([name, f"{links[name]}#{n}"])
        diff_rows.append(row)
    data = {
        "title": "Comparison of " + ", ".join(names),
        "subtitle": f"{len(names)} runs · {len(common)} episodes in common",
        "runs": [{"name": n, "report": report_page(n, "index.html")} for n in names],
        "table": {"header": header, "rows": table_rows,
                  "note": "The columns of the paper's Table 1 (Krantz et al., ICCV 2021): TL trajectory length, NE navigation "
                          "error, OS oracle success, SR success rate, SPL, EET estimated execution time, SCT success weighted "
                          "by completion time; means over each run's episodes."},
        "plots": plots,
        "diff": {"columns": columns, "rows": diff_rows,
                 "note": f"{len(diff_rows)} of the {len(common)} episodes the runs share are solved by some runs and not by "
                         "others (success yes / no per run; NE in metres). Sort by a run's success column to list what "
                         "only it solves."},
    }
    _write(staging / "data" / "compare.js", _js_global("REPORT_COMPARE", data))
    _copy_assets(staging, ("compare.html",), rename={"compare.html": "index.html"})
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    _swap_in(staging, out_dir)
    return out_dir / "index.html"


SERVE_PORT = 8000


def report_server(folder: str | Path, port: int = SERVE_PORT):
    """A `ThreadingHTTPServer` for `folder` on 127.0.0.1:<port> (0: any free port); not started."""
    import functools
    from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

    class QuietHandler(SimpleHTTPRequestHandler):
        def log_message(self, format, *args) -> None:   # noqa: A002 - the base class's name
            pass

    return ThreadingHTTPServer(("127.0.0.1", port), functools.partial(QuietHandler, directory=str(folder)))


def serve_folder(folder: str | Path, announce, port: int = SERVE_PORT) -> None:
    """Serve `folder` (`report_server`) until Ctrl-C, after calling `announce(url)`; the pages
    need no server, this only helps browsers that restrict pages opened from disk."""
    with report_server(folder, port) as server:
        announce(f"http://127.0.0.1:{server.server_address[1]}/")
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            pass
