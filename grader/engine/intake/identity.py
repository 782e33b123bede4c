"""Student ids: unique, stable, and never shared by two people.

An id is the folder name of a student's feedback and the key of every gradebook
row, so two submissions must never end up under one.  A submission from an LMS
download carries the LMS's own user id, which goes into its id
(``smithjohn_12345``, ``José_García-Núñez_345678``): two people with one name
stay two ids.  Where two submissions still give one id (``Ann Lee/`` and
``Ann_Lee/``; ``Ann_Lee`` and ``ann_lee`` on a case-insensitive disk), the first in
the order of their sources keeps it, the others get ``-2``, ``-3`` ..., and each
of them carries :data:`NOTE_COLLISION` (the class summary lists it too).  The
order depends only on the names of the sources, so a rerun gives the same ids.
"""

from __future__ import annotations

from grader.engine.intake.read import MAX_ID, Submission, safe_student_id

#: names the grader writes into OUT itself (and its hidden files): no student's folder
RESERVED_IDS = frozenset(
    name.casefold()
    for name in (
        "gradebook.csv",
        "gradebook.json",
        "summary.txt",
        "summary.png",
        "overrides.csv",
        "late-policy.json",
        "grader-errors.log",
        "canvas.csv",
        "moodle.csv",
    )
)
NOTE_RESERVED = (
    "{source} would be named {name}, which is a file the grader writes itself; it is graded as {id}"
)
#: what no id starts with: a hidden file, a command-line option, a spreadsheet formula
UNSAFE_START = (".", "-", "+", "@")
NOTE_UNSAFE_START = (
    "{source} would be named {name}, which a shell or a spreadsheet would misread "
    "(an option, a formula); it is graded as {id}"
)
NOTE_COLLISION = (
    "{source} and {other} both give the id {base}; they are kept apart as {ids} "
    "(check that these are different people)"
)


def base_id(sub: Submission) -> str:
    """The id a submission asks for: its name, plus the LMS user id when it has one;
    never one of the grader's own output names (:data:`RESERVED_IDS`) or a hidden name."""
    name = safe_student_id(sub.display_name or sub.student)
    lms_id = safe_student_id(sub.lms_id) if sub.lms_id else ""
    if lms_id and not name.endswith("_" + lms_id):
        # a long name is cut, never the LMS id that tells two people apart
        room = max(1, MAX_ID - len(lms_id) - 1)
        name = safe_student_id(f"{name[:room].rstrip('._-')}_{lms_id}")
    if name.casefold() in RESERVED_IDS:
        safe = "student_" + name.lstrip(".")
        sub.notes.append(NOTE_RESERVED.format(source=sub.source, name=name, id=safe))
        name = safe
    elif name.startswith(UNSAFE_START):
        safe = "student_" + name.lstrip("".join(UNSAFE_START))
        sub.notes.append(NOTE_UNSAFE_START.format(source=sub.source, name=name, id=safe))
        name = safe
    return name


def assign_ids(subs: list[Submission]) -> list[str]:
    """Give every submission a distinct id (in place); return the class notes on collisions."""
    groups: dict[str, list[Submission]] = {}
    for s in subs:
        s.student = base_id(s)
        groups.setdefault(s.student.casefold(), []).append(s)
    taken = {s.student.casefold() for s in subs}
    notes: list[str] = []
    for members in groups.values():
        if len(members) < 2:
            continue
        members.sort(key=lambda s: s.source)
        base = members[0].student
        n = 1
        for s in members[1:]:
            while True:
                n += 1
                candidate = f"{base}-{n}"
                if candidate.casefold() not in taken:
                    break
            taken.add(candidate.casefold())
            s.student = candidate
        ids = ", ".join(s.student for s in members)
        for s in members:
            others = [o.source for o in members if o is not s]
            note = NOTE_COLLISION.format(
                source=s.source, other=", ".join(others), base=base, ids=ids
            )
            s.notes.append(note)
        notes.append(
            NOTE_COLLISION.format(
                source=members[0].source,
                other=", ".join(o.source for o in members[1:]),
                base=base,
                ids=ids,
            )
        )
    return notes
