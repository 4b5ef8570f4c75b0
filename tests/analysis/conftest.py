"""A Behavior-Based Babbling run of the box, trained at a small scale, shared by the task and controller tests."""

import pytest

from explauto_bimanual.experiments import BehaviorBasedBabbling


@pytest.fixture(scope="session")
def trained_bbb():
    """Box, seed 0: delta maps from 1200 iterations, then 250 bimanual actions (the tests must not change it)."""
    bbb = BehaviorBasedBabbling("box", pretrain_iterations=1200, random_state=0, eval_every=0, progress=False)
    bbb.run(250)
    return bbb
