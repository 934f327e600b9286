"""Shared fixtures: models are compiled once per session to keep the CPU suite fast."""

from __future__ import annotations

import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "tests" / "data"


@pytest.fixture(scope="session")
def flat_model():
    from envs.model import build_model
    from terrains.grid import flat_grid

    return build_model(flat_grid())
