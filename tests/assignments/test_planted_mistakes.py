"""A student's test of the self-checks: planted mistakes, as data.

Every mistake of the grader's library (``tests/grader/fixtures/variants.py``, each of
which the grader charges in its own question) and every mistake of the self-check
review below must FAIL the self-check of its question with a message that names the
cause; every correct variant of the grader's library (written differently from the
reference) must pass.  The review's own mistakes are also graded, cheaply (one class,
only their questions), and each must lose points in its question.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

from assignments.questions import get_question
from assignments.selfcheck import run_checks
from grader.commands import main as cli_main

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "grader"))  # the grader tests' student variants
from fixtures.classes import notebook, write_class  # noqa: E402
from fixtures.variants import GOOD, MISTAKES, PRELUDE, Mistake  # noqa: E402

#: what the self-check's message says for each mistake of the grader's library: its
#: cause where the case recognises it ("this looks like ..."), else the words that
#: name what went wrong
NAMED = {
    "greedy_forgets_explore": "this looks like the explore branch's own chance",
    "argmax_ties": "this looks like ties always given to the first best action",
    "explore_non_greedy_only": "this looks like exploring only among the other actions",
    "global_random": "this looks like random numbers drawn from np.random",
    "inverted_epsilon": "this looks like the two branches swapped",
    "never_counts": "this looks like a count that never grows",
    "overwrites_mean": "this looks like the estimate replaced by the reward",
    "testbed_no_exploration": "not about 0.1",
    "testbed_counts_not_fraction": "a multiple of 1/runs",
    "testbed_summed_reward": "the average reward is about 0",
    "exercise_2_1_wrong": "is not within 0.005 of the grader's value",
    "sums_wrong_axis": "this looks like a sum over the next states instead of over the rewards",
    "unweighted_reward": "this looks like an unweighted mean of the rewards",
    "nan_where_impossible": "your result has nan where p(s'|s,a) = 0",
    "counts_not_normalised": "sum to 1 over s'",
    "summed_rewards": "this looks like R_hat as the sum of the rewards",
    "unique_values_mean": "this looks like the mean of the distinct ages",
    "median_not_mean": "this looks like the median",
    "ignores_gamma": "this looks like a missing discount",
    "p_hat_wrong": "is not within 0.005 of the grader's value",
    "returns_forward_sum": "this looks like a sum from the start of the episode",
    "returns_no_gamma": "this looks like a missing discount",
    "always_first_visit": "these are the first-visit values",
    "episode_return_everywhere": "x the lecture's A-E episodes",
    "q_keyed_by_state": "key the returns by the pair (s, a)",
    "v_c_wrong": "is not within 0.005 of the grader's value",
    "td_no_gamma": "this looks like a missing discount",
    "td_no_old_value": "this looks like the old value left out",
    "td_key_error": "your function raised KeyError",
    "mutates_v0": "x V0 and the episodes are left unchanged",
    "online_reseeds": "this looks like a reseed every episode",
    "online_bootstraps_from_s": "this looks like a target that bootstraps on V(s)",
    "online_random_actions": "act with the policy's action of the current state",
    "ema_swapped": "this looks like alpha and 1 - alpha swapped",
    "weights_without_x0": "this looks like x0's weight left out",
    "td_v_c_wrong": "is not within 0.005 of the grader's value",
    "vi_no_gamma": "x two states, gamma = 0.9",
    "vi_wrong_axis": "x the lecture's 4x3 values, gamma = 1",
    "policy_axis_0": "this looks like the argmax taken over the states",
    "ignores_terminated": "this looks like a target that bootstraps after a terminal step",
    "uses_same_action": "this looks like a target on the same action a in s_next",
    "sarsa_uses_max": "this looks like Q-learning's target in SARSA",
    "q_learning_on_policy_target": "x CliffWalking: the greedy policy walks the optimal path",
    "q_learning_reseeds": "this looks like a reseed every episode",
    "bonus_k_over_n": "instead of a division by zero",
    "explore_ignores_bonus": "this looks like the bonus left out",
    "schedule_not_clamped": "this looks like a line that goes on past decay_steps",
    "ucb_no_sqrt": "this looks like the square root left out of the bonus",
    "plain_target": "this looks like a plain target",
    "never_counts_visits": "x CliffWalking (deterministic), 30 episodes",
}

#: the grader's mistakes the self-check does not catch yet: the grader replays the
#: learner's own run through its update rule, which the public cases do not do
NOT_CAUGHT = {"q_learning_greedy_only", "sarsa_off_policy"}


def _m(name: str, qid: str, source: str) -> Mistake:
    return Mistake(name, qid, {qid.split(".")[1]: source})


#: the self-check review's own planted mistakes (issue 22), with the cause each names
REVIEW: list[tuple[Mistake, str]] = [
    (
        _m(
            "returns_shifted",
            "direct_evaluation.discounted_returns",
            """
def discounted_returns(rewards, gamma):
    G, out = 0.0, []
    for r in reversed(list(rewards)):
        out.append(G)  # stored before adding the reward: G_{t+1} for step t
        G = r + gamma * G
    return out[::-1]
""",
        ),
        "this looks like a return shifted by one step",
    ),
    (
        _m(
            "returns_truth_of_array",
            "direct_evaluation.discounted_returns",
            """
def discounted_returns(rewards, gamma):
    if not rewards:
        return []
    G, out = 0.0, []
    for r in rewards[::-1]:
        G = r + gamma * G
        out.append(G)
    return out[::-1]
""",
        ),
        "x rewards as a numpy array",
    ),
    (
        _m(
            "mean_counted_after",
            "bandits.update_sample_average",
            """
def update_sample_average(Q, N, action, reward):
    Q[action] += (reward - Q[action]) / N[action]
    N[action] += 1
    return Q, N
""",
        ),
        "this looks like the visit counted after the update",
    ),
    (
        _m(
            "sarsa_reseeds",
            "q_learning.sarsa",
            """
def sarsa(env, n_episodes, *, alpha, gamma, epsilon, seed):
    rng = assignments.make_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    for episode in range(n_episodes):
        s, _ = env.reset(seed=seed)  # every episode
        a = epsilon_greedy(Q[s], epsilon, rng)
        done = False
        while not done:
            s2, r, terminated, truncated, _ = env.step(a)
            a2 = epsilon_greedy(Q[s2], epsilon, rng)
            Q[s, a] += alpha * ((r if terminated else r + gamma * Q[s2, a2]) - Q[s, a])
            s, a, done = s2, a2, terminated or truncated
    return Q
""",
        ),
        "this looks like a reseed every episode",
    ),
    (
        _m(
            "exploration_reseeds",
            "exploration.q_learning_exploration",
            """
def q_learning_exploration(env, n_episodes, *, alpha, gamma, k, seed):
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    N = np.zeros_like(Q)
    for episode in range(n_episodes):
        s, _ = env.reset(seed=seed)  # every episode
        done = False
        while not done:
            a = int(np.argmax(Q[s] + k / (N[s] + 1.0)))
            s2, r, terminated, truncated, _ = env.step(a)
            N[s, a] += 1
            best = np.max(Q[s2] + k / (N[s2] + 1.0))
            Q[s, a] += alpha * ((r if terminated else r + gamma * best) - Q[s, a])
            s, done = s2, terminated or truncated
    return Q
""",
        ),
        "this looks like a reseed every episode",
    ),
    (
        _m(
            "ucb_log_t_minus_1",
            "exploration.ucb_action",
            """
def ucb_action(Q, N, t, c):
    N = np.asarray(N, dtype=float)
    if (N == 0).any():
        return int(np.flatnonzero(N == 0)[0])
    return int(np.argmax(np.asarray(Q) + c * np.sqrt(np.log(t - 1) / N)))
""",
        ),
        "this looks like ln(t - 1) where the bound has ln t",
    ),
    (
        _m(
            "mean_of_ints_truncated",
            "model_based.expected_value_model_free",
            """
def expected_value_model_free(samples):
    total = 0
    for a in samples:
        total += a
    return total // len(samples)
""",
        ),
        "this looks like integer arithmetic",
    ),
    (
        _m(
            "ema_records_before",
            "td_learning.ema",
            """
def ema(xs, alpha, x0=0.0):
    out, m = [], x0
    for x in xs:
        out.append(m)  # the average before the sample
        m = (1 - alpha) * m + alpha * x
    return out
""",
        ),
        "this looks like a list shifted by one",
    ),
    (
        _m(
            "td_no_alpha",
            "td_learning.td0_update",
            """
def td0_update(V, s, r, s_next, alpha, gamma):
    V = dict(V)
    V[s] = r + gamma * V.get(s_next, 0.0)
    return V
""",
        ),
        "this looks like a missing learning rate",
    ),
]


def _namespace(mistake: Mistake) -> dict:
    """The reference of the mistake's notebook, with the mistaken function written in."""
    namespace = dict(vars(importlib.import_module(f"solutions.{mistake.topic}")))
    from solutions.bandits import epsilon_greedy, update_sample_average

    namespace.setdefault("epsilon_greedy", epsilon_greedy)
    namespace.setdefault("update_sample_average", update_sample_average)
    exec(PRELUDE, namespace)  # noqa: S102 -- the kit's own fixtures
    for source in mistake.sources.values():
        exec(source, namespace)  # noqa: S102
    namespace.update(mistake.answers)
    return namespace


def _verdict(mistake: Mistake):
    namespace = _namespace(mistake) if mistake.sources else dict(mistake.answers)
    with np.errstate(all="ignore"):
        report = run_checks(mistake.qid, namespace)
    return report.result(mistake.qid)


PLANTED = [(m, NAMED[m.name]) for m in MISTAKES if m.name not in NOT_CAUGHT] + REVIEW


def test_every_mistake_of_the_graders_library_is_listed():
    assert {m.name for m in MISTAKES} == set(NAMED) | NOT_CAUGHT
    assert not set(NAMED) & NOT_CAUGHT


@pytest.mark.parametrize(("mistake", "named"), PLANTED, ids=[m.name for m, _ in PLANTED])
def test_a_planted_mistake_fails_its_self_check_naming_the_cause(mistake, named):
    result = _verdict(mistake)
    text = "\n".join(result.lines())
    assert result.status == "failed", text
    assert named in text, f"{named!r} not in:\n{text}"
    assert "+=" not in text.split("input:")[0], "a message prints code"


@pytest.mark.parametrize("name", sorted(NOT_CAUGHT))
def test_the_known_gaps_still_pass_the_self_check(name):
    """Documented, so that closing a gap updates the list (the grader catches them)."""
    (mistake,) = [m for m in MISTAKES if m.name == name]
    assert _verdict(mistake).status == "passed"


GOOD_FUNCTIONS = [
    (topic, name)
    for topic, sources in GOOD.items()
    for name in sources
    if f"{topic}.{name}" != "bandits.run_testbed"  # a plain loop over 2000 runs: slow
]


@pytest.mark.parametrize(("topic", "name"), GOOD_FUNCTIONS, ids=lambda x: x)
def test_a_correct_variant_passes_its_self_check(topic, name):
    qid = f"{topic}.{name}"
    mistake = Mistake(f"good_{name}", qid, {name: GOOD[topic][name]})
    result = _verdict(mistake)
    assert get_question(qid).kind == "function"
    assert result.status == "passed", "\n".join(result.lines())


def test_a_correct_caller_of_a_wrong_callee_waits_for_it():
    """mc_evaluate is not judged while its discounted_returns fails: "fix it first"."""
    (shifted, _), *_ = REVIEW
    namespace = _namespace(shifted)
    exec(GOOD["direct_evaluation"]["mc_evaluate"], namespace)  # noqa: S102
    namespace["mc_evaluate"] = _calling_mc_evaluate(namespace)
    report = run_checks("direct_evaluation.mc_evaluate", namespace)
    result = report.result("direct_evaluation.mc_evaluate")
    assert result.status == "blocked"
    assert "fix discounted_returns first" in result.detail
    assert "a mistake in discounted_returns costs points only in discounted_returns" in (
        result.detail
    )
    assert report.result("direct_evaluation.discounted_returns").status == "failed"
    # with the callee fixed, the same caller is judged, and passes
    from solutions.direct_evaluation import discounted_returns

    namespace["discounted_returns"] = discounted_returns
    report = run_checks("direct_evaluation.mc_evaluate", namespace)
    assert report.result("direct_evaluation.mc_evaluate").status == "passed"
    assert report.result("direct_evaluation.discounted_returns") is None  # passing: not shown


def _calling_mc_evaluate(namespace: dict):
    source = """
def mc_evaluate(episodes, gamma=1.0, first_visit=False):
    total, count = {}, {}
    for episode in episodes:
        returns = discounted_returns([step[2] for step in episode], gamma)
        seen = set()
        for (s, *_), G in zip(episode, returns):
            if first_visit and s in seen:
                continue
            seen.add(s)
            total[s] = total.get(s, 0.0) + G
            count[s] = count.get(s, 0) + 1
    return {s: total[s] / count[s] for s in total}
"""
    exec(source, namespace)  # noqa: S102
    return namespace["mc_evaluate"]


@pytest.fixture(scope="module")
def review_book(tmp_path_factory):
    """The review's mistakes graded: one student per notebook and mistake slot."""
    root = tmp_path_factory.mktemp("review")
    students: dict[str, dict] = {}
    for mistake, _ in REVIEW:
        slot = 0
        while mistake.topic in students.get(f"s{slot}", {}):
            slot += 1
        students.setdefault(f"s{slot}", {})[mistake.topic] = (
            mistake,
            notebook(mistake.topic, mistake.sources),
        )
    owners = {}
    files = {}
    for student, notebooks in students.items():
        files[student] = {topic: nb for topic, (_, nb) in notebooks.items()}
        for mistake, _ in notebooks.values():
            owners[mistake.name] = student
    write_class(root / "subs", files)
    qids = sorted({m.qid for m, _ in REVIEW})
    status = cli_main(
        [
            "grade",
            str(root / "subs"),
            "--out",
            str(root / "out"),
            "--quiet",
            "--jobs",
            "2",
            "--only",
            *qids,
        ]
    )
    assert status == 0
    import json

    return json.loads((root / "out" / "gradebook.json").read_text()), owners


@pytest.mark.parametrize(("mistake", "named"), REVIEW, ids=[m.name for m, _ in REVIEW])
def test_the_grader_charges_a_review_mistake_in_its_question(review_book, mistake, named):
    book, owners = review_book
    question = book["students"][owners[mistake.name]]["questions"][mistake.qid]
    assert question["points"] < get_question(mistake.qid).points, question
