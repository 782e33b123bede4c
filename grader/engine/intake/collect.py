"""The class: every submission under SUBMISSIONS, in whichever layout it came.

:func:`discover_class` recognises, without flags, the layouts of
:mod:`.layouts` (Canvas flat files, Moodle folders, a Gradescope export), each
loose or as the one archive the LMS hands out, and the plain ones (a folder or a
zip per student).  Several files of one person (Canvas: one file per notebook;
Moodle: the ``file`` and ``onlinetext`` folders) become one submission, keyed on
the LMS's user id; every submission then gets a distinct id (:mod:`.identity`).
Nothing found is dropped silently: a loose notebook that fits no layout is a
class problem (a line in the summary, a non-zero exit status).
"""

from __future__ import annotations

import io
import os
import unicodedata
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from grader.engine.intake.identity import assign_ids
from grader.engine.intake.layouts import (
    GRADESCOPE_METADATA,
    attempt_number,
    canvas_file,
    gradescope_metadata,
    moodle_folder,
    parse_time,
)
from grader.engine.intake.read import (
    MAX_NOTEBOOK_BYTES,
    MAX_ZIP_MEMBERS,
    MAX_ZIP_TOTAL_BYTES,
    NOTE_BOTH,
    NotebookFile,
    Submission,
    _read_capped,
    directory_too_large,
    read_folder,
    read_zip_bytes,
    read_zip_file,
)
from grader.errors import OutputFolderError, SubmissionsNotFoundError

MAX_CLASS_NOTEBOOKS = 20000
#: the characters of a display name kept (Gradescope's metadata holds what a student
#: typed as their name; a folder name is at most 255 bytes anyway)
MAX_NAME = 200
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
MSG_LOOSE = (
    "{file} was not graded: a notebook directly in SUBMISSIONS that fits no LMS layout "
    "(Canvas names its files <name>_<user id>_<submission id>_<file>); put it in a "
    "folder named after the student"
)
NOTE_CLASS_ARCHIVE = "{file} was unpacked as the whole class's download ({layout})"
MSG_NOT_A_NOTEBOOK = (
    "{file} is not a notebook (.ipynb) and was not graded; submit the notebooks "
    "Jupyter saves (File > Download as > Notebook)"
)


@dataclass
class ClassIntake:
    """What was found: the submissions, notes for the summary, and what was dropped."""

    submissions: list[Submission]
    notes: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  #: dropped files: exit non-zero


@dataclass
class _Item:
    name: str  #: its name in SUBMISSIONS (or in the class archive)
    kind: str  #: dir | file | zip
    sub: Submission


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
    items, metadata = _items_on_disk(root, intake)
    subs = _group(items, metadata, intake)
    if not subs:
        if intake.problems:
            raise SubmissionsNotFoundError(
                MSG_NONE_BUT_LOOSE.format(
                    root=root, n=len(intake.problems), first=intake.problems[0].split(" ")[0]
                )
            )
        raise SubmissionsNotFoundError(MSG_NONE.format(root=root))
    for s in subs:
        times = [f.mtime for f in s.files if f.mtime]
        if s.submitted_at is None and times:
            s.submitted_at, s.submitted_from = max(times), "files"
    intake.notes += assign_ids(subs)
    intake.submissions = sorted(subs, key=lambda s: s.student)
    return intake


# ----------------------------------------------------------------------- reading
def _items_on_disk(root: Path, intake: ClassIntake) -> tuple[list[_Item], dict]:
    items: list[_Item] = []
    metadata: dict = {}
    for entry in sorted(os.scandir(root), key=lambda e: e.name):
        name = unicodedata.normalize("NFC", entry.name)
        if name.startswith(".") or name == "__MACOSX":
            continue
        if entry.is_dir(follow_symlinks=False):
            items.append(_Item(name, "dir", read_folder(Path(entry.path), name)))
        elif not entry.is_file(follow_symlinks=False):
            continue
        elif name == GRADESCOPE_METADATA:
            metadata = gradescope_metadata(
                (_read_capped(Path(entry.path), MAX_NOTEBOOK_BYTES) or b"").decode(
                    "utf-8", "replace"
                )
            )
        elif name.lower().endswith(".zip"):
            data = _read_capped(Path(entry.path), MAX_ZIP_TOTAL_BYTES)
            layout = _class_archive(data) if data else None
            if layout is not None:
                intake.notes.append(NOTE_CLASS_ARCHIVE.format(file=name, layout=layout))
                more, meta = _items_in_archive(data, name)
                items += more
                metadata = metadata or meta
            else:
                items.append(_Item(name, "zip", read_zip_file(Path(entry.path), name[:-4])))
        elif name.lower().endswith(".ipynb"):
            st = entry.stat(follow_symlinks=False)
            data = _read_capped(Path(entry.path), MAX_NOTEBOOK_BYTES)
            f = NotebookFile(name, data, mtime=st.st_mtime)
            items.append(_Item(name, "file", Submission(name, name, [f])))
        elif canvas_file(name) is not None:  # a person's upload that is no notebook
            f = NotebookFile(name, problem=MSG_NOT_A_NOTEBOOK.format(file=name))
            items.append(_Item(name, "file", Submission(name, name, [f])))
    return items, metadata


def _archive_names(data: bytes) -> list[str] | None:
    if directory_too_large(data):
        return None
    try:
        return [n.replace("\\", "/") for n in zipfile.ZipFile(io.BytesIO(data)).namelist()]
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return None


def _strip_top(names: list[str]) -> str:
    """The one folder every member sits in (Gradescope's ``assignment_<id>_export/``), or ''."""
    tops = {n.split("/", 1)[0] for n in names if n.strip("/")}
    if len(tops) == 1 and all("/" in n for n in names if n.strip("/")):
        return tops.pop() + "/"
    return ""


def _class_archive(data: bytes) -> str | None:
    """The layout of a whole-class archive, or None for one student's zip."""
    names = _archive_names(data)
    if not names:
        return None
    top = _strip_top(names)
    rel = [n[len(top) :] for n in names]
    if GRADESCOPE_METADATA in rel:
        return "gradescope"
    if any("/" not in n and canvas_file(n) for n in rel):
        return "canvas"
    if any(moodle_folder(n.split("/", 1)[0]) for n in rel if "/" in n):
        return "moodle"
    return None


def _items_in_archive(data: bytes, name: str) -> tuple[list[_Item], dict]:
    whole = read_zip_bytes(data, name, name, max_notebooks=MAX_CLASS_NOTEBOOKS)
    names = _archive_names(data) or []
    top = _strip_top(names)
    metadata: dict = {}
    if top + GRADESCOPE_METADATA in names:
        with zipfile.ZipFile(io.BytesIO(data)) as zf, zf.open(top + GRADESCOPE_METADATA) as f:
            metadata = gradescope_metadata(f.read(MAX_NOTEBOOK_BYTES).decode("utf-8", "replace"))
    items: dict[str, _Item] = {}
    out: list[_Item] = []
    for f in whole.files:
        rel = f.name[len(top) :] if top and f.name.startswith(top) else f.name
        head, _, rest = rel.partition("/")
        head = unicodedata.normalize("NFC", head)
        if not rest:
            out.append(_Item(head, "file", Submission(head, f"{name}:{head}", [f])))
            continue
        item = items.get(head)
        if item is None:
            item = items[head] = _Item(head, "dir", Submission(head, f"{name}:{head}"))
            out.append(item)
        item.sub.files.append(
            NotebookFile(rest, f.data, f.problem, attempt=f.attempt, mtime=f.mtime)
        )
    for rel, member in _other_members(data, top):
        head, _, rest = rel.partition("/")
        head = unicodedata.normalize("NFC", head)
        if not rest:  # a loose file of the archive (Canvas): a person of its own
            if member.data is not None or member.problem:
                sub = (
                    read_zip_bytes(member.data, f"{name}:{head}", head)
                    if member.data is not None
                    else Submission(head, f"{name}:{head}", [member])
                )
                out.append(_Item(head, "zip" if member.data is not None else "file", sub))
            continue
        item = items.get(head)
        if item is None:  # a person whose folder holds no notebook at all
            item = items[head] = _Item(head, "dir", Submission(head, f"{name}:{head}"))
            out.append(item)
        if member.data is not None:  # a zip inside the person's folder
            inner = read_zip_bytes(member.data, f"{name}:{rel}", head)
            item.sub.files += [
                NotebookFile(f"{rest}/{f.name}", f.data, f.problem, attempt=f.attempt)
                for f in inner.files
            ]
            item.sub.notes += inner.notes + ([inner.problem] if inner.problem else [])
        # other files in a person's folder (Moodle's onlinetext.html, a PDF) are left
        # alone, as in a folder on disk: the person is there, with what they handed in
    if whole.problem:
        out.append(_Item(name, "zip", Submission(name, name, problem=whole.problem)))
    return out, metadata


def _other_members(data: bytes, top: str) -> list[tuple[str, NotebookFile]]:
    """The members of a class archive that are not notebooks: zips (read, as ``data``)
    and any other file (a ``problem`` saying it is no notebook), so that nobody whose
    submission is a zip, a script or a PDF disappears from the class (a person's
    folder appears whatever it holds; a loose file of Canvas's is its own person)."""
    if directory_too_large(data):
        return []
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return []
    out: list[tuple[str, NotebookFile]] = []
    for info in infos[:MAX_ZIP_MEMBERS]:
        member = info.filename.replace("\\", "/")
        rel = member[len(top) :] if top and member.startswith(top) else member
        parts = [p for p in rel.split("/") if p]
        if (
            info.is_dir()
            or not parts
            or ".." in parts
            or any(p.startswith(".") or p == "__MACOSX" for p in parts)
            or parts[-1].lower().endswith(".ipynb")
            or parts[-1] == GRADESCOPE_METADATA
        ):
            continue
        rel = "/".join(parts)
        if parts[-1].lower().endswith(".zip") and info.file_size <= MAX_ZIP_TOTAL_BYTES:
            try:
                with zf.open(info) as f:
                    out.append((rel, NotebookFile(rel, f.read(MAX_ZIP_TOTAL_BYTES))))
                continue
            except (zipfile.BadZipFile, OSError, RuntimeError, ValueError, EOFError):
                pass
        out.append((rel, NotebookFile(rel, problem=MSG_NOT_A_NOTEBOOK.format(file=rel))))
    return out


# ----------------------------------------------------------------------- grouping
def _group(items: list[_Item], metadata: dict, intake: ClassIntake) -> list[Submission]:
    """One submission per person: Canvas files by user id, Moodle folders by participant."""
    people: dict[tuple[str, str], Submission] = {}
    dirs = {i.name for i in items if i.kind == "dir"}
    for item in items:
        canvas = canvas_file(item.name) if item.kind in ("file", "zip") else None
        moodle = moodle_folder(item.name) if item.kind == "dir" else None
        if canvas is not None:
            key = ("canvas", canvas.user_id)
            sub = people.setdefault(key, _person(canvas.name, canvas.user_id, "canvas"))
            sub.source = sub.source or item.name
            for f in item.sub.files:
                name = canvas.original if item.kind == "file" else f"{canvas.original}/{f.name}"
                sub.files.append(NotebookFile(name, f.data, f.problem, f.attempt, f.mtime))
            if item.kind == "file":
                sub.files[-1].attempt = attempt_number(canvas.original)
            sub.late = bool(sub.late) or canvas.late
            sub.notes += item.sub.notes
            continue
        if moodle is not None:
            key = ("moodle", moodle.participant)
            sub = people.setdefault(key, _person(moodle.name, moodle.participant, "moodle"))
            sub.source = sub.source or item.name
            sub.files += item.sub.files
            sub.notes += item.sub.notes
            sub.problem = sub.problem or item.sub.problem
            continue
        if item.kind == "dir" and item.name in metadata:
            meta = metadata[item.name]
            sub = item.sub
            sub.display_name = meta.get("name") or item.name
            sub.lms_id = meta.get("sid") or meta.get("email", "")
            sub.layout = "gradescope"
            sub.source = item.name
            late = meta.get("late", "").lower()
            sub.late = True if late in ("true", "yes") else (False if late else None)
            when = parse_time(meta.get("created_at", ""))
            if when is not None:
                sub.submitted_at, sub.submitted_from = when, "lms"
            people[("gradescope", item.name)] = sub
            continue
        if item.kind == "file":
            intake.problems.append(MSG_LOOSE.format(file=item.name))
            continue
        if item.kind == "zip" and item.name[:-4] in dirs:
            target = people.get(("folder", item.name[:-4]))
            note = NOTE_BOTH.format(zip=item.name, folder=item.name[:-4])
            if target is not None:
                target.notes.append(note)
            else:
                intake.notes.append(note)
            continue
        sub = item.sub
        sub.display_name = item.name[:-4] if item.kind == "zip" else item.name
        sub.layout = "zip" if item.kind == "zip" else "folder"
        sub.source = item.name
        key, n = ("folder", sub.display_name), 1
        while key in people:  # two folders, one name once normalised (NFC and NFD José/):
            n += 1  # both are kept, and identity tells them apart with a note
            key = ("folder", f"{sub.display_name}\0{n}")
        people[key] = sub
    for sub in people.values():  # a name from the LMS's metadata may be anything
        sub.display_name = sub.display_name[:MAX_NAME]
    return list(people.values())


def _person(name: str, lms_id: str, layout: str) -> Submission:
    return Submission(name, "", display_name=name, lms_id=lms_id, layout=layout)
