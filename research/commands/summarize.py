"""``shipgnc summarize DIR [--by COLUMN] [--out DIR2] [--json]``: the summary of a campaign directory.

Reads ``DIR/results.parquet`` (what ``shipgnc campaign SPEC --out DIR`` wrote, complete or not)
and reports, per controller (or per ``--by`` column): runs, failures, success (arrival) and
collision rates with 95 % Wilson intervals, and the median and 5th/95th percentiles of minimum
clearance, path length and cross-track error (:mod:`shipgnc.research.campaign_summary`). Writes
``summary.md``, ``summary.csv`` and ``summary.pdf``/``.png`` (rates with their intervals, box
plots of the distributions) into ``--out`` (default ``DIR``).

``DIR/manifest.json`` is checked first (:func:`~shipgnc.research.campaign_store.read_manifest`):
one that is there but unreadable, not a JSON object, of another format, or whose ``spec_sha256``
is not its spec's is an error (exit 2); a missing one or an unfinished campaign is a one-line
warning on stderr. Metric values that are infinite or beyond
:data:`~shipgnc.research.campaign_summary.PHYSICAL_LIMIT` are left out of the distributions and
reported (a warning, a line in summary.md, ``out_of_range`` in the JSON, the figure's title);
see docs/CAMPAIGNS.md.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from shipgnc.research.commands import out_arg
from shipgnc.research.output import OutputDir


def register(sub) -> None:
    p = sub.add_parser("summarize", help="summarize a campaign directory: rates with Wilson intervals, distributions")
    p.add_argument("dir", help="campaign directory (shipgnc campaign SPEC --out DIR)")
    p.add_argument("--by", default="controller", help="group by this column (default: controller)")
    p.add_argument("--out", default=None, type=out_arg, help="write summary.md/.csv/.pdf/.png here (default: DIR)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from shipgnc.core.result import atomic_write_text, jsonable
    from shipgnc.research.campaign_store import manifest_notes, read_manifest, read_results
    from shipgnc.research.campaign_summary import PHYSICAL_LIMIT, distribution_table, out_of_range, summary_figure
    from shipgnc.research.plotting import save
    directory = Path(args.dir)
    if not directory.is_dir():
        raise ValueError(f"dir: {directory} is not a directory")
    out = OutputDir(args.out if args.out else directory, command="summarize").check()  # before any work
    manifest = read_manifest(directory)
    frame = read_results(directory)
    notes = manifest_notes(directory, manifest, frame)   # warnings only once nothing is refused
    if args.by not in frame:
        raise ValueError(f"--by: {args.by!r} is not a column of the results; allowed: "
                         f"{', '.join(c for c in frame.columns if frame[c].nunique() < 50)}")
    table = distribution_table(frame, args.by)
    excluded = out_of_range(frame)
    if excluded:
        notes.append(f"metric values infinite or beyond +-{PHYSICAL_LIMIT:g} (not physical) are left out of the "
                     f"distributions: {', '.join(f'{k} of {c}' for c, k in excluded.items())}")
    fig = summary_figure(frame, args.by, title=f"{len(frame)} runs")
    markdown = _markdown(table)
    with out.staging() as stage:  # complete files only, nothing outside --out
        atomic_write_text(stage.path("summary", suffix=".md"),
                          f"# Campaign summary ({len(frame)} runs, by {args.by})\n\n{markdown}\n\n"
                          "success = arrived at the final waypoint; rates with 95 % Wilson intervals (_lo, _hi); "
                          "distributions: median, 5th and 95th percentiles over the _runs runs where the metric "
                          f"is defined and within +-{PHYSICAL_LIMIT:g} (- : no such run).\n"
                          + "".join(f"\nNote: {n}.\n" for n in notes))
        atomic_write_text(stage.path("summary", suffix=".csv"), table.to_csv(index=False, float_format="%.9g"))
        save(fig, stage.path("summary"))
    for note in notes:   # one line each, whatever a directory name holds
        print(f"shipgnc summarize: warning: {' '.join(note.split())}", file=sys.stderr)
    if args.json:
        print(json.dumps(jsonable({"runs": len(frame), "by": args.by, "summary": table.to_dict(orient="records"),
                                   "out_of_range": excluded, "warnings": notes,
                                   "files": [str(p) for p in stage.written]}), allow_nan=False))
    else:
        print(f"{len(frame)} runs in {directory}\n")
        print(markdown)
    return 0


def _markdown(table) -> str:
    """The table as Markdown, an undefined value (NaN) as "-" rather than "nan"."""
    shown = table.astype(object).where(table.notna(), None)
    return shown.to_markdown(index=False, floatfmt=".4g", missingval="-")
