"""Benchmarks of explauto-bimanual; run them all with ``python -m benchmarks``."""
