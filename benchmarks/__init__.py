"""Benchmark scripts: each prints JSON and writes ``benchmarks/results/``; run one from the
repository root as ``python -m benchmarks.NAME``. Shared plumbing is in :mod:`benchmarks.common`."""
