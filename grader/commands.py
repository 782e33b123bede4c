"""The grading sub-commands of ``python -m grader`` (parsers and dispatch).

Kept apart from :mod:`grader.cli` so that the command line stays a thin table of
contents: ``grade``, ``validate``, ``demo``, ``gradescope build|run``,
``calibrate`` and ``bench --grading``.  Errors a teacher can fix
(:class:`grader.errors.GraderError`) are printed and give exit status 2.
"""

from __future__ import annotations

import argparse
import sys

COMMANDS = ("grade", "validate", "demo", "gradescope", "calibrate")


def add_parsers(sub) -> None:
    bench = sub.choices.get("bench")
    if bench is not None:
        bench.add_argument(
            "--grading",
            action="store_true",
            help="benchmark the grader: --jobs 2 against --jobs 1, and a "
            "stub-only submission against starting a Jupyter kernel",
        )
        bench.add_argument(
            "--students",
            type=int,
            default=6,
            help="class size of the grading benchmark (default 6)",
        )
    grade = sub.add_parser(
        "grade",
        help="grade a folder of submissions",
        description="Grade SUBMISSIONS/<student_id>/*.ipynb (or <student_id>.zip) into OUT: "
        "gradebook.csv, gradebook.json, summary.txt/png and <student>/feedback.md/html.  "
        "Run it again after an interruption: students already graded are skipped.",
    )
    grade.add_argument("submissions", metavar="SUBMISSIONS")
    grade.add_argument("--out", required=True, metavar="OUT")
    grade.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="students graded in parallel (default 1; use the number of cores)",
    )
    grade.add_argument(
        "--only",
        nargs="+",
        metavar="QUESTION_ID",
        help="grade only these questions (a topic name selects all of its)",
    )
    grade.add_argument("--quiet", action="store_true", help="no progress display")
    grade.add_argument(
        "--isolation",
        choices=("namespace", "uid", "process"),
        help="force an isolation level (default: the strongest available)",
    )
    sub.add_parser(
        "validate",
        help="check the grader: the reference earns full marks, the "
        "stubs zero ('not attempted'), two runs agree",
    )
    demo = sub.add_parser("demo", help="grade a small sample class and print its gradebook")
    demo.add_argument("--out", default="out/demo", metavar="OUT")
    demo.add_argument("--jobs", type=int, default=2, metavar="N")
    gs = sub.add_parser("gradescope", help="Gradescope autograder: build its files, or run in it")
    gs_sub = gs.add_subparsers(dest="gs_command", metavar="ACTION")
    build = gs_sub.add_parser("build", help="write setup.sh, run_autograder and autograder.zip")
    build.add_argument("--out", default="out/gradescope", metavar="DIR")
    run = gs_sub.add_parser("run", help="grade ROOT/submission into ROOT/results/results.json")
    run.add_argument(
        "--root",
        default="/autograder",
        metavar="DIR",
        help="the autograder root (default /autograder)",
    )
    cal = sub.add_parser(
        "calibrate",
        help="measure every statistical check's false-fail rate "
        "by judging the reference under many seeds",
    )
    cal.add_argument("--seeds", type=int, default=200)
    cal.add_argument("--only", nargs="+", metavar="QUESTION_ID")
    cal.add_argument("--jobs", type=int, default=2)


def dispatch(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from grader.errors import GraderError

    try:
        return _dispatch(args, parser)
    except GraderError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _dispatch(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.command == "bench":
        from grader.bench import run_grading_benchmark

        return run_grading_benchmark(students=args.students)
    if args.command == "grade":
        from grader.pipeline import grade_class
        from grader.report import print_gradebook

        book = grade_class(
            args.submissions,
            args.out,
            jobs=args.jobs,
            only=args.only,
            progress=not args.quiet,
            isolation=args.isolation,
        )
        print_gradebook(book)
        print(
            f"\ngraded {len(book.students)} students ({book.regraded} now) in "
            f"{book.seconds:.1f} s, isolation {book.isolation}; written to {book.out}"
        )
        return 0
    if args.command == "validate":
        from grader.validate import validate

        return validate()
    if args.command == "demo":
        from grader.demo import run_demo

        return run_demo(args.out, jobs=args.jobs)
    if args.command == "gradescope":
        from grader import gradescope

        if args.gs_command == "build":
            return gradescope.build(args.out)
        if args.gs_command == "run":
            return gradescope.run(args.root)
        parser.error("gradescope needs an action: build or run")
    if args.command == "calibrate":
        from grader.calibrate import run_calibration

        return run_calibration(seeds=args.seeds, only=args.only, jobs=args.jobs)
    parser.error(f"unknown command {args.command!r}")
    return 2
