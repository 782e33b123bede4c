"""Command line of the grader: a thin layer over the Python API.

Each sub-command lives in the module named after it; this file only parses
arguments and dispatches.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m grader",
        description="Grade the RL assignment kit's notebooks: a class, a demo, or the reference.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("lecture", help="recompute the lecture's worked examples with the reference")
    bench = sub.add_parser("bench", help="benchmarks (timings as ratios; not part of the tests)")
    bench.add_argument("--runs", type=int, default=200)
    bench.add_argument("--steps", type=int, default=1000)
    notebooks = sub.add_parser("build-notebooks", help="write notebooks/*.ipynb from their sources")
    notebooks.add_argument("--check", action="store_true", help="only report stale notebooks")
    selfcheck = sub.add_parser(
        "build-selfcheck", help="write the self-checks' public expected results from the reference"
    )
    selfcheck.add_argument("--check", action="store_true", help="only report a stale file")
    release = sub.add_parser(
        "release", help="write the student bundle (no reference, no hidden cases)"
    )
    release.add_argument("--out", required=True, help="directory to create")
    release.add_argument("--force", action="store_true", help="replace an existing directory")
    from grader.commands import add_parsers

    add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.command == "lecture":
        from grader.lecture import print_lecture_numbers

        return print_lecture_numbers()
    from grader.commands import COMMANDS, dispatch

    if args.command in COMMANDS or getattr(args, "grading", False):
        return dispatch(args, parser)
    if args.command == "bench":
        from grader.bench import run_benchmarks

        return run_benchmarks(runs=args.runs, steps=args.steps)
    if args.command == "build-notebooks":
        from grader.build_notebooks import build_all

        return build_all(check=args.check)
    if args.command == "build-selfcheck":
        from grader.selfcheck_data import write_expected

        return write_expected(check=args.check)
    if args.command == "release":
        from grader.release import main as release_main

        return release_main(args.out, force=args.force)
    parser.error(f"unknown command {args.command!r}")
    return 2
