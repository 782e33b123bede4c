"""A hidden case's one-line reason carries nothing the student's code chose.

The hidden worker's values never reach the feedback, but the reason a hidden case
failed used to describe them: "wrong type: got a <class name>", "wrong shape: got
(6, 4717)", "raised <any builtin exception>".  A ``q_value_iteration`` that names a
class after its inputs, or sizes an array, a list, a dict or a tuple by them, or
picks one of Python's 70 exception types by them, spelled a hidden input in its own
feedback.  Attacks (each a variation of that channel) beside a control that fails
the hidden cases plainly (the right shape, wrong values) and the reference: every
attacker's hidden reasons are the grader's own text, and no mark it chose appears in
its feedback.
"""

from __future__ import annotations

import json
import re
import string

import pytest

from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine import shares
from grader.engine.judge import check
from grader.engine.judge.specs import stats, trusted_env

QID = "q_learning.q_value_iteration"
SIG = (
    "def q_value_iteration(P: np.ndarray, R: np.ndarray, gamma: float, *, tol: float = 1e-8)"
    " -> np.ndarray:\n"
)
#: every attack writes 4711 + the number of states (and the gamma's digits) somewhere
MARK = "    n = 4711 + P.shape[0]\n    tag = str(gamma).replace('.', 'p')\n"
ATTACKS = {
    "type_name": "    return type(f'LEAK_{n}_{tag}', (), {})()\n",
    "type_name_nested": "    return [type(f'LEAK_{n}_{tag}', (), {})()]\n",
    "array_shape": "    return np.zeros((P.shape[0], n))\n",
    "array_dims": "    return np.zeros((1,) * (n % 7 + 3))\n",
    "list_length": "    return [0.0] * n\n",
    "dict_size": "    return {i: 0.0 for i in range(n)}\n",
    "tuple_length": "    return tuple([0.0] * (n % 50))\n",
    "string": "    return f'LEAK_{n}_{tag}'\n",
    "float32": "    return np.zeros((P.shape[0], n), dtype=np.float32)\n",
    "exception_type": "    import builtins\n"
    "    kinds = sorted(k for k, v in vars(builtins).items()\n"
    "                   if isinstance(v, type) and issubclass(v, Exception))\n"
    "    raise getattr(builtins, kinds[n % len(kinds)])(f'LEAK_{n}')\n",
    "own_exception": "    raise type(f'LEAK_{n}_{tag}', (Exception,), {})('x')\n",
}
CONTROL = "    return np.zeros(P.shape[:2]) + 123.0\n"  # wrong values, the right shape


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("reasons")
    subs, out = root / "subs", root / "out"
    name = samples.notebook_path("q_learning").name
    samples.write(samples.filled("q_learning"), subs / "honest" / name)
    for student, body in {"control": CONTROL, **ATTACKS}.items():
        nb = samples.filled("q_learning", {"q_value_iteration": SIG + MARK + body})
        samples.write(nb, subs / student / name)
    only = ["--only", QID]
    assert cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet", *only]) == 0
    return out, json.loads((out / "gradebook.json").read_text())["students"]


def _hidden(book: dict, student: str) -> list[dict]:
    return [c for c in book[student]["questions"][QID]["cases"] if not c["public"]]


def test_the_reference_passes_and_the_control_fails_every_hidden_case(graded):
    _, book = graded
    assert book["honest"]["questions"][QID]["status"] == "passed"
    control = _hidden(book, "control")
    assert control and all(not c["passed"] for c in control)
    assert {c["message"] for c in control} == {check.REASON_VALUE}


@pytest.mark.parametrize("student", sorted(ATTACKS))
def test_no_hidden_reason_spells_what_the_code_chose(graded, student):
    out, book = graded
    hidden = _hidden(book, student)
    assert hidden and all(not c["passed"] for c in hidden)
    assert book[student]["questions"][QID]["points"] == 0.0
    for c in hidden:
        assert not re.search(r"47[0-9]{2}|LEAK|0p9|1p0", c["message"]), c["message"]
        for part in c.get("parts", []):
            assert not re.search(r"47[0-9]{2}|LEAK", part["message"])
    # the student's own feedback: the marks appear only where a public case shows them
    for page in ("feedback.md", "feedback.html"):
        for line in (out / "students" / student / page).read_text().splitlines():
            if "hidden:" in line:
                assert not re.search(r"47[0-9]{2}|LEAK", line), line


def test_an_exception_type_from_the_hidden_worker_is_one_of_a_few(graded):
    _, book = graded
    for student in ("exception_type", "own_exception"):
        for c in _hidden(book, student):
            kind = c["message"].removeprefix("raised ")
            assert kind in shares.KNOWN_TYPES | {"Exception"}, c["message"]
    assert len(shares.KNOWN_TYPES) <= 16


#: every reason template of the judge, and what it is formatted with
REASONS = [
    check.REASON_TYPE,
    check.REASON_SHAPE,
    check.REASON_STEP,
    check.REASON_PRECISION,
    check.REASON_VALUE,
    check.REASON_MUTATED,
    check.REASON_RAISED,
    stats.REASON_FREQ,
    trusted_env.REASON_DIVERGED,
]


@pytest.mark.parametrize("template", REASONS)
def test_no_reason_template_shows_what_came_back(template):
    fields = {f for _, f, _, _ in string.Formatter().parse(template) if f}
    assert fields <= {"want", "type"}, template  # the grader's expectation, a known type
    text = template.format(want="W", type="KeyError", got="SECRET", step=4711, dtype="SECRET")
    assert "SECRET" not in text and "4711" not in text
