"""``python -m grader demo``: a small sample class, graded, its gradebook printed.

The class is :mod:`grader.authoring.sample_class` (the reference, the stubs and
four plausible students, one of them a zip).
"""

from __future__ import annotations

import sys
from pathlib import Path

from grader.authoring.sample_class import build_class
from grader.commands.grade import default_jobs, jobs_count
from grader.commands.paths import output_folder
from grader.commands.similarity import run_similarity
from grader.engine.pipeline import grade_class
from grader.engine.report import print_gradebook

HELP = "grade a small sample class and print its gradebook"


def add_parser(sub) -> None:
    demo = sub.add_parser("demo", help=HELP)
    demo.add_argument("--out", default="out/demo", metavar="OUT")
    demo.add_argument("--jobs", type=jobs_count, default=None, metavar="N")


def main(args, parser) -> int:
    output_folder(args.out, "the output folder --out")
    return run_demo(args.out, jobs=args.jobs if args.jobs is not None else default_jobs())


def run_demo(out: str, jobs: int = 2) -> int:
    out_path = Path(out)
    subs = build_class(out_path.parent / (out_path.name + "-class"))
    book = grade_class(subs, out_path, jobs=jobs, progress=True)
    similarity = run_similarity(out_path)
    print()
    print_gradebook(book)
    print(
        f"\nsubmissions: {subs}\nfeedback:    {out_path}/students/<student>/feedback.html"
        f"\ngradebook:   {out_path}/gradebook.csv, gradebook.json, summary.txt, summary.png"
        f"\n{similarity}"
        f"\n{len(book.students)} students in {book.seconds:.1f} s (isolation: "
        f"{book.isolation})",
        file=sys.stdout,
    )
    return 0
