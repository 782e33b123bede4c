"""The lecture's own worked examples, pinned against the reference.

These numbers come from the lecture (slides and book), not from running the
reference: if one of these fails, the reference is wrong.
"""

from __future__ import annotations

import pytest

from assignments import CROSS_EPISODES, CROSS_POLICY, GRID_TRIALS, TD_EXAMPLE_STEPS, TD_EXAMPLE_V0
from solutions import bandits, direct_evaluation, model_based, td_learning


def test_exercise_2_1_greedy_probability():
    assert bandits.greedy_probability(0.5, 2) == pytest.approx(0.75)


def test_learned_transition_and_reward_of_c_east_d():
    T_hat, R_hat = model_based.estimate_model(CROSS_EPISODES)
    assert T_hat[("C", "east", "D")] == pytest.approx(0.75)
    assert T_hat[("C", "east", "A")] == pytest.approx(0.25)
    assert R_hat[("C", "east", "D")] == pytest.approx(-1.0)


def test_learned_model_values():
    T_hat, R_hat = model_based.estimate_model(CROSS_EPISODES)
    V = model_based.evaluate_learned_model(T_hat, R_hat, CROSS_POLICY, gamma=1.0)
    assert V["C"] == pytest.approx(4.0)
    assert V["B"] == pytest.approx(3.0)
    assert V["E"] == pytest.approx(3.0)
    assert V["D"] == pytest.approx(10.0)
    assert V["A"] == pytest.approx(-10.0)


def test_direct_evaluation_of_the_cross_episodes():
    V = direct_evaluation.mc_evaluate(CROSS_EPISODES, gamma=1.0)
    assert pytest.approx({"A": -10.0, "B": 8.0, "C": 4.0, "D": 10.0, "E": -2.0}) == V


def test_direct_evaluation_after_first_grid_trial():
    V = direct_evaluation.mc_evaluate(GRID_TRIALS[:1], gamma=1.0)
    assert V[(1, 3)] == pytest.approx(0.84)
    assert V[(2, 3)] == pytest.approx(0.92)


def test_direct_evaluation_of_3_2_after_three_trials():
    V = direct_evaluation.mc_evaluate(GRID_TRIALS, gamma=1.0)
    assert V[(3, 2)] == pytest.approx(-0.06)


def test_first_visit_differs_from_every_visit_on_trial_one():
    # (1, 3) is visited twice in trial 1: returns 0.80 and 0.88; first-visit keeps 0.80
    V = direct_evaluation.mc_evaluate(GRID_TRIALS[:1], gamma=1.0, first_visit=True)
    assert V[(1, 3)] == pytest.approx(0.80)


def test_td_example_with_d_equal_8():
    (s1, _, r1, n1), (s2, _, r2, n2) = TD_EXAMPLE_STEPS
    V = td_learning.td0_update(TD_EXAMPLE_V0, s1, r1, n1, alpha=0.5, gamma=1.0)
    assert V["B"] == pytest.approx(-1.0)
    V = td_learning.td0_update(V, s2, r2, n2, alpha=0.5, gamma=1.0)
    assert V["C"] == pytest.approx(3.0)
    assert TD_EXAMPLE_V0["B"] == 0.0, "td0_update must not mutate the caller's dict"


def test_td_target_on_the_grid():
    # after trial 1, V(2,3) = 0.92; trial 2 steps (1,3) -> (2,3) with -0.04: target 0.88
    V = direct_evaluation.mc_evaluate(GRID_TRIALS[:1], gamma=1.0)
    step = GRID_TRIALS[1][2]
    assert step[0] == (1, 3) and step[3] == (2, 3)
    V1 = td_learning.td0_update(V, step[0], step[2], step[3], alpha=1.0, gamma=1.0)
    assert V1[(1, 3)] == pytest.approx(0.88)
