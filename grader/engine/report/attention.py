"""What summary.txt says beyond the statistics: whether the run finished, and who needs a look.

A teacher reads ``summary.txt`` to know what to do next, so it says, in its first
line, when the gradebook is incomplete (the run was stopped: only the students
graded so far are in it), and lists per student what their grade rests on that is
not an ordinary grade: a notebook damaged (graded 0 as unreadable, or a latest
upload that could not be read), a notebook missing, a submission late (with its
penalty, or "late, time unknown" when the LMS recorded no time), a question timed
out, a failure of the grader's own.
"""

from __future__ import annotations

from assignments.questions import NOTEBOOKS, TOPICS
from grader.engine.results import GRADER_ERROR, Gradebook, StudentGrade

MSG_INCOMPLETE = (
    "INCOMPLETE: the run was stopped; {n} students graded so far are in this gradebook. "
    "Run the same command again to finish (exports leave everyone else as the LMS has them)"
)
MSG_LOOK_HEAD = "students to look at ({n}):"
ITEM_MISSING = "missing {files}"
ITEM_DAMAGED = "damaged {file} ({why})"
ITEM_LATEST_UNREADABLE = "latest upload unreadable (an earlier one graded)"
ITEM_LATE = "late: {penalty} points deducted"
ITEM_LATE_UNKNOWN = "late, time unknown (no penalty)"
ITEM_TIME_UNKNOWN = "hand-in time unknown (no penalty)"
ITEM_TIMEOUT = "timed out: {qids}"
ITEM_GRADER_ERROR = "not graded: the grader failed (run again)"
#: the start of a notebook's message when nothing was found for it
_MISSING = "no notebook for this topic was found"


def _first_clause(text: str) -> str:
    head = text.split(";", 1)[0].split(". ", 1)[0]
    return head[:120]


def items(book: Gradebook, s: StudentGrade) -> list[str]:
    """What this student's grade rests on that a teacher should know."""
    from grader.engine.late import NOTE_LATE_UNKNOWN, NOTE_TIME_UNKNOWN

    found: list[str] = []
    missing, damaged = [], []
    for topic in TOPICS:
        qs = [s.questions[q] for q in book.qids if q.startswith(topic + ".") and q in s.questions]
        if not qs or any(q.status != "not_gradable" for q in qs):
            continue
        message = qs[0].message
        if message.startswith(_MISSING):
            missing.append(NOTEBOOKS[topic])
        else:
            damaged.append(
                ITEM_DAMAGED.format(
                    file=s.notebooks.get(topic) or NOTEBOOKS[topic], why=_first_clause(message)
                )
            )
    if missing:
        found.append(ITEM_MISSING.format(files=", ".join(missing)))
    found += damaged
    if any(n.startswith("your latest upload") for n in s.notes):
        found.append(ITEM_LATEST_UNREADABLE)
    if s.penalty > 0:
        found.append(ITEM_LATE.format(penalty=round(s.penalty, 4)))
    elif NOTE_LATE_UNKNOWN in s.notes:
        found.append(ITEM_LATE_UNKNOWN)
    elif NOTE_TIME_UNKNOWN in s.notes:
        found.append(ITEM_TIME_UNKNOWN)
    timed = [q.qid for q in s.questions.values() if q.status == "timeout"]
    if timed:
        found.append(ITEM_TIMEOUT.format(qids=", ".join(timed)))
    if any(q.status == GRADER_ERROR for q in s.questions.values()):
        found.append(ITEM_GRADER_ERROR)
    return found


def attention_text(book: Gradebook) -> tuple[str, str]:
    """``(head, tail)`` around summary.txt's statistics: the incomplete line first,
    the per-student list last ('' where there is nothing to say)."""
    from grader.engine.report.text import plain

    head = MSG_INCOMPLETE.format(n=len(book.students)) + "\n\n" if book.incomplete else ""
    rows = [(s, items(book, s)) for s in book.students]
    rows = [(s, found) for s, found in rows if found]
    if not rows:
        return head, ""
    lines = [MSG_LOOK_HEAD.format(n=len(rows))]
    lines += [f"  {plain(s.student)}: {plain('; '.join(found))}" for s, found in rows]
    return head, "\n" + "\n".join(lines) + "\n"
