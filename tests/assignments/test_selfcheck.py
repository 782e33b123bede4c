"""The self-checks: the reference passes every public case; known-bad implementations fail
with the message a student needs; differently written correct ones pass; stubs, missing
names, exceptions and endless loops never stop the notebook; the random streams of the
student are left alone; the stored data is fresh and holds no numeric answer."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import json
import random
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

import assignments
from assignments.questions import QUESTIONS, get_question
from assignments.seeding import make_rng
from assignments.selfcheck import check, run_checks, skip_if_not_implemented
from assignments.selfcheck import messages as msg
from assignments.selfcheck.cases import CASES
from assignments.selfcheck.compare import Tolerance, compare
from assignments.selfcheck.data import EXPECTED_PATH
from assignments.selfcheck.runner import run_question
from grader.authoring.selfcheck_data import render
from grader.engine.judge.specs.answers import reference_answers

FUNCTION_QUESTIONS = [q.id for q in QUESTIONS if q.kind == "function"]


def reference_namespace(topic: str) -> dict:
    namespace = dict(vars(importlib.import_module(f"solutions.{topic}")))
    from solutions.bandits import epsilon_greedy, update_sample_average

    namespace.setdefault("epsilon_greedy", epsilon_greedy)
    namespace.setdefault("update_sample_average", update_sample_average)
    return namespace


def only(report):
    (result,) = report.results
    return result


def test_every_function_question_has_public_cases():
    assert set(CASES) == set(FUNCTION_QUESTIONS)
    for qid, cases in CASES.items():
        names = [c.name for c in cases]
        assert len(names) == len(set(names)), qid
        assert len(cases) >= 2, qid


@pytest.mark.parametrize("qid", FUNCTION_QUESTIONS)
def test_the_reference_passes(qid):
    result = only(run_checks(qid, reference_namespace(get_question(qid).topic)))
    assert result.status == "passed", "\n".join(result.lines())


def test_the_stored_expected_values_are_fresh():
    assert EXPECTED_PATH.read_text(encoding="utf-8") == render(), (
        "run python -m grader build-selfcheck"
    )


# ------------------------------------------------------------ known-bad implementations
def _ns(source: str, topic: str = "bandits") -> dict:
    namespace = reference_namespace(topic)
    exec(source, namespace)
    return namespace


BAD = [
    (
        "bandits.greedy_probability",
        "def greedy_probability(epsilon, k):\n    return 1 - epsilon\n",
        ["x ten arms, epsilon = 0.1", "expected: 0.91", "got:      0.9", "adds epsilon / k"],
    ),
    (
        "bandits.epsilon_greedy",
        "def epsilon_greedy(Q, epsilon, rng):\n"
        "    if rng.random() < epsilon:\n        return int(rng.integers(len(Q)))\n"
        "    return int(np.argmax(Q))\n",
        [
            "x epsilon = 0 breaks ties uniformly at random",
            "ties always given to the first best action",
        ],
    ),
    (
        "bandits.epsilon_greedy",
        "def epsilon_greedy(Q, epsilon, rng):\n"
        "    if rng.random() < epsilon:\n"
        "        others = [a for a in range(len(Q)) if a != np.argmax(Q)]\n"
        "        return int(rng.choice(others))\n"
        "    return int(rng.choice(np.flatnonzero(Q == Q.max())))\n",
        ["x the greedy action comes up with probability 1 - eps + eps/k", "ALL k actions"],
    ),
    (
        "bandits.epsilon_greedy",
        "def epsilon_greedy(Q, epsilon, rng):\n"
        "    if np.random.random() < epsilon:\n        return int(np.random.randint(len(Q)))\n"
        "    return int(np.random.choice(np.flatnonzero(Q == Q.max())))\n",
        ["x two generators from one seed give the same actions", "drawn from np.random"],
    ),
    (
        "bandits.update_sample_average",
        "def update_sample_average(Q, N, action, reward):\n"
        "    Q[action] += (reward - Q[action]) / (N[action] + 1)\n    return Q, N\n",
        ["(Q, N)[1][1]: expected 1.0, got 0.0", "a count that never grows"],
    ),
    (
        "bandits.run_testbed",
        "def run_testbed(epsilon, *, runs=2000, steps=1000, k=10, seed=0):\n"
        "    return np.zeros(steps), np.zeros(steps)\n",
        ["x epsilon = 1 (random play): 1/k optimal, reward about 0", "ITS problem"],
    ),
    (
        "direct_evaluation.mc_evaluate",
        "from solutions.direct_evaluation import mc_evaluate as _mc\n"
        "def mc_evaluate(episodes, gamma=1.0, first_visit=False):\n"
        "    return _mc(episodes, gamma, not first_visit)\n",
        ["V[(1, 2)]: expected 0.8, got 0.76", "these are the first-visit values"],
    ),
    (
        "td_learning.td0_update",
        "def td0_update(V, s, r, s_next, alpha, gamma):\n"
        "    V = dict(V)\n"
        "    V[s] = V.get(s, 0.0) + alpha * (r + gamma * V[s_next] - V.get(s, 0.0))\n"
        "    return V\n",
        ["your function raised KeyError: 'x'", "is worth 0", "did not run"],
    ),
    (
        "td_learning.td0_evaluate",
        "def td0_evaluate(episodes, alpha, gamma, V0=None):\n"
        "    V = V0 if V0 is not None else {}\n"
        "    for ep in episodes:\n        for s, a, r, t in ep:\n"
        "            V[s] = V.get(s, 0.0) + alpha * (r + gamma * V.get(t, 0.0) - V.get(s, 0.0))\n"
        "    return V\n",
        ["x V0 and the episodes are left unchanged", "copy it first, e.g. V0 = dict(V0)"],
    ),
    (
        "td_learning.ema_weights",
        "def ema_weights(n, alpha):\n    return alpha * (1 - alpha) ** np.arange(n + 1)\n",
        ["result[3]: expected 0.125, got 0.0625", "x0"],
    ),
    (
        "q_learning.q_learning_update",
        "def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):\n"
        "    Q[s, a] += alpha * (r + gamma * np.max(Q[s_next]) - Q[s, a])\n    return Q\n",
        ["x a step that terminates: no future value", "Q[0, 0]: expected 2.5, got 4.3"],
    ),
    (
        "q_learning.sarsa_update",
        "def sarsa_update(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):\n"
        "    target = r if terminated else r + gamma * np.max(Q[s_next])\n"
        "    Q[s, a] += alpha * (target - Q[s, a])\n    return Q\n",
        ["is the first where your result differs", "not the best one"],
    ),
    (
        "exploration.exploration_function",
        "def exploration_function(u, n, k):\n    return u + k / n\n",
        ["your function raised ZeroDivisionError", "instead of a division by zero"],
    ),
    (
        "exploration.ucb_action",
        "def ucb_action(Q, N, t, c):\n"
        "    return int(np.argmax(Q + c * np.sqrt(np.log(t) / (N + 1))))\n",
        ["x untried arms come first, lowest index", "result: expected 1, got 0"],
    ),
]


@pytest.mark.parametrize(
    ("qid", "source", "expected"), BAD, ids=[f"{q}-{i}" for i, (q, *_) in enumerate(BAD)]
)
def test_a_known_bad_implementation_fails_with_a_helpful_message(qid, source, expected):
    q = get_question(qid)
    with np.errstate(all="ignore"):
        result = only(run_checks(qid, _ns(source, q.topic)))
    text = "\n".join(result.lines())
    assert result.status == "failed", text
    for fragment in expected:
        assert fragment in text, f"{fragment!r} not in:\n{text}"


def test_the_rendered_failure_reads_as_specified():
    result = only(run_checks("bandits.greedy_probability", _ns(BAD[0][1])))
    hint = msg.CASE_HINT.format(hint=CASES["bandits.greedy_probability"][0].hint)
    assert result.lines()[:6] == [
        "bandits.greedy_probability " + "." * 26 + " FAIL (1/4 public cases)",
        "  x ten arms, epsilon = 0.1",
        "      input:    greedy_probability(epsilon=0.1, k=10)",
        "      expected: 0.91",
        "      got:      0.9",
        "      differs:  result: expected 0.91, got 0.9",
    ]
    assert result.lines()[6] == msg.CASE_CAUSE.format(
        cause=msg.CAUSE.format(
            means="the explore branch's own chance of the greedy action left out (only 1 - epsilon)"
        )
    )
    assert result.lines()[7] == hint


# --------------------------------------------------- correct, but written differently
GOOD = [
    (
        "bandits.epsilon_greedy",
        "def epsilon_greedy(Q, epsilon, rng):\n"
        "    Q = np.asarray(Q)\n"
        "    if rng.uniform() >= epsilon:\n"
        "        best = [a for a in range(len(Q)) if Q[a] == max(Q)]\n"
        "        return int(best[rng.integers(len(best))])\n"
        "    return int(rng.choice(len(Q)))\n",
    ),
    (
        "direct_evaluation.mc_evaluate",
        "def mc_evaluate(episodes, gamma=1.0, first_visit=False):\n"
        "    sums, counts = {}, {}\n"
        "    for ep in episodes:\n"
        "        seen = set()\n"
        "        for t, (s, a, r, s2) in enumerate(ep):\n"
        "            if first_visit and s in seen:\n                continue\n"
        "            seen.add(s)\n"
        "            G = sum(gamma ** j * step[2] for j, step in enumerate(ep[t:]))\n"
        "            sums[s] = sums.get(s, 0.0) + G\n            counts[s] = counts.get(s, 0) + 1\n"
        "    V = {s: sums[s] / counts[s] for s in sums}\n    V['x'] = 0.0\n    return V\n",
    ),
    (
        "td_learning.td0_update",
        "def td0_update(V, s, r, s_next, alpha, gamma):\n"
        "    V[s] = (1 - alpha) * V.get(s, 0) + alpha * (r + gamma * V.get(s_next, 0))\n"
        "    return V\n",
    ),
    (
        "td_learning.ema",
        "def ema(xs, alpha, x0=0.0):\n"
        "    out, m = [], x0\n"
        "    for x in xs:\n        m += alpha * (x - m)\n        out.append(m)\n"
        "    return out\n",
    ),
    (
        "q_learning.greedy_policy",
        "def greedy_policy(Q):\n"
        "    best = lambda s: max(range(Q.shape[1]), key=lambda a: (Q[s, a], a))\n"
        "    return np.array([best(s) for s in range(len(Q))])\n",
    ),
    (
        "q_learning.q_learning_update",
        "def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):\n"
        "    Q = Q.copy()\n"
        "    future = 0 if terminated else gamma * Q[s_next].max()\n"
        "    Q[s, a] = (1 - alpha) * Q[s, a] + alpha * (r + future)\n"
        "    return Q\n",
    ),
    (
        "exploration.explore_action",
        "def explore_action(Q, N, s, k):\n"
        "    values = [exploration_function(Q[s, a], N[s, a], k) for a in range(Q.shape[1])]\n"
        "    return values.index(max(values))\n",
    ),
]


@pytest.mark.parametrize(("qid", "source"), GOOD, ids=[q for q, _ in GOOD])
def test_a_correct_implementation_written_differently_passes(qid, source):
    result = only(run_checks(qid, _ns(source, get_question(qid).topic)))
    assert result.status == "passed", "\n".join(result.lines())


def test_q_learning_uses_the_students_epsilon_greedy_and_names_a_missing_one():
    namespace = reference_namespace("q_learning")

    def epsilon_greedy(Q, epsilon, rng):
        raise NotImplementedError("bandits.epsilon_greedy: paste your function from notebook 01")

    namespace["epsilon_greedy"] = epsilon_greedy
    # the reference q_learning calls solutions.bandits.epsilon_greedy; a notebook's calls its own
    exec(
        "def q_learning(env, n_episodes, *, alpha, gamma, epsilon, seed):\n"
        "    return epsilon_greedy(np.zeros(4), epsilon, make_rng(seed))\n",
        namespace,
    )
    result = only(run_checks("q_learning.q_learning", namespace))
    assert result.status == "failed"
    assert "your function called bandits.epsilon_greedy, which is not implemented yet" in "\n".join(
        result.lines()
    )


# --------------------------------------------------------------- robustness and form
def test_a_stub_is_not_attempted_and_a_missing_function_is_named():
    namespace = {
        "greedy_probability": _stub("bandits.greedy_probability"),
        "epsilon_gredy": lambda Q, eps, rng: 0,
    }
    report = run_checks("bandits", namespace)
    by_id = {r.qid: r for r in report.results}
    assert by_id["bandits.greedy_probability"].status == "not attempted"
    missing = by_id["bandits.epsilon_greedy"]
    assert missing.status == "missing"
    assert (
        "no function named 'epsilon_greedy' in this notebook; did you mean epsilon_gredy?"
        in missing.detail
    )
    assert by_id["bandits.ANSWER_EXERCISE_2_1"].status == "missing"
    assert not report.passed


def _stub(qid):
    def stub(*args, **kwargs):
        raise NotImplementedError(f"{qid}: not implemented yet")

    return stub


def test_a_misspelled_target_gets_suggestions(capsys):
    check("td_learning.td0_updat", namespace={})
    out = capsys.readouterr().out
    assert out.startswith("check('td_learning.td0_updat'): there is no question or topic")
    assert "Did you mean 'td_learning.td0_update'" in out


def test_check_of_the_notebook_guesses_the_topic(capsys):
    namespace = reference_namespace("exploration")
    check(namespace=namespace)
    assert msg.SUMMARY_ALL_PASSED.format(topic="exploration") in capsys.readouterr().out


@pytest.mark.parametrize(
    ("value", "status", "fragment"),
    [
        (None, "not attempted", "is still None"),
        ("0.75", "failed", "must be a number (int or float), got '0.75' of type str"),
        (float("nan"), "failed", "must be a finite number"),
        (True, "failed", "must be a number"),
        (3, "failed", "is not within 0.005 of the grader's value"),
        (0.5, "failed", "a salted hash of every value the grader accepts"),
        (0.75, "passed", "ANSWER_EXERCISE_2_1 = 0.75: right, to within 0.005"),
        (0.7549, "passed", "right, to within 0.005"),
        (0.7451, "passed", "right, to within 0.005"),
        (0.7562, "failed", "is not within 0.005"),
        (3 / 4, "passed", "right"),
    ],
)
def test_numeric_answers_are_checked_without_storing_them(value, status, fragment):
    result = only(run_checks("bandits.ANSWER_EXERCISE_2_1", {"ANSWER_EXERCISE_2_1": value}))
    assert result.status == status
    assert fragment in "\n".join(result.lines())


def test_an_endless_loop_is_stopped_with_the_time_limit():
    question = dataclasses.replace(get_question("td_learning.ema_weights"), time_limit=0.3)

    def ema_weights(n, alpha):
        while True:
            try:  # noqa: SIM105
                pass
            except Exception:  # a student's blanket except does not swallow the timer
                pass

    result = run_question(question, ema_weights, CASES[question.id], {})
    assert result.status == "failed"
    text = "\n".join(result.lines())
    assert "no result after 0.3 s; the grader allows 0.3 s" in text


def test_an_unusable_result_is_reported_not_raised():
    namespace = _ns("def estimate_model(episodes):\n    return None\n", "model_based")
    result = only(run_checks("model_based.estimate_model", namespace))
    assert result.status == "failed"
    assert "cannot read" in "\n".join(result.lines()) or "could not use" in "\n".join(
        result.lines()
    )


def test_the_checks_leave_the_students_random_streams_alone():
    np.random.seed(123)  # noqa: NPY002 -- the legacy global state must survive
    random.seed(123)
    student_rng = make_rng(5)
    want_np, want_py = np.random.random(3), [random.random() for _ in range(3)]  # noqa: NPY002
    want_rng = make_rng(5).random(3)
    np.random.seed(123)  # noqa: NPY002 -- the legacy global state must survive
    random.seed(123)
    namespace = _ns(BAD[3][1])  # an epsilon_greedy that draws from np.random
    namespace["rng"] = student_rng
    run_checks(["bandits.epsilon_greedy", "bandits.run_testbed"], namespace)
    assert np.array_equal(np.random.random(3), want_np)  # noqa: NPY002
    assert [random.random() for _ in range(3)] == want_py
    assert np.array_equal(student_rng.random(3), want_rng)


def test_skip_if_not_implemented_skips_stubs_and_closes_their_figures(capsys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    with skip_if_not_implemented():
        plt.figure()
        _stub("bandits.run_testbed")()
    assert plt.get_fignums() == before
    assert "needs run_testbed, which is not implemented yet -- question bandits.run_testbed" in (
        capsys.readouterr().out
    )
    with pytest.raises(ZeroDivisionError), skip_if_not_implemented():
        1 / 0  # noqa: B018


def test_compare_names_the_first_difference():
    diff = compare({"A": 1.0, "C": 4.0}, {"A": 1.0, "C": 9.0, "x": 0.0}, Tolerance(), "V")
    assert diff.where == "V['C']: expected 4.0, got 9.0"
    diff = compare(np.zeros((2, 3)), np.array([[0, 0, 0], [0, 1.0, 2.0]]), Tolerance(), "Q")
    assert diff.where == "Q[1, 1]: expected 0.0, got 1.0 (1 more difference)"
    assert compare([1.0, 2.0], np.array([1.0, 2.0 + 1e-12])) is None
    assert "expected a dict" in compare({"A": 1.0}, [1.0]).where


# ------------------------------------------------- nothing hidden, no answer, no reference
def _stored() -> dict:
    return json.loads(EXPECTED_PATH.read_text(encoding="utf-8"))["expected"]


def test_no_case_stores_a_numeric_answer():
    """Each numeric answer is a quantity of the lecture data; no public case may store it."""
    stored = _stored()
    assert not any("ANSWER" in key for key in stored)
    answers = reference_answers()
    assert set(answers) == {q.id for q in QUESTIONS if q.kind == "answer"}
    # the cases that use the same data select the asked quantities away
    from assignments.selfcheck.codec import decode

    def keys_of(key):
        value = decode(stored[key])
        values = value if isinstance(value, tuple) else (value,)
        return {k for v in values if isinstance(v, dict) for k in v}

    for key in stored:
        qid, name = key.split("::")[:2]
        if qid == "bandits.greedy_probability":
            case = next(c for c in CASES[qid] if c.name == name)
            assert (case.kwargs.get("epsilon"), case.kwargs.get("k")) != (0.5, 2)
        if qid == "model_based.estimate_model" and "A-E" in name:
            assert not any(k[:2] == ("C", "east") for k in keys_of(key))
        if qid.startswith("direct_evaluation.mc_evaluate") and ("A-E" in name):
            assert not keys_of(key) & {"C", ("C", "east")}
        if qid.startswith("direct_evaluation.mc_evaluate") and "three 4x3 trials" in name:
            assert not keys_of(key) & {(3, 2), ((3, 2), "north")}
    for case in CASES["td_learning.td0_update"]:
        assert not (case.args[1:2] in (("B",), ("C",)) and case.args[4:] == (0.5, 1.0))
    for case in CASES["td_learning.ema_weights"] + CASES["td_learning.ema"]:
        assert getattr(case, "args", ())[:2] != (10, 0.1)


def test_the_student_package_never_imports_the_reference_or_the_grader():
    root = Path(assignments.__file__).parent
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom | ast.Import):
                names = (
                    [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else [a.name for a in node.names]
                )
                assert not any(n.split(".")[0] in ("solutions", "grader") for n in names), path


def test_every_case_runs_in_well_under_its_time_limit():
    seconds = defaultdict(float)
    for qid in FUNCTION_QUESTIONS:
        result = only(run_checks(qid, reference_namespace(get_question(qid).topic)))
        seconds[qid] = result.seconds
        assert result.seconds < get_question(qid).time_limit / 3, (qid, result.seconds)
