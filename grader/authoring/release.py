"""The student bundle (``python -m grader release --out DIR``): what a teacher hands out.

The bundle holds exactly

* ``notebooks/`` -- the six notebooks, freshly built from their sources, without outputs;
* ``assignments/`` -- the student package (environments, plotting, self-checks);
* ``pyproject.toml`` and ``requirements.txt`` -- ``python -m pip install .`` installs it;
* ``README.md`` -- how to start.

It never holds ``solutions/``, ``grader/`` (the hidden cases live there) or the notebook
sources.  Before finishing, :func:`audit_bundle` checks the written tree: only the
allowed paths, no import of ``solutions`` or ``grader``, and no function whose body is
the reference's (compared as syntax trees, so reformatting does not hide a copy).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import json
import shutil
import textwrap
import tomllib
from collections.abc import Iterator
from pathlib import Path

import nbformat

from assignments.questions import NOTEBOOKS
from grader.authoring.notebooks import build_notebook

__all__ = ["ALLOWED_TOP_LEVEL", "audit_bundle", "main", "release"]

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "assignments"
ALLOWED_TOP_LEVEL = {"notebooks", PACKAGE, "pyproject.toml", "requirements.txt", "README.md"}
FORBIDDEN_MODULES = ("solutions", "grader")
REFERENCE_TOPICS = tuple(NOTEBOOKS)

DEPENDENCIES = [
    "numpy>=1.26",
    "gymnasium>=1.0,<2",
    "matplotlib>=3.8",
    "ipykernel>=6.25",
]

PYPROJECT = """\
[build-system]
requires = ["setuptools>=68"]
build-backend = "setuptools.build_meta"

[project]
name = "rlcourse-assignments"
version = "{version}"
description = "Notebooks and helpers of the introductory reinforcement-learning assignments"
readme = "README.md"
requires-python = ">=3.11"
dependencies = [
{dependencies}
]

[project.optional-dependencies]
jupyter = ["jupyterlab>=4"]

[tool.setuptools.packages.find]
include = ["assignments*"]

[tool.setuptools.package-data]
"assignments.selfcheck" = ["*.json"]
"""

README = """\
# Reinforcement learning: the assignments

Six notebooks, one per topic of the lecture:

{notebooks}

## Install

With Python 3.11 or newer, in this folder:

    python -m venv .venv
    . .venv/bin/activate            # Windows: .venv\\Scripts\\activate
    python -m pip install ".[jupyter]"
    jupyter lab notebooks/

(`python -m pip install .` alone installs the package and its dependencies without
JupyterLab, if you already have Jupyter; `requirements.txt` lists the same dependencies.)

## Work

Write your code in the cells tagged *answer*: replace each `raise NotImplementedError(...)`
with your implementation, and each `ANSWER_... = None` with your number. Leave the other
cells as they are; you may add your own cells anywhere. After every function a
`check("...")` cell runs the public self-checks and explains what differs; the grader runs
more cases, with the time limits stated in each notebook. A number you work out by hand
(`ANSWER_... = ...`) is checked against a salted hash of every value the grader accepts
(within 0.005), so the self-check says whether it is right without storing it. Each
function is graded on its own: a mistake in one costs points only there, never in a
function that calls it. Use only
the random generator you are given (`rng`, or `make_rng(seed)`), never `np.random.*`
directly.

Every experiment cell ends with a sanity line: `ok: ...` when the result looks like a
correct implementation's, `CHECK: ...` and what to look at when it does not. The worked
answers to the "think about it" questions are folded under each question; open them
after you have thought about it.

## Submit

Hand in the six `.ipynb` files (renaming them is fine).
"""


# ---------------------------------------------------------------------------- writing
def _copy_package(out: Path) -> None:
    source = ROOT / PACKAGE
    shutil.copytree(
        source,
        out / PACKAGE,
        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"),
    )


def _clean(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    return nb


def _version() -> str:
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]["version"]


def release(out: Path | str, *, force: bool = False) -> Path:
    """Write the bundle to ``out`` (a new directory) and audit it; returns ``out``.

    Raises:
        FileExistsError: if ``out`` exists and ``force`` is not set.
        RuntimeError: if the audit finds anything that must not ship.
    """
    out = Path(out)
    if out.exists():
        if not force:
            raise FileExistsError(f"{out} exists; choose another directory or pass --force")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    (out / "notebooks").mkdir()
    for topic, filename in NOTEBOOKS.items():
        nbformat.write(_clean(build_notebook(topic)), out / "notebooks" / filename)
    _copy_package(out)
    deps = "\n".join(f'    "{d}",' for d in DEPENDENCIES)
    (out / "pyproject.toml").write_text(
        PYPROJECT.format(version=_version(), dependencies=deps), encoding="utf-8"
    )
    (out / "requirements.txt").write_text("\n".join(DEPENDENCIES) + "\n", encoding="utf-8")
    listing = "\n".join(f"* `notebooks/{name}`" for name in NOTEBOOKS.values())
    (out / "README.md").write_text(README.format(notebooks=listing), encoding="utf-8")
    problems = audit_bundle(out)
    if problems:
        raise RuntimeError("the bundle must not ship:\n  " + "\n  ".join(problems))
    return out


# ---------------------------------------------------------------------------- auditing
def _body_fingerprint(node: ast.FunctionDef) -> str:
    body = node.body
    if (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(getattr(body[0], "value", None), ast.Constant)
    ):
        body = body[1:]  # the docstring
    return ast.dump(ast.Module(body=body, type_ignores=[]), annotate_fields=False)


def reference_fingerprints() -> dict[str, str]:
    """Fingerprint of the body of every reference function -> ``solutions.<topic>.<name>``."""
    prints = {}
    for topic in REFERENCE_TOPICS:
        module = importlib.import_module(f"solutions.{topic}")
        for node in ast.parse(inspect.getsource(module)).body:
            if isinstance(node, ast.FunctionDef):
                prints[_body_fingerprint(node)] = f"solutions.{topic}.{node.name}"
    return prints


def _python_sources(out: Path) -> Iterator[tuple[str, str]]:
    """``(where, source)`` of every Python file and notebook code cell in the bundle."""
    for path in sorted(out.rglob("*.py")):
        yield str(path.relative_to(out)), path.read_text(encoding="utf-8")
    for path in sorted(out.rglob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for i, cell in enumerate(nb.cells):
            if cell.cell_type == "code":
                yield f"{path.relative_to(out)} cell {i}", cell.source


def audit_bundle(out: Path | str) -> list[str]:
    """Everything in ``out`` that must not ship (an empty list when the bundle is clean)."""
    out = Path(out)
    problems = []
    for path in sorted(out.iterdir()):
        if path.name not in ALLOWED_TOP_LEVEL:
            problems.append(f"{path.name}: not part of the bundle")
    for path in sorted(out.rglob("*")):
        parts = path.relative_to(out).parts
        if any(part in FORBIDDEN_MODULES or part.startswith(FORBIDDEN_MODULES) for part in parts):
            problems.append(f"{path.relative_to(out)}: reference or grader file")
    fingerprints = reference_fingerprints()
    for where, source in _python_sources(out):
        try:
            tree = ast.parse(textwrap.dedent(source))
        except SyntaxError:
            continue  # notebook cells with IPython syntax; the stubs parse
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = (
                    [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else [alias.name for alias in node.names]
                )
                for name in names:
                    if name.split(".")[0] in FORBIDDEN_MODULES:
                        problems.append(f"{where}: imports {name}")
            if isinstance(node, ast.FunctionDef):
                origin = fingerprints.get(_body_fingerprint(node))
                if origin:
                    problems.append(f"{where}: function {node.name} has the body of {origin}")
    expected = out / PACKAGE / "selfcheck" / "public_expected.json"
    if expected.exists():
        keys = json.loads(expected.read_text(encoding="utf-8"))["expected"]
        for key in keys:
            if ".ANSWER_" in key:
                problems.append(f"{expected.relative_to(out)}: stores a numeric answer ({key})")
    return problems


def main(out: str, *, force: bool = False) -> int:
    """The ``release`` sub-command: exit status 0 on success."""
    try:
        path = release(out, force=force)
    except (FileExistsError, RuntimeError) as error:
        print(f"release: {error}")
        return 1
    files = sum(1 for p in path.rglob("*") if p.is_file())
    print(f"wrote the student bundle to {path} ({files} files); hand it out as it is")
    return 0
