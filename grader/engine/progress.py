"""Progress of a class run on stderr, the way users know it.

Three levels (``python -m grader grade --quiet`` / default / ``--verbose``):

* ``QUIET``: nothing;
* ``NORMAL``: on a terminal, one tqdm bar with the count, the rate and the time
  left, its postfix naming the last student graded; elsewhere (a log, CI) one line
  per student;
* ``VERBOSE``: one line per student always, with the seconds of each notebook
  and the student's notes below it.

tqdm draws the bar because it already does what we would otherwise write by hand:
rate and ETA smoothing, terminal width, and ``tqdm.write`` lines that do not tear
the bar.
"""

from __future__ import annotations

import sys
from typing import TextIO

from grader.engine.report.model import num
from grader.engine.report.text import plain
from grader.engine.results import StudentGrade

QUIET, NORMAL, VERBOSE = 0, 1, 2
MSG_LINE = "[{done:>{width}}/{total}] {student}: {total_points}/{max_points} ({how})"
MSG_CACHED = "already graded"


class Progress:
    """Reports each graded student; use as a context manager (closes the bar)."""

    def __init__(self, total: int, verbosity: int = NORMAL, stream: TextIO | None = None):
        self.total, self.done, self.verbosity = total, 0, verbosity
        self.stream = stream or sys.stderr
        self.bar = None
        interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        if verbosity == NORMAL and interactive and total:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, unit="student", file=self.stream, dynamic_ncols=True, leave=True
            )

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def line(self, grade: StudentGrade, cached: bool) -> str:
        return MSG_LINE.format(
            done=self.done,
            width=len(str(self.total)),
            total=self.total,
            student=grade.student,
            total_points=num(grade.final),
            max_points=num(grade.max_total),
            how=MSG_CACHED if cached else f"{grade.seconds:.1f} s",
        )

    def step(self, grade: StudentGrade, cached: bool = False) -> None:
        """One student done: ``grade`` as the gradebook shows it (its ``final`` total,
        after the teacher's overrides and the late penalty)."""
        self.done += 1
        if self.verbosity == QUIET:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(
                f"{grade.student}: {num(grade.final)}/{num(grade.max_total)}", refresh=False
            )
            self.bar.update(1)
            return
        lines = [self.line(grade, cached)]
        if self.verbosity == VERBOSE:
            lines += [f"    {plain(n)}" for n in grade.notes]
        self.stream.write("\n".join(lines) + "\n")
        self.stream.flush()
