"""SIGTERM ends a long command (train, eval) cleanly: one line saying what was kept, exit status 0.

`with stop_on_sigterm("train") as stop: ...` turns SIGTERM into `Stopped` (raised in the main
thread wherever the command is) from its first line on, so that a stop during start-up (loading,
building, spawning workers) is no exit 143 with a lost message. `stop.exit(what_was_kept)` prints
`<command>: stopped by SIGTERM; <what_was_kept>` and returns the `typer.Exit(0)` to raise. Code
that handles SIGTERM itself (the trainers: finish the step, save `latest.pt`) installs its own
handler while it runs and restores this one afterwards.
"""

from __future__ import annotations

import signal
import threading

import typer


class Stopped(BaseException):
    """SIGTERM arrived. A BaseException, like KeyboardInterrupt, so no `except Exception` swallows it."""


class stop_on_sigterm:
    """Context manager: SIGTERM raises `Stopped` inside it (module docstring)."""

    def __init__(self, command: str):
        self.command = command
        self.signal_name: str | None = None
        self._previous = None

    def __enter__(self) -> stop_on_sigterm:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.signal_name = signal.Signals(signum).name
        raise Stopped(self.signal_name)

    def exit(self, what_was_kept: str) -> typer.Exit:
        typer.echo(f"{self.command}: stopped by {self.signal_name}; {what_was_kept}", err=True)
        return typer.Exit(0)

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)
            self._previous = None
