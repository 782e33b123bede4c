"""One cause per gate, stop and hint: a reproducibility gate does not fire on a result
that is wrong everywhere, the grader's step cap is reported as the grader's stop, a
KeyError hint fits what was looked up, an exact comparison says so."""

from __future__ import annotations

import pytest
from conftest import grade_cli, notebook, write_class

from assignments.questions import get_question
from grader.engine.judge import check
from grader.engine.judge.score import MSG_GATE_WAIVED, MSG_STEP_STOP, REASON_STEP_STOP
from grader.engine.judge.specs import get_spec, seeds
from grader.engine.judge.verdict import HINT_KEY_OTHER, HINT_KEY_VALUES

INT_TABLE = """
def td0_online(env, policy, n_episodes, *, alpha, gamma, seed):
    policy = np.asarray(policy)
    V = np.zeros(env.observation_space.n, dtype=int)  # an int table: every update truncated
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        while True:
            s_next, r, terminated, truncated, _ = env.step(int(policy[s]))
            target = r if terminated else r + gamma * V[s_next]
            V[s] += alpha * (target - V[s])
            s = s_next
            if terminated or truncated:
                break
    return V
"""
CONSTANT_SEED = INT_TABLE.replace(", dtype=int", "").replace(
    "env.reset(seed=seed)", "env.reset(seed=0)"
)
NEVER_ENDS = """
def td0_online(env, policy, n_episodes, *, alpha, gamma, seed):
    V = np.zeros(env.observation_space.n)
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        while True:  # never stops at the end of an episode
            s, r, terminated, truncated, _ = env.step(int(policy[s]))
            if terminated or truncated:
                s, _ = env.reset()
    return V
"""
QID = "td_learning.td0_online"


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    root = tmp_path_factory.mktemp("one-cause")
    students = {
        name: {"td_learning": notebook("td_learning", {"td0_online": source})}
        for name, source in {
            "int_table": INT_TABLE,
            "constant_seed": CONSTANT_SEED,
            "never_ends": NEVER_ENDS,
        }.items()
    }
    subs = write_class(root / "subs", students)
    return grade_cli(subs, root / "out", "--jobs", "1", "--only", QID)


def _is_gate(case: dict) -> bool:
    return case["label"] in {c.label for c in get_spec(QID).cases() if c.gate}


def _gate(book, student):
    (gate,) = [c for c in book["students"][student]["questions"][QID]["cases"] if _is_gate(c)]
    return gate


def test_a_table_wrong_everywhere_is_not_also_charged_by_the_seed_gate(book):
    got = book["students"]["int_table"]["questions"][QID]
    assert got["points"] < get_question(QID).points
    assert not any(c["passed"] for c in got["cases"] if not _is_gate(c))
    assert _gate(book, "int_table")["message"] == MSG_GATE_WAIVED


def test_a_constant_seed_still_fails_the_gate(book):
    gate = _gate(book, "constant_seed")
    assert not gate["passed"] and gate["message"] == seeds.MSG_IGNORED


def test_the_step_cap_is_the_graders_stop_in_public_and_hidden_cases(book):
    cap = "100,000"
    cases = book["students"]["never_ends"]["questions"][QID]["cases"]
    public = [c for c in cases if c["public"] and not _is_gate(c)]
    hidden = [c for c in cases if not c["public"]]
    assert any(c["message"] == MSG_STEP_STOP.format(cap=cap) for c in public)
    assert hidden and all(c["message"] == REASON_STEP_STOP.format(cap=cap) for c in hidden)
    assert not any("raised" in c["message"] for c in cases)


@pytest.mark.parametrize(
    ("line", "hint"),
    [
        ("cell 3, line 4, in td0_update: V[s] = V[s] + alpha * (r - V[s])", HINT_KEY_VALUES),
        ("cell 3, line 4, in f: return Q[(s, a)]", HINT_KEY_VALUES),
        ("cell 5, line 9, in evaluate_learned_model: a = policy[s]", HINT_KEY_OTHER),
        ("cell 5, line 9, in f: p = T_hat[(s, a, t)] * V[t]", HINT_KEY_OTHER),
    ],
)
def test_a_key_error_hint_fits_what_was_looked_up(line, hint):
    v = check.raised({"type": "KeyError", "message": "'s'", "where": line})
    assert v.hint == hint


def test_an_exact_comparison_does_not_speak_of_a_tolerance():
    v = check.exact_int(2, 1, where="action")
    assert not v.passed and "tolerance" not in v.reason and v.reason == check.REASON_EXACT


def test_a_selected_public_case_shows_what_the_function_returned():
    import assignments
    from grader.engine.judge.specs.base import Outcome
    from solutions.model_based import estimate_model

    spec = get_spec("model_based.estimate_model")
    case, expected = spec.cases()[0], spec.expected()[0]
    T, R = estimate_model(assignments.CROSS_EPISODES)
    wrong = ({k: v * 0.5 for k, v in T.items()}, R)  # what a student returned
    v = case.judge(Outcome(True, wrong, {"args_after": case.plan["args"]}), expected)
    assert not v.passed and v.got == check.fmt(wrong)
    right = case.judge(Outcome(True, (T, R), {}), expected)
    assert right.passed
