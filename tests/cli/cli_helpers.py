"""Run the CLI in-process and check the bad-input contract: exit status != 0, exactly one
`error:` line naming what is wrong, no traceback."""

from __future__ import annotations

from typer.testing import CliRunner

from waypoint_vln.cli import app

_runner = CliRunner()


def invoke(*args):
    """The `Result` of `waypoint-vln ARGS...` (stdout and stderr both in `result.output`)."""
    return _runner.invoke(app, [str(a) for a in args])


def assert_clean_error(result, *words: str) -> str:
    """Assert the bad-input contract and that the error line holds each of `words`; returns it."""
    uncaught = result.exception if not isinstance(result.exception, SystemExit) else None
    assert uncaught is None, f"uncaught {type(uncaught).__name__}: {uncaught}\n{result.output}"
    assert result.exit_code != 0, result.output
    assert "Traceback" not in result.output, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, f"expected one error line:\n{result.output}"
    for word in words:
        assert word in errors[0], f"{word!r} not in {errors[0]!r}"
    return errors[0]


def assert_ok(result):
    uncaught = result.exception if not isinstance(result.exception, SystemExit) else None
    assert uncaught is None and result.exit_code == 0, f"{uncaught!r}\n{result.output}"
    assert "Traceback" not in result.output, result.output
    return result
