"""Properties of the reference beyond the lecture's numbers: edge cases, independent
re-derivations on random inputs, and determinism of every random function."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import assignments  # noqa: F401
from assignments.seeding import make_rng
from solutions import bandits, direct_evaluation, exploration, model_based, q_learning, td_learning


def random_dynamics(rng, n_states=4, n_actions=3, n_rewards=3):
    """A random four-argument p(s', r | s, a) with some zero-probability transitions."""
    p = rng.random((n_states, n_actions, n_states, n_rewards))
    p[rng.random(p.shape[:3]) < 0.4] = 0.0
    p[:, :, 0, :] += 1e-3  # keep every (s, a) row non-empty
    return p / p.sum(axis=(2, 3), keepdims=True), rng.normal(size=n_rewards)


@pytest.mark.parametrize("seed", range(5))
def test_dynamics_equations_against_loops(seed):
    p, rewards = random_dynamics(make_rng(seed))
    S, A, _, K = p.shape
    P = model_based.transition_probs(p)
    r_sa = model_based.expected_reward(p, rewards)
    r_sas = model_based.expected_reward_next(p, rewards)
    np.testing.assert_allclose(P.sum(axis=2), 1.0)
    for s in range(S):
        for a in range(A):
            assert r_sa[s, a] == pytest.approx(
                sum(rewards[i] * p[s, a, t, i] for t in range(S) for i in range(K))
            )
            for t in range(S):
                mass = p[s, a, t].sum()
                want = 0.0 if mass == 0 else float(np.dot(rewards, p[s, a, t]) / mass)
                assert r_sas[s, a, t] == pytest.approx(want)
    # eq. 3.5 is eq. 3.6 averaged over s'
    np.testing.assert_allclose((P * r_sas).sum(axis=2), r_sa)


def test_expected_value_model_based_equals_model_free():
    ages = make_rng(3).integers(18, 30, size=500)
    assert model_based.expected_value_model_based(ages) == pytest.approx(
        model_based.expected_value_model_free(ages)
    )
    with pytest.raises(ValueError):
        model_based.expected_value_model_free([])


def test_discounted_returns_backwards():
    assert direct_evaluation.discounted_returns([1, 2, 3], 0.5) == pytest.approx(
        [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3]
    )
    assert direct_evaluation.discounted_returns([], 0.9) == []


def random_episodes(rng, n=6, states="ABCD"):
    episodes = []
    for _ in range(n):
        length = int(rng.integers(1, 7))
        seq = [states[i] for i in rng.integers(len(states), size=length)] + ["x"]
        episodes.append(
            [(s, "go", float(rng.integers(-3, 4)), t) for s, t in zip(seq, seq[1:], strict=False)]
        )
    return episodes


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("first_visit", [False, True])
def test_mc_evaluate_against_forward_sums(seed, first_visit):
    rng = make_rng(seed)
    episodes, gamma = random_episodes(rng), 0.8
    returns: dict = {}
    for ep in episodes:
        seen = set()
        for t, (s, *_rest) in enumerate(ep):
            G = sum(gamma**j * step[2] for j, step in enumerate(ep[t:]))
            if first_visit and s in seen:
                continue
            seen.add(s)
            returns.setdefault(s, []).append(G)
    want = {s: float(np.mean(g)) for s, g in returns.items()}
    assert direct_evaluation.mc_evaluate(episodes, gamma, first_visit) == pytest.approx(want)
    Q = direct_evaluation.mc_evaluate_q(episodes, gamma, first_visit)
    assert {s: v for (s, _a), v in Q.items()} == pytest.approx(want)


def test_td0_evaluate_replays_in_order_and_keeps_v0():
    V0 = {"A": 1.0}
    V = td_learning.td0_evaluate([[("A", "a", 1.0, "B"), ("B", "a", 0.0, "x")]], 0.5, 0.9, V0)
    assert V["A"] == pytest.approx(1.0 + 0.5 * (1.0 + 0.9 * 0.0 - 1.0))
    assert V["B"] == pytest.approx(0.0)
    assert V0 == {"A": 1.0}


def test_ema_and_its_weights_agree():
    xs, alpha, x0 = make_rng(0).normal(size=7), 0.3, 2.0
    m = td_learning.ema(xs, alpha, x0)
    w = td_learning.ema_weights(len(xs), alpha)
    assert w.sum() == pytest.approx(1.0)
    assert m[-1] == pytest.approx(np.dot(w[:-1], xs[::-1]) + w[-1] * x0)
    assert w[-1] == pytest.approx(0.7**7)


def test_q_updates_terminal_and_nonterminal():
    Q = np.array([[0.0, 1.0], [2.0, 4.0]])
    out = q_learning.q_learning_update(Q.copy(), 0, 0, 1.0, 1, False, 0.5, 0.9)
    assert out[0, 0] == pytest.approx(0.5 * (1.0 + 0.9 * 4.0))
    out = q_learning.q_learning_update(Q.copy(), 0, 0, 1.0, 1, True, 0.5, 0.9)
    assert out[0, 0] == pytest.approx(0.5)
    out = q_learning.sarsa_update(Q.copy(), 0, 0, 1.0, 1, 0, False, 0.5, 0.9)
    assert out[0, 0] == pytest.approx(0.5 * (1.0 + 0.9 * 2.0))


def test_exploration_helpers():
    assert exploration.exploration_function(1.0, 0, 2.0) == pytest.approx(3.0)
    assert exploration.exploration_function(1.0, 3, 2.0) == pytest.approx(1.5)
    Q, N = np.array([[1.0, 1.0, 0.0]]), np.array([[1, 1, 0]])
    assert exploration.explore_action(Q, N, 0, 3.0) == 2
    assert exploration.explore_action(Q, N, 0, 2.0) == 0  # a three-way tie: lowest index
    assert exploration.explore_action(Q, N, 0, 0.0) == 0
    assert exploration.epsilon_schedule(0, 1.0, 0.1, 10) == pytest.approx(1.0)
    assert exploration.epsilon_schedule(5, 1.0, 0.1, 10) == pytest.approx(0.55)
    assert exploration.epsilon_schedule(50, 1.0, 0.1, 10) == pytest.approx(0.1)
    assert exploration.ucb_action(np.array([5.0, 0.0, 0.0]), np.array([1, 0, 0]), 2, 1.0) == 1
    Q, N = np.array([1.0, 0.9]), np.array([10, 1])
    assert exploration.ucb_action(Q, N, 11, 1.0) == 1
    assert exploration.ucb_action(Q, N, 11, 0.0) == 0


def test_epsilon_greedy_frequencies_and_ties():
    rng = make_rng(0)
    Q = np.array([0.0, 2.0, 2.0, 1.0])
    picks = np.bincount([bandits.epsilon_greedy(Q, 0.2, rng) for _ in range(20_000)], minlength=4)
    # greedy set {1, 2}: each 0.4 + 0.05, others 0.05; 6-sigma bounds, false-fail < 1e-8
    expected = np.array([0.05, 0.45, 0.45, 0.05]) * 20_000
    assert np.all(np.abs(picks - expected) < 6 * np.sqrt(expected))


def test_update_sample_average_is_the_mean():
    Q, N = np.zeros(3), np.zeros(3)
    for r in [1.0, 2.0, 6.0]:
        Q, N = bandits.update_sample_average(Q, N, 1, r)
    assert Q[1] == pytest.approx(3.0)
    assert N[1] == 3


def _run_random(fn_name):
    env = gym.make("rlcourse/GridWorld4x3-v0")
    if fn_name == "run_testbed":
        return bandits.run_testbed(0.1, runs=50, steps=50, seed=7)
    if fn_name == "td0_online":
        policy = np.ones(env.observation_space.n, dtype=int)
        return td_learning.td0_online(env, policy, 20, alpha=0.1, gamma=0.9, seed=7)
    if fn_name == "q_learning":
        return q_learning.q_learning(env, 20, alpha=0.1, gamma=0.9, epsilon=0.2, seed=7)
    if fn_name == "sarsa":
        return q_learning.sarsa(env, 20, alpha=0.1, gamma=0.9, epsilon=0.2, seed=7)
    if fn_name == "q_learning_exploration":
        return exploration.q_learning_exploration(env, 20, alpha=0.1, gamma=0.9, k=1.0, seed=7)
    if fn_name == "epsilon_greedy":
        rng = make_rng(7)
        return [bandits.epsilon_greedy(np.zeros(5), 0.5, rng) for _ in range(50)]
    raise KeyError(fn_name)


RANDOM_FUNCTIONS = [
    "run_testbed",
    "td0_online",
    "q_learning",
    "sarsa",
    "q_learning_exploration",
    "epsilon_greedy",
]


@pytest.mark.parametrize("fn_name", RANDOM_FUNCTIONS)
def test_same_seed_same_output(fn_name):
    a, b = _run_random(fn_name), _run_random(fn_name)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_reference_leaves_global_random_state_alone():
    import random

    np_state = np.random.get_state()[1].copy()  # noqa: NPY002 (checking it is untouched)
    py_state = random.getstate()
    for name in RANDOM_FUNCTIONS:
        _run_random(name)
    assert np.array_equal(np.random.get_state()[1], np_state)  # noqa: NPY002
    assert random.getstate() == py_state


def test_td0_online_approaches_policy_value():
    env = gym.make("rlcourse/GridWorld4x3-v0")
    from assignments.mdp import model_from_env

    P, R = model_from_env(env)
    u = env.unwrapped
    policy = q_learning.greedy_policy(q_learning.q_value_iteration(P, R, gamma=1.0))
    S = len(policy)
    P_pi = P[np.arange(S), policy]
    r_pi = (P[np.arange(S), policy] * R[np.arange(S), policy]).sum(axis=1)
    v = np.linalg.solve(np.eye(S) - P_pi, r_pi)
    V = td_learning.td0_online(env, policy, 3000, alpha=0.02, gamma=1.0, seed=0)
    start = u.state_of((1, 1))
    assert V[start] == pytest.approx(v[start], abs=0.05)
