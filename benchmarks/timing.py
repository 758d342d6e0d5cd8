"""Timing helper shared by the benchmarks."""
from __future__ import annotations

import statistics
import time


def median_and_best(fn, repeat: int) -> tuple[float, float]:
    """Run ``fn`` ``repeat`` times; (median, best) wall time in seconds."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out), min(out)
