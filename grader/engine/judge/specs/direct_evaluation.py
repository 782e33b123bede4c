"""Specs of topic 03, direct (Monte Carlo) evaluation.

* ``discounted_returns``: a list (a 1-D array or tuple is accepted) of every
  ``G_t``, ``rtol = 1e-9``.
* ``mc_evaluate`` / ``mc_evaluate_q``: the lecture's episodes and the 4x3 trials
  (every-visit by default, first-visit on request, gamma = 1 and < 1) and random
  episodes with revisits; dicts compared key by key (a missing key counts as 0),
  ``rtol = 1e-9``; the episodes must not be modified.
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
from grader.engine.judge.specs.model_based import random_episodes
from grader.engine.judge.specs.public import selfcheck_public

EXACT = {"rtol": 1e-9, "atol": 1e-12}


def _returns_compare(got, want):
    if isinstance(got, np.ndarray) and got.ndim == 1 or isinstance(got, tuple):
        got = list(got)
    if not isinstance(got, list):
        return check.fail(
            check.MSG_TYPE.format(want="a list of floats", got=check.kind(got)),
            check.REASON_TYPE.format(want="a list", got=check.kind(got)),
        )
    if len(got) != len(want):
        return check.fail(
            check.MSG_LENGTH.format(want=len(want), got=len(got)),
            check.REASON_SHAPE.format(want=len(want), got=len(got)),
            expected=check.fmt(want),
            got=check.fmt(got),
        )
    return check.close_array(got, want, name="G", **EXACT)


def _discounted_returns(variant: int) -> list[Case]:
    judge = vj(_returns_compare)
    cases = selfcheck_public("direct_evaluation.discounted_returns", lambda e, plan: judge)
    cases += [
        Case("hidden", call([-1, -1, 10], 1.0), judge, hidden_label="3 int rewards, gamma = 1"),
        Case("hidden", call([1, 0, 0, 2], 0.5), judge, hidden_label="4 int rewards, gamma = 0.5"),
    ]
    rng = hidden_rng("direct_evaluation.discounted_returns", variant)
    cases.append(Case("hidden", call([5.0], 0.9), judge, hidden_label="a single reward"))
    for n, gamma in ((12, 0.9), (30, 0.99)):
        rewards = [float(v) for v in np.round(rng.normal(size=n), 3)]
        cases.append(
            Case(
                "hidden", call(rewards, gamma), judge, hidden_label=f"{n} rewards, gamma = {gamma}"
            )
        )
    # "a list or array": arrays too (``if not rewards:`` raises on one)
    floats = np.round(rng.normal(size=7), 3)
    cases.append(
        Case("hidden", call(floats, 0.9), judge, hidden_label="a float array of 7 rewards")
    )
    ints = rng.integers(-3, 4, size=5)
    cases.append(Case("hidden", call(ints, 0.5), judge, hidden_label="an int array of 5 rewards"))
    return cases


def _mc_cases(qid: str, variant: int, name: str) -> list[Case]:
    def compare(g, w):
        return check.close_mapping(g, w, name=name, **EXACT)

    judge = unchanged_judge(compare, ["episodes"], (0,))
    cross, grid = assignments.CROSS_EPISODES, assignments.GRID_TRIALS
    cases = selfcheck_public(qid, lambda e, plan: judge, unchanged=True)
    for args, label in (
        ((cross, 1.0), "the lecture's four A-E episodes, gamma = 1"),
        ((grid, 1.0, True), "the three 4x3 trials, gamma = 1, first_visit = True"),
    ):
        cases.append(Case("hidden", call(*args, check_unchanged=True), judge, hidden_label=label))
    rng = hidden_rng(qid, variant)
    cases.append(
        Case(
            "hidden",
            call(grid, 0.9, check_unchanged=True),
            judge,
            hidden_label="the three 4x3 trials, gamma = 0.9",
        )
    )
    cases.append(
        Case(
            "hidden",
            call(cross[:0:-1], check_unchanged=True),
            judge,
            hidden_label="three of the A-E episodes, in another order, default arguments",
        )
    )
    for style, first, gamma in (("str", False, 0.95), ("tuple", True, 0.9), ("int", False, 1.0)):
        eps = random_episodes(rng, style, 6)
        cases.append(
            Case(
                "hidden",
                call(eps, gamma, first, check_unchanged=True),
                judge,
                hidden_label=f"random episodes with revisits ({style} states), "
                f"gamma = {gamma}, first_visit = {first}",
            )
        )
    return cases


SPECS = [
    Spec("direct_evaluation.discounted_returns", _discounted_returns),
    Spec(
        "direct_evaluation.mc_evaluate",
        lambda v: _mc_cases("direct_evaluation.mc_evaluate", v, "V"),
    ),
    Spec(
        "direct_evaluation.mc_evaluate_q",
        lambda v: _mc_cases("direct_evaluation.mc_evaluate_q", v, "Q"),
    ),
]
