"""`make bench`: each module ``benchmarks/bench_*.py`` defines ``run() -> dict[str, float]``.

Timings are reported as ratios against a reference computed in the same process and run, never as
absolute pass/fail thresholds: these machines are shared and noisy.
"""
