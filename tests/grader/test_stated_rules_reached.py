"""Every rule a docstring states is reached by a hidden case: each of these mistakes
passed every self-check and every grader case before (issue 18), and now loses points
in its own question, while the differently written correct functions keep full marks."""

from __future__ import annotations

import pytest
from conftest import grade_cli, notebook, write_class
from fixtures.variants import GOOD

from assignments.questions import get_question

#: question -> a mistake that no case reached
UNREACHED = {
    # "a list or array": ``if not rewards`` raises on an array
    "direct_evaluation.discounted_returns": """
def discounted_returns(rewards, gamma):
    if not rewards:
        return []
    out, G = [], 0.0
    for r in reversed(rewards):
        G = r + gamma * G
        out.append(float(G))
    return out[::-1]
""",
    # int arrays, as the notebook's survey passes them: statistics.mean keeps the int type
    "model_based.expected_value_model_free": """
def expected_value_model_free(samples):
    import statistics
    return statistics.mean(samples)
""",
    # "ties go to the lowest index": a random choice among the tied actions
    "exploration.explore_action": """
def explore_action(Q, N, s, k):
    f = Q[s] + k / (N[s] + 1)
    return int(np.random.choice(np.flatnonzero(f == f.max())))
""",
    # "ln t": the count before this step
    "exploration.ucb_action": """
def ucb_action(Q, N, t, c):
    N = np.asarray(N, dtype=float)
    if (N == 0).any():
        return int(np.flatnonzero(N == 0)[0])
    return int(np.argmax(Q + c * np.sqrt(np.log(t - 1) / N)))
""",
    # "in place; returns Q": a copy returned, the caller's table left as it was
    "q_learning.q_learning_update": """
def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):
    Q = Q.copy()
    target = r if terminated else r + gamma * np.max(Q[s_next])
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
""",
    "q_learning.sarsa_update": """
def sarsa_update(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):
    Q = np.array(Q)
    target = r if terminated else r + gamma * Q[s_next, a_next]
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
""",
}


def _topic(qid: str) -> str:
    return get_question(qid).topic


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    root = tmp_path_factory.mktemp("stated-rules")
    students: dict[str, dict] = {}
    for qid, source in UNREACHED.items():
        name = get_question(qid).name
        students[f"wrong_{name}"] = {_topic(qid): notebook(_topic(qid), {name: source})}
    good: dict[str, dict[str, str]] = {}
    for qid in UNREACHED:
        name = get_question(qid).name
        good.setdefault(_topic(qid), {})[name] = GOOD[_topic(qid)][name]
    students["good"] = {topic: notebook(topic, sources) for topic, sources in good.items()}
    students["reference"] = {topic: notebook(topic) for topic in good}
    subs = write_class(root / "subs", students)
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", *UNREACHED)


@pytest.mark.parametrize("qid", sorted(UNREACHED))
def test_the_mistake_loses_points_in_its_own_question(book, qid):
    got = book["students"][f"wrong_{get_question(qid).name}"]["questions"]
    assert got[qid]["points"] < get_question(qid).points, got[qid]["message"]
    others = [q for q in got if q != qid and _topic(q) == _topic(qid)]  # its notebook's
    assert all(got[q]["points"] == get_question(q).points for q in others)


@pytest.mark.parametrize("student", ["good", "reference"])
def test_correct_functions_keep_full_marks(book, student):
    got = book["students"][student]["questions"]
    assert {q: g["points"] for q, g in got.items()} == {
        q: get_question(q).points for q in UNREACHED
    }
