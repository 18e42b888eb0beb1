"""`waypoint-vln train --config NAME|FILE.yaml [--set key=value ...] [--resume]`.

`train.algorithm: il` runs imitation learning (teacher forcing / DAgger), `ppo` runs DD-PPO; under
`torchrun --nproc_per_node=N --no-python waypoint-vln train ...` every rank runs the same command
(docs/training.md).
"""

from __future__ import annotations

from typing import Annotated

import typer

from waypoint_vln.cli.stopping import Stopped, stop_on_sigterm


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
        with stop_on_sigterm("train") as stop:
            try:
                best = _train(config, overrides or [], resume, progress)
            except Stopped:
                raise stop.exit("outside a training step; what the run saved is in its out_dir (continue with "
                                "--resume if it holds latest.pt, else run the command again)") from None
        typer.echo(f"checkpoint: {best}", err=True)


def _train(config: str, overrides: list[str], resume: bool, progress: bool):
    """Load and check the experiment and its data, then run its trainer; returns the best checkpoint."""
    from waypoint_vln.train.config import load_experiment

    cfg = load_experiment(config, overrides)
    check_runnable(cfg)
    if cfg.train.algorithm == "il":
        from waypoint_vln.train.il import train_il

        return train_il(cfg, progress=progress, resume=resume)
    from waypoint_vln.train.ddppo import train_ppo

    return train_ppo(cfg, progress=progress, resume=resume)


def check_runnable(cfg) -> None:
    """Refuse (first problem as an `EpisodeFormatError`) a training or evaluation split with an
    invalid episode, a missing scene, or an episode that cannot run on its scene (start or goal
    off the walkable surface, goal unreachable: `data.placement`)."""
    from waypoint_vln.data.episodes import EpisodeFormatError, load_split, raise_first, split_paths
    from waypoint_vln.data.placement import unrunnable_episodes

    for name in dict.fromkeys((cfg.train.split, cfg.train.eval_split)):
        split, file = load_split(cfg.data_dir, name), split_paths(cfg.data_dir, name)[0]
        if not split.episodes:
            raise EpisodeFormatError(file, None, "episodes", "no episodes: the trainer needs at least one")
        raise_first(unrunnable_episodes(split, cfg.sim), file)
