"""Grades back into the LMS: the import file of Canvas or Moodle, from ``gradebook.json``.

* **Canvas** (Grades > Import, "Import a CSV file"): the columns Canvas matches a
  student on, ``Student, ID, SIS User ID, SIS Login ID, Section`` (``ID`` is the
  Canvas user id, the number in the bulk download's file names), then one column
  per assignment, here ONE, named after the assignment; Canvas shows points with
  at most two decimals, so they are rounded to two.  Source: Canvas Instructor
  Guide "How do I import grades in the Gradebook?" (the CSV must keep the
  Student, ID, SIS User ID, SIS Login ID and Section columns of the gradebook
  export; a column whose name matches no assignment creates one).
* **Moodle** (the assignment's "Upload grading worksheet", offline grading): the
  worksheet's columns ``Identifier, Full name, Email address, Status, Grade,
  Maximum grade, Grade can be changed, Last modified (grade), Feedback comments``;
  ``Identifier`` is ``Participant <participant id>`` (the number in the download's
  folder names), the only column Moodle matches on.  Source: Moodle docs
  "Assignment settings" (offline grading worksheet) and
  ``mod/assign/feedback/offline/importgradeslib.php`` (the columns found by the
  strings ``recordid`` "Identifier", ``grade`` "Grade" and the feedback plugin's
  "Feedback comments"; the id read after ``hiddenuser`` "Participant ").

A roster (the LMS's own export: Canvas's gradebook CSV, Moodle's worksheet)
supplies ids the download lacks and the students who handed in nothing: they are
written with 0 and a note, never left out.
"""

from __future__ import annotations

import csv
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grader.engine.report.comment import short_comment
from grader.engine.report.model import num
from grader.engine.report.text import CsvWriter
from grader.errors import GraderError

CANVAS_COLUMNS = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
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
    "{student}: not graded (the grader failed, not the student): left blank; run the "
    "same grade command again, then export"
)
NOTE_NO_LMS_ID = (
    "{student} has no {lms} id (not in the download, not in the roster): give a "
    "--roster with this student, or enter the grade by hand"
)
MSG_NO_GRADEBOOK = (
    "{out} holds no gradebook.json; run `python -m grader grade ... --out {out}` first"
)
MSG_BAD_ROSTER = "{file} is not a {lms} roster: expected the columns {columns}"


class ExportError(GraderError):
    """The gradebook or the roster cannot be read for an export."""


@dataclass
class Export:
    text: str
    warnings: list[str] = field(default_factory=list)


def load_gradebook(out: str | Path) -> dict[str, Any]:
    path = Path(out) / "gradebook.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ExportError(MSG_NO_GRADEBOOK.format(out=out)) from None


def read_roster(path: str | Path, lms: str) -> list[dict[str, str]]:
    """The rows of the LMS's own class list (Canvas gradebook CSV, Moodle worksheet)."""
    text = Path(path).read_text(encoding="utf-8-sig")
    rows = list(csv.DictReader(io.StringIO(text)))
    need = ["Student", "ID"] if lms == "canvas" else ["Identifier", "Full name"]
    if not rows or any(c not in rows[0] for c in need):
        raise ExportError(MSG_BAD_ROSTER.format(file=path, lms=lms, columns=", ".join(need)))
    # Canvas's export has a "Points Possible" row (and sometimes a muted row)
    return [r for r in rows if (r.get("ID") or r.get("Identifier") or "").strip()]


def _moodle_id(identifier: str) -> str:
    m = re.search(r"(\d+)\s*$", identifier or "")
    return m.group(1) if m else ""


def _rows(book: dict, roster: list[dict[str, str]] | None, lms: str):
    """(gradebook entry or None, roster row or None) per person, gradebook order first."""
    students = book["students"]
    key = "ID" if lms == "canvas" else "Identifier"
    by_id: dict[str, dict[str, str]] = {}
    for r in roster or []:
        rid = r[key].strip() if lms == "canvas" else _moodle_id(r[key])
        by_id[rid] = r
    by_name = {(r.get("Student") or r.get("Full name") or "").strip(): r for r in roster or []}
    used: set[int] = set()
    out = []
    for sid, s in students.items():
        r = by_id.get(s.get("lms_id") or "") or by_name.get(s.get("name") or sid)
        if r is not None:
            used.add(id(r))
        out.append((sid, s, r))
    for r in roster or []:
        if id(r) not in used:
            out.append((None, None, r))
    return out


def _points(s: dict | None) -> float:
    return 0.0 if s is None else float(s.get("final", s["total"]))


def _not_graded(s: dict | None) -> bool:
    """The grader failed on this student (its own failure): no grade to import."""
    questions = (s or {}).get("questions") or {}
    return any(q.get("status") == "grader_error" for q in questions.values())


def _grade_cell(s: dict | None, name: str, warnings: list[str]) -> str:
    """The grade to import: blank (the LMS leaves the grade as it is) where the grader
    failed, with a warning; 0 with a note for nothing submitted."""
    if _not_graded(s):
        warnings.append(NOTE_GRADER_ERROR.format(student=name))
        return ""
    return num(round(_points(s), 2))


def _comment(s: dict | None, sid: str | None = None) -> str:
    if s is None:
        return NOTE_NO_SUBMISSION
    return short_comment(s, sid)


def canvas_csv(book: dict, assignment: str, roster: list[dict[str, str]] | None = None) -> Export:
    """The Canvas gradebook import file: the five matching columns, one assignment column."""
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    w.writerow([*CANVAS_COLUMNS, assignment])
    warnings: list[str] = []
    for sid, s, r in _rows(book, roster, "canvas"):
        r = r or {}
        canvas_id = (s or {}).get("lms_id") or r.get("ID", "")
        if not canvas_id:
            warnings.append(NOTE_NO_LMS_ID.format(student=sid, lms="Canvas"))
        name = r.get("Student") or (s or {}).get("name") or sid
        if s is None:
            warnings.append(f"{name}: {NOTE_NO_SUBMISSION}")
        w.writerow(
            [
                name,
                canvas_id,
                r.get("SIS User ID", ""),
                r.get("SIS Login ID", ""),
                r.get("Section", ""),
                _grade_cell(s, name, warnings),
            ]
        )
    return Export(buf.getvalue(), warnings)


def moodle_csv(book: dict, roster: list[dict[str, str]] | None = None) -> Export:
    """The Moodle grading worksheet: ``Participant <id>``, the grade and a comment."""
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    w.writerow(MOODLE_COLUMNS)
    max_total = sum(q["max_points"] for q in book["questions"].values())
    warnings: list[str] = []
    for sid, s, r in _rows(book, roster, "moodle"):
        r = r or {}
        pid = (s or {}).get("lms_id") or _moodle_id(r.get("Identifier", ""))
        if not pid:
            warnings.append(NOTE_NO_LMS_ID.format(student=sid, lms="Moodle participant"))
        name = r.get("Full name") or (s or {}).get("name") or sid
        if s is None:
            warnings.append(f"{name}: {NOTE_NO_SUBMISSION}")
        w.writerow(
            [
                f"{MOODLE_PARTICIPANT}{pid}" if pid else "",
                name,
                r.get("Email address", ""),
                r.get("Status", ""),
                _grade_cell(s, name, warnings),
                num(max_total),
                r.get("Grade can be changed", "Yes"),
                r.get("Last modified (grade)", ""),
                _comment(s, sid),
            ]
        )
    return Export(buf.getvalue(), warnings)
