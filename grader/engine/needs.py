"""Which top-level statements the graded names need: a static dependency analysis.

Every top-level statement of a notebook binds some module-level names and reads
others.  :func:`names_of` finds both with :mod:`symtable` (so a function's local
variables, parameters and comprehension variables are not mistaken for globals;
names read inside function bodies, decorators, default arguments, class bodies
and lambdas are).  Writing into an object (``CACHE[k] = v``, ``solver.gamma =
0.9``, ``LN.append(x)``, ``SETTINGS.update(...)``, also inside a ``for``, ``while``,
``with`` block) counts as binding its root name, since it changes what that name holds;
an augmented assignment (``N_CALLS += 1``, ``global`` ones too) reads what it updates.

:func:`select` starts from the graded names (functions and answers) and keeps,
transitively, every statement that binds a name a kept statement reads, in
notebook order, as Jupyter would have run them.  What nothing graded needs
(experiments, plots, long loops) is left out.
"""

from __future__ import annotations

import ast
import symtable
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Names:
    """The module-level names one top-level statement binds and reads."""

    binds: frozenset[str]
    reads: frozenset[str]
    #: the names it only writes into (a method call, an item or attribute), among binds
    mutates: frozenset[str] = frozenset()


def _root(target: ast.expr) -> str | None:
    while isinstance(target, ast.Attribute | ast.Subscript | ast.Starred):
        target = target.value
    return target.id if isinstance(target, ast.Name) else None


def _targets(node: ast.stmt) -> list[ast.expr]:
    if isinstance(node, ast.Assign):
        targets = list(node.targets)
    elif isinstance(node, ast.AugAssign | ast.AnnAssign | ast.For | ast.AsyncFor):
        targets = [node.target]
    elif isinstance(node, ast.With | ast.AsyncWith):
        targets = [i.optional_vars for i in node.items if i.optional_vars is not None]
    else:
        return []
    flat: list[ast.expr] = []
    while targets:
        t = targets.pop()
        if isinstance(t, ast.Tuple | ast.List):
            targets += t.elts
        else:
            flat.append(t)
    return flat


def _statements(node: ast.stmt) -> Iterable[ast.stmt]:
    """``node`` and every statement nested in its blocks (``for``, ``while``, ``with``,
    ``if``, ``try``, ``match``), but not inside a function or class it defines."""
    todo = [node]
    while todo:
        st = todo.pop()
        yield st
        if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            continue
        for child in ast.iter_child_nodes(st):
            if isinstance(child, ast.stmt):
                todo.append(child)
            elif isinstance(child, ast.excepthandler | ast.match_case):
                todo += child.body


def _mutated(node: ast.stmt) -> set[str]:
    """Names whose object a top-level statement writes into: ``d[k] = v``, ``o.a = v``,
    a method called for its effect (``LN.append(x)``, ``SETTINGS.update(...)``), also
    inside the ``for``/``while``/``with``/``if``/``try`` blocks it opens; each changes
    what that name holds, so it runs wherever the name is needed, in notebook order."""
    out: set[str] = set()
    for st in _statements(node):
        for t in _targets(st):
            if isinstance(t, ast.Attribute | ast.Subscript) and (root := _root(t)) is not None:
                out.add(root)
        if (
            isinstance(st, ast.Expr)
            and isinstance(st.value, ast.Call)
            and isinstance(st.value.func, ast.Attribute)
            and (root := _root(st.value.func.value)) is not None
        ):
            out.add(root)
    return out


def _augmented(node: ast.stmt) -> set[str]:
    """Names an augmented assignment updates (``N_CALLS += 1``): it reads them too."""
    return {
        n.target.id
        for n in ast.walk(node)
        if isinstance(n, ast.AugAssign) and isinstance(n.target, ast.Name)
    }


def _walk(table: symtable.SymbolTable, binds: set[str], reads: set[str]) -> None:
    top = table.get_type() == "module"
    for sym in table.get_symbols():
        name = sym.get_name()
        if top:
            if sym.is_referenced():
                reads.add(name)
            if sym.is_assigned() or sym.is_imported() or sym.is_namespace():
                binds.add(name)
        else:
            if sym.is_global() and sym.is_referenced():
                reads.add(name)
            if sym.is_declared_global() and sym.is_assigned():
                binds.add(name)
    for child in table.get_children():
        _walk(child, binds, reads)


def names_of(node: ast.stmt, source: str) -> Names:
    """What ``node`` (whose own text is ``source``) binds and reads at module level."""
    binds: set[str] = set()
    reads: set[str] = set()
    try:
        table = symtable.symtable(source, "<cell>", "exec")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        # text and node disagree (should not happen): fall back to a plain walk
        for n in ast.walk(node):
            if isinstance(n, ast.Name):
                (binds if isinstance(n.ctx, ast.Store) else reads).add(n.id)
    else:
        _walk(table, binds, reads)
    mutates = _mutated(node)
    # ``N_CALLS += 1`` at module level, or after ``global N_CALLS`` in a function, reads
    # the module's N_CALLS (symtable counts it as assigned only); a local one is not a bind
    reads |= _augmented(node) & binds
    return Names(frozenset(binds | mutates), frozenset(reads), frozenset(mutates - binds))


def select(
    units: Sequence[Names], roots: Iterable[str], always: Iterable[int] = ()
) -> tuple[list[int], dict[str, set[int]]]:
    """The indices of the statements ``roots`` need (in order, ``always`` included), and
    for every root the statements it needs by itself (to explain a failure)."""
    binders: dict[str, list[int]] = {}
    for i, u in enumerate(units):
        for name in u.binds:
            binders.setdefault(name, []).append(i)

    def closure(start: Iterable[str], seed: Iterable[int] = ()) -> set[int]:
        kept: set[int] = set()
        todo = list(seed)
        seen: set[str] = set()
        for name in start:
            if name not in seen:
                seen.add(name)
                todo += binders.get(name, [])
        while todo:
            i = todo.pop()
            if i in kept:
                continue
            kept.add(i)
            for name in units[i].reads:
                if name not in seen:
                    seen.add(name)
                    todo += binders.get(name, [])
        return kept

    roots = list(roots)
    per_root = {r: closure([r]) for r in roots}
    always = set(always)
    kept = set().union(*per_root.values()) if per_root else set()
    kept |= closure((), always)
    return sorted(kept), per_root
