"""Fixtures of the sitl tests."""

import pytest

from tests.support.mavlink_bench import Bench


@pytest.fixture
def bench():
    """The PX4 front-end and autopilot in process, the client system 245/190 (see ``tests.support.mavlink_bench``)."""
    return Bench()
