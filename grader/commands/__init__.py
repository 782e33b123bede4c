"""The command line, ``python -m grader VERB``: one thin module per verb.

Every verb module has ``HELP`` (its line in ``--help``), ``add_parser(sub)`` and
``main(args, parser) -> exit status``; the work itself is done by the engine
(:mod:`grader.engine`) or the course-authoring tools (:mod:`grader.authoring`).
Errors a teacher can fix (:class:`grader.errors.GraderError`) are printed to
stderr as ``error: ...`` and give exit status 2, for every verb (argparse's own
usage errors too); a run stopped by SIGINT/SIGTERM prints one line and exits
128 + the signal's number.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

#: verb -> module under grader.commands, in the order ``--help`` lists them
VERBS = {
    "lecture": "lecture",
    "bench": "bench",
    "build-notebooks": "build_notebooks",
    "build-selfcheck": "build_selfcheck",
    "release": "release",
    "grade": "grade",
    "export": "export",
    "similarity": "similarity",
    "questions": "questions",
    "validate": "validate",
    "demo": "demo",
    "gradescope": "gradescope",
    "calibrate": "calibrate",
    "doctor": "doctor",
}


def _module(verb: str):
    return importlib.import_module(f"grader.commands.{VERBS[verb]}")


def _version() -> str:
    from grader.engine.results import GRADER_VERSION

    return GRADER_VERSION


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m grader",
        description="Grade the RL assignment kit's notebooks: a class, a demo, or the reference.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for verb in VERBS:
        _module(verb).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from grader.engine.interrupts import RunStopped
    from grader.errors import GraderError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return _module(args.command).main(args, parser)
    except GraderError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except RunStopped as exc:
        print(exc.message, file=sys.stderr)
        return exc.exit_status
