"""`waypoint-vln pretrain --config NAME|FILE.yaml [--set key=value ...] [--resume]`: pretrain the RGB
and depth encoders on labelled frames of a benchmark's train scenes (docs/pretrain.md)."""

from __future__ import annotations

from typing import Annotated

import typer

from waypoint_vln.cli.stopping import Stopped, stop_on_sigterm


def register(app: typer.Typer) -> None:
    """Attach the `pretrain` command to the main app."""

    @app.command("pretrain")
    def pretrain(
        config: Annotated[str, typer.Option("--config", "-c", help="Pretraining YAML file, or the name of a shipped one (pretrain-compact, pretrain-paper).")],
        overrides: Annotated[list[str], typer.Option("--set", "-s", help="Override a key, e.g. --set pretrain.epochs=4 (repeatable).")] = None,
        resume: Annotated[bool, typer.Option(help="Continue the run in out_dir from latest.pt (same config required).")] = False,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    ) -> None:
        """Pretrain the RGB and depth encoders on frames of the train scenes only (room type, visible
        objects and colours, doorways, free space); writes rgb.pt / depth.pt for model.rgb_weights /
        model.depth_weights."""
        with stop_on_sigterm("pretrain") as stop:
            try:
                from waypoint_vln.pretrain.config import load_pretrain_config
                from waypoint_vln.pretrain.trainer import pretrain as run_pretrain

                cfg = load_pretrain_config(config, overrides or [])
                written = run_pretrain(cfg, progress=progress, resume=resume)
            except Stopped:
                raise stop.exit("outside a training epoch; continue with --resume if out_dir holds latest.pt") from None
        if not written:
            typer.echo(f"pretrain: stopped; continue with --resume (state in {cfg.out_dir}/latest.pt)", err=True)
            return
        for modality, path in written.items():
            typer.echo(f"{modality} weights: {path}", err=True)
