"""SIGTERM / SIGINT during training: finish the current step, save a checkpoint, exit cleanly."""

from __future__ import annotations

import signal
import threading


class StopRequest:
    """Context manager that turns SIGTERM (and SIGINT) into a flag the training loop polls.

    `requested` becomes True on the first signal; a second SIGINT raises KeyboardInterrupt as
    usual. `request()` sets the flag programmatically (tests, time budgets). Handlers are only
    installed in the main thread and are restored on exit.
    """

    def __init__(self) -> None:
        self.requested = False
        self.signal_name: str | None = None
        self._previous: dict[int, object] = {}

    def request(self, name: str = "request") -> None:
        self.requested, self.signal_name = True, name

    def _handle(self, signum, frame) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.request(signal.Signals(signum).name)

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
