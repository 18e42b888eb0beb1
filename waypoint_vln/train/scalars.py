"""TensorBoard scalars of a run (docs/training.md defines every tag), written by rank 0 only."""

from __future__ import annotations

import math
from pathlib import Path


class ScalarLogger:
    """`log(stats, step)` writes each finite float as a scalar under `<out_dir>/tensorboard`.

    Disabled (a no-op) on non-zero ranks or with `enabled=False`. `last` keeps the most recent
    value of every tag (for progress bars and tests).
    """

    def __init__(self, out_dir: str | Path, enabled: bool = True):
        self.enabled = enabled
        self.last: dict[str, float] = {}
        self._writer = None
        if enabled:
            from torch.utils.tensorboard import SummaryWriter  # lazy: ~1.5 s to import; rank 0 only

            self._writer = SummaryWriter(log_dir=str(Path(out_dir) / "tensorboard"))

    def log(self, stats: dict[str, float], step: int) -> None:
        for tag, value in stats.items():
            value = float(value)
            if not math.isfinite(value):
                continue
            self.last[tag] = value
            if self._writer is not None:
                self._writer.add_scalar(tag, value, step)

    def flush(self) -> None:
        if self._writer is not None:
            self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
