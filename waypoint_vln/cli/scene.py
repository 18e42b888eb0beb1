"""`waypoint-vln` commands of this group (being written; see docs/contracts.md)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Attach this module's commands to the main app."""
