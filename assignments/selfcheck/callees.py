"""Which graded functions a student's function calls, read from its code.

A function's code object names every global it uses (``co_names``, nested
functions and lambdas included); those that are graded function questions, bound to
a function in the namespace the student's function actually sees
(``fn.__globals__``), are its graded callees; a helper of the same namespace that it
calls is read too (a ``_average_returns`` that calls ``discounted_returns``).  The
self-check runs their checks first, so that a caller is never blamed for a helper's
mistake.
"""

from __future__ import annotations

import types
from collections.abc import Iterator
from typing import Any

from assignments.questions import QUESTIONS, Question

__all__ = ["graded_callees"]

_BY_NAME: dict[str, Question] = {}
for _q in QUESTIONS:
    if _q.kind == "function":
        _BY_NAME.setdefault(_q.name, _q)


def _names(code: types.CodeType) -> Iterator[str]:
    yield from code.co_names
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _names(const)


def _used(code: types.CodeType, scope: dict) -> set[str]:
    """The globals ``code`` uses, through the helpers of the same namespace it calls
    (``_average_returns`` calling ``discounted_returns``), graded ones not entered."""
    used: set[str] = set()
    todo, seen = [code], set()
    while todo:
        current = todo.pop()
        if current in seen:
            continue
        seen.add(current)
        for name in _names(current):
            used.add(name)
            helper = scope.get(name)
            if (
                isinstance(helper, types.FunctionType)
                and helper.__globals__ is scope
                and name not in _BY_NAME
            ):
                todo.append(helper.__code__)
    return used


def graded_callees(fn: Any, question: Question) -> list[tuple[Question, Any]]:
    """``(question, function)`` for every graded function ``fn`` calls, in the order of
    the questions (``fn`` itself and names bound to no function left out)."""
    code = getattr(getattr(fn, "__wrapped__", fn), "__code__", None)
    scope = getattr(fn, "__globals__", None)
    if code is None or not isinstance(scope, dict):
        return []
    used = _used(code, scope)
    out = []
    for q in QUESTIONS:
        if q.kind != "function" or q.name not in used or q.id == question.id:
            continue
        if _BY_NAME.get(q.name) is not q:
            continue
        callee = scope.get(q.name)
        if callable(callee):
            out.append((q, callee))
    return out
