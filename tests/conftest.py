"""Shared pytest configuration: headless plotting, small helpers."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import explauto_bimanual  # noqa: E402,F401  (repairs and registers before any test imports explauto)
