"""Benchmarks of explauto-bimanual; run them all with ``python -m benchmarks``."""

import explauto_bimanual  # noqa: F401  (repairs explauto before any benchmark imports it)
