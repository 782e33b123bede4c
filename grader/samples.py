"""Notebooks to grade without students: the reference, the stubs, and variations.

``validate``, ``demo``, ``bench`` and the tests all need "this topic's student
notebook with these functions filled in".  The notebooks are the real ones in
``notebooks/`` when they exist; otherwise :func:`skeleton` builds a minimal one
of the same shape (one answer cell per question, holding the stub or the
``ANSWER_X = None`` line), so the grader can be exercised before the notebooks
are written.  :func:`filled` writes sources into a notebook with
:mod:`grader.fill`: the reference's by default, any function overridden.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from pathlib import Path

import nbformat

from assignments.questions import NOTEBOOKS, questions_for
from grader.answers import reference_answers
from grader.fill import ANSWER_TAG, fill_notebook, is_answer_cell, reference_sources

REPO = Path(__file__).resolve().parent.parent


def notebook_path(topic: str) -> Path:
    return REPO / "notebooks" / NOTEBOOKS[topic]


def _stub(topic: str, name: str, qid: str) -> str:
    fn = getattr(importlib.import_module(f"solutions.{topic}"), name)
    sig = inspect.signature(fn)
    params = [
        p
        for p in sig.parameters.values()
        if not (p.kind == p.KEYWORD_ONLY and p.name == "tol" and name != "q_value_iteration")
    ]
    sig = sig.replace(parameters=params, return_annotation=inspect.Signature.empty)
    doc = (inspect.getdoc(fn) or "").split("\n\n")[0].replace('"""', "'")
    return (
        f'def {name}{sig}:\n    """{doc}"""\n'
        f'    raise NotImplementedError("{qid}: implement {name}")\n'
    )


def skeleton(topic: str) -> nbformat.NotebookNode:
    """A minimal student notebook: every graded function a stub, every answer None."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["rlcourse"] = {"topic": topic, "version": "skeleton"}
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.cells.append(nbformat.v4.new_markdown_cell(f"# {topic.replace('_', ' ').title()}"))
    nb.cells.append(
        nbformat.v4.new_code_cell(
            "import numpy as np\nimport gymnasium as gym\n\nimport assignments"
        )
    )
    for q in questions_for(topic):
        source = _stub(topic, q.name, q.id) if q.kind == "function" else f"{q.name} = None\n"
        cell = nbformat.v4.new_code_cell(source)
        cell.metadata["tags"] = [ANSWER_TAG]
        nb.cells.append(cell)
        nb.cells.append(nbformat.v4.new_code_cell(f"# try it out\n# {q.summary}"))
    return nb


def stub_notebook(topic: str) -> nbformat.NotebookNode:
    """The notebook as students receive it (the real one if it exists)."""
    path = notebook_path(topic)
    if path.is_file():
        return nbformat.read(path, as_version=4)
    return skeleton(topic)


def filled(
    topic: str,
    overrides: Mapping[str, str] | None = None,
    answers: Mapping[str, object] | None = None,
    base: nbformat.NotebookNode | None = None,
    extra_prelude: str = "",
) -> nbformat.NotebookNode:
    """The topic's notebook with the reference written in, ``overrides`` replacing
    functions (name -> full source) and ``answers`` replacing numbers (name -> value);
    ``extra_prelude`` goes before the reference's imports (imports the overrides need)."""
    nb = base if base is not None else stub_notebook(topic)
    sources, prelude = reference_sources(topic)
    if extra_prelude:
        prelude = extra_prelude.rstrip("\n") + "\n" + prelude
    sources = {**sources, **{k: v.strip("\n") + "\n" for k, v in (overrides or {}).items()}}
    present: set[str] = set()
    for cell in nb.cells:
        if is_answer_cell(cell):
            for line in cell.source.splitlines():
                if line.startswith("def "):
                    present.add(line[4:].split("(")[0].strip())
    extra = [src for name, src in sources.items() if name not in present]
    if extra:
        prelude = prelude + "\n\n\n" + "\n\n".join(s.rstrip("\n") for s in extra)
    values = {qid.split(".", 1)[1]: v for qid, v in reference_answers(topic).items()}
    values.update(answers or {})
    return fill_notebook(nb, sources, answers=values, prelude=prelude)


def write(nb: nbformat.NotebookNode, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(path))
    return path
