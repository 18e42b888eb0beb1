"""Bad input ends a command with one line: `error: <message>` on stderr, exit status 2, no traceback.

Every command runs under `OneLineErrors` (the app's group class), which turns the exceptions that
signal bad input into that line:
- usage errors of the command line (unknown option, `--seed abc`, `typer.BadParameter`);
- `ValueError` and its subclasses, which the library raises for invalid files, configs and values
  (`DataFileError`, `EpisodeFormatError`, `ConfigError`, `SceneError`, `MotionModelError`, ...),
  with messages that name the file, episode and field;
- `OSError` (missing, unreadable or unwritable paths), whose messages name the path.
Any other exception is a bug and keeps its traceback. `WAYPOINT_VLN_TRACEBACK=1` shows the
traceback of bad-input errors too (debugging).
"""

from __future__ import annotations

import os
import sys

import typer
from typer._click.exceptions import NoArgsIsHelpError
from typer.core import TyperGroup

BAD_INPUT = (ValueError, OSError, EOFError)
"""Exception classes that mean "the input is wrong", not "the program is wrong"."""
BAD_INPUT_EXIT_CODE = 2
TRACEBACK_VARIABLE = "WAYPOINT_VLN_TRACEBACK"


def one_line(message: str) -> str:
    """`message` with every run of whitespace (newlines included) folded into one space."""
    return " ".join(str(message).split())


def fail(message: str, exit_code: int = BAD_INPUT_EXIT_CODE) -> typer.Exit:
    """Print `error: <message>` as one line on stderr; returns the `typer.Exit` to raise."""
    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(exit_code)


def _message(error: BaseException) -> str:
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        return f"{error.filename}: {error.strerror}"
    return str(error) or type(error).__name__


class OneLineErrors(TyperGroup):
    """Typer group that reports bad input as one line (module docstring) for all its commands."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except NoArgsIsHelpError:
            raise
        except typer.TyperException as e:   # usage errors: unknown option, bad value, BadParameter
            if os.environ.get(TRACEBACK_VARIABLE):
                raise
            message = e.format_message().removeprefix("Invalid value: ")   # BadParameter without an option
            raise fail(message, getattr(e, "exit_code", BAD_INPUT_EXIT_CODE)) from None
        except BAD_INPUT as e:
            if os.environ.get(TRACEBACK_VARIABLE):
                raise
            sys.stdout.flush()
            raise fail(_message(e)) from None
