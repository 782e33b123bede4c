"""The layouts an LMS hands submissions out in, recognised from their names.

Each recogniser is a pure function of a name (or of a metadata file's text), so
the formats are tested here, without a disk:

* **Canvas** "Download Submissions" (a ``submissions.zip`` of flat files, one per
  file a student handed in), as ``lib/content_zipper.rb`` names them:
  ``<name>[_LATE]_<user_id>_<attachment_id>_<original name>``, where ``<name>``
  is the student's sortable name lower-cased with every non-word character
  removed (``smithjohn``, ``garcíanúñezjosé``: Unicode letters stay), ``<user_id>``
  the Canvas user id (the ``ID`` column of the Canvas gradebook export); an online
  text entry is ``<prefix>_text.html`` (a URL ``<prefix>_link.html``); anonymous
  grading writes ``anon_<anonymous id>`` and no name (``[LATE_]anon_x7Kq2_...``:
  that id is no user id, even when it is all digits); older Canvas lower-cased
  the whole prefix (``_late_``).  A re-upload of one file name gets ``-1``,
  ``-2`` ... before the extension.  The ``LATE`` marker says late, never how late.
* **Moodle** "Download all submissions": one folder per submission plugin of each
  participant, ``<Full Name>_<participant_id>_assignsubmission_<plugin>/`` (current
  ``mod/assign/classes/downloader.php``; older ``locallib.php`` added a trailing
  ``_``), ``file`` for uploaded files, ``onlinetext`` for the online text; without
  "in folders", flat files ``<Full Name>_<participant_id>_assignsubmission_file_<file
  name>``.  The full name is written with its underscores turned into spaces
  (accents kept); blind marking names everyone ``Participant``.  The participant
  id is what the grading worksheet's ``Identifier`` column holds (``Participant
  345678``).
* **Gradescope** "Export Submissions": ``submission_metadata.yml`` beside one folder
  per submission (``submission_<id>/``), the YAML keyed on the folder name with
  ``:submitters:`` (``:name:``, ``:sid:``, ``:email:``; a group lists several),
  the submission's own ``:created_at:`` (the hand-in time) and ``:history:`` (the
  earlier attempts, each with a ``:created_at:`` of its own, never the
  submission's).

Every number and date read from a name or a metadata file is bounded: an id or an
attempt number of thousands of digits, or a year 9999 with a ``-23:59`` offset, is
no id, no attempt and no time, never an exception.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field
from datetime import UTC, datetime

#: the most digits an LMS id may have (Canvas and Moodle ids are database keys:
#: 19 digits at most); a longer run of digits is no id
MAX_ID_DIGITS = 20
#: the most digits an attempt number may have (``-1``, ``-2`` ...; ``(3)``)
MAX_ATTEMPT_DIGITS = 6
#: hand-in times outside these years are no times (a forged ``9999-12-31 -23:59``)
YEARS = (1970, 2200)

_ID = rf"\d{{1,{MAX_ID_DIGITS}}}"
#: ``smithjohn[_LATE]_12345_67890_01_bandits[-1].ipynb`` and ``smithjohn_12345_text.html``
CANVAS_FILE = re.compile(
    rf"^(?P<name>[^_/]+?)(?:_(?P<late>late))?_(?P<user>{_ID})_"
    rf"(?:(?P<file>{_ID})_(?P<original>[^/]+)|(?P<online>text|link)\.html)$",
    re.IGNORECASE,
)
#: anonymous grading: ``[LATE_]anon_<anonymous id>_...`` (no name, no user id)
CANVAS_ANON = re.compile(
    rf"^(?:(?P<late>late)_)?anon_(?P<anon>[0-9a-z]{{1,{MAX_ID_DIGITS}}})_"
    rf"(?:(?P<file>{_ID})_(?P<original>[^/]+)|(?P<online>text|link)\.html)$",
    re.IGNORECASE,
)
#: ``José García-Núñez_345678_assignsubmission_file`` (older Moodle: a trailing ``_``)
MOODLE_FOLDER = re.compile(
    rf"^(?P<name>[^/]+?)_(?P<participant>{_ID})_assignsubmission_(?P<plugin>[a-z0-9]+)_?$"
)
#: the download without folders: ``José García-Núñez_345678_assignsubmission_file_x.ipynb``
MOODLE_FLAT = re.compile(
    rf"^(?P<name>[^/_]+)_(?P<participant>{_ID})_assignsubmission_(?P<plugin>[a-z0-9]+)_"
    r"(?P<original>[^/]+)$"
)
#: a re-upload or a downloaded copy: ``name-1.ipynb``, ``name (2).ipynb``
ATTEMPT = re.compile(
    rf"(?:-(?P<dash>\d{{1,{MAX_ATTEMPT_DIGITS}}})|\s\((?P<paren>\d{{1,{MAX_ATTEMPT_DIGITS}}})\))"
    r"(?=\.[^.]+$)"
)
#: the names the LMSs give their class downloads (Canvas ``submissions.zip``, a second
#: download ``submissions (1).zip``; Gradescope ``assignment_<id>_export.zip``)
DOWNLOAD_NAME = re.compile(
    r"^(?:.*submissions(?: ?\(\d{1,3}\))?|assignment_\d{1,20}_export(?: ?\(\d{1,3}\))?)\.zip$",
    re.IGNORECASE,
)

GRADESCOPE_METADATA = "submission_metadata.yml"


@dataclass(frozen=True)
class CanvasName:
    name: str  #: the sortable name as the file carries it ('' when anonymous)
    late: bool
    user_id: str  #: the Canvas user id ('' when anonymous)
    submission_id: str  #: the attachment's id ('' for an online text or URL)
    original: str  #: the student's own file name, attempt suffix kept (``text.html``)
    anonymous_id: str = ""  #: anonymous grading's id (never a user id)
    online: str = ""  #: ``text`` or ``link`` for an online entry, else ''

    @property
    def person(self) -> str:
        """What tells two people of one download apart."""
        return f"anon_{self.anonymous_id}" if self.anonymous_id else self.user_id


def canvas_file(filename: str) -> CanvasName | None:
    """The parts of a Canvas bulk-download file name, or None if it is not one."""
    filename = unicodedata.normalize("NFC", filename)
    m = CANVAS_ANON.match(filename)
    if m is not None:
        original = m["original"] or f"{m['online'].lower()}.html"
        return CanvasName(
            "", bool(m["late"]), "", m["file"] or "", original, m["anon"], (m["online"] or "")
        )
    m = CANVAS_FILE.match(filename)
    if m is None or m["name"].lower() == "anon":
        return None
    original = m["original"] or f"{m['online'].lower()}.html"
    online = (m["online"] or "").lower()
    return CanvasName(m["name"], bool(m["late"]), m["user"], m["file"] or "", original, "", online)


@dataclass(frozen=True)
class MoodleFolder:
    name: str
    participant: str
    plugin: str
    original: str = ""  #: the file's own name (flat download only)


def moodle_folder(dirname: str) -> MoodleFolder | None:
    """The parts of a Moodle submission folder name, or None if it is not one."""
    m = MOODLE_FOLDER.match(unicodedata.normalize("NFC", dirname))
    if m is None:
        return None
    return MoodleFolder(m["name"], m["participant"], m["plugin"])


def moodle_file(filename: str) -> MoodleFolder | None:
    """The parts of a flat Moodle download's file name (no folders), or None."""
    m = MOODLE_FLAT.match(unicodedata.normalize("NFC", filename))
    if m is None:
        return None
    return MoodleFolder(m["name"], m["participant"], m["plugin"], m["original"])


def attempt_number(filename: str) -> int:
    """``-2`` or `` (2)`` before the extension: 2; no suffix (or thousands of digits): 0."""
    m = ATTEMPT.search(filename)
    if m is None:
        return 0
    return int(m["dash"] or m["paren"])


def strip_attempt(filename: str) -> str:
    """The file name without its attempt suffix (``01_bandits-1.ipynb`` -> ``01_bandits.ipynb``)."""
    return ATTEMPT.sub("", filename, count=1)


def bounded_time(dt: datetime) -> float | None:
    """``dt`` as epoch seconds if it names an instant between the years :data:`YEARS`
    (in UTC, so an offset cannot carry it out of range), else None."""
    try:
        utc = dt.astimezone(UTC)
    except (OverflowError, ValueError, OSError):
        return None
    if not YEARS[0] <= utc.year <= YEARS[1]:
        return None
    return utc.timestamp()


def parse_time(text: str) -> float | None:
    """A time as Gradescope writes it (``2026-12-01 10:00:00.000000000 -08:00``), or an
    ISO 8601 time with its zone, as epoch seconds; None without a zone or out of range."""
    text = text.strip()[:64]
    parts = text.split()
    if len(parts) >= 2:
        parts[1] = parts[1].split(".")[0]
    candidates = [" ".join(parts[:2]) + "".join(parts[2:3]), text]
    for candidate in candidates:
        try:
            dt = datetime.fromisoformat(candidate)
        except ValueError:
            continue
        return bounded_time(dt) if dt.tzinfo else None
    return None


# ----------------------------------------------------------------------- gradescope
def _scalar(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    return text


@dataclass
class GradescopeSubmission:
    """One entry of ``submission_metadata.yml``."""

    submitters: list[dict[str, str]] = field(default_factory=list)  #: name, sid, email
    created_at: str = ""  #: the submission's own hand-in time (not an earlier attempt's)
    late: str = ""  #: what the export says of lateness, where it says it


def gradescope_metadata(text: str) -> dict[str, GradescopeSubmission]:
    """``{folder: GradescopeSubmission}`` from the export's YAML.

    Reads the subset Gradescope writes: top-level keys ``submission_<id>:``; under
    each, keys at one indentation (the submission's own: ``:created_at:``,
    ``:submitters:``, ``:history:`` ...) and lists below them.  Every submitter is
    kept (a group); ``:created_at:`` is taken only at the submission's own level,
    never from a list (``:history:``'s attempts).  A line that does not fit is
    skipped, never executed: no YAML loader runs.
    """
    out: dict[str, GradescopeSubmission] = {}
    current: GradescopeSubmission | None = None
    level: int | None = None  #: the indentation of the submission's own keys
    section = ""  #: the key whose list the following items belong to
    item: dict[str, str] | None = None
    for raw in text.splitlines():
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        indent = len(raw) - len(raw.lstrip(" "))
        line = raw.strip()
        if indent == 0:
            current, level, section, item = None, None, "", None
            if line.endswith(":") and not line.startswith("-"):
                current = out.setdefault(_scalar(line[:-1]), GradescopeSubmission())
            continue
        if current is None:
            continue
        if level is None:
            level = indent
        listed = line.startswith("- ")
        if indent == level and not listed:  # the submission's own key
            key, _, value = line.lstrip(":").partition(":")
            key, value = key.strip(), _scalar(value)
            section, item = (key if not value else ""), None
            if key == "created_at":
                current.created_at = value
            elif key in ("late", "lateness") and value:
                current.late = value
            continue
        if indent < level:
            continue
        if listed:
            item = {}
            if section == "submitters":
                current.submitters.append(item)
            line = line[2:].strip()
        if item is None:
            continue
        key, sep, value = line.lstrip(":").partition(":")
        if sep and key.strip() in ("name", "sid", "email"):
            item[key.strip()] = _scalar(value)
    return out
