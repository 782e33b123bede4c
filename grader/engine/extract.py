"""Turn a notebook into the code its answers need, without running anything.

Every code cell is read in notebook order, wherever the student put their work.
Each cell is read as IPython reads it (:func:`grader.engine.cells.strip_ipython`:
``%magic``, ``!shell``, ``x = !ls``, ``obj?`` become the ``get_ipython()`` calls
IPython makes, inert in the worker), then parsed with :mod:`ast` and split into
top-level statements.  What is kept is decided by need (:mod:`grader.engine.needs`):
every statement that binds a name a graded function or answer reads, or writes into
it (``LN.append(...)``, ``SETTINGS.update(...)``, a ``for`` loop filling a table),
transitively (through helpers, classes, decorators, default arguments), whatever its
form (assignments of any shape, ``try``/``with``/``if`` blocks), in notebook order;
and every import.  A graded name bound by assignment (a lambda, a
``functools.partial``, an alias) is a graded function.

Experiment and plot cells are therefore never run, so a slow demo cell costs
nothing; each statement left out that binds a name is kept in
:attr:`Extraction.left_out`, and named in a question's message only when that
question failed on one of its names (a NameError), so a correct student reads no
list of their own experiments and a NameError is never a mystery.
A cell with a syntax error is split into its top-level blocks and the blocks
that parse are still kept; the rest is reported in the notes too.

The grader also learns here, statically, which graded functions are stubs
(a body of only a docstring, ``pass``, ``...`` or ``raise NotImplementedError``):
those are "not attempted" and never run.
"""

from __future__ import annotations

import ast
import difflib
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from grader.engine import made_once
from grader.engine.cells import (
    NOTE_MAGIC_CELL,
    NOTE_SYNTAX,
    cell_source,
    parse_cell,
    segment,
    strip_ipython,
)
from grader.engine.needs import Names, names_of, select

__all__ = [
    "MSG_LEFT_OUT",
    "NOTE_MAGIC_CELL",
    "NOTE_SYNTAX",
    "Extraction",
    "LeftOut",
    "extract",
    "strip_ipython",
]

CONSTANT_NAME = re.compile(r"^[A-Z][A-Z0-9_]*$")
#: said in a question's message when it failed on a name only a left-out statement binds
MSG_LEFT_OUT = (
    "; {name!r} is bound only by `{code}` in cell {cell}, line {lineno}, which the grader "
    "does not run (no graded function needs it as written): move what your function "
    "needs into the function or into a cell of its own"
)
NOT_RUN_WIDTH = 60


class NotStatic(Exception):
    """An answer expression that needs running to know its value."""


@dataclass(frozen=True)
class FunctionInfo:
    name: str
    cell: int
    lineno: int
    is_stub: bool
    params: tuple[str, ...]
    calls: frozenset[str] = frozenset()  #: names the body calls (to explain knock-on failures)


@dataclass(frozen=True)
class AnswerInfo:
    name: str
    cell: int
    lineno: int
    expression: str
    static: bool
    value: Any = None  #: the value when ``static``


@dataclass(frozen=True)
class LeftOut:
    """A top-level statement not run because no graded function needs it."""

    cell: int
    lineno: int
    code: str  #: its first line, shortened
    names: frozenset[str]


@dataclass
class Extraction:
    """What one notebook contributes: statements to run and what they define."""

    statements: list[dict] = field(default_factory=list)
    functions: dict[str, FunctionInfo] = field(default_factory=dict)
    answers: dict[str, AnswerInfo] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: for every graded name, the positions in :attr:`statements` it needs
    needs: dict[str, list[int]] = field(default_factory=dict)
    #: every module-level name the kept statements read
    reads: set[str] = field(default_factory=set)
    #: the statements left out that bind a name: named only where a graded function
    #: failed on one of those names (:func:`grader.engine.notebook.explain_left_out`)
    left_out: list[LeftOut] = field(default_factory=list)

    def suggest(self, name: str) -> str:
        """``" Did you mean 'x'?"`` among the functions the notebook defines."""
        close = difflib.get_close_matches(name, list(self.functions), n=1, cutoff=0.6)
        return f" Did you mean {close[0]!r}?" if close else ""


def _is_stub(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    body = list(node.body)
    if (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and (isinstance(body[0].value.value, str))
    ):
        body = body[1:]
    for st in body:
        if isinstance(st, ast.Pass):
            continue
        if (
            isinstance(st, ast.Expr)
            and isinstance(st.value, ast.Constant)
            and (st.value.value is Ellipsis or isinstance(st.value.value, str))
        ):
            continue
        if isinstance(st, ast.Raise) and st.exc is not None:
            exc = st.exc.func if isinstance(st.exc, ast.Call) else st.exc
            if isinstance(exc, ast.Name) and exc.id == "NotImplementedError":
                continue
        return False
    return True


def _kept(node: ast.stmt) -> str | None:
    """The kind of a top-level statement worth keeping, or None."""
    if isinstance(node, ast.Import | ast.ImportFrom):
        return "import"
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
        return "def"
    if isinstance(node, ast.ClassDef):
        return "class"
    if (
        isinstance(node, ast.Assign)
        and node.targets
        and all(isinstance(t, ast.Name) and CONSTANT_NAME.match(t.id) for t in node.targets)
    ):
        return "assign"
    if (
        isinstance(node, ast.AnnAssign)
        and isinstance(node.target, ast.Name)
        and (CONSTANT_NAME.match(node.target.id) and node.value is not None)
    ):
        return "assign"
    if (
        isinstance(node, ast.Try)
        and node.body
        and all(isinstance(n, ast.Import | ast.ImportFrom) for n in node.body)
    ):
        return "import"
    return None


_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.FloorDiv: lambda a, b: a // b,
    ast.Mod: lambda a, b: a % b,
}


def static_value(node: ast.expr) -> Any:
    """The value of a literal or plain arithmetic expression; raises :class:`NotStatic`."""
    if isinstance(node, ast.Constant) and (
        node.value is None or isinstance(node.value, int | float | str | bool)
    ):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        v = static_value(node.operand)
        if isinstance(v, int | float) and not isinstance(v, bool):
            return -v if isinstance(node.op, ast.USub) else +v
    if isinstance(node, ast.BinOp):
        a, b = static_value(node.left), static_value(node.right)
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in (a, b)):
            try:
                if isinstance(node.op, ast.Pow):
                    if abs(b) <= 64 and abs(a) <= 1e6:
                        return a**b
                elif type(node.op) in _BINOPS:
                    return _BINOPS[type(node.op)](a, b)
            except (ZeroDivisionError, OverflowError):
                pass
    if isinstance(node, ast.Tuple | ast.List):
        try:
            return ast.literal_eval(node)
        except ValueError:
            pass
    raise NotStatic


def _params(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) -> tuple[str, ...]:
    a = node.args
    return tuple(x.arg for x in a.posonlyargs + a.args + a.kwonlyargs)


def _called(node: ast.AST) -> frozenset[str]:
    return frozenset(
        n.func.id
        for n in ast.walk(node)
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
    )


def _nested_defs(node: ast.stmt) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    """Functions defined inside a top-level ``if``/``try``/``with`` block (any depth)."""
    out: list[ast.FunctionDef | ast.AsyncFunctionDef] = []
    bodies = [getattr(node, f, None) or [] for f in ("body", "orelse", "finalbody")] + [
        h.body for h in getattr(node, "handlers", [])
    ]
    for body in bodies:
        for st in body:
            if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef):
                out.append(st)
            elif isinstance(st, ast.If | ast.Try | ast.With):
                out += _nested_defs(st)
    return out


def _first_line(text: str) -> str:
    lines = text.strip().split("\n")
    line = lines[0].strip()
    if len(line) > NOT_RUN_WIDTH or len(lines) > 1:
        line = line[: NOT_RUN_WIDTH - 3].rstrip() + " ..."
    return line


def extract(nb: Any, graded: Iterable[str] | None = None) -> Extraction:
    """The :class:`Extraction` of a notebook (a dict or an ``nbformat`` node).

    ``graded`` are the names the questions read (functions and answers); the
    statements they need are kept (:mod:`grader.engine.needs`), with every import.
    Without ``graded``, every function, class and ALL_CAPS name counts as graded.
    Made once for the same cells and names (:mod:`.made_once`); shared, never changed."""
    return made_once.extraction(_extract, nb, None if graded is None else list(graded))


def _extract(nb: Any, graded: list[str] | None) -> Extraction:
    result = Extraction()
    found: list[tuple[ast.stmt, str, int, int, Names]] = []
    cells = nb.get("cells", []) if isinstance(nb, dict) else []
    for index, cell in enumerate(cells if isinstance(cells, list) else [], start=1):
        if not isinstance(cell, dict) or cell.get("cell_type") != "code":
            continue
        source, skipped = strip_ipython(cell_source(cell))
        if skipped:
            result.notes.append(NOTE_MAGIC_CELL.format(cell=index, magic=skipped))
            continue
        if not source.strip():
            continue
        for node, lines, offset in parse_cell(source, index, result.notes):
            text, first = segment(node, lines)
            found.append((node, text, index, first + offset, names_of(node, text)))
    # a method called on a module (``np.random.seed(0)``, ``plt.plot(...)``) is not
    # a write into a name of the student's: it does not make the statement needed
    imported = {n for node, _, _, _, names in found if _kept(node) == "import" for n in names.binds}
    found = [
        (node, text, index, lineno, _without_modules(names, imported))
        for node, text, index, lineno, names in found
    ]
    found = _calls_bind_globals(found)
    if graded is None:
        roots = {
            n
            for node, _, _, _, names in found
            if _kept(node) in ("def", "class", "assign")
            for n in names.binds
        }
    else:
        roots = set(graded)
    always = [i for i, (node, *_rest) in enumerate(found) if _kept(node) == "import"]
    kept, per_root = select([f[4] for f in found], roots, always)
    kept_set = set(kept)
    for i, (node, text, index, lineno, names) in enumerate(found):
        if i not in kept_set:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                _describe(node, index, lineno, names, roots, result)  # for "did you mean"
            if names.binds and not isinstance(node, ast.Import | ast.ImportFrom):
                result.left_out.append(LeftOut(index, lineno, _first_line(text), names.binds))
            continue
        result.statements.append(
            {
                "cell": index,
                "lineno": lineno,
                "source": text,
                "kind": _kept(node) or "statement",
                "names": sorted(names.binds),
            }
        )
        result.reads |= names.reads
        _describe(node, index, lineno, names, roots, result)
    positions = {i: k for k, i in enumerate(kept)}
    result.needs = {r: sorted(positions[i] for i in idx) for r, idx in per_root.items()}
    return result


def _calls_bind_globals(found: list) -> list:
    """A top-level call of a function that assigns ``global`` names (``setup()``, whose
    body says ``global TABLE; TABLE = ...``) binds those names, as running it does."""
    writes: dict[str, frozenset[str]] = {}
    for node, _, _, _, names in found:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            writes[node.name] = names.binds - {node.name}
    if not any(writes.values()):
        return found
    out = []
    for node, text, index, lineno, names in found:
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            extra = frozenset().union(*(writes.get(c, frozenset()) for c in _called(node)))
            if extra - names.binds:
                names = Names(names.binds | extra, names.reads, names.mutates | extra)
        out.append((node, text, index, lineno, names))
    return out


def _without_modules(names: Names, imported: set[str]) -> Names:
    dropped = names.mutates & imported
    if not dropped:
        return names
    return Names(names.binds - dropped, names.reads, names.mutates - dropped)


def _describe(
    node: ast.stmt, index: int, lineno: int, names: Names, roots: set[str], result: Extraction
) -> None:
    """Record the functions and answers a kept statement defines."""
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
        result.functions[node.name] = FunctionInfo(
            node.name, index, lineno, _is_stub(node), _params(node), _called(node)
        )
        return
    if isinstance(node, ast.If | ast.Try | ast.With):
        for d in _nested_defs(node):
            if d.name in roots:
                result.functions[d.name] = FunctionInfo(
                    d.name,
                    index,
                    d.lineno + lineno - node.lineno,
                    _is_stub(d),
                    _params(d),
                    _called(d),
                )
        return
    if not isinstance(node, ast.Assign | ast.AnnAssign) or node.value is None:
        return
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    value_node = node.value
    for t in targets:
        if not isinstance(t, ast.Name):
            continue
        if CONSTANT_NAME.match(t.id):
            try:
                value, static = static_value(value_node), True
            except (NotStatic, RecursionError):
                value, static = None, False
            try:
                expression = ast.unparse(value_node)[:200]
            except RecursionError:
                expression = "..."
            result.answers[t.id] = AnswerInfo(t.id, index, lineno, expression, static, value)
        elif t.id in roots or isinstance(value_node, ast.Lambda):
            # a graded function bound by assignment: a lambda, a partial, an alias
            params = _params(value_node) if isinstance(value_node, ast.Lambda) else ()
            result.functions[t.id] = FunctionInfo(
                t.id, index, lineno, False, params, _called(value_node) | names.reads
            )
