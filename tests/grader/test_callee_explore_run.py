"""``explore_action`` inside ``q_learning_exploration`` graded on its own: a wrong
``explore_action`` beside a correct ``q_learning_exploration`` (which calls it, as the
notebook asks) costs points only in ``explore_action``; the caller keeps full marks and
names it; a caller wrong by itself beside the same callee still loses points.  Judged in
this process through the engine's own functions (:mod:`test_callee_tables`)."""

from __future__ import annotations

import inspect

import pytest
from test_callee_tables import CAP, SHORT_CAP, _grade

import solutions.exploration
from grader.engine.judge.specs.callees import MSG_CALLEE_QUESTION

COVERED = {
    ("exploration.q_learning_exploration", "exploration.explore_action"),
    ("exploration.q_learning_exploration", "exploration.exploration_function"),
}
QID = "exploration.q_learning_exploration"

#: ties go to the highest index (the docstring says the lowest)
HIGHEST_TIE = """
def explore_action(Q, N, s, k):
    f = Q[s] + k / (N[s] + 1.0)
    return int(len(f) - 1 - np.argmax(f[::-1]))
"""
#: ignores the visit counts: no exploration bonus at all
NO_BONUS = """
def explore_action(Q, N, s, k):
    return int(np.argmax(Q[s]))
"""
#: a correct caller written otherwise: int counts, the target through exploration_function
OTHERWISE = """
def q_learning_exploration(env, n_episodes, *, alpha, gamma, k, seed):
    n_s, n_a = env.observation_space.n, env.action_space.n
    Q = np.zeros((n_s, n_a))
    N = np.zeros((n_s, n_a), dtype=int)
    for episode in range(n_episodes):
        s, _ = env.reset(seed=seed) if episode == 0 else env.reset()
        done = False
        while not done:
            a = explore_action(Q, N, s, k)
            s2, r, terminated, truncated, _ = env.step(a)
            N[s, a] += 1
            best = max(exploration_function(Q[s2, b], N[s2, b], k) for b in range(n_a))
            target = r if terminated else r + gamma * best
            Q[s, a] += alpha * (target - Q[s, a])
            s, done = s2, terminated or truncated
    return Q
"""
#: the count shifted twice
SHIFTED_TWICE = """
def exploration_function(u, n, k):
    return u + k / (n + 2)
"""
#: explore_action through the exploration function, one call per action
VIA_F = """
def explore_action(Q, N, s, k):
    return int(np.argmax([exploration_function(Q[s, a], N[s, a], k) for a in range(Q.shape[1])]))
"""
#: wrong by itself beside the same exploration_function: no discount on the target
NO_GAMMA = OTHERWISE.replace("r + gamma * best", "r + best")
#: wrong by itself: the plain max Q(s') target, without the optimism
PLAIN_TARGET = OTHERWISE.replace(
    "max(exploration_function(Q[s2, b], N[s2, b], k) for b in range(n_a))", "np.max(Q[s2])"
)


def _namespace(*sources: str) -> dict:
    ns: dict = {}
    exec(inspect.getsource(solutions.exploration), ns)
    for source in sources:
        exec(source, ns)
    return ns


@pytest.mark.parametrize(
    ("callee", "caller", "only"),
    [(HIGHEST_TIE, None, None), (HIGHEST_TIE, OTHERWISE, ""), (NO_BONUS, None, "")],
    ids=["highest-tie", "highest-tie-otherwise", "no-bonus-stopped"],
)
def test_a_wrong_explore_action_costs_points_only_in_its_own_question(callee, caller, only):
    """(``only=""``: the hidden cases, which carry the points; the first runs them all.
    Without the bonus the runs never end: the grader's stop, here at 3,000 steps, is
    the callee's.)"""
    ns = _namespace(*([callee] + ([caller] if caller else [])))
    own = _grade("exploration.explore_action", ns)
    assert own.points < own.max_points
    got = _grade(QID, ns, only, SHORT_CAP if callee is NO_BONUS else CAP)
    assert got.points == got.max_points, [(c.label, c.message, c.parts) for c in got.cases]
    note = MSG_CALLEE_QUESTION.format(callee="explore_action", notebook="06_exploration.ipynb")
    assert got.message.endswith(note)


@pytest.mark.parametrize("callee", [HIGHEST_TIE, None], ids=["wrong-callee", "right-callee"])
def test_a_wrong_caller_beside_explore_action_still_loses_points(callee):
    ns = _namespace(*([callee] if callee else []), PLAIN_TARGET)
    got = _grade(QID, ns, "GridWorld")
    assert got.points < got.max_points, got.message


def test_the_reference_keeps_full_marks_naming_nothing():
    got = _grade(QID, _namespace())
    assert got.points == got.max_points and "judged with your" not in got.message


@pytest.mark.parametrize("explore", [None, VIA_F], ids=["inline-explore", "explore-via-f"])
def test_a_wrong_exploration_function_in_the_target_costs_points_only_in_its_own_question(
    explore,
):
    ns = _namespace(SHIFTED_TWICE, *([explore] if explore else []), OTHERWISE)
    own = _grade("exploration.exploration_function", ns)
    assert own.points < own.max_points
    got = _grade(QID, ns, "")
    assert got.points == got.max_points, [(c.label, c.message, c.parts) for c in got.cases]
    note = MSG_CALLEE_QUESTION.format(
        callee="exploration_function", notebook="06_exploration.ipynb"
    )
    assert note in got.message


@pytest.mark.parametrize("f", [SHIFTED_TWICE, None], ids=["wrong-f", "right-f"])
def test_a_caller_wrong_by_itself_beside_its_exploration_function_still_loses_points(f):
    ns = _namespace(*([f] if f else []), NO_GAMMA)
    got = _grade(QID, ns, "GridWorld")
    assert got.points < got.max_points, got.message
