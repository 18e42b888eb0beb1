"""HTML report of a run directory: `report/index.html` with the summary table and one section per
episode (map, instruction, metrics). Static HTML with relative image paths (`report/maps/*.png`),
no scripts, so it opens from disk in any browser."""

from __future__ import annotations

import html
from pathlib import Path

from rich.progress import track

from waypoint_vln.data.episodes import load_split
from waypoint_vln.eval.evaluator import METRICS, read_records
from waypoint_vln.eval.maps import draw_episode_map
from waypoint_vln.fileio import atomic_write_text, read_json
from waypoint_vln.sim.simulator import Simulator

MAX_MAPS = 200
"""Maps drawn per report (the first episodes of the run); later episodes get a section without one."""

_STYLE = """
body { font-family: sans-serif; margin: 2em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
td, th { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
td:first-child, th:first-child { text-align: left; }
section { border-top: 1px solid #ccc; padding-top: 1em; margin-top: 1em; }
img { max-width: 640px; border: 1px solid #ddd; }
.instruction { max-width: 640px; font-style: italic; }
"""


def _value(value, unit: str) -> str:
    if value is None:
        return "-"
    return f"{100 * value:.1f}" if unit == "fraction" else f"{value:.2f}"


def _metrics_table(rows: list[tuple[str, str, str]]) -> str:
    body = "".join(f"<tr><td>{html.escape(a)}</td><td>{html.escape(b)}</td><td>{html.escape(c)}</td></tr>" for a, b, c in rows)
    return f"<table><tr><th>metric</th><th>unit</th><th>value</th></tr>{body}</table>"


def _rows(metrics: dict) -> list[tuple[str, str, str]]:
    return [(short, "%" if unit == "fraction" else unit, _value(metrics.get(key), unit)) for key, short, unit in METRICS]


def write_report(run_dir: str | Path, data_dir: str | Path, split_name: str, max_maps: int = MAX_MAPS,
                 progress: bool = False) -> Path:
    """Write `run_dir/report/index.html` (+ `report/maps/episode_<id>.png`) and return its path.

    data_dir / split_name: the dataset the run evaluated (for scenes, goals and reference paths);
    progress: show a rich progress bar while the maps are drawn.
    """
    run_dir = Path(run_dir)
    records = read_records(run_dir)
    summary = read_json(run_dir / "summary.json")
    split = load_split(data_dir, split_name, check=False)
    episodes = {str(e.episode_id): e for e in split.episodes}
    report_dir = run_dir / "report"
    grids: dict[str, object] = {}
    sections = []
    for index, record in enumerate(track(records, description="report maps", disable=not progress)):
        key = str(record["episode_id"])
        episode = episodes.get(key)
        if episode is None:
            raise KeyError(f"{run_dir}: episode {key} is not in split {split_name} of {data_dir}; pass the dataset the run used")
        image = ""
        if index < max_maps:
            if episode.scene_id not in grids:
                grids[episode.scene_id] = Simulator.from_scene_file(split.scenes_dir / episode.scene_id).grid
            truth = split.ground_truth.get(key)
            reference = truth.locations if truth is not None else episode.reference_path
            name = f"maps/episode_{key}.png"
            draw_episode_map(grids[episode.scene_id], record, reference, episode.goal_position, report_dir / name)
            image = f'<img src="{html.escape(name)}" alt="map of episode {html.escape(key)}">'
        status = "success" if record["metrics"].get("success") else ("stopped" if record["stopped"] else "not stopped")
        sections.append(
            f'<section id="episode-{html.escape(key)}"><h2>Episode {html.escape(key)} '
            f"<small>({html.escape(episode.scene_id)}, {status})</small></h2>"
            f'<p class="instruction">{html.escape(record.get("instruction", ""))}</p>{image}'
            f"{_metrics_table(_rows(record['metrics']))}</section>"
        )
    run = read_json(run_dir / "run.json") if (run_dir / "run.json").exists() else {}
    title = f"{run.get('agent', run_dir.name)} on {split_name}"
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><p>{summary.get('num_episodes', len(records))} episodes; "
        "fractions in %, lengths in metres, times in seconds (docs/metrics.md).</p>"
        f"<h2>Summary</h2>{_metrics_table(_rows(summary))}{''.join(sections)}</body></html>\n"
    )
    return atomic_write_text(report_dir / "index.html", page)
