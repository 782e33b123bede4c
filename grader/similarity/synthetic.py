"""A synthetic graded class for the similarity benchmark (``bench --similarity``).

Every student's kept code is the reference's with a few random edits per function
(an operator changed, a statement dropped or repeated, a value wrapped in a call),
so the class spreads the way a real one does; one student in twenty copies another's
code.  Written as the grader writes a graded class (``gradebook.json`` and the kept
code in the state folder), so the benchmark times what ``similarity`` does.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np

from grader.engine.kept import FORMAT, code_path
from grader.engine.report.files import write_atomic
from grader.similarity.corpus import reference_code

OPS = [ast.Add, ast.Sub, ast.Mult, ast.Div]
COPY_RATE = 0.05


def _blocks(fn: ast.AST) -> list[list[ast.stmt]]:
    return [
        n.body
        for n in ast.walk(fn)
        if isinstance(getattr(n, "body", None), list) and n.body and isinstance(n.body[0], ast.stmt)
    ]


def _edit(tree: ast.Module, name: str, rng: np.random.Generator) -> None:
    fn = next(
        (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == name), None
    )
    if fn is None:
        return
    kind = int(rng.integers(4))
    if kind == 0:
        ops = [n for n in ast.walk(fn) if isinstance(n, ast.BinOp)]
        if ops:
            ops[int(rng.integers(len(ops)))].op = OPS[int(rng.integers(len(OPS)))]()
        return
    blocks = [b for b in _blocks(fn) if len(b) > 1]
    if kind in (1, 2) and blocks:
        block = blocks[int(rng.integers(len(blocks)))]
        i = int(rng.integers(len(block) - 1))
        if kind == 1:
            del block[i]
        else:
            block.insert(i, block[i])
        return
    names = [n for n in ast.walk(fn) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)]
    if names:
        target = names[int(rng.integers(len(names)))]
        target.id = f"float({target.id})"  # unparsed as a call, parsed back as one


def _student_code(rng: np.random.Generator) -> dict[str, dict]:
    functions = {}
    for qid, ref in reference_code().items():
        tree = ast.parse(ref.source)
        for _ in range(int(rng.integers(2, 6))):
            _edit(tree, ref.name, rng)
        functions[qid] = {"name": ref.name, "stub": False, "source": ast.unparse(tree) + "\n"}
    return functions


def write_synthetic_class(out: Path, students: int = 200, seed: int = 0) -> Path:
    """A graded class of ``students`` in ``out`` (gradebook and kept code only)."""
    rng = np.random.default_rng(seed)
    names = [f"s{i:03d}" for i in range(students)]
    kept: dict[str, dict] = {}
    for name in names:
        if kept and rng.random() < COPY_RATE:
            kept[name] = kept[names[int(rng.integers(len(kept)))]]
        else:
            kept[name] = _student_code(rng)
        data = {"format": FORMAT, "student": name, "functions": kept[name]}
        write_atomic(code_path(out, name), json.dumps(data))
    book = {"questions": {q: {} for q in reference_code()}, "students": {n: {} for n in names}}
    write_atomic(out / "gradebook.json", json.dumps(book))
    return out
