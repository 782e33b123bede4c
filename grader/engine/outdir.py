"""OUT's layout: the students' folders apart from every name the grader writes itself.

A student id comes from a submission (a folder's or a zip's name, an LMS's file
name), so it can be any safe folder name at all: ``overridden``,
``canvas-import.csv``, ``gradebook.json``.  No id may ever meet one of the
grader's own files, so the two never share a folder::

    OUT/
    ├── students/<id>/          each student's feedback.md, feedback.html, plots/
    ├── gradebook.csv, gradebook.json, summary.txt, summary.png
    ├── similarity.html, similarity.csv   (python -m grader similarity OUT)
    ├── canvas-import.csv, moodle-import.csv, overrides.csv, late-policy.json
    ├── grader-errors.log
    └── .grader-state/          the grader's own (0700)
        ├── grades/<id>.json    each student's saved grade (the resume state)
        ├── running/<id>        the pid of the pool process grading them
        ├── code/<id>.json      each student's kept code per graded function (kept.py)
        └── overridden.json     the ids the last run overrode

Under ``students/`` and ``grades/`` there are only ids, so any id is safe there.

What is read back from OUT is read as the grader wrote it or not at all
(:func:`read_json`): a state file that is not a regular file (a folder, a fifo),
is too large, is not JSON, or holds another shape is treated as missing, never a
crash: the student is graded again.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path
from typing import Any

from grader.engine.results import STATUSES, StudentGrade

STUDENTS = "students"  #: OUT/students/<id>/: every student's feedback
STATE_DIR = ".grader-state"  #: the grader's own state (0700)
GRADES = "grades"  #: STATE_DIR/grades/<id>.json: a student's saved grade
RUNNING = "running"  #: STATE_DIR/running/<id>: the pid of the process grading them
OVERRIDDEN = "overridden.json"  #: STATE_DIR/overridden.json: the ids last overridden
#: a state file larger than this is not one the grader wrote (a saved grade is ~100 KB)
MAX_STATE_BYTES = 64 * 2**20


def student_folder(out: str | os.PathLike, student: str) -> Path:
    """``OUT/students/<id>``: the student's feedback files and plots."""
    return Path(out) / STUDENTS / student


def state_folder(out: str | os.PathLike) -> Path:
    return Path(out) / STATE_DIR


def grade_state(out: str | os.PathLike, student: str) -> Path:
    """The student's saved grade, keyed on their submission and the grader's code."""
    return state_folder(out) / GRADES / f"{student}.json"


def saved_grades(out: str | os.PathLike) -> list[Path]:
    """Every saved grade in OUT (regular files only)."""
    folder = state_folder(out) / GRADES
    return sorted(p for p in folder.glob("*.json") if _regular(p))


def running_folder(out: str | os.PathLike) -> Path:
    return state_folder(out) / RUNNING


def running_marker(out: str | os.PathLike, student: str) -> Path:
    return running_folder(out) / student


def overridden_record(out: str | os.PathLike) -> Path:
    return state_folder(out) / OVERRIDDEN


def make_state_folders(out: str | os.PathLike) -> None:
    """The state folders, private to the teacher (the saved grades hold hidden cases'
    details); a file where one of them belongs is the grader's own leftover: removed."""
    for folder in (state_folder(out), state_folder(out) / GRADES, running_folder(out)):
        if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
            folder.unlink()
        folder.mkdir(exist_ok=True, mode=0o700)
        os.chmod(folder, 0o700)


def write_state(path: Path, value: Any) -> None:
    """Save ``value`` as JSON at ``path`` in the state folder; whatever stands there
    instead of a file (a folder, a link) is not the grader's: it is replaced."""
    from grader.engine.report.files import write_atomic

    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    write_atomic(path, json.dumps(value, indent=1))


def _regular(path: Path) -> bool:
    try:
        st = os.stat(path, follow_symlinks=False)
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode) and st.st_size <= MAX_STATE_BYTES


def read_json(path: str | os.PathLike, kind: type = dict) -> Any | None:
    """The JSON value in ``path`` if it is a regular file (not a link, a folder, a
    fifo) of at most :data:`MAX_STATE_BYTES` holding a ``kind``; else ``None``."""
    path = Path(path)
    if not _regular(path):
        return None
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            raw = f.read(MAX_STATE_BYTES + 1)
        if len(raw) > MAX_STATE_BYTES:
            return None
        value = json.loads(raw.decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    return value if isinstance(value, kind) else None


def read_string_list(path: str | os.PathLike) -> list[str] | None:
    """A JSON list of strings (``overridden.json``), or ``None``."""
    value = read_json(path, list)
    if value is None or not all(isinstance(v, str) for v in value):
        return None
    return value


def load_grade(out: str | os.PathLike, student: str, key: str | None = None) -> StudentGrade | None:
    """The student's saved grade as the grader wrote it (for ``key``, when given), or
    ``None``: missing, another shape, another student's, another key."""
    d = read_json(grade_state(out, student))
    if d is None or d.get("student") != student or (key is not None and d.get("key") != key):
        return None
    if not _grade_shape(d):
        return None
    try:
        return StudentGrade.from_dict(d)
    except Exception:  # noqa: BLE001 -- any shape from_dict cannot take is not ours
        return None


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _grade_shape(d: dict) -> bool:
    """The fields every later stage reads have the types the grader writes."""
    questions = d.get("questions")
    if not isinstance(d.get("key"), str) or not isinstance(questions, dict):
        return False
    if not isinstance(d.get("notes", []), list) or not isinstance(d.get("notebooks", {}), dict):
        return False
    for q in questions.values():
        if not isinstance(q, dict) or q.get("status") not in STATUSES:
            return False
        if not (_number(q.get("points")) and _number(q.get("max_points"))):
            return False
        if not isinstance(q.get("message"), str) or not isinstance(q.get("cases", []), list):
            return False
        if not all(isinstance(c, dict) and _number(c.get("score")) for c in q.get("cases", [])):
            return False
    return True
