"""Experiment scripts: one module per figure, table or study.

Each module listed in :data:`EXPERIMENTS` exposes::

    def run(out_dir: pathlib.Path, quick: bool = False) -> list[pathlib.Path]

which writes its figures (PDF + PNG, via :func:`research.plotting.save`), the data each figure is
drawn from (CSV or NPZ beside it) and any tables (Markdown + CSV) into ``out_dir``, and returns
the paths written. ``quick=True`` is a fast variant the test-suite runs (seconds). Each module
also has a module-level docstring naming the paper figure/table it reproduces; ``shipgnc paper``
(``make figures``) runs them all and writes ``paper_figs/INDEX.md``.
"""
EXPERIMENTS: tuple[str, ...] = (
    "experiments.fig06_vector_field",
    "experiments.fig07_09_repelling_vo",
    "experiments.fig10_15_paper_runs",
    "experiments.fig17_18_pool",
    "experiments.tables_paper",
    "experiments.linear_analysis",
    "experiments.fig5_nomoto_identification",
    "experiments.closing_the_loop",
    "experiments.comparison_study",
)
