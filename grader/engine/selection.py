"""Which questions a run grades, and the fingerprint its saved state is keyed on.

``--only`` takes question ids and topic names (a misspelt id is an error with a
suggestion); the fingerprint changes whenever the grader's code, a spec or the
selection changes, so a resumed run never reuses a grade made by other code.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from assignments.questions import QUESTIONS, TOPICS, get_question, questions_for
from grader.engine.judge.specs import get_spec
from grader.engine.results import GRADER_VERSION
from grader.engine.time_limits import time_scale
from grader.errors import UnknownQuestionIdError


def select_questions(only: list[str] | None) -> list[str]:
    """Question ids to grade: all, or those named (a topic name selects its questions)."""
    if not only:
        return [q.id for q in QUESTIONS]
    chosen: set[str] = set()
    known = [q.id for q in QUESTIONS]
    for item in only:
        if item in TOPICS:
            chosen |= {q.id for q in questions_for(item)}
            continue
        try:
            chosen.add(get_question(item).id)
        except KeyError:
            raise UnknownQuestionIdError(item, known + list(TOPICS)) from None
    return [q for q in known if q in chosen]


def fingerprint(qids: list[str]) -> str:
    """Changes whenever the grader's code, a spec or the selection changes."""
    h = hashlib.sha256(GRADER_VERSION.encode())
    root = Path(__file__).resolve().parents[1]  # the whole grader package
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + path.read_bytes())
    for qid in qids:
        h.update(f"{qid}:{get_spec(qid).version}".encode())
    h.update(f"time scale {time_scale():g}".encode())  # other limits, other grades
    return h.hexdigest()


def prepare(qids: list[str]) -> None:
    """Build every case and compute every expectation now (before processes fork)."""
    for qid in qids:
        spec = get_spec(qid)
        spec.cases()
        spec.expected()
