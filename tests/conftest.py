"""Shared pytest configuration: headless plotting, small helpers."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings  # noqa: E402

import explauto_bimanual  # noqa: E402,F401  (repairs and registers before any test imports explauto)

# Property tests draw the same examples on every machine (CI must not depend on luck), and no local
# example database changes what a run tries, so a local run is the clean clone's run;
# HYPOTHESIS_PROFILE=explore searches new ones (with `pytest --hypothesis-seed=N`).
settings.register_profile("default", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
