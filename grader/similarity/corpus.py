"""What is compared: every student's kept code per graded function, the hidden
reference's, and the released notebook's (which nobody is credited or charged with).

A class's code comes from its output folder: the students listed in
``OUT/gradebook.json``, each with the kept code the grader saved while grading them
(:mod:`grader.engine.kept`).  The reference is the topic's notebook with the reference
written in, and the template is the notebook as handed out, both put through the very
same extraction as a student's notebook, so all three are alike in form.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from assignments.questions import QUESTIONS, TOPICS
from grader.engine.cells import cell_source, strip_ipython
from grader.engine.kept import kept_code, read_kept
from grader.errors import NotGradedError
from grader.similarity.fingerprint import kgram_hashes
from grader.similarity.normalise import module_tokens, tokens

REFERENCE = "reference solution"
MSG_NO_GRADEBOOK = (
    "{out} holds no readable gradebook.json: grade the class first "
    "(python -m grader grade SUBMISSIONS --out {out})"
)
MSG_NO_CODE = (
    "{n} student(s) of {out} have no kept code ({names}): they were graded by an "
    "earlier version of the grader; grade again with --force to compare them"
)

#: every graded function's name (a call to one is never inlined: each is compared alone)
GRADED_NAMES = frozenset(q.name for q in QUESTIONS if q.kind == "function")
FUNCTION_QIDS = [q.id for q in QUESTIONS if q.kind == "function"]


@dataclass(frozen=True)
class Code:
    """One person's code for one graded function."""

    owner: str  #: the student's id, prefixed with the cohort for an earlier class
    cohort: str  #: "" for the class itself, the earlier OUT's name otherwise
    qid: str
    name: str
    source: str
    stub: bool = False


def load_class(out: str | Path, cohort: str = "") -> tuple[list[Code], list[str]]:
    """The kept code of every student of the graded class in ``out`` (of the questions
    its gradebook holds), and the students who have none (graded before it was kept)."""
    out = Path(out)
    try:
        book = json.loads((out / "gradebook.json").read_text(encoding="utf-8"))
        students = list(book["students"])
        graded = set(book.get("questions") or FUNCTION_QIDS)
    except (OSError, ValueError, KeyError, TypeError):
        raise NotGradedError(MSG_NO_GRADEBOOK.format(out=out)) from None
    codes: list[Code] = []
    missing: list[str] = []
    for student in students:
        kept = read_kept(out, str(student))
        if kept is None:
            missing.append(str(student))
            continue
        owner = f"{cohort}/{student}" if cohort else str(student)
        for qid in FUNCTION_QIDS:
            entry = kept.get(qid) if qid in graded else None
            if entry is not None:
                codes.append(
                    Code(owner, cohort, qid, entry["name"], entry["source"], entry["stub"])
                )
    return codes, missing


@cache
def reference_code() -> dict[str, Code]:
    """The hidden reference's kept code per function question."""
    from grader.authoring import samples

    out = {}
    for topic in TOPICS:
        for qid, entry in kept_code(samples.filled(topic), topic).items():
            out[qid] = Code(REFERENCE, "", qid, entry["name"], entry["source"])
    return out


@cache
def template_hashes(topic: str) -> frozenset[int]:
    """Every k-gram of the notebook as handed out: the stubs as extraction keeps them,
    and every code cell (the setup, the experiments, the self-checks)."""
    from grader.authoring import samples

    nb = samples.stub_notebook(topic)
    hashes: set[int] = set()
    for entry in kept_code(nb, topic).values():
        hashes |= set(kgram_hashes(tokens(entry["source"], entry["name"], GRADED_NAMES)))
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            text, skipped = strip_ipython(cell_source(cell))
            if not skipped:
                hashes |= set(kgram_hashes(module_tokens(text)))
    return frozenset(hashes)
