"""Specs of topic 02, finite MDP dynamics and model-based learning.

* ``transition_probs``, ``expected_reward``, ``expected_reward_next``: random
  four-argument dynamics ``p(s', r | s, a)`` (some transitions impossible),
  compared entry by entry with ``rtol = 1e-7, atol = 1e-9``.
* ``estimate_model``: the lecture's episodes and random episodes with string,
  tuple and int states; both dicts compared key by key (a missing key counts as
  0), ``rtol = 1e-9``; the episodes must not be modified.
* ``expected_value_model_based`` / ``_model_free``: ``rtol = 1e-9``.
* ``evaluate_learned_model``: values of the policy in a learned model, compared
  with ``atol = rtol = 1e-4`` (any stopping rule of iterative evaluation to
  ``1e-6`` stays well inside it; an exact linear solve is fine too).
"""

from __future__ import annotations

import numpy as np

import assignments
from grader.engine.judge import check
from grader.engine.judge.specs.base import (
    Case,
    Spec,
    call,
    hidden_rng,
    unchanged_judge,
)
from grader.engine.judge.specs.base import value_judge as vj
from grader.engine.judge.specs.public import selfcheck_public

ARRAY_TOL = {"rtol": 1e-7, "atol": 1e-9}
EXACT = {"rtol": 1e-9, "atol": 1e-12}
VALUE_TOL = {"rtol": 1e-4, "atol": 1e-4}


def random_dynamics(rng: np.random.Generator, S: int, A: int, K: int):
    p = rng.random((S, A, S, K))
    p[rng.random(p.shape[:3]) < 0.4] = 0.0
    p[:, :, 0, :] += 1e-3
    p = p / p.sum(axis=(2, 3), keepdims=True)
    return p, np.round(rng.normal(size=K) * 3, 2)


def random_mdp(rng: np.random.Generator, S: int, A: int):
    p, rewards = random_dynamics(rng, S, A, 3)
    P = p.sum(axis=-1)
    weighted = np.einsum("uvwi,i->uvw", p, rewards)
    R = np.divide(weighted, P, out=np.zeros_like(P), where=P > 0)
    P[-1] = 0.0  # the last state is terminal
    R[-1] = 0.0
    return P, R


def _dynamics_cases(qid: str, variant: int, with_rewards: bool, name: str) -> list[Case]:
    judge = vj(lambda g, w: check.close_array(g, w, name=name, **ARRAY_TOL))
    # the lecture-style public example: 2 states, 2 actions, rewards (-1, +10)
    p = np.zeros((2, 2, 2, 2))
    p[0, 0, 0, 0], p[0, 0, 1, 1] = 0.25, 0.75
    p[0, 1, 1, 0] = 1.0
    p[1, 0, 0, 0], p[1, 0, 1, 0] = 0.5, 0.5
    p[1, 1, 1, 1] = 1.0
    rewards = np.array([-1.0, 10.0])
    args = (p, rewards) if with_rewards else (p,)
    cases = selfcheck_public(qid, lambda e, plan: judge)
    cases.append(
        Case("hidden", call(*args), judge, hidden_label="2 states, 2 actions, rewards [-1, 10]")
    )
    rng = hidden_rng(qid, variant)
    for S, A, K in [(4, 3, 3), (6, 2, 4), (3, 4, 2)]:
        p, rewards = random_dynamics(rng, S, A, K)
        args = (p, rewards) if with_rewards else (p,)
        cases.append(
            Case(
                "hidden",
                call(*args),
                judge,
                hidden_label=f"random dynamics, {S} states, {A} actions, {K} rewards",
            )
        )
    return cases


def random_episodes(rng: np.random.Generator, style: str, n: int) -> list[list[tuple]]:
    """Random recorded episodes over a small chain, with states in several styles."""
    labels = {
        "str": ["s0", "s1", "s2", "s3", "s4"],
        "int": [0, 1, 2, 3, 4],
        "tuple": [(1, 1), (1, 2), (2, 1), (2, 2), (3, 1)],
    }[style]
    actions = ["left", "right"] if style != "int" else [0, 1]
    episodes = []
    for _ in range(n):
        s = int(rng.integers(1, 4))
        ep = []
        for _ in range(30):
            a = int(rng.integers(2))
            move = (1 if a else -1) * (1 if rng.random() < 0.8 else -1)
            s_next = min(max(s + move, 0), 4)
            r = float(np.round(rng.normal(-1, 1), 2))
            ep.append((labels[s], actions[a], r, labels[s_next]))
            s = s_next
            if s in (0, 4):
                ep.append(
                    (
                        labels[s],
                        "exit" if style != "int" else 2,
                        10.0 if s == 4 else -10.0,
                        "x" if style != "int" else 99,
                    )
                )
                break
        episodes.append(ep)
    return episodes


def _model_compare(got, want):
    return check.close_tuple(
        got,
        want,
        [
            ("T_hat", lambda g, w: check.close_mapping(g, w, name="T_hat", **EXACT)),
            ("R_hat", lambda g, w: check.close_mapping(g, w, name="R_hat", **EXACT)),
        ],
    )


def _estimate_model(variant: int) -> list[Case]:
    judge = unchanged_judge(_model_compare, ["episodes"], (0,))
    cases = selfcheck_public("model_based.estimate_model", lambda e, plan: judge, unchanged=True)
    for episodes, label in (
        (assignments.CROSS_EPISODES, "the lecture's four A-E episodes"),
        (assignments.GRID_TRIALS, "the three 4x3 trials"),
    ):
        cases.append(
            Case("hidden", call(episodes, check_unchanged=True), judge, hidden_label=label)
        )
    rng = hidden_rng("model_based.estimate_model", variant)
    for style in ("str", "tuple", "int"):
        eps = random_episodes(rng, style, int(rng.integers(3, 8)))
        cases.append(
            Case(
                "hidden",
                call(eps, check_unchanged=True),
                judge,
                hidden_label=f"random episodes, {style} states",
            )
        )
    return cases


def _sample_cases(qid: str, variant: int) -> list[Case]:
    judge = vj(lambda g, w: check.close_number(g, w, **EXACT))
    cases = selfcheck_public(qid, lambda e, plan: judge)
    cases.append(
        Case("hidden", call([20, 22, 20, 25, 22, 20]), judge, hidden_label="6 samples, repeated")
    )
    rng = hidden_rng(qid, variant)
    for n in (1, 7, 40):
        samples = [int(v) for v in rng.integers(18, 30, size=n)]
        label = f"{n} sample" + ("s" if n != 1 else "")
        cases.append(Case("hidden", call(samples), judge, hidden_label=label))
    cases.append(
        Case(
            "hidden",
            call([float(v) for v in np.round(rng.normal(size=9), 2)]),
            judge,
            hidden_label="9 float samples",
        )
    )
    # "a list or an array": int arrays, as the notebook's own survey passes them (a mean
    # kept in the array's int type, statistics.mean's, would be truncated)
    for n in (5, 11):
        ints = rng.integers(18, 30, size=n)
        while float(ints.mean()).is_integer():
            ints = rng.integers(18, 30, size=n)
        cases.append(Case("hidden", call(ints), judge, hidden_label=f"an int array of {n} samples"))
    cases.append(
        Case(
            "hidden",
            call(np.round(rng.normal(size=6), 2)),
            judge,
            hidden_label="a float array of 6 samples",
        )
    )
    return cases


def _learned_policy(T_hat: dict) -> dict:
    """Some policy that takes, in every state, an action observed there."""
    policy = {}
    for s, a, _ in sorted(T_hat, key=repr):
        policy.setdefault(s, a)
    return policy


def _evaluate_learned_model(variant: int) -> list[Case]:
    from solutions.model_based import estimate_model

    def compare(g, w):
        return check.close_mapping(g, w, name="V", **VALUE_TOL)

    judge = unchanged_judge(compare, ["T_hat", "R_hat", "policy"], (0, 1, 2))
    T, R = estimate_model(assignments.CROSS_EPISODES)
    cases = selfcheck_public(
        "model_based.evaluate_learned_model", lambda e, plan: judge, unchanged=True
    )
    for gamma in (0.5,):  # gamma = 1 is the lecture's worked example (V(C) = 4): known
        cases.append(
            Case(
                "hidden",
                call(T, R, assignments.CROSS_POLICY, gamma, check_unchanged=True),
                judge,
                hidden_label=f"the model learned from the lecture's episodes, gamma = {gamma}",
            )
        )
    rng = hidden_rng("model_based.evaluate_learned_model", variant)
    for style, gamma in (("str", 0.9), ("tuple", 1.0), ("int", 0.8)):
        T, R = estimate_model(random_episodes(rng, style, 12))
        policy = {}
        for s, a, _s2 in sorted(T, key=repr):
            if a in ("right", 1, "exit", 2):
                policy[s] = a
        cases.append(
            Case(
                "hidden",
                call(T, R, policy, gamma, check_unchanged=True),
                judge,
                hidden_label=f"a model learned from random episodes ({style} states), "
                f"gamma = {gamma}",
            )
        )
    return cases


SPECS = [
    Spec(
        "model_based.transition_probs",
        lambda v: _dynamics_cases("model_based.transition_probs", v, False, "P"),
    ),
    Spec(
        "model_based.expected_reward",
        lambda v: _dynamics_cases("model_based.expected_reward", v, True, "r"),
    ),
    Spec(
        "model_based.expected_reward_next",
        lambda v: _dynamics_cases("model_based.expected_reward_next", v, True, "r"),
    ),
    Spec("model_based.estimate_model", _estimate_model),
    Spec(
        "model_based.expected_value_model_based",
        lambda v: _sample_cases("model_based.expected_value_model_based", v),
    ),
    Spec(
        "model_based.expected_value_model_free",
        lambda v: _sample_cases("model_based.expected_value_model_free", v),
    ),
    Spec("model_based.evaluate_learned_model", _evaluate_learned_model),
]
