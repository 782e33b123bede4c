"""Each function is graded on its own: a wrong callee beside a correct caller costs points
only in the callee's question, the caller keeps full marks and its feedback names the
callee; a wrong caller beside the same wrong callee still loses points (the attack)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import grade_cli, notebook, write_class
from fixtures.variants import MISTAKES

from assignments.questions import NOTEBOOKS, get_question
from grader.engine.judge.specs.callees import LINKS, MSG_CALLEE_QUESTION, REASON_CALLEE
from grader.engine.notebook import MSG_NOT_GRADED_CALLEE


def _mistake(name: str) -> dict[str, str]:
    return next(m for m in MISTAKES if m.name == name).sources


#: correct callers that call their graded callee where the reference computes inline
CALLING = {
    "expected_reward_next": """
def expected_reward_next(p, rewards):
    p = np.asarray(p, dtype=float)
    P = transition_probs(p)
    weighted = (p * np.asarray(rewards, dtype=float)).sum(axis=-1)
    return np.divide(weighted, P, out=np.zeros_like(P), where=P > 0)
""",
    "explore_action": """
def explore_action(Q, N, s, k):
    values = [exploration_function(Q[s, a], N[s, a], k) for a in range(Q.shape[1])]
    return int(np.argmax(values))
""",
}
#: a caller wrong by itself, with the wrong callee beside it: charged all the same
WRONG_MC_EVALUATE = """
def mc_evaluate(episodes, gamma=1.0, first_visit=False):
    total, count = {}, {}
    for episode in episodes:
        returns = discounted_returns([step[2] for step in episode], gamma)
        for (s, *_), G in zip(episode, returns):
            total[s] = total.get(s, 0.0) + G
            count[s] = count.get(s, 0) + 1
    return {s: total[s] / count[s] for s in total}  # ignores first_visit
"""

INVERTED_EPSILON = _mistake("inverted_epsilon")["epsilon_greedy"]
INVERTED_RESTYLED = INVERTED_EPSILON.replace(
    "    Q = np.asarray(Q)\n",
    '    """Pasted from notebook 01."""\n    Q = np.asarray(Q)  # estimates\n\n',
)
#: a q_learning that overrides its callee's answer: too greedy with a right callee
OVERRIDES_ITS_CALLEE = """
def q_learning(env, n_episodes, *, alpha, gamma, epsilon, seed):
    rng = make_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        done = False
        while not done:
            a = epsilon_greedy(Q[s], epsilon, rng)
            if rng.random() < 0.5:
                a = int(np.argmax(Q[s]))  # not what epsilon_greedy answered
            s_next, r, terminated, truncated, _ = env.step(a)
            q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma)
            s, done = s_next, terminated or truncated
    return Q
"""
#: student -> (topic, sources, the callee charged, its callers that keep full marks)
STUDENTS = {
    "wrong_returns": (
        "direct_evaluation",
        _mistake("returns_forward_sum"),
        "direct_evaluation.discounted_returns",
        ["direct_evaluation.mc_evaluate", "direct_evaluation.mc_evaluate_q"],
    ),
    "wrong_td_update": (
        "td_learning",
        _mistake("td_no_gamma"),
        "td_learning.td0_update",
        ["td_learning.td0_evaluate"],
    ),
    "wrong_transition_probs": (
        "model_based",
        {**_mistake("sums_wrong_axis"), "expected_reward_next": CALLING["expected_reward_next"]},
        "model_based.transition_probs",
        ["model_based.expected_reward_next"],
    ),
    "wrong_epsilon_greedy": (
        "bandits",
        {"epsilon_greedy": INVERTED_EPSILON},
        "bandits.epsilon_greedy",
        ["q_learning.q_learning", "q_learning.sarsa"],
    ),
    "wrong_exploration_function": (
        "exploration",
        {
            "exploration_function": "\ndef exploration_function(u, n, k):\n"
            "    return u + k / (n + 2)  # the count shifted twice\n",
            "explore_action": CALLING["explore_action"],
        },
        "exploration.exploration_function",
        ["exploration.explore_action"],
    ),
}
CONTROLS = {
    # the same callers, with a correct callee: full marks everywhere (honest control)
    "right_callees": {
        "model_based": notebook(
            "model_based",
            {"expected_reward_next": CALLING["expected_reward_next"]},
            standalone=False,
        ),
        "exploration": notebook(
            "exploration", {"explore_action": CALLING["explore_action"]}, standalone=False
        ),
    },
    # a run that overrides what its wrong epsilon_greedy answered: charged (attack)
    "overrides_its_callee": {
        "bandits": notebook("bandits", {"epsilon_greedy": INVERTED_EPSILON}),
        "q_learning": notebook(
            "q_learning",
            {"epsilon_greedy": INVERTED_EPSILON, "q_learning": OVERRIDES_ITS_CALLEE},
            standalone=False,
        ),
    },
    # a paste into 05 that is not notebook 01's graded (correct) epsilon_greedy: 05's own
    # code, charged in its callers (attack of the graded-callee rule)
    "pasted_differs": {
        "bandits": notebook("bandits"),
        "q_learning": notebook(
            "q_learning", {"epsilon_greedy": INVERTED_EPSILON}, standalone=False
        ),
    },
    # a wrong caller beside the wrong callee: both charged (attack)
    "both_wrong": {
        "direct_evaluation": notebook(
            "direct_evaluation",
            {**_mistake("returns_forward_sum"), "mc_evaluate": WRONG_MC_EVALUATE},
            standalone=False,
        )
    },
}


def _qids() -> list[str]:
    out = set()
    for _topic, _sources, callee, callers in STUDENTS.values():
        out |= {callee, *callers}
    return sorted(out)


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    root = tmp_path_factory.mktemp("callees")
    students = {
        name: {topic: notebook(topic, sources, standalone=False)}
        for name, (topic, sources, _c, _cs) in STUDENTS.items()
    }
    # the callee of another notebook, pasted into the callers' notebook as it asks (the
    # same code written out otherwise: it is the graded one)
    students["wrong_epsilon_greedy"]["q_learning"] = notebook(
        "q_learning", {"epsilon_greedy": INVERTED_RESTYLED}, standalone=False
    )
    students.update(CONTROLS)
    subs = write_class(root / "subs", students)
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", *_qids())


def test_every_graded_callee_is_covered():
    from test_callee_explore_run import COVERED as EXPLORE  # judged in this process
    from test_callee_tables import COVERED  # the learning runs' update rules, judged there

    assert {(link.caller, link.callee) for link in LINKS} == COVERED | EXPLORE | {
        (caller, callee) for _t, _s, callee, callers in STUDENTS.values() for caller in callers
    }


@pytest.mark.parametrize("student", sorted(STUDENTS))
def test_a_wrong_callee_costs_points_only_in_its_own_question(book, student):
    _topic, _sources, callee, callers = STUDENTS[student]
    got = book["students"][student]["questions"]
    assert got[callee]["points"] < get_question(callee).points
    name = get_question(callee).name
    notebook_file = NOTEBOOKS[get_question(callee).topic]
    for caller in callers:
        assert got[caller]["points"] == get_question(caller).points, got[caller]
        assert got[caller]["message"].endswith(
            MSG_CALLEE_QUESTION.format(callee=name, notebook=notebook_file)
        )
        hidden = [c for c in got[caller]["cases"] if not c["public"]]
        assert any(c["message"] == REASON_CALLEE.format(callee=name) for c in hidden)


def test_correct_callers_with_correct_callees_keep_full_marks_and_name_nothing(book):
    got = book["students"]["right_callees"]["questions"]
    for qid in (
        "model_based.expected_reward_next",
        "exploration.explore_action",
        "model_based.transition_probs",
        "exploration.exploration_function",
    ):
        assert got[qid]["points"] == get_question(qid).points, got[qid]
        assert got[qid]["message"] == f"all {len(got[qid]['cases'])} cases passed"


def test_a_run_not_taking_its_callees_answers_is_still_charged(book):
    got = book["students"]["overrides_its_callee"]["questions"]
    assert got["bandits.epsilon_greedy"]["points"] < 1
    assert got["q_learning.q_learning"]["points"] < get_question("q_learning.q_learning").points
    assert got["q_learning.sarsa"]["points"] == get_question("q_learning.sarsa").points


def test_a_wrong_paste_that_is_not_the_graded_callee_is_charged_in_its_callers(book):
    got = book["students"]["pasted_differs"]["questions"]
    assert got["bandits.epsilon_greedy"]["points"] == 2
    note = MSG_NOT_GRADED_CALLEE.format(callee="epsilon_greedy", notebook="01_bandits.ipynb")
    for qid in ("q_learning.q_learning", "q_learning.sarsa"):
        assert got[qid]["points"] < get_question(qid).points, got[qid]
        assert got[qid]["message"].endswith(note), got[qid]["message"]


def test_a_wrong_caller_beside_a_wrong_callee_is_still_charged(book):
    got = book["students"]["both_wrong"]["questions"]
    assert got["direct_evaluation.discounted_returns"]["points"] < 1
    assert (
        got["direct_evaluation.mc_evaluate"]["points"]
        < get_question("direct_evaluation.mc_evaluate").points
    )
    # mc_evaluate_q is the reference's: the wrong callee is not charged there
    assert (
        got["direct_evaluation.mc_evaluate_q"]["points"]
        == get_question("direct_evaluation.mc_evaluate_q").points
    )


@pytest.mark.parametrize(
    "value",
    [
        np.array([0.5, -1.25, 3.0]),
        np.array([np.nan, 1.0]),
        np.array([np.inf, -np.inf]),
        np.array([1e308, 1e308]),
        np.array([1, 2], dtype=np.int64),
        np.zeros((2, 2)),
        2.5,
        float("inf"),
        7,
        True,
        "east",
        None,
        np.float64(0.1),
        np.random.default_rng(0),
    ],
)
def test_the_watchs_fast_encoding_is_the_encoders(value):
    """The watch's fast path gives what the encoder gives, and a size never below the
    JSON it takes (the record's budget errs on the safe side)."""
    from grader.engine.worker.encoding import encode
    from grader.engine.worker.plans import _light

    plain, size = _light(value, {})
    assert plain == encode(value)
    assert size >= len(json.dumps(plain))


def test_the_watch_stops_recording_at_its_budget_and_says_so():
    """A callee called with large arguments fills the record's character budget: the
    record stops there and says it is incomplete (the judge then does not credit from
    it); a few small calls are recorded whole.  The calls themselves always run."""
    from grader.engine.worker.plans import WATCH_CHARS, _Watch

    ns = {"f": lambda s: len(s)}
    watch = _Watch(["f"], ns, {})
    assert [ns["f"]("ab"), ns["f"]("abc")] == [2, 3]
    small = watch.stop()
    assert small["complete"]
    assert small["log"]["f"] == [[["ab"], {}, 2, None], [["abc"], {}, 3, None]]

    big = "x" * (WATCH_CHARS // 10)
    watch = _Watch(["f"], ns, {})
    assert [ns["f"](big) for _ in range(12)] == [len(big)] * 12
    record = watch.stop()
    assert not record["complete"]
    assert 5 <= len(record["log"]["f"]) < 12
    assert ns["f"]("ab") == 2 and not hasattr(ns["f"], "__wrapped__")  # put back
