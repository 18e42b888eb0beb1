"""`waypoint-vln bench NAME --json FILE`: run one benchmark suite and write its JSON result.

Each suite is a module `waypoint_vln.bench.<name>` with `run(quick: bool) -> dict`; the dict is
written as JSON (atomically) and printed as a table.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Annotated

import typer

SUITES = ("sim", "data", "eval", "model", "train", "pretrain")


def _run_suite(name: str, quick: bool) -> dict:
    module = importlib.import_module(f"waypoint_vln.bench.{name}")
    return module.run(quick=quick)


def _print(name: str, result: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"bench {name}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else json.dumps(value))
    Console().print(table)


def register(app: typer.Typer) -> None:
    bench_app = typer.Typer(help="Benchmarks with JSON output (docs/benchmarks.md lists them and the measured numbers).", no_args_is_help=True)

    def make_command(name: str):
        def command(
            json_path: Annotated[Path | None, typer.Option("--json", help="Write the result to this JSON file.")] = None,
            quick: Annotated[bool, typer.Option(help="Fewer repetitions (a smoke run, not a measurement).")] = False,
        ) -> None:
            from waypoint_vln.fileio import write_json

            result = _run_suite(name, quick)
            _print(name, result)
            if json_path is not None:
                write_json(json_path, result, indent=2)

        command.__doc__ = f"Run the `{name}` benchmark suite."
        return command

    for suite in SUITES:
        if suite != "pretrain":
            bench_app.command(suite)(make_command(suite))

    @bench_app.command("pretrain")
    def bench_pretrain(
        json_path: Annotated[Path | None, typer.Option("--json", help="Write the result to this JSON file.")] = None,
        quick: Annotated[bool, typer.Option(help="Fewer frames (a smoke run, not a measurement).")] = False,
        data: Annotated[Path | None, typer.Option(help="Benchmark folder (probes fit on its train scenes, score on val_unseen); default: a generated tiny one.")] = None,
        rgb_weights: Annotated[str | None, typer.Option(help="RGB encoder weight file (path or pkg:NAME); default: the shipped compact one.")] = None,
        depth_weights: Annotated[str | None, typer.Option(help="Depth encoder weight file (path or pkg:NAME); default: the shipped compact one.")] = None,
        il_checkpoint: Annotated[Path | None, typer.Option(help="Also probe the encoders of this IL checkpoint (trained end to end).")] = None,
    ) -> None:
        """Linear probes (room type, objects, colours, doorways) of pretrained, random and IL encoders."""
        from waypoint_vln.bench.pretrain import run
        from waypoint_vln.fileio import write_json

        weights = {k: v for k, v in (("rgb_weights", rgb_weights), ("depth_weights", depth_weights)) if v}
        result = run(quick=quick, data_dir=data, il_checkpoint=il_checkpoint, **weights)
        _print("pretrain", result)
        if json_path is not None:
            write_json(json_path, result, indent=2)

    @bench_app.command("all")
    def bench_all(
        json_dir: Annotated[Path, typer.Option(help="Directory for <suite>.json files.")] = Path("bench_results"),
        quick: Annotated[bool, typer.Option(help="Fewer repetitions.")] = False,
    ) -> None:
        """Run every benchmark suite, one JSON file per suite."""
        from waypoint_vln.fileio import write_json

        for suite in SUITES:
            result = _run_suite(suite, quick)
            _print(suite, result)
            write_json(json_dir / f"{suite}.json", result, indent=2)

    app.add_typer(bench_app, name="bench")
