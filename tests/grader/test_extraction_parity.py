"""What Jupyter runs, the grader runs: each form of notebook code, beside a control, gives
the same result in a real kernel and in the grader (extraction, then the worker).

The forms (issue 18): a module-level ``for`` loop and a method call filling a table, a
``global`` augmented assignment, continuation lines starting with ``%`` or ``!=`` inside
brackets, IPython magics whose result is assigned (``x = !ls``, ``t = %timeit -o ...``),
``%time`` binding its statement, a call of a function that assigns ``global`` names,
and Jupyter's ``display``.  Each control leaves out
the statement its function needs (or calls a name Jupyter does not have), so the kernel
fails it too, and the grader must fail it the same way.
"""

from __future__ import annotations

import json
import textwrap

import nbclient
import nbformat
import pytest

from grader.engine.extract import MSG_LEFT_OUT, extract
from grader.engine.notebook import explain_left_out
from grader.engine.results import CaseGrade, QuestionGrade
from grader.engine.sandbox import Sandbox

#: name -> the cells defining it.  ``*_control`` fail in a kernel as in the grader.
FORMS = {
    "loop_table": [
        "import math\nLN = [0.0]\n",
        "for i in range(1, 5):\n    LN.append(math.log(i))\n",
        "def loop_table():\n    return LN[4]\n",
    ],
    "loop_table_control": [
        "LN2 = [0.0]\n",
        "def loop_table_control():\n    return LN2[4]\n",
    ],
    "method_update": [
        "SETTINGS = {'tol': 1e-8}\n",
        "SETTINGS.update(max_sweeps=7)\n",
        "def method_update():\n    return SETTINGS['max_sweeps']\n",
    ],
    "method_update_control": [
        "SETTINGS2 = {'tol': 1e-8}\n",
        "def method_update_control():\n    return SETTINGS2['max_sweeps']\n",
    ],
    "global_counter": [
        "N_CALLS = 0\n",
        "def global_counter():\n    global N_CALLS\n    N_CALLS += 1\n    return N_CALLS\n",
    ],
    "global_counter_control": [
        "def global_counter_control():\n    global N_CALLS2\n    N_CALLS2 += 1\n"
        "    return N_CALLS2\n",
    ],
    "setup_call": [
        "def setup():\n    global TABLE3\n    TABLE3 = [1, 2]\n",
        "setup()\n",
        "def setup_call():\n    return TABLE3[1]\n",
    ],
    "setup_call_control": [
        "def setup4():\n    global TABLE4\n    TABLE4 = [1, 2]\n",
        "def setup_call_control():\n    return TABLE4[1]\n",
    ],
    "continuation": [
        "def continuation():\n    total = (17\n%5)\n    other = [1, 2\n!= 3]\n"
        "    return [total, other]\n",
    ],
    "continuation_control": [
        "def continuation_control():\n    return (17\n%5) + MISSING_NAME\n",
    ],
    "magic_results": [
        "LISTING = !echo hello\nt = %timeit -o -n1 -r1 sum([1])\n"
        "def magic_results():\n    return len(LISTING) >= 0\n",
    ],
    "magic_results_control": [
        "%ls\ndef magic_results_control():\n    return len(LISTING2) >= 0\n",
    ],
    "timed_binding": [
        "%time TIMED = 41 + 1\n",
        "def timed_binding():\n    return TIMED\n",
    ],
    "timed_binding_control": [
        "%timeit -n1 -r1 TIMED2 = 1\n",
        "def timed_binding_control():\n    return TIMED2\n",
    ],
    "shows": [
        "def shows():\n    display('working...')\n    return 3\n",
    ],
    "shows_control": [
        "def shows_control():\n    displayy('working...')\n    return 3\n",
    ],
}

_RESULTS = """
import json as _json
_r = {}
for _name in %s:
    try:
        _r[_name] = ["ok", globals()[_name]()]
    except Exception as _e:
        _r[_name] = ["error", type(_e).__name__]
print("RESULTS" + _json.dumps(_r))
"""


def _notebook() -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for cells in FORMS.values() for src in cells]
    return nb


@pytest.fixture(scope="module")
def in_kernel() -> dict:
    nb = _notebook()
    nb.cells.append(nbformat.v4.new_code_cell(_RESULTS % (list(FORMS),)))
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", allow_errors=True).execute()
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.get("name") == "stdout")
    return json.loads(text.split("RESULTS", 1)[1])


@pytest.fixture(scope="module")
def in_grader() -> dict:
    ext = extract(_notebook(), list(FORMS))
    statements = [
        {k: st[k] for k in ("cell", "lineno", "source", "names")} for st in ext.statements
    ]
    plans = [
        {"qid": f"t.{n}", "kind": "function", "name": n, "cases": [{"kind": "call"}]} for n in FORMS
    ]
    with Sandbox() as sb:
        run = sb.run(statements, plans, {f"t.{n}": 30.0 for n in FORMS})
    out = {}
    for n in FORMS:
        frame = run.questions[f"t.{n}"].cases.get(0) or {}
        if frame.get("ok"):
            out[n] = ["ok", frame.get("value")]
        else:
            out[n] = ["error", (frame.get("error") or {}).get("type")]
    return out


@pytest.mark.parametrize("name", [n for n in FORMS if not n.endswith("_control")])
def test_each_form_gives_in_the_grader_what_it_gives_in_a_kernel(in_kernel, in_grader, name):
    assert in_kernel[name][0] == "ok", in_kernel[name]
    assert in_grader[name] == in_kernel[name]
    control = f"{name}_control"
    assert in_kernel[control][0] == "error"
    assert in_grader[control] == in_kernel[control]


def test_a_left_out_statement_is_named_only_where_a_function_fails_on_its_name():
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(src)
        for src in (
            "import numpy as np\n",
            "def f():\n    return np.mean(eval('SCORES'))  # read where no analysis sees\n",
            "def g():\n    return 1\n",
            "for run in range(3):\n    print(run)\nSCORES = [g() for _ in range(10)]\n",
        )
    ]
    ext = extract(nb, ["f", "g"])
    assert ext.notes == [] and {lo.cell for lo in ext.left_out} == {4}
    assert all("SCORES" not in st["names"] for st in ext.statements)

    def grade(status: str, error: str) -> QuestionGrade:
        case = CaseGrade("a case", True, 1.0, 0.0, error)
        return QuestionGrade("t.x", 0.0, 1.0, status, "failed", [case])

    failing = grade("error", "NameError: name 'SCORES' is not defined")
    other = grade("failed", "NameError: name 'run' is not in the table")  # not a NameError text
    passing = grade("passed", "NameError: name 'SCORES' is not defined")
    explain_left_out(ext, [failing, other, passing])
    lo = next(lo for lo in ext.left_out if "SCORES" in lo.names)
    assert failing.message == "failed" + MSG_LEFT_OUT.format(
        name="SCORES", code=lo.code, cell=4, lineno=lo.lineno
    )
    assert other.message == "failed" and passing.message == "failed"


def test_a_method_call_on_a_module_does_not_pull_an_experiment_in():
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(textwrap.dedent(src))
        for src in (
            "import numpy as np\n",
            "def f(x):\n    return np.sum(x)\n",
            "np.mean([f(np.ones(10**9)) for _ in range(100)])\n",  # an experiment's last line
            "TABLE = {}\nTABLE.update(a=1)\nnp.random.seed(0)\n",
        )
    ]
    kept = [st["source"] for st in extract(nb, ["f"]).statements]
    assert kept == ["import numpy as np", "def f(x):\n    return np.sum(x)"]
