"""``python -m grader export OUT --to canvas|moodle``: the LMS's import file."""

from __future__ import annotations

import sys
from pathlib import Path

HELP = "write the Canvas or Moodle import file of a graded class"
MSG_LEFT = (
    "{n} student(s) could not be given a grade from OUT and were left as the LMS has "
    "them (listed above); exit status 1"
)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "export",
        help=HELP,
        description="Write OUT's grades as the file the LMS imports as it is.  With "
        "--roster (Canvas: the gradebook export; Moodle: the downloaded grading worksheet) "
        "the file written is that roster, every other byte kept, with the assignment's "
        "cells filled (Canvas: its 'Title (id)' column; the points fitted to the LMS's "
        "maximum).  Without a roster: Canvas's Student, ID, SIS User ID, SIS Login ID, "
        "Section and one column, or Moodle's worksheet columns.  Nobody is given a grade "
        "OUT does not hold: they are listed and the exit status is 1.",
    )
    p.add_argument("out", metavar="OUT", help="the folder `grade` wrote")
    p.add_argument("--to", required=True, choices=("canvas", "moodle"))
    p.add_argument(
        "--roster",
        metavar="FILE",
        help="the LMS's own class list (Canvas: the gradebook export, any of its options; "
        "Moodle: the downloaded grading worksheet): written back with the grades filled",
    )
    p.add_argument(
        "--assignment",
        default=None,
        help="Canvas: the assignment column (its title, its id or 'Title (id)'); with a "
        "roster of one assignment, that one; without a roster, the column's name "
        "(default 'RL assignment')",
    )
    p.add_argument(
        "--scale",
        action="store_true",
        help="scale every grade to the LMS's maximum (Canvas Points Possible, Moodle "
        "Maximum grade) when it differs from the grader's (refused otherwise)",
    )
    p.add_argument("--out", dest="file", metavar="FILE", help="default OUT/<lms>-import.csv")


def main(args, parser) -> int:
    from grader.engine.report import write_atomic
    from grader.engine.report.export import ExportError, canvas_csv, load_gradebook, moodle_csv
    from grader.engine.report.roster import RosterError, read_roster
    from grader.engine.report.text import plain

    book = load_gradebook(args.out)
    try:
        roster = read_roster(args.roster, args.to) if args.roster else None
        if args.to == "canvas":
            result = canvas_csv(book, args.assignment, roster, scale=args.scale)
        else:
            result = moodle_csv(book, roster, scale=args.scale)
    except RosterError as exc:
        raise ExportError(str(exc)) from None
    target = Path(args.file or Path(args.out) / f"{args.to}-import.csv")
    write_atomic(target, result.text)
    for w in result.warnings:
        print(f"warning: {plain(w)}", file=sys.stderr)
    if result.left:
        print(MSG_LEFT.format(n=len(result.left)), file=sys.stderr)
    print(f"wrote {target}")
    return 1 if result.failed else 0
