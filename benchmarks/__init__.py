"""``make bench``: each module in :data:`BENCHMARKS` has ``main(quick: bool = False) -> str``
returning a Markdown table (with ratios measured in the same run); the runner prints them all."""
BENCHMARKS: tuple[str, ...] = (
    "benchmarks.bench_simulation",
    "benchmarks.bench_campaign",
    "benchmarks.bench_identification",
    "benchmarks.bench_mpc",
)
