"""``python -m grader export OUT --to canvas|moodle``: the LMS's import file."""

from __future__ import annotations

import sys
from pathlib import Path

HELP = "write the Canvas or Moodle import file of a graded class"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "export",
        help=HELP,
        description="Write OUT's grades as the file the LMS imports as it is: Canvas's "
        "gradebook CSV (Student, ID, SIS User ID, SIS Login ID, Section, one assignment "
        "column) or Moodle's grading worksheet (Identifier, Full name, ..., Grade, Maximum "
        "grade, ..., Feedback comments).",
    )
    p.add_argument("out", metavar="OUT", help="the folder `grade` wrote")
    p.add_argument("--to", required=True, choices=("canvas", "moodle"))
    p.add_argument(
        "--roster",
        metavar="FILE",
        help="the LMS's own class list (Canvas: the gradebook export; Moodle: the "
        "downloaded grading worksheet): fills missing ids, lists who handed in nothing",
    )
    p.add_argument("--assignment", default="RL assignment", help="Canvas column name")
    p.add_argument("--out", dest="file", metavar="FILE", help="default OUT/<lms>-import.csv")


def main(args, parser) -> int:
    from grader.engine.report import write_atomic
    from grader.engine.report.export import canvas_csv, load_gradebook, moodle_csv, read_roster
    from grader.engine.report.text import plain

    book = load_gradebook(args.out)
    roster = read_roster(args.roster, args.to) if args.roster else None
    if args.to == "canvas":
        result = canvas_csv(book, args.assignment, roster)
    else:
        result = moodle_csv(book, roster)
    target = Path(args.file or Path(args.out) / f"{args.to}-import.csv")
    write_atomic(target, result.text)
    for w in result.warnings:
        print(f"warning: {plain(w)}", file=sys.stderr)
    print(f"wrote {target}")
    return 1 if any("has no" in w for w in result.warnings) else 0
