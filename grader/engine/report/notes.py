"""Which of a student's notes the feedback shows, and where.

The grader notes much on a notebook: cells it did not run, a syntax error, a
function taken from another notebook, which file was graded.  A note is shown only
where it explains a lost point (:mod:`.model` puts a notebook's notes in the
section of a notebook that lost points, under the question whose function they
name); which file was graded is about the submission and always said at the top.
Notes are recognised by the templates that wrote them, never by their position.
"""

from __future__ import annotations

import re

from grader.engine.intake.match import NOTE_DUPLICATE, NOTE_RENAMED
from grader.engine.results import StudentGrade


def _pattern(template: str) -> re.Pattern:
    """A note's template as a pattern: each ``{field}`` matches any text."""
    return re.compile(re.sub(r"\\\{\w+\\\}", ".*", re.escape(template)))


#: which file was graded for a notebook: about the submission, always shown at the top
_ABOUT_FILES = [_pattern(t) for t in (NOTE_DUPLICATE, NOTE_RENAMED)]


def notes_by_notebook(g: StudentGrade) -> tuple[dict[str, list[str]], list[str]]:
    """The student's notes split: per notebook (those that start with its file's name,
    prefix removed) and about the submission as a whole."""
    prefixes = {f"{file}: ": t for t, file in g.notebooks.items() if file}
    per: dict[str, list[str]] = {}
    whole: list[str] = []
    for n in g.notes:
        if any(p.search(n) for p in _ABOUT_FILES):
            whole.append(n)
            continue
        for prefix, topic in prefixes.items():
            if n.startswith(prefix):
                per.setdefault(topic, []).append(n[len(prefix) :])
                break
        else:
            whole.append(n)
    return per, whole
