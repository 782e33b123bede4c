"""Which graded callees that run beside their callers are the graded ones.

A caller passes for its callee's mistake (:mod:`grader.engine.judge.specs.callees`)
only when the callee that ran in the caller's worker is the function graded in the
callee's own question.  Inside one notebook it always is (one namespace, the
definition that runs is the one graded).  A callee of an earlier notebook that this
one defines itself (``epsilon_greedy``, pasted into 05 as the notebook asks) is the
graded one only when it is the same code: compared as syntax trees, without
docstring, comments or layout, never by cell position.  A paste that differs, or a
callee whose own notebook has no graded definition, is the caller's notebook's code,
and its mistakes cost points in the caller.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping

from assignments.questions import get_question
from grader.engine.extract import Extraction, extract
from grader.engine.intake import TopicNotebook
from grader.engine.judge.specs import callees


def _normalised_def(ext: Extraction, name: str) -> str | None:
    """The function ``name`` as the notebook defines it (the definition that runs),
    as its syntax tree without docstring, comments or layout; None if it has none."""
    info = ext.functions.get(name)
    if info is None or info.is_stub:
        return None
    for st in ext.statements:
        if (st["cell"], st["lineno"]) != (info.cell, info.lineno):
            continue
        try:
            tree = ast.parse(st["source"])
        except SyntaxError:
            return None
        for node in tree.body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name == name:
                body = node.body
                if (
                    body
                    and isinstance(body[0], ast.Expr)
                    and isinstance(body[0].value, ast.Constant)
                ):
                    node.body = body[1:] or [ast.Pass()]
                return ast.dump(node, include_attributes=False)
    return None


def not_graded_here(
    ext: Extraction, topic: str, others: Mapping[str, TopicNotebook] | None
) -> set[str]:
    """The graded callees of an earlier notebook this notebook defines itself (a paste)
    otherwise than the one graded there (compared as code, not by position): the
    function that runs beside its callers is then not the graded one, so its mistakes
    count in the callers (:func:`callees.not_graded_here`).  A paste of the graded
    function, or none (the graded one is lent: :func:`borrow`), is the graded one."""
    out = set()
    for link in callees.LINKS:
        callee = get_question(link.callee)
        if callee.topic == topic or get_question(link.caller).topic != topic:
            continue
        here = _normalised_def(ext, callee.name)
        if here is None:
            continue  # not defined here: the graded one is lent
        tnb = (others or {}).get(callee.topic)
        graded = None
        if tnb is not None and tnb.nb is not None:
            graded = _normalised_def(extract(tnb.nb, [callee.name]), callee.name)
        if graded != here:
            out.add(callee.name)
    return out
