"""Shared fixtures: the paper's scenarios from seed 1 and a ramp field."""

import numpy as np
import pytest

import tidepool


@pytest.fixture(scope="session")
def scenarios():
    """The paper's twelve scenarios from seed 1 (what `tidepool simulate --seed 1` uses)."""
    return tidepool.paper_scenarios(1)


@pytest.fixture
def ramp():
    """A 41 x 21 field whose value is the flat index (cols * row + col)."""
    return tidepool.Field(np.arange(41 * 21, dtype=float).reshape(21, 41))
