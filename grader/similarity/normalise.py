"""A graded function's kept code as a token sequence that disguises do not change.

The input is the text :mod:`grader.engine.kept` saved: the function and every
statement it needs.  The output is one token per syntax-tree node, in an order
that depends on the code's structure only (JPlag and Dolos tokenise the same way:
node kinds, no names, no values):

* identifiers the student chose (variables, parameters, helpers, classes) are
  all ``ID``, and every literal is ``CONST``: renaming and retyping numbers do not
  count; what names the student did not choose stay, because they say how the code
  works: a library's (``numpy.flatnonzero``, whatever the module was imported as),
  a built-in's (``len``), a method's (``.integers``), another graded function's;
* comments, formatting, docstrings, type hints, ``pass`` and ``print`` calls leave
  nothing;
* dead code is dropped: statements after a ``return``/``raise``/``break``/
  ``continue``, the branch an ``if`` on a constant never takes, assignments to names
  nothing reads (repeatedly, until none is left), functions nothing calls;
* ``x += y`` reads as ``x = x + y``;
* independent statements of a block are put in one canonical order (a statement
  that reads or writes what an earlier one writes, or reads what a later one
  writes, stays after it; the rest by their own tokens), so reordering them changes
  nothing;
* a helper the function calls (a function, a class, a lambda of the student's) is
  inlined where it is first used, so moving code into a helper is no disguise.

Tokens carry the line they come from, so that a match can be shown in the source.
"""

from __future__ import annotations

import ast
import builtins
from dataclasses import dataclass

from grader.similarity.dead_code import clean_block, prune, target_names
from grader.similarity.inline import expand_blocks
from grader.similarity.order import canonical_order

BUILTINS = frozenset(dir(builtins))
MAX_TOKENS = 20_000  #: a longer sequence is cut (nobody's graded function is that long)
MAX_INLINE_DEPTH = 8
SKIPPED_FIELDS = frozenset({"annotation", "returns", "type_comment", "type_params", "ctx"})


@dataclass(frozen=True)
class Token:
    text: str
    line: int


# ------------------------------------------------------------------------------ tokens
class _Tokens:
    """Emits the tokens of the graded function, inlining the student's own helpers."""

    def __init__(self, tree: ast.Module, graded: frozenset[str]) -> None:
        self.graded = graded
        self.modules: dict[str, str] = {}  # local alias -> what was imported
        self.defs: dict[str, ast.AST] = {}  # module-level name -> what binds it
        for st in tree.body:
            if isinstance(st, ast.Import):
                for a in st.names:
                    self.modules[a.asname or a.name.split(".")[0]] = (
                        a.name if a.asname else a.name.split(".")[0]
                    )
            elif isinstance(st, ast.ImportFrom):
                for a in st.names:
                    self.modules[a.asname or a.name] = f"{st.module or ''}.{a.name}"
            else:
                self._bind(st)
        self.own_attrs: set[str] = set()  # attributes and methods the student named
        for n in ast.walk(tree):
            if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
                self.own_attrs.add(n.attr)
            elif isinstance(n, ast.ClassDef):
                self.own_attrs.update(
                    f.name for f in n.body if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef)
                )
        self.module_names = frozenset(self.modules)
        self.out: list[Token] = []
        self.inlined: set[str] = set()
        self.stack: list[str] = []
        self.shapes: dict[int, str] = {}
        self.pruned: set[int] = set()

    def _bind(self, st: ast.stmt) -> None:
        if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            self.defs[st.name] = st
        elif isinstance(st, ast.Assign | ast.AnnAssign) and st.value is not None:
            targets = st.targets if isinstance(st, ast.Assign) else [st.target]
            for name in target_names(targets) or []:
                self.defs[name] = st.value
        elif isinstance(st, ast.If | ast.Try | ast.With):
            for field in ("body", "orelse", "finalbody"):
                for inner in getattr(st, field, None) or []:
                    self._bind(inner)
            for h in getattr(st, "handlers", []):
                for inner in h.body:
                    self._bind(inner)

    def emit(self, text: str, node: ast.AST | None) -> None:
        if len(self.out) < MAX_TOKENS:
            self.out.append(Token(text, getattr(node, "lineno", 0)))

    # a statement's own tokens, without inlining: the key of the canonical order
    def shape(self, node: ast.AST) -> str:
        if id(node) in self.shapes:
            return self.shapes[id(node)]
        saved, self.out = self.out, []
        saved_inlined = self.inlined
        self.inlined = set(self.defs)  # nothing inlined while measuring
        self.visit(node)
        text = " ".join(t.text for t in self.out)
        self.out, self.inlined = saved, saved_inlined
        self.shapes[id(node)] = text
        return text

    def block(self, body: list[ast.stmt]) -> None:
        for st in canonical_order(clean_block(body), self.shape, self.module_names):
            self.visit(st)
        self.emit("End", None)

    def inlinable(self, name: str) -> bool:
        return not (
            name in self.graded
            or name not in self.defs
            or name in self.inlined
            or len(self.stack) >= MAX_INLINE_DEPTH
        )

    def claim(self, name: str) -> bool:
        """May ``name`` be inlined here? If so it is, from now on, inlined."""
        if not self.inlinable(name):
            return False
        self.inlined.add(name)
        return True

    def inline(self, name: str, node: ast.AST) -> bool:
        """Emit the student's own ``name`` in place, the first time it is used."""
        if not self.inlinable(name):
            return False
        self.inlined.add(name)
        self.stack.append(name)
        self.emit("Inline", node)
        self.visit(self.defs[name])
        self.stack.pop()
        return True

    def visit(self, node: ast.AST) -> None:
        if len(self.out) >= MAX_TOKENS:
            return
        method = getattr(self, "visit_" + type(node).__name__, None)
        if method is not None:
            method(node)
            return
        self.emit(type(node).__name__, node)
        self.children(node)

    def children(self, node: ast.AST) -> None:
        for field, value in ast.iter_fields(node):
            if field in SKIPPED_FIELDS:
                continue
            if isinstance(value, list):
                if value and isinstance(value[0], ast.stmt):
                    self.block(value)
                else:
                    for v in value:
                        if isinstance(v, ast.AST):
                            self.visit(v)
            elif isinstance(value, ast.AST):
                self.visit(value)

    def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        if id(node) not in self.pruned:
            prune(node)
            self.pruned.add(id(node))
        self.emit("Def", node)
        for d in node.decorator_list:
            self.visit(d)
        self.visit(node.args)
        self.block(node.body)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self.emit("Class", node)
        for b in node.bases:
            self.visit(b)
        self.block(node.body)

    def visit_arg(self, node: ast.arg) -> None:
        self.emit("arg", node)

    def visit_keyword(self, node: ast.keyword) -> None:
        self.emit(f"kw={node.arg}", node)
        self.visit(node.value)

    def visit_Constant(self, node: ast.Constant) -> None:
        self.emit("CONST", node)

    def visit_Name(self, node: ast.Name) -> None:
        name = node.id
        if isinstance(node.ctx, ast.Load):
            if name in self.modules:
                self.emit(self.modules[name], node)
                return
            if name in self.graded:
                self.emit(f"graded:{name}", node)
                return
            if self.inline(name, node):
                return
            if name in BUILTINS and name not in self.defs:
                self.emit(name, node)
                return
        self.emit("ID", node)

    def visit_Attribute(self, node: ast.Attribute) -> None:
        base = node.value
        if isinstance(base, ast.Name) and base.id in self.modules and base.id not in self.defs:
            self.emit(f"{self.modules[base.id]}.{node.attr}", node)
            return
        self.emit("ID" if node.attr in self.own_attrs else f".{node.attr}", node)
        self.visit(base)

    def visit_AugAssign(self, node: ast.AugAssign) -> None:
        self.emit("Assign", node)
        self.visit(node.target)
        self.emit(f"BinOp:{type(node.op).__name__}", node)
        self.visit(node.target)
        self.visit(node.value)

    def visit_AnnAssign(self, node: ast.AnnAssign) -> None:
        if node.value is None:
            return
        self.emit("Assign", node)
        self.visit(node.target)
        self.visit(node.value)

    def visit_BinOp(self, node: ast.BinOp) -> None:
        self.emit(f"BinOp:{type(node.op).__name__}", node)
        self.visit(node.left)
        self.visit(node.right)

    def visit_Compare(self, node: ast.Compare) -> None:
        self.emit("Compare:" + ",".join(type(op).__name__ for op in node.ops), node)
        self.visit(node.left)
        for c in node.comparators:
            self.visit(c)


def _root(tree: ast.Module, name: str) -> ast.AST | None:
    """What binds the graded ``name`` last at module level (a def, or an assigned value)."""
    found: ast.AST | None = None
    todo = list(tree.body)
    while todo:
        st = todo.pop(0)
        if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            if st.name == name:
                found = st
        elif isinstance(st, ast.Assign | ast.AnnAssign) and st.value is not None:
            targets = st.targets if isinstance(st, ast.Assign) else [st.target]
            if name in (target_names(targets) or []):
                found = st.value
        elif isinstance(st, ast.If | ast.Try | ast.With):
            todo[:0] = [*st.body, *getattr(st, "orelse", []), *getattr(st, "finalbody", [])]
            for h in getattr(st, "handlers", []):
                todo[:0] = h.body
    return found


def tokens(source: str, name: str, graded: frozenset[str] = frozenset()) -> list[Token]:
    """The normalised tokens of the graded function ``name`` in ``source`` (its kept
    code); ``graded`` are the names of every graded function (never inlined: each is
    compared on its own).  Code that does not parse gives no tokens."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return []
    root = _root(tree, name)
    if root is None:
        return []
    t = _Tokens(tree, graded - {name})
    t.inlined.add(name)
    try:
        if isinstance(root, ast.FunctionDef | ast.AsyncFunctionDef):
            prune(root)
            expand_blocks(root, t.defs, t.claim)
            t.pruned.add(id(root))
        t.visit(root)
    except RecursionError:
        return []
    return t.out


def module_tokens(source: str) -> list[Token]:
    """Every top-level statement's tokens, without inlining (the released notebook's
    code, whose k-grams no student is credited or charged with)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return []
    t = _Tokens(tree, frozenset())
    t.inlined = set(t.defs)
    try:
        for st in tree.body:
            t.visit(st)
    except RecursionError:
        pass
    return t.out
