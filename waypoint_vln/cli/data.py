"""`waypoint-vln data ...`: generate the built-in benchmark, validate and summarise split files.

Statistics (docs/data.md defines each): episodes, scenes, trajectories, geodesic path length (m),
the share of episodes with start and goal on different storeys, words per instruction,
reference-path points, ground-truth actions, vocabulary coverage, and the language of the
instructions (distinct words, sentence openings, distinct three-word phrases, unigram / bigram
Jensen-Shannon divergence to the reference split).
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

SPLIT_SUFFIX = ".json.gz"


def split_files(path: Path) -> list[tuple[str, Path]]:
    """(split name, `{split}.json.gz`) of a split file, or of every split below a data dir."""
    if path.is_file():
        if not path.name.endswith(SPLIT_SUFFIX) or path.name.endswith("_gt" + SPLIT_SUFFIX):
            raise typer.BadParameter(f"{path}: expected a {{split}}{SPLIT_SUFFIX} file or a data directory")
        return [(path.name[: -len(SPLIT_SUFFIX)], path)]
    if path.is_dir() and (path / f"{path.name}{SPLIT_SUFFIX}").is_file():   # a split folder
        return [(path.name, path / f"{path.name}{SPLIT_SUFFIX}")]
    if path.is_dir():
        order = {"train": 0, "val_seen": 1, "val_unseen": 2, "test": 3}
        found = sorted(((d.name, d / f"{d.name}{SPLIT_SUFFIX}") for d in path.iterdir()
                        if (d / f"{d.name}{SPLIT_SUFFIX}").is_file()), key=lambda f: (order.get(f[0], 9), f[0]))
        if found:
            return found
    raise typer.BadParameter(f"{path}: no split file here (expected DIR/<split>/<split>{SPLIT_SUFFIX} or a split file)")


def split_statistics(episodes, vocab, ground_truth=None, reference=None) -> dict:
    """Summary numbers of one split (keys and definitions in docs/data.md); None where undefined.
    `reference`: the `CorpusCounts` of the reference split (the divergences are None without it);
    the key "counts" holds this split's own `CorpusCounts`."""
    import numpy as np

    from waypoint_vln.builtin.benchmark import on_different_storeys
    from waypoint_vln.data.language import CorpusCounts, jensen_shannon_bits
    from waypoint_vln.data.vocab import PAD_INDEX, UNK_INDEX

    def mean(values):
        return float(np.mean(values)) if len(values) else None

    def sd(values):
        return float(np.std(values)) if len(values) else None

    geodesic = [e.info["geodesic_distance"] for e in episodes if "geodesic_distance" in e.info]
    apart = [on_different_storeys(e) for e in episodes if e.goal_position is not None]
    words = [len(e.instruction.instruction_text.split()) for e in episodes]
    tokens = np.array([t for e in episodes for t in e.instruction.instruction_tokens if t != PAD_INDEX], dtype=np.int64)
    used = np.unique(tokens[(tokens != UNK_INDEX) & (tokens >= 0) & (tokens < len(vocab))]) if len(tokens) else tokens
    with_path = [len(e.reference_path) for e in episodes if e.reference_path]
    counts = CorpusCounts.of(e.instruction.instruction_text for e in episodes)
    top_opening = counts.openings.most_common(1)
    return {
        "episodes": len(episodes),
        "scenes": len({e.scene_id for e in episodes}),
        "trajectories": len({e.trajectory_id for e in episodes}),
        "geodesic_mean_m": mean(geodesic),
        "geodesic_sd_m": sd(geodesic),
        "geodesic_min_m": float(min(geodesic)) if geodesic else None,
        "geodesic_max_m": float(max(geodesic)) if geodesic else None,
        "other_storey_share": float(np.mean(apart)) if apart else None,
        "words_mean": mean(words),
        "words_sd": sd(words),
        "reference_points_mean": mean(with_path),
        "gt_actions_mean": mean([len(g.actions) for g in ground_truth.values()]) if ground_truth else None,
        "vocab_words_used": int(len(used)),
        "vocab_coverage": float(len(used) / (len(vocab) - 2)) if len(vocab) > 2 else None,
        "unk_token_rate": float(np.mean(tokens == UNK_INDEX)) if len(tokens) else None,
        "distinct_words": len(counts.unigrams),
        "sentences_mean": counts.sentence_count / len(episodes) if episodes else None,
        "top_openings_share": counts.top_opening_share(),
        "top_opening": f"{top_opening[0][0]} ({top_opening[0][1] / counts.sentence_count:.1%})" if top_opening else None,
        "distinct_trigram_share": counts.distinct_trigram_share(),
        "unigram_jsd_bits": jensen_shannon_bits(counts.unigrams, reference.unigrams) if reference else None,
        "bigram_jsd_bits": jensen_shannon_bits(counts.bigrams, reference.bigrams) if reference else None,
        "counts": counts,
    }


_ROWS = (
    ("episodes", "episodes", "{:.0f}"),
    ("scenes", "scenes", "{:.0f}"),
    ("trajectories", "trajectories (paths)", "{:.0f}"),
    ("geodesic_mean_m", "path length, geodesic (m), mean", "{:.2f}"),
    ("geodesic_sd_m", "path length, geodesic (m), sd", "{:.2f}"),
    ("geodesic_min_m", "path length, geodesic (m), min", "{:.2f}"),
    ("geodesic_max_m", "path length, geodesic (m), max", "{:.2f}"),
    ("other_storey_share", "start and goal on different storeys", "{:.1%}"),
    ("words_mean", "words per instruction, mean", "{:.1f}"),
    ("words_sd", "words per instruction, sd", "{:.1f}"),
    ("reference_points_mean", "reference-path points, mean", "{:.2f}"),
    ("gt_actions_mean", "ground-truth actions, mean", "{:.1f}"),
    ("vocab_words_used", "vocabulary words used", "{:.0f}"),
    ("vocab_coverage", "vocabulary coverage (of words 2..V-1)", "{:.1%}"),
    ("unk_token_rate", "UNK share of tokens", "{:.2%}"),
    ("distinct_words", "distinct words", "{:.0f}"),
    ("sentences_mean", "sentences per instruction, mean", "{:.2f}"),
    ("top_openings_share", "top-10 openings, sentence share", "{:.1%}"),
    ("top_opening", "most frequent opening (share)", "{}"),
    ("distinct_trigram_share", "distinct 3-word phrases / all", "{:.3f}"),
    ("unigram_jsd_bits", "unigram JSD to reference, bits", "{:.3f}"),
    ("bigram_jsd_bits", "bigram JSD to reference, bits", "{:.3f}"),
)


def _load_stats(name: str, path: Path, reference=None) -> dict:
    """`split_statistics` of the split file `path` (with its ground truth when present)."""
    from waypoint_vln.data.episodes import read_episodes, read_ground_truth

    episodes, vocab = read_episodes(path)
    gt_path = path.with_name(f"{name}_gt{SPLIT_SUFFIX}")
    ground_truth = read_ground_truth(gt_path) if gt_path.is_file() else None
    return split_statistics(episodes, vocab, ground_truth, reference)


@contextmanager
def scene_progress(label: str):
    """A progress bar over the scenes of a generation job: yields the `progress(done, total)`
    callback that `generate_benchmark` / `augment_benchmark` call after every scene."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()) as bar:
        task = bar.add_task(label, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def register(app: typer.Typer) -> None:
    """Attach this module's commands to the main app."""
    data_app = typer.Typer(help="Episodes: generate the built-in benchmark, check and summarise VLN-CE split files.",
                           no_args_is_help=True)

    @data_app.command("generate")
    def generate(
        out: Annotated[Path, typer.Option(help="Output data directory (splits, scenes, benchmark.json).")],
        profile: Annotated[str, typer.Option(help="Benchmark size: tiny (seconds) or standard (VLN-CE sized, minutes).")] = "tiny",
        seed: Annotated[int, typer.Option(min=0, help="Seed of the whole benchmark (>= 0); the same seed gives the same files.")] = 0,
        workers: Annotated[int, typer.Option(min=1, help="Worker processes (scenes are generated in parallel).")] = 2,
    ) -> None:
        """Generate the built-in benchmark on procedural houses into OUT."""
        from waypoint_vln.builtin.benchmark import PROFILES, generate_benchmark

        if profile not in PROFILES:
            raise typer.BadParameter(f"unknown profile {profile!r}; choose one of {sorted(PROFILES)}")
        with scene_progress("scenes") as progress:
            summary = generate_benchmark(out, profile, seed, workers, progress=progress)
        for split, info in summary["splits"].items():
            short = f" (warning: {info['paths_short']} paths short of the profile)" if info["paths_short"] else ""
            typer.echo(f"{split}: {info['episodes']} episodes, {info['paths']} paths, {len(info['scenes'])} scenes{short}")
        typer.echo(f"wrote {out} in {summary['seconds']:.1f} s")

    @data_app.command("augment")
    def augment(
        data: Annotated[Path, typer.Option(help="A built-in benchmark directory (from `data generate`); the split is written into it.")],
        paths_per_scene: Annotated[int, typer.Option(min=1, help="New paths per train scene (three episodes each).")] = 100,
        seed: Annotated[int, typer.Option(min=0, help="Seed of the new paths (>= 0); the same seed gives the same split.")] = 0,
        workers: Annotated[int, typer.Option(min=1, help="Worker processes (scenes are sampled in parallel).")] = 2,
    ) -> None:
        """Write DATA/train_aug: the train episodes plus new paths with instructions in the train houses (docs/data.md)."""
        from waypoint_vln.builtin.benchmark import AUGMENTED_SPLIT, augment_benchmark

        with scene_progress("train scenes") as progress:
            summary = augment_benchmark(data, paths_per_scene, seed, workers, progress=progress)
        short = f" (warning: {summary['paths_short']} paths short)" if summary["paths_short"] else ""
        typer.echo(f"{AUGMENTED_SPLIT}: {summary['episodes']} episodes ({summary['train_episodes']} of train + "
                   f"{summary['new_episodes']} new on {summary['new_paths']} paths){short}; wrote {data / AUGMENTED_SPLIT} "
                   f"in {summary['seconds']:.1f} s")

    @data_app.command("check")
    def check(
        path: Annotated[Path, typer.Argument(help="A data directory (DIR/<split>/<split>.json.gz) or one split file.")],
        walkable: Annotated[bool, typer.Option(help="Also check that starts and goals are on the walkable surface and goals reachable (needs the scenes).")] = True,
        limit: Annotated[int, typer.Option(min=0, help="Problems printed per split.")] = 20,
    ) -> None:
        """Validate split files (format, values, goals, tokens, scenes, walkable surface, reachability); exit 1 on any problem."""
        from waypoint_vln.data.episodes import (
            EpisodeFormatError,
            read_episodes,
            read_ground_truth,
            validate,
        )
        from waypoint_vln.data.placement import ScenePlacement

        failed = False
        for name, file in split_files(path):
            scenes_dir = file.parent.parent / "scenes"
            problems: list[EpisodeFormatError] = []
            try:
                episodes, vocab = read_episodes(file, problems)
                gt_path = file.with_name(f"{name}_gt{SPLIT_SUFFIX}")
                ground_truth = read_ground_truth(gt_path) if gt_path.is_file() else None
                problems += validate(
                    episodes, vocab, file=file, split=name, ground_truth=ground_truth,
                    scenes_dir=scenes_dir if scenes_dir.is_dir() else None,
                    placement=ScenePlacement(scenes_dir) if walkable and scenes_dir.is_dir() else None,
                )
            except (EpisodeFormatError, OSError, ValueError) as e:
                problems.append(e)
                episodes = []
            status = "ok" if not problems else f"{len(problems)} problem(s)"
            extra = "" if scenes_dir.is_dir() else " (no scenes dir: scene files and navigability not checked)"
            typer.echo(f"{file}: {len(episodes)} episodes, {status}{extra}")
            for problem in problems[:limit]:
                typer.echo(f"  {problem}")
            if len(problems) > limit:
                typer.echo(f"  ... and {len(problems) - limit} more")
            failed |= bool(problems)
        raise typer.Exit(1 if failed else 0)

    @data_app.command("stats")
    def stats(
        path: Annotated[Path, typer.Argument(help="A data directory or one split file.")],
        reference: Annotated[Path, typer.Option(help="A real VLN-CE split file to print beside (e.g. R2R val_unseen).")] = None,
    ) -> None:
        """Print a table of split statistics (definitions: docs/data.md), beside a reference split when given."""
        from rich.console import Console
        from rich.table import Table

        files = split_files(path)
        reference_column = []
        if reference is not None:
            references = split_files(reference)
            if len(references) != 1:
                raise typer.BadParameter(f"--reference {reference}: expected one split file, found {len(references)} splits")
            (ref_name, ref_file), = references
            ref_stats = _load_stats(ref_name, ref_file)
            ref_stats.update(unigram_jsd_bits=0.0, bigram_jsd_bits=0.0)  # a split's divergence to itself
            reference_column = [(f"reference: {ref_name}", ref_stats)]
        ref_counts = reference_column[0][1]["counts"] if reference_column else None
        columns = [(name, _load_stats(name, file, ref_counts)) for name, file in files] + reference_column
        table = Table(title=f"split statistics: {path}")
        table.add_column("statistic")
        for name, _ in columns:
            table.add_column(name, justify="right")
        for key, label, fmt in _ROWS:
            table.add_row(label, *("-" if s[key] is None else fmt.format(s[key]) for _, s in columns))
        Console(width=max(Console().width, 40 + 14 * len(columns))).print(table)

    app.add_typer(data_app, name="data")
