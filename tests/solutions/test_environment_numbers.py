"""Reference numbers that need an environment: value iteration on the 4x3 world and
FrozenLake, Figure 2.2's shape, Q-learning on CliffWalking."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import assignments  # noqa: F401  (registers the environments)
from assignments.mdp import model_from_env
from solutions import bandits, exploration, q_learning


@pytest.fixture(scope="module")
def grid():
    return gym.make("rlcourse/GridWorld4x3-v0")


def test_4x3_utilities_from_q_value_iteration(grid):
    P, R = model_from_env(grid)
    V = q_learning.q_value_iteration(P, R, gamma=1.0).max(axis=1)
    u = grid.unwrapped
    expected = {(3, 3): 0.918, (1, 3): 0.812, (1, 1): 0.705, (4, 1): 0.388}
    for cell, value in expected.items():
        assert V[u.state_of(cell)] == pytest.approx(value, abs=5e-4), cell


@pytest.mark.parametrize(("gamma", "expected"), [(0.9, 0.0689), (0.99, 0.5420)])
def test_frozenlake_optimal_start_value(gamma, expected):
    env = gym.make("FrozenLake-v1")
    P, R = model_from_env(env)
    V = q_learning.q_value_iteration(P, R, gamma=gamma, tol=1e-12).max(axis=1)
    assert V[0] == pytest.approx(expected, abs=5e-5)


@pytest.fixture(scope="module")
def testbed():
    return {
        eps: bandits.run_testbed(eps, runs=2000, steps=1000, seed=0) for eps in (0.0, 0.01, 0.1)
    }


def test_figure_2_2_ordering_at_step_1000(testbed):
    # average the last 20 steps: the ordering of single steps is the book's, with less noise
    reward = {eps: r[-20:].mean() for eps, (r, _) in testbed.items()}
    optimal = {eps: o[-20:].mean() for eps, (_, o) in testbed.items()}
    assert reward[0.0] < reward[0.01] < reward[0.1]
    assert optimal[0.0] < optimal[0.01] < optimal[0.1]
    assert testbed[0.1][0][-1] > testbed[0.0][0][-1]
    assert testbed[0.1][1][-1] > testbed[0.01][1][-1] > testbed[0.0][1][-1]


def test_figure_2_2_epsilon_0_1_levels(testbed):
    reward, optimal = testbed[0.1]
    assert reward[-100:].mean() == pytest.approx(1.36, abs=0.06)
    assert optimal[-100:].mean() == pytest.approx(0.80, abs=0.04)
    assert reward.shape == optimal.shape == (1000,)


def test_figure_2_2_first_step_is_random(testbed):
    # with all estimates 0 the first action is uniform: about 1/k of runs are optimal
    assert testbed[0.0][1][0] == pytest.approx(0.1, abs=0.03)


def _greedy_return(env, Q, max_steps=200):
    s, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(max_steps):
        s, r, terminated, truncated, _ = env.step(int(np.argmax(Q[s])))
        total += r
        if terminated or truncated:
            break
    return total


def test_q_learning_reaches_minus_13_on_cliffwalking():
    env = gym.make("CliffWalking-v1")
    Q = q_learning.q_learning(env, 500, alpha=0.5, gamma=1.0, epsilon=0.1, seed=0)
    assert _greedy_return(env, Q) == -13


def test_q_learning_exploration_reaches_minus_13_on_cliffwalking():
    env = gym.make("CliffWalking-v1")
    Q = exploration.q_learning_exploration(env, 300, alpha=0.5, gamma=1.0, k=10.0, seed=0)
    assert _greedy_return(env, Q) == -13


def test_q_learning_matches_value_iteration_on_the_grid(grid):
    P, R = model_from_env(grid)
    Q_star = q_learning.q_value_iteration(P, R, gamma=1.0)
    Q = q_learning.q_learning(grid, 3000, alpha=0.1, gamma=1.0, epsilon=0.3, seed=1)
    u = grid.unwrapped
    for cell in [(1, 1), (1, 3), (3, 3)]:
        s = u.state_of(cell)
        assert np.argmax(Q[s]) == np.argmax(Q_star[s]), cell
