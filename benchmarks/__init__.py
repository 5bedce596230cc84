"""Benchmarks of robotadapt (``make bench`` = ``python -m benchmarks.run``); see ``docs/performance.md``."""
