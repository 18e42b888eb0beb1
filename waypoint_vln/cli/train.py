"""`waypoint-vln train --config NAME|FILE.yaml [--set key=value ...] [--resume]`.

`train.algorithm: il` runs imitation learning (teacher forcing / DAgger), `ppo` runs DD-PPO; under
`torchrun --nproc_per_node=N --no-python waypoint-vln train ...` every rank runs the same command
(docs/training.md).
"""

from __future__ import annotations

from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Attach the `train` command to the main app."""

    @app.command("train")
    def train(
        config: Annotated[str, typer.Option("--config", "-c", help="Experiment YAML file, or the name of a shipped config (e.g. wpn-dc, demo).")],
        overrides: Annotated[list[str], typer.Option("--set", "-s", help="Override a key, e.g. --set ppo.lr=1e-4 (repeatable).")] = None,
        resume: Annotated[bool, typer.Option(help="Continue the run in out_dir from latest.pt (same config required).")] = False,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    ) -> None:
        """Train a waypoint agent (IL or DD-PPO) and keep the best checkpoint by val_unseen SPL."""
        from rich.console import Console

        from waypoint_vln.config import ConfigError
        from waypoint_vln.fileio import DataFileError
        from waypoint_vln.train.config import load_experiment

        console = Console(stderr=True)
        try:
            cfg = load_experiment(config, overrides or [])
            if cfg.train.algorithm == "il":
                from waypoint_vln.train.il import train_il

                best = train_il(cfg, progress=progress, resume=resume)
            else:
                from waypoint_vln.train.ddppo import train_ppo

                best = train_ppo(cfg, progress=progress, resume=resume)
        except (ConfigError, DataFileError, FileNotFoundError, FileExistsError) as e:
            console.print(f"error: {e}", markup=False, highlight=False)
            raise typer.Exit(2) from e
        console.print(f"checkpoint: {best}")
