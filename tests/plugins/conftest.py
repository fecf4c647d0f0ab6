"""Fixtures of the plugin families' tests."""

import pytest

from facegraph.plugins.rigs.rig import load_rig
from tests.support import FACS50


@pytest.fixture(scope="module")
def rig():
    """The facs50 sample rig, loaded once per test module."""
    return load_rig(FACS50)
