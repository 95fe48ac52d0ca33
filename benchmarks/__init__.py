"""Benchmarks: each module prints its figures. Run as modules from the repository root
(``python -m benchmarks.sitl``), so that ``benchmarks/sitl.py`` does not shadow the ``sitl`` package."""
