"""Specs of topic 05, Q-value iteration, Q-learning and SARSA.

* ``q_value_iteration``: ``Q`` compared with the reference's fixed point,
  ``atol = rtol = 1e-5`` (any stopping rule at ``tol <= 1e-8`` is far inside it;
  in-place/Gauss-Seidel sweeps reach the same fixed point).
* ``greedy_policy``: any argmax action per state is accepted (ties included).
* ``q_learning_update`` / ``sarsa_update``: replayed over sequences of
  transitions (terminal ones included, on a Q table whose terminal rows are not
  zero, so ignoring ``terminated`` shows); every snapshot ``rtol = 1e-9``.
* ``q_learning`` / ``sarsa``: on a recording environment, judged by their runs
  (:mod:`.learning_runs`).  False-fail rates over 400 seeds are in ``grader/README.md``.
"""

from __future__ import annotations

import numpy as np

from assignments.selfcheck.spec import Property
from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs.base import (
    IN_PLACE,
    Case,
    Outcome,
    Spec,
    call,
    hidden_rng,
    in_place_judge,
    sequence,
)
from grader.engine.judge.specs.base import value_judge as vj
from grader.engine.judge.specs.learning_runs import learning_cases, learning_setups  # noqa: F401
from grader.engine.judge.specs.model_based import random_mdp
from grader.engine.judge.specs.public import grader_arg, selfcheck_public

VI_TOL = {"rtol": 1e-5, "atol": 1e-5}
EXACT = {"rtol": 1e-9, "atol": 1e-12}


def _q_value_iteration(variant: int) -> list[Case]:
    from assignments.mdp import model_from_env

    judge = vj(lambda g, w: check.close_array(g, w, name="Q", **VI_TOL))
    grid = EnvArg.of("rlcourse/GridWorld4x3-v0").make()
    P, R = model_from_env(grid)
    cases = selfcheck_public("q_learning.q_value_iteration", lambda e, plan: judge)
    P2, R2 = model_from_env(EnvArg.of("rlcourse/Cross-v0").make())
    cases.append(Case("hidden", call(P2, R2, 0.9), judge, hidden_label="Cross, gamma = 0.9"))
    cases.append(Case("hidden", call(P, R, 0.9), judge, hidden_label="GridWorld4x3, gamma = 0.9"))
    lake = model_from_env(EnvArg.of("FrozenLake-v1").make())
    cases.append(Case("hidden", call(*lake, 0.9), judge, hidden_label="FrozenLake 4x4, gamma 0.9"))
    cliff = model_from_env(EnvArg.of("CliffWalking-v1").make())
    cases.append(
        Case(
            "hidden",
            call(*cliff, 1.0, tol=1e-10),
            judge,
            hidden_label="CliffWalking, gamma = 1, tol = 1e-10",
        )
    )
    rng = hidden_rng("q_learning.q_value_iteration", variant)
    for S, A, gamma in ((5, 3, 0.8), (7, 2, 0.95)):
        cases.append(
            Case(
                "hidden",
                call(*random_mdp(rng, S, A), gamma),
                judge,
                hidden_label=f"a random {S}-state MDP, gamma = {gamma}",
            )
        )
    return cases


def _argmax_compare(got, Q: np.ndarray) -> check.Verdict:
    Q = np.asarray(Q, dtype=float)
    arr = got
    if isinstance(arr, list | tuple):
        arr = (
            np.array(arr)
            if all(isinstance(v, int) and not isinstance(v, bool) for v in arr)
            else None
        )
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iu" or arr.shape != (Q.shape[0],):
        want = f"an int array of shape ({Q.shape[0]},)"
        return check.fail(
            check.MSG_TYPE.format(want=want, got=check.kind(got)),
            check.REASON_TYPE.format(want=want, got=check.kind(got)),
        )
    for s, a in enumerate(arr.tolist()):
        if not 0 <= a < Q.shape[1] or Q[s, a] < Q[s].max():
            best = np.flatnonzero(Q[s] == Q[s].max()).tolist()
            return check.fail(
                f"state {s}: action {a} is not greedy (greedy: {best}, Q[{s}] = {check.fmt(Q[s])})",
                "an action that is not greedy",
            )
    return check.ok(message="an argmax action in every state")


def _public_greedy(entry, plan: dict) -> Case:
    Q = np.asarray(plan_q(entry), dtype=float)
    return Case(
        entry.name,
        plan,
        vj(lambda g, w, Q=Q: _argmax_compare(g, Q)),
        public=True,
        expect=lambda ref: None,
    )


def plan_q(entry) -> np.ndarray:
    """The Q table a public greedy_policy case passes."""
    args = entry.inputs.args if isinstance(entry, Property) else entry.args
    return grader_arg(args[0], record=False)


def _greedy_policy(variant: int) -> list[Case]:
    cases = selfcheck_public("q_learning.greedy_policy", _public_greedy)
    Q = np.array([[0.0, 1.0, 0.5], [2.0, -1.0, 2.0], [-3.0, -2.0, -1.0]])
    cases.append(
        Case(
            "hidden",
            call(Q),
            vj(lambda g, w, Q=Q: _argmax_compare(g, Q)),
            expect=lambda ref: None,
            hidden_label="a 3x3 Q table with a tie",
        )
    )
    rng = hidden_rng("q_learning.greedy_policy", variant)
    for S, A in ((12, 4), (48, 4), (5, 2)):
        Q = np.round(rng.normal(size=(S, A)), 1)
        cases.append(
            Case(
                "hidden",
                call(Q),
                vj(lambda g, w, Q=Q: _argmax_compare(g, Q)),
                expect=lambda ref: None,
                hidden_label=f"a {S}x{A} Q table",
            )
        )
    return cases


def _update_cases(qid: str, variant: int, sarsa: bool) -> list[Case]:
    def judge(text):
        def j(outcome: Outcome, expected):
            got = outcome.value if isinstance(outcome.value, list) else []
            return check.snapshots(
                got,
                expected,
                text,
                lambda g, w: check.close_array(g, w, name="Q", **EXACT),
                None if outcome.ok else outcome.error,
            )

        return j

    def steps_of(transitions, alpha, gamma):
        out = []
        for s, a, r, s2, a2, term in transitions:
            out.append(
                [s, a, r, s2, a2, term, alpha, gamma]
                if sarsa
                else [s, a, r, s2, term, alpha, gamma]
            )
        return out

    Q0 = np.array([[0.0, 0.0], [1.0, 2.0], [4.0, 3.0]])
    public = [(0, 1, -1.0, 1, 0, False), (1, 0, -1.0, 2, 1, False), (2, 1, 10.0, 2, 0, True)]
    text = [
        f"(s={s}, a={a}, r={r}, s'={s2}" + (f", a'={a2}" if sarsa else "") + f", terminated={t})"
        for s, a, r, s2, a2, t in public
    ]

    def judge_for(entry, plan: dict):
        if plan["kind"] == "sequence":
            return judge([f"step {i + 1}" for i in range(len(plan["steps"]))])
        return vj(lambda g, w: check.close_array(g, w, name="Q", **EXACT))

    cases = selfcheck_public(qid, judge_for)
    cases.append(
        Case(
            "hidden",
            sequence([Q0], steps_of(public, 0.5, 0.9)),
            judge(text),
            hidden_label="3 steps on a 3x2 table, the last one terminal",
        )
    )
    rng = hidden_rng(qid, variant)
    for S, A, gamma in ((6, 3, 0.9), (4, 4, 1.0)):
        Q0 = np.round(rng.normal(size=(S, A)), 2)
        trans = []
        for _ in range(30):
            s, a, s2 = int(rng.integers(S)), int(rng.integers(A)), int(rng.integers(S))
            trans.append(
                (
                    s,
                    a,
                    float(np.round(rng.normal(), 2)),
                    s2,
                    int(rng.integers(A)),
                    bool(rng.random() < 0.2),
                )
            )
        alpha = float(np.round(rng.uniform(0.1, 0.9), 2))
        cases.append(
            Case(
                "hidden",
                sequence([Q0], steps_of(trans, alpha, gamma)),
                judge([f"step {i + 1}" for i in range(len(trans))]),
                hidden_label=f"30 random transitions on a {S}x{A} table, gamma = {gamma}",
            )
        )
        # "in place": the table passed in is the one updated (a caller relies on it)
        one = {**call(Q0, *steps_of(trans[:1], alpha, gamma)[0], check_unchanged=True), **IN_PLACE}
        same_q = in_place_judge(lambda g, w: check.close_array(g, w, name="Q", **EXACT))
        cases.append(Case("hidden", one, same_q, hidden_label=f"one update of a {S}x{A} table"))
    return cases


SPECS = [
    Spec("q_learning.q_value_iteration", _q_value_iteration),
    Spec("q_learning.greedy_policy", _greedy_policy),
    Spec(
        "q_learning.q_learning_update",
        lambda v: _update_cases("q_learning.q_learning_update", v, sarsa=False),
    ),
    Spec(
        "q_learning.sarsa_update", lambda v: _update_cases("q_learning.sarsa_update", v, sarsa=True)
    ),
    Spec(
        "q_learning.q_learning",
        lambda v: learning_cases("q_learning.q_learning", v, "Q-learning"),
        statistical=True,
    ),
    Spec(
        "q_learning.sarsa",
        lambda v: learning_cases("q_learning.sarsa", v, "SARSA"),
        statistical=True,
    ),
]
