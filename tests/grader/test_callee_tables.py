"""A learning run's update rule graded on its own: a wrong ``q_learning_update`` /
``sarsa_update`` beside a correct ``q_learning`` / ``sarsa`` costs points only in the
update's question (the caller keeps full marks and names it), whether the update copies
the table instead of updating it in place (the run never ends: the grader stops it) or
uses a wrong target; a caller wrong by itself beside the same update still loses points.

Judged in this process through the engine's own functions (the worker's
:func:`run_plan` with the student's namespace, then the question's judges), on the
questions needed only: no class is graded here."""

from __future__ import annotations

import inspect
import json

import pytest

import solutions.bandits
import solutions.q_learning
from assignments.questions import get_question
from grader.engine import worker
from grader.engine.judge.score import _judge, case_grade, finish
from grader.engine.judge.specs import callees, get_spec
from grader.engine.judge.specs.base import Outcome
from grader.engine.judge.specs.callees import MSG_CALLEE_QUESTION, REASON_CALLEE
from grader.engine.judge.specs.learning_runs import MSG_GATE_STOPPED

#: the links this module judges (tests/grader/test_callee_charged_once.py covers the rest)
COVERED = {
    ("q_learning.q_learning", "q_learning.q_learning_update"),
    ("q_learning.sarsa", "q_learning.sarsa_update"),
}
#: a smaller step cap than the grader's 100,000 (a run that never ends stops sooner;
#: still above the longest correct run, about 12,300 steps)
CAP = {"max_trace_steps": 13_000}
#: for runs that never end: the record of a stopped run is then complete
SHORT_CAP = {"max_trace_steps": 3_000}

#: copies Q against its docstring ("in place") and returns the copy: the reference's
#: loop, which keeps its own table, never learns, and the grader stops the run
COPIES = """
def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):
    Q = Q.copy()
    target = r if terminated else r + gamma * np.max(Q[s_next])
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
"""
#: a wrong target: the value of the same action in s' instead of the best one
SAME_ACTION = """
def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * Q[s_next, a]
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
"""
SARSA_USES_MAX = """
def sarsa_update(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * np.max(Q[s_next])
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
"""
#: a correct q_learning written otherwise: goes on with the table its update returns
ASSIGNS = """
def q_learning(env, n_episodes, *, alpha, gamma, epsilon, seed):
    rng = make_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    for episode in range(n_episodes):
        s, _ = env.reset(seed=seed) if episode == 0 else env.reset()
        while True:
            a = epsilon_greedy(Q[s], epsilon, rng)
            s2, r, terminated, truncated, _ = env.step(a)
            Q = q_learning_update(Q, s, a, r, s2, terminated, alpha=alpha, gamma=gamma)
            if terminated or truncated:
                break
            s = s2
    return Q
"""
#: wrong by itself: two updates per step
TWICE = ASSIGNS.replace(
    "            Q = q_learning_update(",
    "            q_learning_update(Q, s, a, r, s2, terminated, alpha, gamma)\n"
    "            Q = q_learning_update(",
)
#: wrong by itself: reseeds the environment every episode
RESEEDS = ASSIGNS.replace(
    "env.reset(seed=seed) if episode == 0 else env.reset()", "env.reset(seed=seed)"
)


def _namespace(*sources: str) -> dict:
    """The reference's functions, then the student's, in one namespace (a notebook's)."""
    ns: dict = {}
    exec(inspect.getsource(solutions.bandits), ns)
    exec(inspect.getsource(solutions.q_learning), ns)
    for source in sources:
        exec(source, ns)
    return ns


def _grade(qid: str, ns: dict, only: str | None = None, cap: dict = CAP):
    """The question judged from its cases run here (``only``: the hidden case of that
    environment; ``""``: every hidden case).  The gate, which needs the echo of another
    worker, is judged on its own below."""
    q, spec = get_question(qid), get_spec(qid)
    cases, expected = spec.cases(), spec.expected()
    grades = []
    for i, case in enumerate(cases):
        if case.gate or (only is not None and (case.public or only not in case.hidden_label)):
            continue
        frame = json.loads(json.dumps(worker.run_plan(ns[q.name], case.plan, cap, ns)))
        outcome = Outcome.from_frame(frame)
        grades.append(case_grade(case, _judge(case, outcome, expected[i]), outcome))
    grade = finish(q, grades, None)
    callees.name_callees(qid, grade)
    return grade


def _names(grade, callee: str) -> bool:
    q = get_question(callee)
    note = MSG_CALLEE_QUESTION.format(callee=q.name, notebook="05_q_learning.ipynb")
    hidden = [c for c in grade.cases if not c.public]
    reason = REASON_CALLEE.format(callee=q.name)
    credited = any(c.message == reason or reason in [p["message"] for p in c.parts] for c in hidden)
    return grade.message.endswith(note) and credited


@pytest.mark.parametrize(
    ("caller", "sources", "callee", "only", "cap"),
    [
        ("q_learning.q_learning", [COPIES], "q_learning.q_learning_update", None, SHORT_CAP),
        (
            "q_learning.q_learning",
            [SAME_ACTION, ASSIGNS],
            "q_learning.q_learning_update",
            "",
            CAP,
        ),
        ("q_learning.sarsa", [SARSA_USES_MAX], "q_learning.sarsa_update", "", CAP),
    ],
    ids=["copies", "wrong-target-assigning-caller", "sarsa-uses-max"],
)
def test_a_wrong_update_costs_points_only_in_its_own_question(caller, sources, callee, only, cap):
    ns = _namespace(*sources)
    own = _grade(callee, ns)
    assert own.points < own.max_points
    got = _grade(caller, ns, only, cap)
    assert got.points == got.max_points, [(c.label, c.message) for c in got.cases]
    assert _names(got, callee), got.message


@pytest.mark.parametrize(
    ("update", "caller"),
    [(SAME_ACTION, TWICE), (SAME_ACTION, RESEEDS), (COPIES, RESEEDS)],
    ids=["wrong-target-updates-twice", "wrong-target-reseeds", "copies-reseeds"],
)
def test_a_wrong_caller_beside_a_wrong_update_still_loses_points(update, caller):
    got = _grade("q_learning.q_learning", _namespace(update, caller), only="GridWorld")
    assert got.points < got.max_points, got.message


def test_updating_twice_with_a_copying_update_is_one_update():
    """Honest control of the attack above: the first call of a copying update changes
    nothing, so two calls are one right update, and the run is a correct Q-learning."""
    got = _grade("q_learning.q_learning", _namespace(COPIES, TWICE), only="GridWorld")
    assert got.points == got.max_points, got.message
    assert "judged with your" not in got.message


@pytest.mark.parametrize(
    ("sources", "only"),
    [([], "CliffWalking"), ([ASSIGNS], "")],
    ids=["reference", "assigning-caller"],
)
def test_correct_callers_with_a_correct_update_keep_full_marks_naming_nothing(sources, only):
    got = _grade("q_learning.q_learning", _namespace(*sources), only=only)
    assert got.points == got.max_points
    assert "judged with your" not in got.message


def test_a_stopped_gate_is_not_judged_and_the_stop_is_charged_once():
    """The same-seed gate of a run the grader stopped at its cap is not judged (a run
    that never ends shows nothing about seeding; one cause, charged once): with an
    update that copies the table the stop is the update's, and the caller keeps full
    marks (above); with episodes that never end it is the caller's, and its cases fail."""
    spec = get_spec("q_learning.q_learning")
    (i, gate), *_ = [(i, c) for i, c in enumerate(spec.cases()) if c.gate]
    ends = "            if terminated or truncated:\n                break\n"
    never_ends = ASSIGNS.replace(ends, "")
    assert never_ends != ASSIGNS
    for sources in ([COPIES], [never_ends]):
        ns = _namespace(*sources)
        frame = json.loads(json.dumps(worker.run_plan(ns["q_learning"], gate.plan, SHORT_CAP, ns)))
        v = _judge(gate, Outcome.from_frame(frame), spec.expected()[i])
        assert v.passed and v.message == MSG_GATE_STOPPED, v.message
    got = _grade("q_learning.q_learning", _namespace(never_ends), "Cross", SHORT_CAP)
    assert got.points < got.max_points, got.message
    # honest control: a run that ends is judged by the gate as before
    ns = _namespace()
    frame = json.loads(json.dumps(worker.run_plan(ns["q_learning"], gate.plan, CAP, ns)))
    v = _judge(gate, Outcome.from_frame(frame), spec.expected()[i])
    assert v.message != MSG_GATE_STOPPED


def test_the_watch_records_a_table_by_digest_and_changes():
    """A table argument is recorded by its digest and the entries the call changed; a
    returned copy by its own digest and its differences (the grader's digest of the
    same values is the same); a long run's record is cut to a prefix and says so."""
    import numpy as np

    from grader.engine.worker.plans import TRACE_STEP_CHARS, WATCH_CHARS, WATCH_PREFIX, _Watch
    from grader.engine.worker.tables import digest

    ns = _namespace(COPIES)
    watch = _Watch(["q_learning_update"], ns, {})
    Q = np.zeros((3, 2))
    out = ns["q_learning_update"](Q, 0, 1, -1.0, 2, False, 0.5, 0.9)
    (args, kwargs, result, raised), *_ = watch.stop()["log"]["q_learning_update"]
    assert args[0] == {"__table__": digest(np.zeros((3, 2))), "changed": []}
    assert args[1:] == [0, 1, -1.0, 2, False, 0.5, 0.9] and kwargs == {} and raised is None
    assert result == {"__table__": digest(out), "from": 0, "changed": [[1, -0.5]]}
    assert digest(out) != digest(Q) and digest(-0.0 * Q) == digest(Q)

    ns = _namespace()
    watch = _Watch(["q_learning_update"], ns, {})
    for _ in range(WATCH_PREFIX + 10):
        ns["q_learning_update"](Q, 0, 1, -1.0, 2, False, 0.5, 0.9)
    record = watch.stop()
    assert watch.chars >= len(json.dumps(record["log"]))  # the budget errs on the safe side
    assert record["complete"] and record["log"]["q_learning_update"][0][2] == {"__same__": 0}
    assert record["log"]["q_learning_update"][0][0][0]["changed"] == [[1, -0.5]]
    watch = _Watch(["q_learning_update"], ns, {})
    for _ in range(WATCH_PREFIX + 10):
        ns["q_learning_update"](Q, 0, 1, -1.0, 2, False, 0.5, 0.9)
    record = watch.stop(steps=WATCH_CHARS // TRACE_STEP_CHARS)
    assert not record["complete"] and len(record["log"]["q_learning_update"]) == WATCH_PREFIX
