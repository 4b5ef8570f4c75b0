"""A Behavior-Based Babbling run of the box, trained at a small scale, shared by the task and controller tests."""

import pytest

from tests._trained import trained_box_bbb


@pytest.fixture(scope="session")
def trained_bbb():
    """:func:`tests._trained.trained_box_bbb` (the tests must not change it)."""
    return trained_box_bbb()
