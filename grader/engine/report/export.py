"""Grades back into the LMS: the import file of Canvas or Moodle, from ``gradebook.json``.

* **Canvas** (Grades > Import; ``app/models/gradebook_importer.rb``): rows are
  matched on ``ID`` (the Canvas user id, the number in the bulk download's file
  names), then the SIS ids, then the name; each further column is an assignment,
  matched by ``Title (id)``, else by title, else created as a NEW assignment; ``;``
  as the delimiter and decimal commas are understood.  Without a roster the file
  is ``Student, ID, SIS User ID, SIS Login ID, Section`` and one column named by
  ``--assignment``.
* **Moodle** (the assignment's "Upload grading worksheet";
  ``mod/assign/feedback/offline/``): ``Identifier`` (``Participant <id>``), ``Grade``
  and ``Last modified (grade)`` are required; a grade above the assignment's
  maximum is skipped as out of range; ``Feedback comments`` is read.

With a roster (the LMS's own export: Canvas's gradebook CSV, Moodle's downloaded
worksheet, :mod:`.roster`) the file written IS the roster, every byte of it kept,
with only the assignment's cells (and Moodle's comments) filled: Canvas's column
is the roster's own ``Title (id)``, and the points are fitted to the LMS's maximum
(Canvas ``Points Possible``, Moodle ``Maximum grade``): equal, or scaled with
``--scale``, or refused.  An export never invents a grade: a student the grader
failed on, one only partly graded, or one absent from an incomplete or partial
OUT keeps the roster's own cell (blank without a roster) and is listed; 0 for
"handed in nothing" only when OUT graded the whole of SUBMISSIONS.  One LMS id
is never two rows.
"""

from __future__ import annotations

import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grader.engine.report.comment import short_comment
from grader.engine.report.model import num
from grader.engine.report.roster import (
    MSG_BAD_ROSTER,
    Record,
    Roster,
    RosterError,
    inert,
    match_rows,
    number,
    participant_id,
    quote,
    read_roster,
)
from grader.engine.report.text import CsvWriter, html_comment
from grader.errors import GraderError

__all__ = ["MSG_BAD_ROSTER", "RosterError", "read_roster"]

CANVAS_COLUMNS = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
#: the column written when neither the roster nor --assignment names one
NEW_ASSIGNMENT = "RL assignment"
MOODLE_COLUMNS = [
    "Identifier",
    "Full name",
    "Email address",
    "Status",
    "Grade",
    "Maximum grade",
    "Grade can be changed",
    "Last modified (grade)",
    "Feedback comments",
]
MOODLE_PARTICIPANT = "Participant "
NOTE_NO_SUBMISSION = "no submission was found for this student; 0 points"
NOTE_GRADER_ERROR = (
    "{student}: not graded (the grader failed, not the student): left as it was; run "
    "the same grade command again, then export"
)
NOTE_PARTLY = (
    "{student}: only part of the questions were graded (a partial run): left as it was; "
    "grade them without --only, then export"
)
NOTE_NOT_GRADED = (
    "{student}: not in OUT's gradebook, which {why}: left as it was (never a 0 for "
    "someone not graded); grade the whole class, then export"
)
WHY_INCOMPLETE = "is incomplete (the run was stopped)"
WHY_PARTIAL = "does not cover all of SUBMISSIONS ({n} not graded)"
WHY_UNPLACED = "holds students the roster does not name ({students}), who may be anyone here"
NOTE_NO_LMS_ID = (
    "{student} has no {lms} id (not in the download, not in the roster): give a "
    "--roster with this student, or enter the grade by hand"
)
NOTE_NOT_IN_ROSTER = (
    "{student} (LMS id {lms_id}) is graded but not in the roster: not exported; enter "
    "the grade by hand or export a roster that lists them"
)
MSG_NO_GRADEBOOK = (
    "{out} holds no gradebook.json; run `python -m grader grade ... --out {out}` first"
)
MSG_TWO_ROWS = (
    "{ids}: one LMS id for several students of the gradebook ({students}); nothing was "
    "written: check these submissions"
)
MSG_WHICH_COLUMN = (
    "{file} has {n} assignment columns; name the one to fill with --assignment (one of: {columns})"
)
MSG_NO_COLUMN = (
    "{file} has no assignment column {name!r} (nor {name!r} followed by its id); "
    "its assignment columns are: {columns}. Canvas would create a NEW assignment: "
    "give one of these names"
)
MSG_MAX_DIFFERS = (
    "the LMS's maximum for {column} is {lms_max}, the grader's {ours}: add --scale to "
    "scale every grade to the LMS's maximum (final x {lms_max} / {ours}), or change "
    "the maximum in the LMS"
)
MSG_NOT_A_MAX = "{column}: the LMS's maximum {value!r} is not a number"
#: the columns of Canvas's export that are no assignment
CANVAS_FIXED = frozenset(
    CANVAS_COLUMNS + ["LastName", "FirstName", "Integration ID", "Root Account"]
)
CANVAS_TOTALS = re.compile(
    r"(Current|Unposted Current|Final|Unposted Final) (Score|Points|Grade)|Override (Score|Grade)"
)


class ExportError(GraderError):
    """The gradebook or the roster cannot be read for an export."""


@dataclass
class Export:
    text: str
    warnings: list[str] = field(default_factory=list)
    left: list[str] = field(default_factory=list)  #: people left as they were (not graded)

    @property
    def failed(self) -> bool:
        """Someone's grade could not be written: the command exits non-zero."""
        return bool(self.left) or any("has no" in w for w in self.warnings)


def load_gradebook(out: str | Path) -> dict[str, Any]:
    path = Path(out) / "gradebook.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ExportError(MSG_NO_GRADEBOOK.format(out=out)) from None


# ----------------------------------------------------------------------- grades
def _not_whole(book: dict) -> str:
    """Why absence from this gradebook does not mean "handed in nothing" ('' if it does)."""
    if (book.get("grader") or {}).get("incomplete"):
        return WHY_INCOMPLETE
    missing = (book.get("intake") or {}).get("not_graded") or []
    return WHY_PARTIAL.format(n=len(missing)) if missing else ""


def _why_not(s: dict) -> str:
    """Why a gradebook entry holds no grade to import ('' when it does)."""
    from grader.engine.merge import MSG_NOT_GRADED_YET

    questions = (s.get("questions") or {}).values()
    if any(q.get("status") == "grader_error" for q in questions):
        return NOTE_GRADER_ERROR
    if any(q.get("message") == MSG_NOT_GRADED_YET for q in questions):
        return NOTE_PARTLY
    return ""


def _max_total(book: dict) -> float:
    return round(sum(float(q["max_points"]) for q in book["questions"].values()), 4)


def _lms_ids(book: dict) -> dict[str, str]:
    """Student -> LMS id; :class:`ExportError` when one id belongs to several students."""
    owners: dict[str, list[str]] = {}
    for sid, s in book["students"].items():
        if s.get("lms_id"):
            owners.setdefault(str(s["lms_id"]), []).append(sid)
    twice = {k: v for k, v in owners.items() if len(v) > 1}
    if twice:
        raise ExportError(
            MSG_TWO_ROWS.format(
                ids=", ".join(twice), students=", ".join(s for v in twice.values() for s in v)
            )
        )
    return {sid: str(s.get("lms_id") or "") for sid, s in book["students"].items()}


def _cell(points: float, decimal_comma: bool) -> str:
    text = num(round(points, 2))
    return text.replace(".", ",") if decimal_comma else text


def _comment(s: dict | None, sid: str | None = None) -> str:
    """Moodle stores its feedback comment as HTML: every character of it is text."""
    if s is None:
        return html_comment(NOTE_NO_SUBMISSION)
    return html_comment(short_comment(s, sid))


# ----------------------------------------------------------------------- canvas
def canvas_assignment(roster: Roster, wanted: str | None) -> str:
    """The roster's column to fill: ``Title (id)`` as Canvas names it (see the errors)."""
    columns = [
        c
        for c in roster.header
        if c and c not in CANVAS_FIXED and not CANVAS_TOTALS.search(c) and c != "Notes"
    ]
    if not columns:  # the roster names no assignment yet: Canvas creates this one
        return wanted or NEW_ASSIGNMENT
    if wanted is None:
        if len(columns) == 1:
            return columns[0]
        raise ExportError(
            MSG_WHICH_COLUMN.format(file=roster.path, n=len(columns), columns="; ".join(columns))
        )
    for c in columns:
        if c == wanted or re.fullmatch(re.escape(wanted) + r" \(\d+\)", c):
            return c
        if re.fullmatch(r".* \(" + re.escape(wanted) + r"\)", c):
            return c
    raise ExportError(
        MSG_NO_COLUMN.format(file=roster.path, name=wanted, columns="; ".join(columns))
    )


def _scale(book: dict, lms_max: str | None, column: str, scale: bool) -> float:
    ours = _max_total(book)
    if lms_max is None or not lms_max.strip():
        return 1.0
    value = number(lms_max)
    if value is None or value <= 0:
        raise ExportError(MSG_NOT_A_MAX.format(column=column, value=lms_max))
    if abs(value - ours) < 1e-9:
        return 1.0
    if not scale:
        raise ExportError(MSG_MAX_DIFFERS.format(column=column, lms_max=num(value), ours=num(ours)))
    return value / ours


def canvas_csv(
    book: dict,
    assignment: str | None = None,
    roster: Roster | None = None,
    scale: bool = False,
) -> Export:
    """The Canvas gradebook import file (see the module's docstring)."""
    if roster is None:
        return _canvas_plain(book, assignment or NEW_ASSIGNMENT)
    column = canvas_assignment(roster, assignment)
    pp = roster.points_possible()
    at = roster.column(column)
    lms_max = pp.values[at] if pp is not None and at is not None and at < len(pp.values) else None
    factor = _scale(book, lms_max, column, scale)
    return _fill(book, roster, {column: lambda s: _cell(s["final"] * factor, roster.decimal_comma)})


def _canvas_plain(book: dict, assignment: str) -> Export:
    ids = _lms_ids(book)
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    w.writerow([*CANVAS_COLUMNS, assignment])
    result = Export("")
    for sid, s in book["students"].items():
        if not ids[sid]:
            result.warnings.append(NOTE_NO_LMS_ID.format(student=sid, lms="Canvas"))
        why = _why_not(s)
        if why:
            result.warnings.append(why.format(student=sid))
            result.left.append(sid)
        grade = "" if why else _cell(s["final"], False)
        w.writerow([s.get("name") or sid, ids[sid], "", "", "", grade])
    result.text = buf.getvalue()
    return result


# ----------------------------------------------------------------------- moodle
def moodle_csv(book: dict, roster: Roster | None = None, scale: bool = False) -> Export:
    """The Moodle grading worksheet: ``Participant <id>``, the grade and a comment."""
    if roster is None:
        return _moodle_plain(book)
    maxima = {roster.value(r, "Maximum grade") for r in roster.students()} - {""}
    factor = _scale(book, sorted(maxima)[0] if len(maxima) == 1 else None, "Grade", scale)
    if len(maxima) > 1:
        raise ExportError(MSG_NOT_A_MAX.format(column="Maximum grade", value=", ".join(maxima)))
    cells = {
        "Grade": lambda s: _cell(s["final"] * factor, roster.decimal_comma),
        "Feedback comments": _comment,
    }
    if roster.column("Last modified (grade)") is None:  # required by Moodle's importer
        cells["Last modified (grade)"] = lambda s: ""
    return _fill(book, roster, cells)


def _moodle_plain(book: dict) -> Export:
    ids = _lms_ids(book)
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    w.writerow(MOODLE_COLUMNS)
    result = Export("")
    max_total = _max_total(book)
    for sid, s in book["students"].items():
        if not ids[sid]:
            result.warnings.append(NOTE_NO_LMS_ID.format(student=sid, lms="Moodle participant"))
        why = _why_not(s)
        if why:
            result.warnings.append(why.format(student=sid))
            result.left.append(sid)
        w.writerow(
            [
                f"{MOODLE_PARTICIPANT}{ids[sid]}" if ids[sid] else "",
                s.get("name") or sid,
                "",
                "",
                "" if why else _cell(s["final"], False),
                num(max_total),
                "Yes",
                "",
                "" if why else _comment(s, sid),
            ]
        )
    result.text = buf.getvalue()
    return result


# ----------------------------------------------------------------------- the roster
def _fill(book: dict, roster: Roster, cells: dict) -> Export:
    """The roster with the ``cells`` of each graded student filled (column -> value of a
    gradebook entry); every other byte as it was."""
    result = Export("")
    key = (
        (lambda r: roster.value(r, "ID"))
        if roster.lms == "canvas"
        else (lambda r: participant_id(roster.value(r, "Identifier")))
    )
    matched = match_rows(roster, book["students"], _lms_ids(book), key)
    whole = _not_whole(book)
    unplaced = [sid for sid in book["students"] if sid not in set(matched.values())]
    if unplaced and not whole:  # one of them may be any unmatched row: no 0 for anyone
        whole = WHY_UNPLACED.format(students=", ".join(unplaced))
    head = Record(list(roster.head.raw), list(roster.head.values), roster.head.end or "\n")
    grade = next(iter(cells))  #: the grade's column (the others: comments, dates)
    at = {}
    for name in cells:
        if roster.column(name) is None:
            head.raw.append(quote(name, roster.delimiter))
            roster.header.append(name)
        at[name] = roster.column(name)
    out: list[Record] = [head]
    for i, rec in enumerate(roster.students()):
        sid = matched.get(i)
        s = book["students"].get(sid) if sid else None
        why = _why_not(s) if s is not None else ""
        who = sid or roster.name(rec) or key(rec)
        if s is None and whole:
            why = NOTE_NOT_GRADED.format(student=who, why=whole)
            result.warnings.append(why)
        elif why:
            result.warnings.append(why.format(student=who))
        if why:
            result.left.append(who)
        fields = list(rec.raw)
        for name, column in at.items():
            while len(fields) <= column:
                fields.append("")
            if why:
                continue  # the roster's own cell: nothing is invented
            value = cells[name](s) if s is not None else ""
            if s is None:  # the whole class was graded: this person handed in nothing
                value = {grade: "0", "Feedback comments": NOTE_NO_SUBMISSION}.get(name, "")
                if name == grade:
                    result.warnings.append(f"{who}: {NOTE_NO_SUBMISSION}")
            fields[column] = quote(value, roster.delimiter)
        rec.raw = fields
    targets = set(at.values())
    for rec in roster.records:
        inert(rec, targets if roster.is_student(rec) else set(), roster.delimiter)
        if not roster.is_student(rec):
            while len(rec.raw) < len(head.raw) and rec.raw != [""]:
                rec.raw.append("")
        out.append(rec)
    in_roster = set(matched.values())
    for sid, s in book["students"].items():
        if sid not in in_roster:
            lms_id = s.get("lms_id") or "none"
            result.warnings.append(NOTE_NOT_IN_ROSTER.format(student=sid, lms_id=lms_id))
            result.left.append(sid)
    lines = [roster.delimiter.join(r.raw) + (r.end or "\n") for r in out]
    if out[-1].end == "" and roster.records and roster.records[-1].end == "":
        lines[-1] = lines[-1][:-1]
    result.text = ("\ufeff" if roster.bom else "") + "".join(lines)
    return result
