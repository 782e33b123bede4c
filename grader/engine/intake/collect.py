"""The class: every submission under SUBMISSIONS, in whichever layout it came.

:func:`discover_class` recognises, without flags and by content, the layouts of
:mod:`.layouts` (Canvas flat files, Moodle folders or flat files, a Gradescope
export) wherever the download's root is: loose in SUBMISSIONS, under wrapping
folders (the class zip unzipped into its own folder, that folder zipped again, a
Gradescope export's ``assignment_<id>_export/``, one more level), or as the class
zip itself; and the plain ones (a folder or a zip per student).  Several
downloads side by side (two sections) are each read as one.

Only the LMS speaks for the LMS: a class download is recognised where the teacher
put it (the top of SUBMISSIONS, alone or beside other downloads), never inside a
person's upload; what a person uploaded is read as that person's own files,
whatever its members are called (:mod:`.people` groups them).  A folder or zip
holding the files of several LMS people beside students' own folders is not
graded as one person: it is listed, with a non-zero exit.  A zip's member dates
never count.  Every submission then gets a distinct id (:mod:`.identity`).
Nothing found is dropped silently: what cannot be placed is a class problem.
"""

from __future__ import annotations

import os
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

from grader.engine.intake.archive import (
    MAX_WRAPPERS,
    MSG_NOT_A_NOTEBOOK,
    archive_items,
    people_named,
    without_folder,
    zip_names,
    zip_root,
)
from grader.engine.intake.identity import assign_ids
from grader.engine.intake.layouts import (
    GRADESCOPE_METADATA,
    canvas_file,
    gradescope_metadata,
    moodle_file,
    moodle_folder,
)
from grader.engine.intake.people import MAX_NAME, MSG_LOOSE, Item, group
from grader.engine.intake.read import (
    MAX_NOTEBOOK_BYTES,
    MAX_NOTEBOOKS,
    MAX_STUDENT_BYTES,
    MAX_ZIP_TOTAL_BYTES,
    NotebookFile,
    Submission,
    _read_capped,
    full_note,
    read_folder,
    read_zip_file,
)
from grader.errors import OutputFolderError, SubmissionsNotFoundError

__all__ = [
    "MAX_NAME",
    "MSG_LOOSE",
    "MSG_NOT_A_NOTEBOOK",
    "ClassIntake",
    "discover",
    "discover_class",
]

MSG_NOT_FOLDER = (
    "{root} is not a folder. Give the folder that holds one sub-folder or one .zip "
    "file per student (SUBMISSIONS/<student_id>/*.ipynb or SUBMISSIONS/<student_id>.zip), "
    "or the files of a Canvas, Moodle or Gradescope download."
)
MSG_NONE = (
    "{root} holds no submissions: expected one folder or one .zip file per student, "
    "or a Canvas, Moodle or Gradescope download."
)
MSG_NONE_BUT_LOOSE = (
    "{root} holds no submissions, but {n} notebooks that fit no layout ({first}, ...): "
    "put each student's notebooks in a folder of their own, SUBMISSIONS/<student_id>/"
)
MSG_OUT_INSIDE = (
    "the output folder {out} is inside the submissions folder {submissions} (it would be "
    "graded as a student on the next run); choose an output folder outside it"
)
MSG_SUBS_INSIDE = (
    "the submissions folder {submissions} is inside the output folder {out}; choose an "
    "output folder that does not contain the submissions"
)
MSG_DOWNLOAD_BESIDE = (
    "{file} was not graded: it holds the files of {n} people of a {layout} download, "
    "beside students' own folders; a class download is read only alone in SUBMISSIONS "
    "(or beside other downloads), never as one student"
)
NOTE_CLASS_ARCHIVE = "{file} was unpacked as the whole class's download ({layout})"
NOTE_DOWNLOAD_FOLDER = "{folder} was read as the class's download ({layout})"


@dataclass
class ClassIntake:
    """What was found: the submissions, notes for the summary, and what was dropped."""

    submissions: list[Submission]
    notes: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  #: dropped files: exit non-zero


def check_output_folder(submissions: str | os.PathLike, out: str | os.PathLike) -> None:
    """Refuse an output folder inside the submissions (or the other way round)."""
    s, o = Path(submissions).resolve(), Path(out).resolve()
    if o == s or s in o.parents:
        raise OutputFolderError(MSG_OUT_INSIDE.format(out=out, submissions=submissions))
    if o in s.parents:
        raise OutputFolderError(MSG_SUBS_INSIDE.format(out=out, submissions=submissions))


def discover(root: str | os.PathLike) -> list[Submission]:
    """Every submission under ``root``, sorted by student id (see :func:`discover_class`)."""
    return discover_class(root).submissions


def discover_class(root: str | os.PathLike, out: str | os.PathLike | None = None) -> ClassIntake:
    """Every submission under ``root`` with a distinct id, and what the summary must say."""
    root = Path(root)
    if not root.is_dir():
        raise SubmissionsNotFoundError(MSG_NOT_FOLDER.format(root=root))
    if out is not None:
        check_output_folder(root, out)
    intake = ClassIntake([])
    base, layout = _download_root(root)
    if base != root:
        folder = base.relative_to(root).as_posix()
        intake.notes.append(NOTE_DOWNLOAD_FOLDER.format(folder=folder + "/", layout=layout))
    items = _level(base, "", intake, top=True)
    grouped = group(items)
    intake.problems += grouped.problems
    intake.notes += grouped.notes
    subs = grouped.people
    if not subs:
        if intake.problems:
            raise SubmissionsNotFoundError(
                MSG_NONE_BUT_LOOSE.format(
                    root=root, n=len(intake.problems), first=intake.problems[0].split(" ")[0]
                )
            )
        raise SubmissionsNotFoundError(MSG_NONE.format(root=root))
    for s in subs:  # a plain folder's files on disk: their times are the only record
        times = [f.mtime for f in s.files if f.mtime]
        if s.layout == "folder" and s.submitted_at is None and times:
            s.submitted_at, s.submitted_from = max(times), "files"
    intake.notes += assign_ids(subs)
    intake.submissions = sorted(subs, key=lambda s: s.student)
    return intake


# ----------------------------------------------------------------------- evidence
def _listing(path: Path) -> list[os.DirEntry]:
    try:
        entries = list(os.scandir(path))
    except OSError:
        return []
    return sorted(
        (e for e in entries if not e.name.startswith(".") and e.name != "__MACOSX"),
        key=lambda e: e.name,
    )


def _diskpeople_named(path: Path) -> tuple[str | None, int]:
    entries = _listing(path)
    files = [_nfc(e.name) for e in entries if e.is_file(follow_symlinks=False)]
    dirs = [_nfc(e.name) for e in entries if e.is_dir(follow_symlinks=False)]
    return people_named(files, dirs)


def _download_root(path: Path, depth: int = 0) -> tuple[Path, str | None]:
    """``path``, or the folder under its wrapping folders that holds a download (or the
    one class zip): a level with one entry only is looked through."""
    layout, n = _diskpeople_named(path)
    if n or depth >= MAX_WRAPPERS:
        return path, layout
    entries = [e for e in _listing(path) if _relevant(e)]
    if len(entries) != 1 or moodle_folder(entries[0].name):
        return path, None
    (only,) = entries
    if only.is_dir(follow_symlinks=False):
        found, layout = _download_root(Path(only.path), depth + 1)
        return (found, layout) if layout else (path, None)
    return path, None


def _relevant(e: os.DirEntry) -> bool:
    if e.is_dir(follow_symlinks=False):
        return True
    lower = e.name.lower()
    return lower.endswith((".zip", ".ipynb")) or canvas_file(e.name) is not None


def _nfc(name: str) -> str:
    return unicodedata.normalize("NFC", name)


# ----------------------------------------------------------------------- one level
def _level(path: Path, where: str, intake: ClassIntake, top: bool = False) -> list[Item]:
    """The items of one level of SUBMISSIONS; at the top, downloads found in its folders
    and zips are read as downloads (alone, or beside other downloads only)."""
    items: list[Item] = []
    metadata: dict = {}
    downloads: list[tuple[os.DirEntry, str, int, bytes | None]] = []
    plain = 0
    entries = _listing(path)
    alone = len([e for e in entries if _relevant(e)]) == 1
    for entry in entries:
        if entry.name == GRADESCOPE_METADATA and entry.is_file(follow_symlinks=False):
            text = _read_capped(Path(entry.path), MAX_NOTEBOOK_BYTES) or b""
            metadata = gradescope_metadata(text.decode("utf-8", "replace"))
    loose: dict[str, list[int]] = {}  #: per LMS person: notebooks and bytes read so far
    for entry in entries:
        name = _nfc(entry.name)
        person_level = canvas_file(name) or moodle_file(name) or moodle_folder(name)
        if entry.is_dir(follow_symlinks=False):
            if top and not person_level and name not in metadata:
                layout, n = _diskpeople_named(_download_root(Path(entry.path))[0])
                if n >= 2 or (n and alone):
                    downloads.append((entry, layout or "", n, None))
                    continue
                plain += 1
            item = Item(name, "dir", read_folder(Path(entry.path), name), where=where)
            item.meta = metadata.get(name)
            items.append(item)
        elif not entry.is_file(follow_symlinks=False) or name == GRADESCOPE_METADATA:
            continue
        elif name.lower().endswith(".zip"):
            data = _read_capped(Path(entry.path), MAX_ZIP_TOTAL_BYTES)
            if top and data and not person_level:
                names = zip_names(data) or []
                _, layout, n = zip_root(names)
                if n >= 2 or (n and alone):
                    downloads.append((entry, layout or "", n, data))
                    continue
                plain += 1
            items.append(Item(name, "zip", read_zip_file(Path(entry.path), name[:-4]), where=where))
        elif name.lower().endswith(".ipynb") or person_level:
            items.append(_loose_file(entry, name, where, loose))
    items += without_folder(metadata, items, where)
    for entry, layout, n, data in downloads:
        name = _nfc(entry.name)
        if plain:
            intake.problems.append(MSG_DOWNLOAD_BESIDE.format(file=name, n=n, layout=layout))
        elif data is not None:
            intake.notes.append(NOTE_CLASS_ARCHIVE.format(file=name, layout=layout))
            items += archive_items(data, name, "" if len(downloads) == 1 else f"{name}:")
        else:
            base, _ = _download_root(Path(entry.path))
            folder = base.relative_to(path).as_posix() + "/"
            intake.notes.append(NOTE_DOWNLOAD_FOLDER.format(folder=folder, layout=layout))
            items += _level(base, "" if len(downloads) == 1 else folder, intake)
    return items


def _loose_file(entry: os.DirEntry, name: str, where: str, loose: dict) -> Item:
    """A file of a level: a notebook read (an LMS person's at most as many and as
    large as one person's files may be), or a person's upload that is no notebook."""
    canvas, moodle = canvas_file(name), moodle_file(name)
    person = canvas.person if canvas else (moodle.participant if moodle else name)
    st = entry.stat(follow_symlinks=False)
    count = loose.setdefault(person, [0, 0])
    if not name.lower().endswith(".ipynb"):
        f = NotebookFile(name, problem=MSG_NOT_A_NOTEBOOK.format(file=name))
    elif count[0] >= MAX_NOTEBOOKS or count[1] + st.st_size > MAX_STUDENT_BYTES:
        f = NotebookFile(name, problem=full_note(name))
    else:
        data = _read_capped(Path(entry.path), MAX_NOTEBOOK_BYTES)
        count[0], count[1] = count[0] + 1, count[1] + len(data or b"")
        lms = canvas is not None or moodle is not None
        f = NotebookFile(name, data, mtime=0.0 if lms else st.st_mtime)
        if data is None:
            f.problem = f"{name} is larger than {MAX_NOTEBOOK_BYTES // 1024**2} MB"
    return Item(name, "file", Submission(name, name, [f]), where=where)
