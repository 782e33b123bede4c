"""Dead code, dropped before comparing: what a copier adds costs the copy nothing.

Dropped: noise (``pass``, docstrings and other bare constants, ``print`` calls),
statements after a ``return``/``raise``/``break``/``continue`` in the same block,
the branch an ``if`` on a constant never takes, ``while False``, and, until none is
left, assignments to names nothing in the function reads (a nested function
nobody calls included).
"""

from __future__ import annotations

import ast

#: expression statements that are never part of how a function works
NOISE_CALLS = frozenset({"print", "display", "breakpoint"})
TERMINAL = (ast.Return, ast.Raise, ast.Break, ast.Continue)


def _loaded(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}


def target_names(targets: list[ast.expr]) -> list[str] | None:
    """The plain names assigned to, or None when something else is (``d[k] = v``)."""
    names: list[str] = []
    todo = list(targets)
    while todo:
        t = todo.pop()
        if isinstance(t, ast.Tuple | ast.List):
            todo += t.elts
        elif isinstance(t, ast.Starred):
            todo.append(t.value)
        elif isinstance(t, ast.Name):
            names.append(t.id)
        else:
            return None
    return names


def _assigned(st: ast.stmt) -> list[str] | None:
    if isinstance(st, ast.Assign):
        return target_names(st.targets)
    if isinstance(st, ast.AugAssign | ast.AnnAssign):
        return target_names([st.target])
    if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return [st.name]
    return None


def _is_noise(st: ast.stmt) -> bool:
    if isinstance(st, ast.Pass):
        return True
    if isinstance(st, ast.Expr):
        v = st.value
        if isinstance(v, ast.Constant):
            return True  # docstrings, ``...``
        if isinstance(v, ast.Call) and isinstance(v.func, ast.Name):
            return v.func.id in NOISE_CALLS
    return False


def _constant_test(test: ast.expr) -> bool | None:
    if isinstance(test, ast.Constant):
        return bool(test.value)
    if isinstance(test, ast.UnaryOp) and isinstance(test.op, ast.Not):
        inner = _constant_test(test.operand)
        return None if inner is None else not inner
    return None


def clean_block(body: list[ast.stmt]) -> list[ast.stmt]:
    """A block without noise, unreachable statements and branches never taken."""
    out: list[ast.stmt] = []
    for st in body:
        if _is_noise(st):
            continue
        if isinstance(st, ast.If) and (taken := _constant_test(st.test)) is not None:
            out += clean_block(st.body if taken else st.orelse)
        elif isinstance(st, ast.While) and _constant_test(st.test) is False:
            out += clean_block(st.orelse)
        else:
            out.append(st)
        if out and isinstance(out[-1], TERMINAL):
            break
    return out


def _prune_blocks(node: ast.AST, reads: set[str]) -> bool:
    changed = False
    bodies = [(node, f) for f in ("body", "orelse", "finalbody")]
    bodies += [(h, "body") for h in getattr(node, "handlers", [])]
    bodies += [(c, "body") for c in getattr(node, "cases", [])]
    for owner, field in bodies:
        body = getattr(owner, field, None)
        if not (isinstance(body, list) and body and isinstance(body[0], ast.stmt)):
            continue
        new = [st for st in clean_block(body) if not ((n := _assigned(st)) and not set(n) & reads)]
        if len(new) != len(body):
            changed = True
            setattr(owner, field, new)
        for st in new:
            if not isinstance(st, ast.ClassDef):
                changed |= _prune_blocks(st, reads)
    return changed


def prune(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
    """Drop, in place and until none is left, the dead code of a function: noise,
    unreachable statements, branches never taken, assignments to names (and nested
    functions) nothing in the function reads."""
    while _prune_blocks(fn, _loaded(fn)):
        pass
