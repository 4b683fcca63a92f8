"""Benchmarks: `python -m bench.<name> [--quick]`; each prints a table and writes bench/results/<name>.json."""
