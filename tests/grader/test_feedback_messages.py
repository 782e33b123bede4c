"""The rendered feedback: what was expected, what came back, where they differ.

Message templates are constants (:mod:`grader.engine.judge.check`,
:mod:`grader.engine.judge.score`, :mod:`grader.engine.notebook`, ...);
these tests render them for known mistakes and compare the exact text.
"""

from __future__ import annotations

import json

import nbformat
import pytest
from conftest import SHORT_LIMITS, notebook, short_time_limits
from fixtures.variants import MISTAKES

from assignments.questions import get_question
from grader.engine import notebook as notebook_stage
from grader.engine.intake import TopicNotebook
from grader.engine.judge import check, score
from grader.engine.judge.specs import callees, get_spec, stats
from grader.engine.notebook import grade_notebook
from grader.engine.sandbox import Sandbox

BY_NAME = {m.name: m for m in MISTAKES}


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as sb:
        yield sb


def graded(sandbox, topic, sources=None, answers=None, only=None, nb=None):
    nb = nb if nb is not None else notebook(topic, sources, answers)
    tnb = TopicNotebook(topic, "nb.ipynb", json.loads(nbformat.writes(nb)), None)
    return grade_notebook(tnb, only, sandbox).questions


def test_frequency_message_and_tie_hint(sandbox):
    m = BY_NAME["argmax_ties"]
    q = graded(sandbox, "bandits", m.sources, only=[m.qid])[m.qid]
    case = q.cases[1]  # Q = [1, 3, 3, 0, 3], epsilon = 0
    n = get_spec(m.qid).cases()[1].plan["n"]  # the self-check's draws
    assert case.message == stats.MSG_FREQ.format(
        a=1,
        got=1.0,
        n=n,
        want=1 / 3,
        lo=1 / 3 - stats.Z_LIMIT * (n * 2 / 9) ** 0.5 / n,
        hi=1 / 3 + stats.Z_LIMIT * (n * 2 / 9) ** 0.5 / n,
    )
    assert case.message.startswith(
        f"action 1 was chosen in 100.0% of {n} draws; a correct "
        "implementation chooses it with probability 33.3%"
    )
    assert "np.argmax always returns the first maximum" in case.hint
    # how many hidden cases have ties depends on the course's secret: count them
    passed = sum(c.passed for c in q.cases)
    assert 0 < passed < len(q.cases) == 13
    assert q.message == score.MSG_SOME.format(passed=passed, n=13)


def test_replay_message_names_the_first_step(sandbox):
    m = BY_NAME["td_no_gamma"]
    q = graded(sandbox, "td_learning", m.sources, only=[m.qid])[m.qid]
    # a hidden case now (the public ones are the self-check's): the teacher's detail
    case = next(c for c in q.cases if c.label.startswith("hidden: three steps from a V"))
    detail = check.MSG_VALUE.format(where="V['B']", want="0.08", got="0.1")
    assert case.detail == check.MSG_STEP.format(step=1, step_input="B -> C", detail=detail)
    assert case.detail == "first differs at step 1 (B -> C): V['B']: expected 0.08, got 0.1"


def test_hidden_cases_do_not_give_the_answer_away(sandbox):
    m = BY_NAME["td_no_gamma"]
    q = graded(sandbox, "td_learning", m.sources, only=[m.qid])[m.qid]
    hidden = [c for c in q.cases if not c.public and not c.passed]
    assert hidden
    for c in hidden:
        assert c.label.startswith("hidden: ")
        assert "expected" not in c.message and not c.expected and not c.got
        assert c.message == check.REASON_STEP
        assert c.detail  # the teacher still sees the full message


def test_dict_message_and_mutation(sandbox):
    m = BY_NAME["mutates_v0"]
    q = graded(sandbox, "td_learning", m.sources, only=[m.qid])[m.qid]
    case = next(c for c in q.cases if c.public and "from TD_EXAMPLE_V0" in c.label)
    assert case.score == 0.0  # right values, but the contract forbids changing V0
    mutated = next(p for p in case.parts if p["message"].startswith("changed"))
    assert mutated["message"] == check.MSG_MUTATED.format(arg="V0")


def test_numeric_answer_message(sandbox):
    q = graded(
        sandbox,
        "bandits",
        answers={"ANSWER_EXERCISE_2_1": 0.5},
        only=["bandits.ANSWER_EXERCISE_2_1"],
    )["bandits.ANSWER_EXERCISE_2_1"]
    assert (q.status, q.points) == ("failed", 0.0)
    assert q.cases[0].message == check.REASON_VALUE  # never the expected number
    q = graded(
        sandbox,
        "bandits",
        answers={"ANSWER_EXERCISE_2_1": 0.75},
        only=["bandits.ANSWER_EXERCISE_2_1"],
    )["bandits.ANSWER_EXERCISE_2_1"]
    assert q.status == "passed"


def test_stub_and_missing_function_messages(sandbox):
    from grader.authoring import samples

    stub = samples.stub_notebook("exploration")
    qs = graded(sandbox, "exploration", nb=stub)
    assert qs["exploration.ucb_action"].message == notebook_stage.MSG_STUB.format(name="ucb_action")
    nb = notebook("exploration", {"ucb_action": "def ucb_actoin(Q, N, t, c):\n    return 0\n"})
    for cell in nb.cells:  # the student renamed the function
        cell.source = cell.source.replace("def ucb_action(", "def ucb_actoin(")
    q = graded(sandbox, "exploration", nb=nb)["exploration.ucb_action"]
    assert q.status == "not_attempted"
    assert q.message == notebook_stage.MSG_MISSING_FN.format(
        name="ucb_action", suggest=" Did you mean 'ucb_actoin'?"
    )


def test_error_status_and_knock_on_note(sandbox):
    m = BY_NAME["td_key_error"]
    nb = notebook("td_learning", m.sources, standalone=False)  # td0_evaluate uses it
    qs = graded(
        sandbox, "td_learning", nb=nb, only=["td_learning.td0_update", "td_learning.td0_evaluate"]
    )
    update = qs["td_learning.td0_update"]
    raised = [c for c in update.cases if "KeyError" in c.message]
    assert raised and "d.get(key, 0.0)" in raised[0].hint
    # the callee raises inside the caller: its mistake costs only there, and the
    # caller's message names it and its notebook (specs/callees.py)
    evaluate = qs["td_learning.td0_evaluate"]
    assert evaluate.points == evaluate.max_points, evaluate.message
    assert evaluate.message.endswith(
        callees.MSG_CALLEE_QUESTION.format(callee="td0_update", notebook="04_td_learning.ipynb")
    )


def test_timeout_and_crash_statuses(sandbox):
    loops = "def greedy_probability(epsilon, k):\n    while True:\n        pass\n"
    dies = "def update_sample_average(Q, N, action, reward):\n    import os\n    os._exit(3)\n"
    with short_time_limits():  # the loop spends its whole limit, in each of its workers
        qs = graded(
            sandbox,
            "bandits",
            {"greedy_probability": loops, "update_sample_average": dies},
            only=[
                "bandits.greedy_probability",
                "bandits.update_sample_average",
                "bandits.ANSWER_EXERCISE_2_1",
            ],
        )
    t = qs["bandits.greedy_probability"]
    assert (t.status, t.points) == ("timeout", 0.0), t.message
    # the limit named is the one applied: the stated 10 s times the run's scale
    stated = get_question("bandits.greedy_probability").time_limit
    assert stated == 10.0
    limit = stated * SHORT_LIMITS
    assert t.message == score.MSG_TIMEOUT.format(limit=limit, done=0, n=len(t.cases))
    c = qs["bandits.update_sample_average"]
    assert (c.status, c.points) == ("error", 0.0)
    assert "exited (status 3)" in c.message
    assert qs["bandits.ANSWER_EXERCISE_2_1"].status == "passed"  # grading went on


def test_cells_out_of_order_and_last_definition_wins(sandbox):
    nb = notebook("td_learning")
    nb.cells.reverse()  # imports after the definitions that annotate with np.ndarray
    qs = graded(sandbox, "td_learning", nb=nb)
    assert {q.status for q in qs.values()} == {"passed"}
    nb = notebook("td_learning")
    nb.cells.append(
        nbformat.v4.new_code_cell("def td0_update(V, s, r, s_next, alpha, gamma):\n    return {}\n")
    )
    q = graded(sandbox, "td_learning", nb=nb, only=["td_learning.td0_update"])
    assert q["td_learning.td0_update"].status == "failed"
