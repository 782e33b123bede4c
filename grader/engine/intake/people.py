"""The people of a class: one submission per person, whatever layout the files came in.

:func:`group` turns what :mod:`.collect` found (a Canvas download's flat files, a
Moodle download's folders or flat files, a Gradescope export's folders, plain
folders and zips) into one :class:`~.read.Submission` per person, keyed on the
LMS's own id (Canvas user id or anonymous id, Moodle participant id, Gradescope
submitter).  Only the LMS's own names and metadata say who a file belongs to;
what a person uploaded (a zip holding files named like another student's) is
that person's own files.  Every member of a Gradescope group submission is a
person of their own with the group's files.  The per-person limits
(:data:`~.read.MAX_NOTEBOOKS`, :data:`~.read.MAX_STUDENT_BYTES`) apply after this
grouping, so 45 loose files under one Canvas user id count as one person's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from grader.engine.intake.layouts import (
    GradescopeSubmission,
    attempt_number,
    canvas_file,
    moodle_file,
    moodle_folder,
    parse_time,
)
from grader.engine.intake.read import (
    MAX_NOTEBOOKS,
    MAX_STUDENT_BYTES,
    NOTE_BOTH,
    NotebookFile,
    Submission,
    full_note,
)

#: the characters of a display name kept (Gradescope's metadata holds what a student
#: typed as their name; a folder name is at most 255 bytes anyway)
MAX_NAME = 200
MSG_LOOSE = (
    "{file} was not graded: a notebook directly in SUBMISSIONS that fits no LMS layout "
    "(Canvas names its files <name>_<user id>_<file id>_<file>); put it in a "
    "folder named after the student"
)
NOTE_GROUP = (
    "handed in as a group with {others} ({source}): every member gets this grade under their own id"
)
NOTE_SAME_PERSON = (
    "{source} is a second submission of this person in the download; graded {chosen} "
    "(the later one by the LMS's time), {other} was ignored"
)
NOTE_ONLINE_TEXT = (
    "the LMS holds an online text entry ({file}) from this student, not a notebook; "
    "it was not graded (submit the .ipynb files)"
)
NOTE_NO_NOTEBOOK = (
    "nothing handed in was a notebook ({files}): 0 points; submit the .ipynb files Jupyter saves"
)


@dataclass
class Item:
    """One entry of a level of SUBMISSIONS (or of a class archive)."""

    name: str  #: its name at that level
    kind: str  #: dir | file | zip
    sub: Submission
    meta: GradescopeSubmission | None = None  #: its entry in the export's metadata
    where: str = ""  #: the download it came from ('' for the top of SUBMISSIONS)


@dataclass
class Grouped:
    people: list[Submission] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def group(items: list[Item]) -> Grouped:
    """One submission per person (see the module's docstring)."""
    result = Grouped()
    people: dict[tuple[str, str], Submission] = {}
    dirs = {(i.where, i.name) for i in items if i.kind == "dir"}
    for item in items:
        if item.kind in ("file", "zip") and _canvas(item, people):
            continue
        if _moodle(item, people):
            continue
        if item.kind == "dir" and item.meta is not None:
            _gradescope(item, people)
            continue
        if item.kind == "file":
            result.problems.append(MSG_LOOSE.format(file=_shown(item)))
            continue
        if item.kind == "zip" and (item.where, item.name[:-4]) in dirs:
            target = people.get(("folder", item.where + item.name[:-4]))
            note = NOTE_BOTH.format(zip=item.name, folder=item.name[:-4])
            (target.notes if target is not None else result.notes).append(note)
            continue
        sub = item.sub
        sub.display_name = item.name[:-4] if item.kind == "zip" else item.name
        sub.layout = "zip" if item.kind == "zip" else "folder"
        sub.source = _shown(item)
        key, n = ("folder", item.where + sub.display_name), 1
        while key in people:  # two folders, one name once normalised (NFC and NFD José/):
            n += 1  # both are kept, and identity tells them apart with a note
            key = ("folder", f"{item.where}{sub.display_name}\0{n}")
        people[key] = sub
    for sub in people.values():
        sub.display_name = sub.display_name[:MAX_NAME]
        _bounded(sub)
        _nothing_to_grade(sub)
    result.people = list(people.values())
    return result


def _shown(item: Item) -> str:
    return f"{item.where}{item.name}" if item.where else item.name


def _person(people: dict, key: tuple[str, str], name: str, lms_id: str, layout: str, src: str):
    sub = people.get(key)
    if sub is None:
        sub = people[key] = Submission(name, src, display_name=name, lms_id=lms_id, layout=layout)
    return sub


def _canvas(item: Item, people: dict) -> bool:
    canvas = canvas_file(item.name)
    if canvas is None:
        return False
    name = canvas.name or f"anon_{canvas.anonymous_id}"
    key = ("canvas", canvas.person)
    sub = _person(people, key, name, canvas.user_id, "canvas", _shown(item))
    if canvas.online:  # an online text or URL entry: the person is there, nothing to grade
        sub.notes.append(NOTE_ONLINE_TEXT.format(file=item.name))
    else:
        for f in item.sub.files:
            own = canvas.original if item.kind == "file" else f"{canvas.original}/{f.name}"
            attempt = attempt_number(canvas.original) if item.kind == "file" else f.attempt
            sub.files.append(NotebookFile(own, f.data, f.problem, attempt))
        if item.sub.problem:
            sub.files.append(NotebookFile(canvas.original, problem=item.sub.problem))
    sub.late = bool(sub.late) or canvas.late
    sub.notes += item.sub.notes
    return True


def _moodle(item: Item, people: dict) -> bool:
    flat = moodle_file(item.name) if item.kind in ("file", "zip") else None
    folder = moodle_folder(item.name) if item.kind == "dir" else None
    found = flat or folder
    if found is None:
        return False
    sub = _person(
        people, ("moodle", found.participant), found.name, found.participant, "moodle", _shown(item)
    )
    if found.plugin == "onlinetext":  # the online text: the person is there, no notebook
        sub.notes.append(NOTE_ONLINE_TEXT.format(file=item.name))
    elif flat is not None and item.kind == "file":
        for f in item.sub.files:
            sub.files.append(NotebookFile(flat.original, f.data, f.problem, f.attempt))
    elif flat is not None:
        sub.files += [
            NotebookFile(f"{flat.original}/{f.name}", f.data, f.problem, f.attempt)
            for f in item.sub.files
        ]
    else:
        sub.files += item.sub.files
    sub.notes += item.sub.notes
    sub.problem = sub.problem or item.sub.problem
    return True


def _gradescope(item: Item, people: dict) -> None:
    meta = item.meta or GradescopeSubmission()
    when = parse_time(meta.created_at)
    late = meta.late.lower()
    members = meta.submitters or [{"name": item.name}]
    names = [m.get("name") or m.get("sid") or m.get("email") or item.name for m in members]
    for member, name in zip(members, names, strict=True):
        lms_id = member.get("sid") or member.get("email") or ""
        sub = Submission(
            name,
            _shown(item),
            files=list(item.sub.files),
            notes=list(item.sub.notes),
            problem=item.sub.problem,
            display_name=name,
            lms_id=lms_id,
            layout="gradescope",
        )
        sub.late = True if late in ("true", "yes") else (False if late else None)
        if when is not None:
            sub.submitted_at, sub.submitted_from = when, "lms"
        if len(members) > 1:
            others = ", ".join(n for n in names if n is not name)
            sub.notes.insert(0, NOTE_GROUP.format(others=others, source=_shown(item)))
        key = ("gradescope", lms_id or f"{item.where}{item.name}\0{name}")
        earlier = people.get(key)
        if earlier is not None:  # one person in two submissions: the later one counts
            newer, older = (
                (sub, earlier) if (when or 0) >= (earlier.submitted_at or 0) else (earlier, sub)
            )
            newer.notes.append(
                NOTE_SAME_PERSON.format(source=sub.source, chosen=newer.source, other=older.source)
            )
            sub = newer
        people[key] = sub


def _bounded(sub: Submission) -> None:
    """The per-person limits, over all of a person's files however they came."""
    kept: list[NotebookFile] = []
    used = 0
    for f in sub.files:
        size = len(f.data or b"")
        if len(kept) >= MAX_NOTEBOOKS or used + size > MAX_STUDENT_BYTES:
            sub.notes.append(full_note(f.name))
            break
        kept.append(f)
        used += size
    sub.files = kept


def _nothing_to_grade(sub: Submission) -> None:
    if sub.problem or any(f.data is not None for f in sub.files):
        return
    if sub.files:
        sub.notes.append(NOTE_NO_NOTEBOOK.format(files=", ".join(f.name for f in sub.files)))
