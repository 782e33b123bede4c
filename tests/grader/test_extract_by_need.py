"""Extraction by need: what graded code reads is run, whatever its form; the rest is not."""

from __future__ import annotations

import nbformat
import pytest
from conftest import grade_cli, notebook, write_class
from fixtures.different import DIFFERENT, WRONG, different_notebook, qids

from assignments.questions import get_question
from grader.authoring.fill import is_answer_cell
from grader.engine.extract import LeftOut, extract
from grader.engine.notebook import MSG_NEEDS_FAILED, NOTE_BORROWED


def cells(*sources: str) -> dict:
    return {"cells": [{"cell_type": "code", "source": s, "metadata": {}} for s in sources]}


def kept(ext) -> list[str]:
    return [st["source"].split("\n")[0] for st in ext.statements]


def test_module_level_names_of_every_kind_are_kept_in_notebook_order():
    ext = extract(
        cells(
            "import numpy as np\nverbose = False\nNEXT, REWARD = 2, 3\n_memo = {}\n"
            "_memo['seed'] = 1\nunused = np.zeros(10**9)\n",
            "try:\n    import numba\n    jit = numba.njit\nexcept ImportError:\n"
            "    def jit(f):\n        return f\n",
            "@jit\ndef f(p, d=REWARD):\n    if verbose:\n        print(_memo)\n"
            "    local = p.sum(axis=d)\n    return helper(local)\n",
            "results = [f(x) for x in range(10**9)]\n",
            "def helper(x):\n    return x\n",
            "g = lambda x: f(x)  # noqa: E731\n",
        ),
        ["f", "g"],
    )
    assert kept(ext) == [
        "import numpy as np",
        "verbose = False",
        "NEXT, REWARD = 2, 3",
        "_memo = {}",
        "_memo['seed'] = 1",
        "try:",
        "@jit",
        "def helper(x):",
        "g = lambda x: f(x)",
    ]
    assert ext.notes == []  # left out, and said only where a function fails on it
    assert ext.left_out == [
        LeftOut(1, 6, "unused = np.zeros(10**9)", frozenset({"unused"})),
        LeftOut(4, 1, "results = [f(x) for x in range(10**9)]", frozenset({"results"})),
    ]
    assert ext.functions["g"].params == ("x",) and not ext.functions["g"].is_stub


def test_local_names_do_not_pull_experiments_in():
    # ``Q`` and ``env`` are local to the function: the module-level ones are not needed
    ext = extract(
        cells(
            "def q(env, n):\n    Q = env * n\n    return [Q for Q in range(n)]\n",
            "env = make()\nQ = q(env, 10**9)\n",
        ),
        ["q"],
    )
    assert kept(ext) == ["def q(env, n):"]
    assert len(ext.left_out) == 2 and ext.notes == []


def test_graded_name_bound_by_assignment_is_a_graded_function():
    ext = extract(
        cells(
            "import functools\nimport numpy as np\n",
            "greedy_policy = functools.partial(np.argmax, axis=1)\n",
            "class D:\n    @staticmethod\n    def t(p):\n        return p\n\n\nt = D.t\n",
            "if True:\n    def s(x):\n        return x\n",
        ),
        ["greedy_policy", "t", "s"],
    )
    assert {"greedy_policy", "t", "s"} <= set(ext.functions)
    assert ext.functions["s"].lineno == 2 and ext.functions["s"].cell == 4


def test_long_first_line_is_shortened_in_the_note():
    ext = extract(cells("x = [" + ", ".join(str(i) for i in range(40)) + "]\n"), ["f"])
    (left,) = ext.left_out
    assert left.code.startswith("x = [0, 1, 2") and left.code.endswith(" ...")


@pytest.fixture(scope="module")
def different_class(tmp_path_factory):
    """The students of ``fixtures/different.py``, graded; ``tests/notebooks`` runs the same
    notebooks in a kernel, where their own self-checks must pass."""
    root = tmp_path_factory.mktemp("different")
    files = {topic: different_notebook(topic) for topic in {*DIFFERENT, *WRONG}}
    subs = write_class(root / "subs", {"different": files})
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", *qids(DIFFERENT), *qids(WRONG))


def test_correct_but_different_students_earn_full_marks(different_class):
    got = different_class["students"]["different"]["questions"]
    lost = {
        q: got[q]["message"] for q in qids(DIFFERENT) if got[q]["points"] != get_question(q).points
    }
    assert not lost


def test_the_wrong_control_beside_them_loses_its_points(different_class):
    got = different_class["students"]["different"]["questions"]
    assert {q: got[q]["points"] for q in qids(WRONG)} == dict.fromkeys(qids(WRONG), 0)


def test_a_kept_statement_that_raises_is_named_by_the_question(tmp_path):
    broken = (
        "class Solver:\n    def __init__(self):\n        raise RuntimeError('no solver')\n\n\n"
        "solver = Solver()\n\n\ndef greedy_probability(epsilon, k):\n"
        "    return solver.p(epsilon, k)\n"
    )
    nb = notebook("bandits", {"greedy_probability": broken})
    subs = write_class(tmp_path / "subs", {"s": {"bandits": nb}})
    book = grade_cli(subs, tmp_path / "out", "--only", "bandits.greedy_probability")
    q = book["students"]["s"]["questions"]["bandits.greedy_probability"]
    cell = next(i for i, c in enumerate(nb.cells, 1) if "class Solver" in c.source)
    line = nb.cells[cell - 1].source.split("\n").index("solver = Solver()") + 1
    assert q["points"] == 0
    assert q["message"].endswith(
        MSG_NEEDS_FAILED.format(cell=cell, lineno=line, type="RuntimeError", message="no solver")
    )


def _without_borrowed_paste(topic: str) -> nbformat.NotebookNode:
    """The reference notebook (graded functions calling the borrowed one), with the cell
    where the earlier notebook's function should be pasted left as the stub."""
    from grader.authoring import samples
    from grader.authoring.fill import defined_functions, replace_functions

    stub = samples.stub_notebook(topic)
    (name,) = stub.metadata["rlcourse"]["borrowed"]
    nb = notebook(topic, standalone=False)
    for cell, stub_cell in zip(nb.cells, stub.cells, strict=True):
        spans = defined_functions(stub_cell.source) if is_answer_cell(stub_cell) else {}
        if name in spans:
            first, last = spans[name]
            source = "\n".join(stub_cell.source.split("\n")[first - 1 : last])
            cell.source = replace_functions(cell.source, {name: source})
    return nb


def test_a_function_from_an_earlier_notebook_is_taken_from_there(tmp_path):
    subs = write_class(
        tmp_path / "subs",
        {
            "pasted_nothing": {
                "bandits": notebook("bandits"),
                "q_learning": _without_borrowed_paste("q_learning"),
            },
            "no_earlier_notebook": {"q_learning": _without_borrowed_paste("q_learning")},
        },
    )
    qids = ["q_learning.q_learning", "q_learning.sarsa"]
    book = grade_cli(subs, tmp_path / "out", "--jobs", "1", "--only", *qids)
    lent = book["students"]["pasted_nothing"]
    assert {q: lent["questions"][q]["points"] for q in qids} == {
        q: get_question(q).points for q in qids
    }
    cell = next(
        i
        for i, c in enumerate(notebook("bandits").cells, 1)
        if is_answer_cell(c) and "def epsilon_greedy" in c.source
    )
    note = NOTE_BORROWED.format(name="epsilon_greedy", file="01_bandits.ipynb", cell=cell)
    # the borrowing explains no lost point here: a student with full marks reads no note
    assert f"05_q_learning.ipynb: {note}" not in lent["notes"] and lent["notes"] == []
    alone = book["students"]["no_earlier_notebook"]["questions"]
    assert all(alone[q]["points"] == 0 for q in qids)


def test_a_kept_statement_past_its_time_share_is_named_and_the_rest_runs(tmp_path):
    from grader.engine.worker.session import MSG_TIME_SHARE, STATEMENT_SECONDS

    slow = (
        "def _forever():\n    while True:\n        pass\n\n\nTABLE = _forever()\n\n\n"
        "def greedy_probability(epsilon, k):\n    return TABLE[epsilon, k]\n"
    )
    nb = notebook("bandits", {"greedy_probability": slow})
    subs = write_class(tmp_path / "subs", {"s": {"bandits": nb}})
    qids = ["bandits.greedy_probability", "bandits.update_sample_average"]
    book = grade_cli(subs, tmp_path / "out", "--only", *qids)
    got = book["students"]["s"]["questions"]
    cell = next(i for i, c in enumerate(nb.cells, 1) if "TABLE = _forever()" in c.source)
    line = nb.cells[cell - 1].source.split("\n").index("TABLE = _forever()") + 1
    assert got["bandits.greedy_probability"]["message"].endswith(
        MSG_NEEDS_FAILED.format(
            cell=cell,
            lineno=line,
            type="TimeShareExceeded",
            message=MSG_TIME_SHARE.format(share=STATEMENT_SECONDS),
        )
    )
    assert got["bandits.update_sample_average"]["status"] == "passed"


def test_a_lent_statement_that_raises_is_named_in_its_own_notebook():
    from grader.engine.notebook import BORROWED_CELLS, _notes_of_run

    (note,) = _notes_of_run(
        [{"cell": BORROWED_CELLS + 7, "lineno": 3, "type": "NameError", "message": "x"}]
    )
    assert note.startswith("cell 7 of 01_bandits.ipynb, line 3: NameError: x")
