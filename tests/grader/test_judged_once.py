"""Each mistake is judged once: a wrong graded update costs points in its own question
only (the learning function that calls it keeps full marks and names it); an update
written inside the learning function costs its update part, never its behaviour."""

from __future__ import annotations

import pytest
from conftest import grade_cli, notebook, write_class

from assignments.questions import get_question
from grader.engine.judge.specs import traces

#: the learning functions of the reference call these updates: a wrong update is the
#: student's only mistake, and the learning function's behaviour is right
WRONG_SARSA_UPDATE = """
def sarsa_update(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * np.max(Q[s_next])  # the max: Q-learning's
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
"""
WRONG_Q_TARGET = """
def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * Q[s_next, a]  # the same action, not the max
    Q[s, a] += alpha * (target - Q[s, a])
    return Q
"""
WRONG_EXPLORATION_TARGET = """
def q_learning_exploration(env, n_episodes, *, alpha, gamma, k, seed):
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    N = np.zeros_like(Q)
    for episode in range(n_episodes):
        s, _ = env.reset(seed=seed if episode == 0 else None)
        done = False
        while not done:
            a = explore_action(Q, N, s, k)
            s2, r, terminated, truncated, _ = env.step(a)
            N[s, a] += 1
            target = r if terminated else r + gamma * np.max(Q[s2])  # no optimism
            Q[s, a] += alpha * (target - Q[s, a])
            s, done = s2, terminated or truncated
    return Q
"""

STUDENTS = {
    "wrong_sarsa_update": ("q_learning", {"sarsa_update": WRONG_SARSA_UPDATE}),
    "wrong_q_target": ("q_learning", {"q_learning_update": WRONG_Q_TARGET}),
    "wrong_exploration_target": (
        "exploration",
        {"q_learning_exploration": WRONG_EXPLORATION_TARGET},
    ),
}
#: student -> (the update question it loses, the learning question it calls it from)
CHARGED = {
    "wrong_sarsa_update": ("q_learning.sarsa_update", "q_learning.sarsa"),
    "wrong_q_target": ("q_learning.q_learning_update", "q_learning.q_learning"),
    "wrong_exploration_target": (None, "exploration.q_learning_exploration"),
}


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    root = tmp_path_factory.mktemp("judged-once")
    students = {
        name: {topic: notebook(topic, sources, standalone=False)}
        for name, (topic, sources) in STUDENTS.items()
    }
    subs = write_class(root / "subs", students)
    qids = sorted({q for pair in CHARGED.values() for q in pair if q})
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", *qids)


@pytest.mark.parametrize("student", sorted(STUDENTS))
def test_a_wrong_update_costs_the_update_part_only(book, student):
    update, learner = CHARGED[student]
    questions = book["students"][student]["questions"]
    got = questions[learner]
    if update is not None:  # a graded callee: its mistake counts in its question alone
        assert questions[update]["points"] < get_question(update).points
        assert got["points"] == get_question(learner).points, got["message"]
        assert f"judged with your {get_question(update).name}" in got["message"]
        return
    assert got["points"] < get_question(learner).points
    failed = [c for c in got["cases"] if not c["passed"]]
    assert failed
    for case in failed:
        assert "behaviour" not in case["message"], case["message"]
        assert "update rule" in case["message"]
    assert "epsilon-greedy" not in got["message"] and "argmax" not in got["message"]


def test_not_judged_is_a_passing_part_that_says_so():
    v = traces.not_judged()
    assert v.passed and v.message == traces.MSG_NOT_JUDGED
    assert v.message == "not judged (the update differs; fix it first)"
