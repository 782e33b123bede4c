"""Teacher overrides: ``OUT/overrides.csv`` applied after grading, kept by every regrade.

The file has the columns ``student, question, points, reason`` (one row per
changed question; ``student`` is the id of gradebook.csv's first column).  The
saved grades (``.grader-state/grades/``) are never changed: the override is applied to
the gradebook and the feedback each time they are written, so a regrade keeps
it, and the question's message says it was overridden, from what, and why.  A
row that names no student, no question or points out of range is a problem of
the run (a line in the summary, exit status 1), never silently skipped.
"""

from __future__ import annotations

import copy
import csv
import io
from pathlib import Path

from grader.engine import outdir
from grader.engine.report.feedback import write_feedback
from grader.engine.report.model import num
from grader.engine.results import StudentGrade

OVERRIDES = "overrides.csv"
COLUMNS = ["student", "question", "points", "reason"]
MSG_OVERRIDDEN = "overridden by the teacher: {points} of {max} (graded {was}); {reason}"
NOTE_OVERRIDE = "{question}: {points} of {max}, set by the teacher ({reason})"
MSG_BAD_FILE = "{file}: expected the columns {columns}; no override was applied"
MSG_BAD_ROW = "{file} line {line}: {why}; this override was not applied"


def apply_overrides(
    out: Path, students: list[StudentGrade], qids: list[str]
) -> tuple[list[StudentGrade], list[str]]:
    """The students with OUT's overrides applied (copies), and the rows that were refused."""
    path = Path(out) / OVERRIDES
    if not path.is_file():
        return students, []
    try:
        rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8-sig"))))
    except (OSError, UnicodeError, csv.Error):
        rows = [{}]  # not a CSV file of text: refused as a whole, like wrong columns
    header = list(rows[0]) if rows else COLUMNS
    if any(c not in header for c in COLUMNS):
        return students, [MSG_BAD_FILE.format(file=OVERRIDES, columns=", ".join(COLUMNS))]
    by_id = {s.student: s for s in students}
    changed: dict[str, StudentGrade] = {}
    problems: list[str] = []
    for line, row in enumerate(rows, start=2):
        sid, qid = (row["student"] or "").strip(), (row["question"] or "").strip()
        reason = (row["reason"] or "").strip() or "no reason given"
        if sid not in by_id:
            problems.append(
                MSG_BAD_ROW.format(file=OVERRIDES, line=line, why=f"no student {sid!r}")
            )
            continue
        if qid not in qids:
            problems.append(
                MSG_BAD_ROW.format(file=OVERRIDES, line=line, why=f"no question {qid!r}")
            )
            continue
        g = changed.get(sid) or copy.deepcopy(by_id[sid])
        q = g.questions[qid]
        try:
            points = float(row["points"])
        except (TypeError, ValueError):
            points = float("nan")
        if not 0 <= points <= q.max_points:
            why = f"points {row['points']!r} are not a number from 0 to {num(q.max_points)}"
            problems.append(MSG_BAD_ROW.format(file=OVERRIDES, line=line, why=why))
            continue
        q.message = MSG_OVERRIDDEN.format(
            points=num(points), max=num(q.max_points), was=num(q.points), reason=reason
        )
        q.points = points
        g.notes.append(
            NOTE_OVERRIDE.format(
                question=qid, points=num(points), max=num(q.max_points), reason=reason
            )
        )
        changed[sid] = g
    return [changed.get(s.student, s) for s in students], problems


def apply_and_write(
    out: Path, students: list[StudentGrade], qids: list[str]
) -> tuple[list[StudentGrade], list[str]]:
    """:func:`apply_overrides`, then the feedback of everyone whose override changed.

    The ids overridden are recorded (``.grader-state/overridden.json``), so removing
    a row from the file rewrites that student's feedback without it.
    """
    after, problems = apply_overrides(out, students, qids)
    record = outdir.overridden_record(out)
    before = set(outdir.read_string_list(record) or [])
    now = {a.student for b, a in zip(students, after, strict=True) if a is not b}
    for g in after:
        if g.student in now or g.student in before:
            write_feedback(out, g)
    if now or before:
        outdir.write_state(record, sorted(now))
    return after, problems
