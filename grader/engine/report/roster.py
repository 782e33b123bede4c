"""The LMS's own class list, read as the LMS wrote it, so it can be written back.

A roster is Canvas's gradebook export or Moodle's grading worksheet, in any of the
variants each really writes: ``,`` or ``;`` as the delimiter (Canvas's locale
option), with or without a UTF-8 BOM, decimal commas (``10,00``), ``Student`` or
``LastName``/``FirstName`` (Canvas's option), the ``    Points Possible`` row and
a possible hidden-assignments row under Canvas's header, ``Participant <id>``
identifiers (Moodle; blind marking names everyone ``Participant``).

Every field is kept as its raw text (quotes included) beside its value, and every
record keeps its own line end: an export changes only the cells it fills, and
every other byte of the roster comes back as it was (a ``-`` stays ``-``), but for
a cell a spreadsheet would run as a formula (:func:`inert`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from grader.engine.report.text import FORMULA_START, csv_cell
from grader.errors import GraderError

MSG_BAD_ROSTER = "{file} is not a {lms} roster: expected the columns {columns}"
MSG_ROSTER_UNREADABLE = "{file} cannot be read as a roster ({detail})"
#: the columns each LMS's importer needs to match a row (one of each tuple)
REQUIRED = {
    "canvas": (("ID",), ("Student", "LastName")),
    "moodle": (("Identifier",),),
}
POINTS_POSSIBLE = "Points Possible"
#: a roster larger than this is no class list
MAX_ROSTER_BYTES = 50 * 1024**2


class RosterError(GraderError):
    """The roster cannot be read."""


@dataclass
class Record:
    raw: list[str]  #: each field as written (quotes and all)
    values: list[str]  #: each field's value
    end: str  #: the line end that closed it ('' for the last record without one)


@dataclass
class Roster:
    path: str
    lms: str
    header: list[str]
    records: list[Record]  #: every record after the header, in order
    head: Record
    delimiter: str = ","
    bom: bool = False
    decimal_comma: bool = False
    notes: list[str] = field(default_factory=list)

    def column(self, name: str) -> int | None:
        return self.header.index(name) if name in self.header else None

    def value(self, rec: Record, name: str) -> str:
        i = self.column(name)
        return rec.values[i].strip() if i is not None and i < len(rec.values) else ""

    def is_student(self, rec: Record) -> bool:
        """A person's row (not Canvas's Points Possible or hidden row, not a blank line)."""
        if self.lms == "canvas":
            first = rec.values[0].strip() if rec.values else ""
            return bool(self.value(rec, "ID")) and first != POINTS_POSSIBLE
        return bool(participant_id(self.value(rec, "Identifier")))

    def students(self) -> list[Record]:
        return [r for r in self.records if self.is_student(r)]

    def points_possible(self) -> Record | None:
        if self.lms != "canvas":
            return None
        return next(
            (r for r in self.records if r.values and r.values[0].strip() == POINTS_POSSIBLE), None
        )

    def name(self, rec: Record) -> str:
        if self.lms == "moodle":
            return self.value(rec, "Full name")
        if self.column("Student") is not None:
            return self.value(rec, "Student")
        parts = (self.value(rec, "LastName"), self.value(rec, "FirstName"))
        return ", ".join(v for v in parts if v)


def participant_id(identifier: str) -> str:
    """``Participant 345678`` (any language's word, then the number): ``345678``."""
    m = re.search(r"(\d{1,20})\s*$", identifier or "")
    return m.group(1) if m else ""


def number(text: str) -> float | None:
    """A number as a roster writes it: ``10``, ``10.5``, ``10,50`` (decimal comma)."""
    text = text.strip().replace("\u00a0", "")
    if not re.fullmatch(r"-?\d{1,12}(?:[.,]\d{1,12})?", text):
        return None
    return float(text.replace(",", "."))


def split_records(text: str, delimiter: str) -> list[Record]:
    """RFC 4180 records with each field's raw text kept (quotes, ``""`` escapes and
    line breaks inside quotes included), and each record's own line end."""
    records: list[Record] = []
    raw: list[str] = []
    values: list[str] = []
    i, n = 0, len(text)
    start, value, quoted = 0, [], False
    while i <= n:
        c = text[i] if i < n else ""
        if quoted:
            if c == '"' and i + 1 < n and text[i + 1] == '"':
                value.append('"')
                i += 2
                continue
            if c == '"':
                quoted = False
            elif c == "":
                break
            else:
                value.append(c)
            i += 1
            continue
        if c == '"' and i == start:
            quoted = True
            i += 1
            continue
        if c == delimiter or c in ("\r", "\n", ""):
            raw.append(text[start:i])
            values.append("".join(value))
            if c == delimiter:
                i += 1
                start, value = i, []
                continue
            end = "\r\n" if text.startswith("\r\n", i) else c
            if c == "" and raw == [""]:
                break  # nothing after the last line end
            records.append(Record(raw, values, end))
            i += max(len(end), 1)
            start, value, raw, values = i, [], [], []
            continue
        value.append(c)
        i += 1
    if quoted:
        raise ValueError("a quoted field is not closed")
    return records


def _delimiter(first_line: str) -> str:
    outside = re.sub(r'"[^"]*"', "", first_line)
    return max((",", ";", "\t"), key=outside.count)


def read_roster(path: str | Path, lms: str) -> Roster:
    """The roster at ``path`` (see the module's docstring), or :class:`RosterError`."""
    try:
        data = Path(path).read_bytes()[: MAX_ROSTER_BYTES + 1]
    except OSError as exc:
        raise RosterError(MSG_ROSTER_UNREADABLE.format(file=path, detail=exc.strerror)) from None
    bom = data.startswith(b"\xef\xbb\xbf")
    try:
        text = data[3 if bom else 0 :].decode("utf-8")
    except UnicodeDecodeError:
        text = data[3 if bom else 0 :].decode("cp1252", "replace")  # Excel's own saving
    if len(data) > MAX_ROSTER_BYTES:
        raise RosterError(MSG_ROSTER_UNREADABLE.format(file=path, detail="too large"))
    delimiter = _delimiter(text.split("\n", 1)[0])
    try:
        records = split_records(text, delimiter)
    except ValueError as exc:
        raise RosterError(MSG_ROSTER_UNREADABLE.format(file=path, detail=exc)) from None
    need = REQUIRED[lms]
    header = [v.strip() for v in records[0].values] if records else []
    if not records or any(not any(c in header for c in group) for group in need):
        columns = ", ".join(" or ".join(g) for g in need)
        raise RosterError(MSG_BAD_ROSTER.format(file=path, lms=lms, columns=columns))
    roster = Roster(str(path), lms, header, records[1:], records[0], delimiter, bom)
    cells = [roster.value(r, "Maximum grade") for r in roster.students()]
    pp = roster.points_possible()
    if pp is not None:
        cells += pp.values
    roster.decimal_comma = any(re.fullmatch(r"\s*\d+,\d+\s*", c) for c in cells)
    return roster


def inert(rec: Record, skip: set[int], delimiter: str) -> None:
    """The roster's own cells of ``rec`` as they were, byte for byte, except one that a
    spreadsheet would run as a formula (``=1+1``, ``@cmd``, ``-3+4``: a name a student
    chose in the LMS): it gets the apostrophe every CSV of ours gives it.  A lone
    ``-`` (the LMS's "no grade") and numbers stay as written."""
    for k, value in enumerate(rec.values):
        v = value.strip()
        if k in skip or k >= len(rec.raw) or v in ("-", "") or number(v) is not None:
            continue
        if value.lstrip().startswith(FORMULA_START) and not rec.raw[k].startswith(("'", "\"'")):
            rec.raw[k] = quote(str(csv_cell(value)), delimiter)


def quote(value: str, delimiter: str) -> str:
    """A cell we fill, written for this roster: quoted where the delimiter, a quote or
    a line break would break it; a formula's first character made inert."""
    value = csv_cell(value) if value and value[0] in "=+@\t\r" else value
    if any(c in value for c in (delimiter, '"', "\n", "\r")) or value != value.strip():
        return '"' + value.replace('"', '""') + '"'
    return value


def _norm(name: str) -> str:
    return re.sub(r"\W", "", name or "").casefold()


def match_rows(roster: Roster, students: dict, ids: dict[str, str], key) -> dict[int, str]:
    """Roster row (its index among :meth:`Roster.students`) -> gradebook student: by
    LMS id (``key`` of the row), else by a name that is unique on both sides and
    belongs to a student without an LMS id."""
    by_id = {v: k for k, v in ids.items() if v}
    rows = roster.students()
    found: dict[int, str] = {}
    for i, rec in enumerate(rows):
        sid = by_id.get(key(rec))
        if sid is not None:
            found[i] = sid
    taken = set(found.values())
    names: dict[str, list[str]] = {}
    for sid, s in students.items():
        if sid not in taken and not ids[sid]:
            names.setdefault(_norm(s.get("name") or sid), []).append(sid)
    by_name: dict[str, list[int]] = {}
    for i, rec in enumerate(rows):
        if i not in found:
            by_name.setdefault(_norm(roster.name(rec)), []).append(i)
    for n, sids in names.items():
        if len(sids) == 1 and len(by_name.get(n, [])) == 1:
            found[by_name[n][0]] = sids[0]
    return found
