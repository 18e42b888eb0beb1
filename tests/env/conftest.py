"""Shared fixtures of the env tests: simulators over tiny worlds built in code (see worlds.py)."""

from __future__ import annotations

import pytest
import worlds


@pytest.fixture(scope="session")
def open_sim():
    return worlds.simulator(worlds.open_room())


@pytest.fixture(scope="session")
def pillar_sim():
    return worlds.simulator(worlds.room_with_pillar())
