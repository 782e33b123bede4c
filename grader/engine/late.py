"""The late policy: a deadline and a deduction per started day (or hour) late.

``grade --deadline 2026-12-01T23:59+01:00 --late-penalty 10 [--late-unit hour]``
saves the policy in OUT (``late-policy.json``, a small file a teacher may also
write by hand), so every later run, a regrade too, applies the same one.  The
deduction is a percentage of the student's maximum total per started unit, at
most the whole total.  When a submission was handed in comes only from a record:

1. ``OUT/hand-in-times.csv``, written by the teacher (:data:`TIMES_FILE`: columns
   ``student`` (the id, the LMS user id or the name) and ``submitted_at`` (ISO 8601
   with its zone, ``2026-12-02T10:15:00+01:00``)), for an LMS whose download holds
   no times (Canvas: its Submissions API or the SpeedGrader's list);
2. the LMS's own record (Gradescope's ``:created_at:`` of the submission);
3. for a plain folder per student on disk, the notebooks' modification times.

Never a zip member's date (Canvas stamps every member with the time the zip was
made).  Canvas's ``LATE`` marker says late, not how late: without a time from (1)
such a student is listed as "late, time unknown" and no penalty is invented; a
file not marked late is on time.  Times outside the years 1970 to 2200 are no
times.  The penalty is shown, never hidden: raw points, penalty and final in the
gradebook and the export, and a note in the feedback, its times in the
deadline's own zone.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from grader.engine import outdir
from grader.engine.intake.layouts import bounded_time, parse_time
from grader.engine.report.feedback import write_feedback
from grader.engine.report.files import write_atomic
from grader.engine.report.model import num
from grader.engine.results import StudentGrade
from grader.errors import GraderError

POLICY_FILE = "late-policy.json"
#: the teacher's hand-in times (``student,submitted_at``), for a download without them
TIMES_FILE = "hand-in-times.csv"
UNITS = {"day": 86400.0, "hour": 3600.0}
NOTE_LATE = (
    "handed in {when}, {n} {unit}(s) after the deadline {deadline} ({source}): "
    "{points} points deducted ({pct}% per {unit}); raw {raw}, final {final}"
)
NOTE_LATE_UNKNOWN = (
    "the LMS marks this submission late but records no time in its download: late, "
    "time unknown; no penalty was applied (the teacher can give the time in "
    f"OUT/{TIMES_FILE})"
)
NOTE_TIME_UNKNOWN = (
    "no hand-in time was recorded for this submission (the download holds none): no "
    f"late penalty was applied (the teacher can give the time in OUT/{TIMES_FILE})"
)
SOURCES = {
    "lms": "the LMS",
    "teacher": f"the teacher's {TIMES_FILE}",
    "files": "the notebooks' file times",
}
MSG_BAD_DEADLINE = (
    "--deadline {value!r} is not a date and time; write it as 2026-12-01T23:59 "
    "(local time) or 2026-12-01T23:59+01:00"
)


class LatePolicyError(GraderError):
    """The deadline or the deduction cannot be understood."""


@dataclass(frozen=True)
class LatePolicy:
    deadline: datetime
    percent: float  #: of the maximum total, per started unit
    unit: str = "day"

    def to_json(self) -> str:
        d = {"deadline": self.deadline.isoformat(), "percent": self.percent, "unit": self.unit}
        return json.dumps(d, indent=1) + "\n"


def parse_deadline(value: str) -> datetime:
    """An ISO date and time; without a zone, the machine's local time."""
    try:
        dt = datetime.fromisoformat(value.strip()[:64])
        dt = dt if dt.tzinfo else dt.astimezone()
    except (ValueError, OverflowError, OSError):
        raise LatePolicyError(MSG_BAD_DEADLINE.format(value=value)) from None
    if bounded_time(dt) is None:
        raise LatePolicyError(MSG_BAD_DEADLINE.format(value=value))
    return dt


def save_policy(out: Path, deadline: str, percent: float, unit: str) -> LatePolicy:
    policy = LatePolicy(parse_deadline(deadline), float(percent), unit)
    write_atomic(Path(out) / POLICY_FILE, policy.to_json())
    return policy


def load_policy(out: Path) -> LatePolicy | None:
    d = outdir.read_json(Path(out) / POLICY_FILE)  # not as the grader writes it: no policy
    try:
        unit, percent = d.get("unit", "day"), float(d["percent"])
        if unit not in UNITS or not 0 <= percent <= 100:
            return None
        return LatePolicy(parse_deadline(str(d["deadline"])), percent, unit)
    except (AttributeError, ValueError, KeyError, TypeError, LatePolicyError):
        return None


def penalty_of(g: StudentGrade, policy: LatePolicy) -> tuple[float, str]:
    """The points deducted and the note saying why (``0, ""`` when on time)."""
    when = None if g.submitted_at is None else bounded_time(_utc(g.submitted_at))
    if when is None:
        if g.late is None:  # no record at all (Moodle, a zip): said, never guessed
            return 0.0, NOTE_TIME_UNKNOWN
        return (0.0, NOTE_LATE_UNKNOWN) if g.late else (0.0, "")
    if g.late is False and g.submitted_from != "teacher":
        return 0.0, ""
    after = when - policy.deadline.timestamp()
    if after <= 0:
        return 0.0, ""
    n = math.ceil(after / UNITS[policy.unit])
    points = round(min(g.total, g.max_total * policy.percent / 100 * n), 4)
    note = NOTE_LATE.format(
        when=datetime.fromtimestamp(when, policy.deadline.tzinfo).isoformat(timespec="minutes"),
        n=n,
        unit=policy.unit,
        deadline=policy.deadline.isoformat(timespec="minutes"),
        source=SOURCES.get(g.submitted_from, g.submitted_from),
        points=num(points),
        pct=num(policy.percent),
        raw=num(g.total),
        final=num(g.total - points),
    )
    return points, note


def _utc(epoch: float) -> datetime:
    try:
        return datetime.fromtimestamp(epoch, UTC)
    except (OverflowError, ValueError, OSError):
        return datetime.max.replace(tzinfo=UTC)


def load_times(out: Path) -> dict[str, float]:
    """``OUT/hand-in-times.csv`` as ``{student, LMS id or name: epoch}`` (rows that do
    not parse are skipped; the file is the teacher's)."""
    try:
        text = (Path(out) / TIMES_FILE).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return {}
    times: dict[str, float] = {}
    for row in csv.DictReader(io.StringIO(text)):
        key = (row.get("student") or "").strip()
        when = parse_time((row.get("submitted_at") or "").replace("T", " ", 1))
        if key and when is not None:
            times[key] = when
    return times


def apply_and_write(out: Path, students: list[StudentGrade]) -> list[StudentGrade]:
    """The students with OUT's late policy applied (copies); their feedback rewritten."""
    result = apply(out, students)
    for before, after in zip(students, result, strict=True):
        if len(after.notes) > len(before.notes):  # a penalty or a note on the time
            write_feedback(out, after)
    return result


def apply(out: Path, students: list[StudentGrade]) -> list[StudentGrade]:
    """The students with OUT's late policy applied: a copy of each one it changes."""
    policy = load_policy(out)
    if policy is None:
        return students
    times = load_times(out)
    result = []
    for g in students:
        given = next(
            (times[k] for k in (g.student, g.lms_id, g.display_name) if k and k in times), None
        )
        if given is not None:
            g = copy.deepcopy(g)
            g.submitted_at, g.submitted_from = given, "teacher"
        points, note = penalty_of(g, policy)
        if points <= 0 and not note:
            result.append(g)
            continue
        g = copy.deepcopy(g)
        g.penalty = points
        g.notes.append(note)
        result.append(g)
    return result
