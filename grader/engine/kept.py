"""Each graded function's kept code, as plain text: what the similarity report compares.

At grading time, for every function question of every notebook a student handed in,
the statements that extraction keeps for that function (its definition and,
transitively, every helper, class and module-level name it reads:
:attr:`~grader.engine.extract.Extraction.needs`) are joined in notebook order into
one text and saved in the grader's state, ``OUT/.grader-state/code/<id>.json``
(0600, the teacher's; :mod:`grader.engine.outdir`).  The file is written by the
grader from the notebook's text alone; nothing in it is ever run or unpickled, it
is read back as the grader wrote it (:func:`~grader.engine.outdir.read_json`) and
every field checked.  Saving it is a service to ``python -m grader similarity``:
a failure here is logged (``grader-errors.log``) and costs no grade.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from assignments.questions import TOPICS, questions_for
from grader.engine import outdir
from grader.engine.extract import extract

CODE = "code"  #: OUT/.grader-state/code/<id>.json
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


def code_path(out: str | os.PathLike, student: str) -> Path:
    """Where ``student``'s kept code is saved: ``OUT/.grader-state/code/<id>.json``
    (a folder of ids only, like the saved grades beside it)."""
    return outdir.state_folder(out) / CODE / f"{student}.json"


def write_kept(out: str | os.PathLike, sub: Any) -> None:
    """Save the kept code of every notebook of one submission (an intake
    :class:`~grader.engine.intake.Submission`) in OUT's state; a failure is logged,
    never raised."""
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
        outdir.write_state(code_path(out, sub.student), data)
    except Exception as exc:  # noqa: BLE001 -- ours; the grade stands without it
        guard.log_failure(out, sub.student, sub.source, "the kept code (similarity)", exc)


def read_kept(out: str | os.PathLike, student: str) -> dict[str, dict[str, Any]] | None:
    """The kept code saved for ``student`` in OUT (question id -> entry), as the grader
    wrote it, or None (graded before it was kept, or not the grader's file)."""
    data = outdir.read_json(code_path(out, student))
    if data is None or data.get("format") != FORMAT or data.get("student") != student:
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
