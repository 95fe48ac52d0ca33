"""Benchmarks: each module prints its figures and its target verdict. Run them as modules from the
repository root (``python -m benchmarks.plume``), so that ``tests.support`` is importable."""
