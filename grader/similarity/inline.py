"""The student's own helpers, inlined where they are called: splitting is no disguise.

As a compiler inlines: a statement that calls a helper function of the student's
(``best = _ties(Q)``) becomes the helper's statements, its parameters renamed to
the caller's arguments (or assigned from them), followed by the statement with the
call replaced by what the helper returns (``best = np.flatnonzero(Q == Q.max())``).
The result is an ordinary block, put in canonical order like any other, so code
moved into a helper reads as if it had stayed.  Each helper is inlined once, at its
first call; a later call reads as a plain call.
"""

from __future__ import annotations

import ast
import copy
from collections.abc import Callable

from grader.similarity.dead_code import clean_block, prune

MAX_DEPTH = 8


def _own_calls(st: ast.stmt) -> list[ast.Call]:
    """The calls of plain names in ``st``'s own expressions (not in the blocks it holds)."""
    roots: list[ast.AST] = []
    for _field, value in ast.iter_fields(st):
        if isinstance(value, ast.expr):
            roots.append(value)
        elif isinstance(value, list):
            roots += [v for v in value if isinstance(v, ast.expr | ast.withitem)]
    return [
        n
        for r in roots
        for n in ast.walk(r)
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
    ]


class _Rename(ast.NodeTransformer):
    def __init__(self, names: dict[str, str]) -> None:
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in self.names:
            return ast.copy_location(ast.Name(self.names[node.id], node.ctx), node)
        return node


class _Replace(ast.NodeTransformer):
    def __init__(self, by: dict[int, ast.expr]) -> None:
        self.by = by

    def visit_Call(self, node: ast.Call) -> ast.AST:
        if id(node) in self.by:
            return self.by[id(node)]
        self.generic_visit(node)
        return node


def _params(fn: ast.FunctionDef) -> list[str]:
    a = fn.args
    return [p.arg for p in a.posonlyargs + a.args]


def expand(
    st: ast.stmt, helpers: dict[str, ast.AST], may_inline: Callable[[str], bool], depth: int = 0
) -> list[ast.stmt]:
    """``st`` as the statements it stands for, its calls of ``helpers`` (name ->
    their ``def``) inlined where ``may_inline(name)`` agrees (it records the use)."""
    if depth >= MAX_DEPTH:
        return [st]
    before: list[ast.stmt] = []
    replace: dict[int, ast.expr] = {}
    for call in _own_calls(st):
        helper = helpers.get(call.func.id)
        if not isinstance(helper, ast.FunctionDef) or not may_inline(call.func.id):
            continue
        fn = copy.deepcopy(helper)
        prune(fn)
        names: dict[str, str] = {}
        for param, arg in zip(_params(fn), call.args, strict=False):
            if isinstance(arg, ast.Name):
                names[param] = arg.id
            else:
                before.append(
                    ast.copy_location(ast.Assign([ast.Name(param, ast.Store())], arg), arg)
                )
        body = [_Rename(names).visit(s) for s in clean_block(fn.body)]
        last = body.pop() if body and isinstance(body[-1], ast.Return) else None
        for inner in body:
            before += expand(inner, helpers, may_inline, depth + 1)
        value = last.value if last is not None and last.value is not None else None
        replace[id(call)] = value or ast.copy_location(ast.Constant(None), call)
    if not replace:
        return before + [st]
    return before + [_Replace(replace).visit(st)]


def expand_blocks(
    node: ast.AST, helpers: dict[str, ast.AST], may_inline: Callable[[str], bool]
) -> None:
    """Inline, in place, the helper calls of every block of ``node`` (a function), in
    the order the code reads."""
    owners = [(node, f) for f in ("body", "orelse", "finalbody")]
    owners += [(h, "body") for h in getattr(node, "handlers", [])]
    owners += [(c, "body") for c in getattr(node, "cases", [])]
    for owner, field in owners:
        body = getattr(owner, field, None)
        if not (isinstance(body, list) and body and isinstance(body[0], ast.stmt)):
            continue
        new = [x for st in clean_block(body) for x in expand(st, helpers, may_inline)]
        setattr(owner, field, new)
        for st in new:
            expand_blocks(st, helpers, may_inline)
