"""Topic 05 -- Q-value iteration, Q-learning and SARSA.

With a known model, Q-value iteration repeats the one-step look-ahead

    Q_{k+1}(s, a) = sum_s' P(s' | s, a) [R(s, a, s') + gamma max_a' Q_k(s', a')].

Q-learning does the same from experience: after each observed ``(s, a, r, s')``
it moves ``Q(s, a)`` a step ``alpha`` towards the sample ``r + gamma max_a'
Q(s', a')``, whatever action is taken next (off-policy).  SARSA uses the action
``a'`` actually taken next instead of the max (on-policy), so it learns the value
of its own epsilon-greedy behaviour -- on CliffWalking the safer path.

Functions, in the order the notebook asks for them: :func:`q_value_iteration`,
:func:`greedy_policy`, :func:`q_learning_update`, :func:`sarsa_update`,
:func:`q_learning`, and the extra :func:`sarsa`.
"""

from __future__ import annotations

import numpy as np

from assignments.seeding import make_rng
from solutions.bandits import epsilon_greedy


def q_value_iteration(
    P: np.ndarray, R: np.ndarray, gamma: float, *, tol: float = 1e-8
) -> np.ndarray:
    """Q-value iteration on a known model until no entry changes by ``tol`` or more.

    ``P[s, a, s']`` and ``R[s, a, s']`` as produced by
    :func:`assignments.mdp.model_arrays` (terminal states have all-zero rows, so
    their values stay 0).  Starts from ``Q_0 = 0``.  Returns ``Q`` of shape
    ``(n_states, n_actions)``.
    """
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    expected_r = np.einsum("ijk,ijk->ij", P, R)
    Q = np.zeros(P.shape[:2])
    for _ in range(1_000_000):
        Q_next = expected_r + gamma * P @ Q.max(axis=1)
        if np.max(np.abs(Q_next - Q)) < tol:
            return Q_next
        Q = Q_next
    raise ValueError("Q-value iteration did not converge; with gamma = 1 every policy must end")


def greedy_policy(Q: np.ndarray) -> np.ndarray:
    """The greedy action of every state, ``argmax_a Q[s, a]`` (ties: lowest index)."""
    return np.argmax(np.asarray(Q), axis=1)


def q_learning_update(
    Q, s, a, r, s_next, terminated: bool, alpha: float, gamma: float
) -> np.ndarray:
    """``Q(s, a) += alpha (r + gamma max_a' Q(s', a') - Q(s, a))``, in place; returns ``Q``.

    When the step ``terminated`` the episode is over and the target is ``r``
    alone (no future value).
    """
    target = r if terminated else r + gamma * np.max(Q[s_next])
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


def sarsa_update(
    Q, s, a, r, s_next, a_next, terminated: bool, alpha: float, gamma: float
) -> np.ndarray:
    """``Q(s, a) += alpha (r + gamma Q(s', a') - Q(s, a))``, in place; returns ``Q``."""
    target = r if terminated else r + gamma * Q[s_next, a_next]
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


def q_learning(
    env, n_episodes: int, *, alpha: float, gamma: float, epsilon: float, seed: int
) -> np.ndarray:
    """Tabular Q-learning with epsilon-greedy behaviour (ties broken at random).

    The environment is reset with ``seed`` before the first episode; the
    behaviour's random numbers come from a generator made from the same seed.
    Returns ``Q`` of shape ``(n_states, n_actions)``.
    """
    rng = make_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        done = False
        while not done:
            a = epsilon_greedy(Q[s], epsilon, rng)
            s_next, r, terminated, truncated, _ = env.step(a)
            q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma)
            s = s_next
            done = terminated or truncated
    return Q


def sarsa(
    env, n_episodes: int, *, alpha: float, gamma: float, epsilon: float, seed: int
) -> np.ndarray:
    """Tabular SARSA: the same loop, but the target uses the next action actually chosen."""
    rng = make_rng(seed)
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        a = epsilon_greedy(Q[s], epsilon, rng)
        done = False
        while not done:
            s_next, r, terminated, truncated, _ = env.step(a)
            a_next = epsilon_greedy(Q[s_next], epsilon, rng)
            sarsa_update(Q, s, a, r, s_next, a_next, terminated, alpha, gamma)
            s, a = s_next, a_next
            done = terminated or truncated
    return Q
