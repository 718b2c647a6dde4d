"""Shared fixtures: the paper's models."""

from __future__ import annotations

import pytest

from core.models.model import StateSpaceModel
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.vehicles import half_car, quarter_car


@pytest.fixture(scope="session")
def qcar() -> StateSpaceModel:
    return quarter_car(PAPER_QUARTER_CAR)


@pytest.fixture(scope="session")
def hcar() -> StateSpaceModel:
    return half_car(PAPER_HALF_CAR)
