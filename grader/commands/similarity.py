"""``python -m grader similarity OUT [--against OUT_2025 ...]``: who wrote alike.

Compares, per graded function, the code the grader kept for every student of the
graded class in OUT (and of earlier graded classes), and each against the hidden
reference; writes ``OUT/similarity.html`` and ``OUT/similarity.csv``
(:mod:`grader.similarity`).  It never changes a grade.
"""

from __future__ import annotations

import time
from pathlib import Path

HELP = "a similarity report per graded function (a reason to look, not a verdict)"
MSG_DONE = (
    "similarity: {pairs} flagged pair(s), {clusters} cluster(s), {reference} match(es) "
    "of the reference solution, in {seconds:.1f} s: {path}"
)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "similarity",
        help=HELP,
        description="Compare every graded function's kept code across the class graded "
        "into OUT, and with the hidden reference: OUT/similarity.html and "
        "OUT/similarity.csv.  A similarity is a reason to look, not a verdict; no grade "
        "changes.",
    )
    p.add_argument("out", metavar="OUT", help="a graded class (the --out of grade)")
    p.add_argument(
        "--against",
        nargs="+",
        default=[],
        metavar="OUT_EARLIER",
        help="earlier years' graded classes to compare with (their own pairs are not)",
    )


def run_similarity(out: str | Path, against: list[str] | tuple[str, ...] = ()) -> str:
    """Write the report of the class graded in ``out``; the line that says so."""
    from grader.similarity.compare import compare_class
    from grader.similarity.report import write_report

    start = time.perf_counter()
    cmp = compare_class(out, against)
    path = write_report(out, cmp)
    return MSG_DONE.format(
        pairs=cmp.flagged_pairs,
        clusters=cmp.clusters,
        reference=cmp.reference_matches,
        seconds=time.perf_counter() - start,
        path=path,
    )


def main(args, parser) -> int:
    from grader.commands.paths import existing_folder

    existing_folder(args.out, "the graded class OUT")
    for other in args.against:
        existing_folder(other, "the earlier class --against")
    print(run_similarity(args.out, args.against))
    return 0
