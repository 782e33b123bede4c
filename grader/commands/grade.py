"""``python -m grader grade SUBMISSIONS --out OUT``: grade a class."""

from __future__ import annotations

import sys
from pathlib import Path

from grader.engine.guard import LOG_NAME

HELP = "grade a folder of submissions"
MSG_NOT_GRADED = "{n} files were not graded (listed above and in {out}/summary.txt); exit status 1"

#: --jobs above this is refused (and it is capped at the class size anyway)
MAX_JOBS = 64
MSG_JOBS = "--jobs must be a whole number from 1 to {max}, not {value!r}"
MSG_GRADER_ERRORS = (
    "the grader failed on {n} student(s): {names}. That is our failure, not theirs: "
    "nothing was charged to them; fix the cause (`python -m grader doctor`) and run "
    "the same command again to grade them"
)
MSG_ERROR_LOG = "what failed, with tracebacks and the command that reproduces each: {log}"


def default_jobs() -> int:
    """``--jobs`` when it is not given: the cores this process may run on (its CPU
    affinity, which a container or ``taskset`` narrows), at least 1.  Each student's
    notebook runs its public and hidden workers at the same time, but their share of
    a student's time is small now that worker starts and cases cost little, so one
    student per core is what keeps the machine busy."""
    import os

    try:
        return max(1, min(MAX_JOBS, len(os.sched_getaffinity(0))))
    except (AttributeError, OSError):  # not Linux
        return max(1, min(MAX_JOBS, os.cpu_count() or 1))


def jobs_count(text: str) -> int:
    """``--jobs``: 1 to :data:`MAX_JOBS` (argparse turns the error into exit 2)."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 1 <= value <= MAX_JOBS:
        raise argparse.ArgumentTypeError(MSG_JOBS.format(max=MAX_JOBS, value=text))
    return value


def add_parser(sub) -> None:
    grade = sub.add_parser(
        "grade",
        help=HELP,
        description="Grade SUBMISSIONS/<student_id>/*.ipynb (or <student_id>.zip) into OUT: "
        "gradebook.csv, gradebook.json, summary.txt/png and "
        "students/<student>/feedback.md/html.  "
        "Run it again after an interruption: students already graded are skipped.",
    )
    grade.add_argument("submissions", metavar="SUBMISSIONS")
    grade.add_argument("--out", required=True, metavar="OUT")
    grade.add_argument(
        "--jobs",
        type=jobs_count,
        default=None,
        metavar="N",
        help=f"students graded in parallel, 1 to {MAX_JOBS}, at most the class size "
        "(default: the cores this machine lets the grader use)",
    )
    grade.add_argument(
        "--only",
        nargs="+",
        metavar="QUESTION_ID",
        help="grade only these questions (a topic name selects all of its); merged into "
        "an existing OUT, every other question and student kept as it was",
    )
    grade.add_argument(
        "--student",
        nargs="+",
        metavar="ID",
        help="grade only these students (id, name or LMS user id); merged into an existing OUT",
    )
    grade.add_argument(
        "--force",
        action="store_true",
        help="regrade even where the saved state says nothing changed",
    )
    grade.add_argument(
        "--deadline",
        metavar="WHEN",
        help="late policy: the deadline, e.g. 2026-12-01T23:59+01:00 (saved in OUT, "
        "kept by later runs)",
    )
    grade.add_argument(
        "--late-penalty",
        type=float,
        default=10.0,
        metavar="PCT",
        help="percent of the maximum deducted per started day (or hour) late (default 10)",
    )
    grade.add_argument("--late-unit", choices=("day", "hour"), default="day")
    grade.add_argument(
        "--similarity",
        action="store_true",
        help="then write OUT/similarity.html and .csv (python -m grader similarity OUT)",
    )
    loud = grade.add_mutually_exclusive_group()
    loud.add_argument(
        "--quiet", action="store_true", help="print nothing but errors (no progress, no table)"
    )
    loud.add_argument(
        "--verbose",
        action="store_true",
        help="one line per student with its notes, even on a terminal",
    )
    grade.add_argument(
        "--isolation",
        choices=("namespace", "uid", "process"),
        help="force an isolation level (default: the strongest available)",
    )


def main(args, parser) -> int:
    from grader.commands.paths import existing_folder, output_folder
    from grader.engine.pipeline import grade_class
    from grader.engine.progress import NORMAL, QUIET, VERBOSE
    from grader.engine.report import print_gradebook
    from grader.engine.report.text import plain

    existing_folder(args.submissions, "the submissions folder")
    output_folder(args.out, "the output folder --out")
    verbosity = QUIET if args.quiet else (VERBOSE if args.verbose else NORMAL)
    book = grade_class(
        args.submissions,
        args.out,
        jobs=args.jobs if args.jobs is not None else default_jobs(),
        only=args.only,
        verbosity=verbosity,
        isolation=args.isolation,
        students=args.student,
        force=args.force,
        late_policy=(args.deadline, args.late_penalty, args.late_unit) if args.deadline else None,
    )
    for problem in book.problems:
        print(f"problem: {plain(problem)}", file=sys.stderr)
    status = 1 if book.problems else 0
    if book.grader_errors:
        names = ", ".join(book.grader_errors)
        print(
            f"error: {MSG_GRADER_ERRORS.format(n=len(book.grader_errors), names=names)}",
            file=sys.stderr,
        )
        log = Path(book.out) / LOG_NAME
        if log.is_file():
            print(MSG_ERROR_LOG.format(log=log), file=sys.stderr)
        status = 3
    similarity = None
    if args.similarity:
        from grader.commands.similarity import run_similarity

        similarity = run_similarity(args.out)  # reads what was graded; changes no grade
    if verbosity == QUIET:
        return status
    print_gradebook(book)
    print(
        f"\ngraded {len(book.students)} students ({book.regraded} now) in "
        f"{book.seconds:.1f} s, isolation {book.isolation}; written to {book.out}"
    )
    if similarity:
        print(similarity)
    if book.problems:
        print(MSG_NOT_GRADED.format(n=len(book.problems), out=book.out), file=sys.stderr)
    return status
