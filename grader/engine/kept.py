"""Each graded function's kept code, as plain text: what the similarity report compares.

At grading time, for every function question of every notebook a student handed in,
the statements that extraction keeps for that function (its definition and,
transitively, every helper, class and module-level name it reads:
:attr:`~grader.engine.extract.Extraction.needs`) are joined in notebook order into
one text and saved in the grader's state, ``OUT/.grader-state/<student>.code.json``
(0600, the teacher's).  The file is written by the grader from the notebook's text
alone; nothing in it is ever run or unpickled, it is read back with ``json.loads``
and every field checked.  Saving it is a service to ``python -m grader similarity``:
a failure here is logged (``grader-errors.log``) and costs no grade.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from assignments.questions import TOPICS, questions_for
from grader.engine.extract import extract
from grader.engine.report.files import write_atomic

CODE_SUFFIX = ".code.json"
FORMAT = 1
#: a kept text longer than this is cut (a notebook is at most a few MB anyway)
MAX_CHARS = 200_000


def kept_code(nb: Any, topic: str) -> dict[str, dict[str, Any]]:
    """``{question id: {"source", "stub", "name"}}`` for the function questions of
    ``topic`` that the notebook ``nb`` defines (a stub included, marked as one)."""
    questions = questions_for(topic)
    ext = extract(nb, [q.name for q in questions])
    out: dict[str, dict[str, Any]] = {}
    for q in questions:
        info = ext.functions.get(q.name)
        if q.kind != "function" or info is None:
            continue
        parts = [
            f"# cell {st['cell']}\n{st['source'].rstrip()}"
            for i in ext.needs.get(q.name, [])
            if (st := ext.statements[i])
        ]
        text = "\n\n".join(parts) + "\n"
        out[q.id] = {"name": q.name, "stub": bool(info.is_stub), "source": text[:MAX_CHARS]}
    return out


def code_path(state: str | os.PathLike, student: str) -> Path:
    """Where ``student``'s kept code is saved in the state folder ``state``
    (``OUT/.grader-state``), beside their saved grade."""
    return Path(state) / f"{student}{CODE_SUFFIX}"


def write_kept(state: str | os.PathLike, sub: Any) -> None:
    """Save the kept code of every notebook of one submission (an intake
    :class:`~grader.engine.intake.Submission`) in the state folder ``state``; a
    failure is logged in the output folder above it, never raised."""
    from grader.engine import guard
    from grader.engine.intake import match_topics

    try:
        with guard.cpu_budget():
            topics = match_topics(sub)
            functions: dict[str, dict[str, Any]] = {}
            for topic in TOPICS:
                tnb = topics.get(topic)
                if tnb is not None and tnb.nb is not None:
                    functions.update(kept_code(tnb.nb, topic))
        data = {"format": FORMAT, "student": sub.student, "functions": functions}
        write_atomic(code_path(state, sub.student), json.dumps(data, indent=0, sort_keys=True))
    except Exception as exc:  # noqa: BLE001 -- ours; the grade stands without it
        guard.log_failure(
            Path(state).parent, sub.student, sub.source, "the kept code (similarity)", exc
        )


def read_kept(state: str | os.PathLike, student: str) -> dict[str, dict[str, Any]] | None:
    """The kept code saved for ``student`` in the state folder ``state`` (question id
    -> entry), or None when there is none (graded before it was kept, or unreadable)."""
    try:
        data = json.loads(code_path(state, student).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return None
    functions = data.get("functions")
    if not isinstance(functions, dict):
        return None
    good = {}
    for qid, entry in functions.items():
        if (
            isinstance(qid, str)
            and isinstance(entry, dict)
            and isinstance(entry.get("source"), str)
            and isinstance(entry.get("name"), str)
            and isinstance(entry.get("stub"), bool)
        ):
            good[qid] = {k: entry[k] for k in ("source", "name", "stub")}
    return good
