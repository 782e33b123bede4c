"""Topic 06 -- exploration: epsilon schedules, exploration functions and UCB.

Epsilon-greedy explores forever and everywhere alike.  Three refinements:

- decay epsilon over time (:func:`epsilon_schedule`);
- be optimistic about what has rarely been tried: the lecture's exploration
  function ``f(u, n) = u + k / n`` adds a bonus that shrinks with the visit count
  ``n``.  We shift the count by one, ``u + k / (n + 1)``, so an untried action
  (``n = 0``) gets the largest *finite* bonus ``k`` (:func:`exploration_function`,
  :func:`explore_action`);
- upper confidence bounds for bandits, ``Q(a) + c sqrt(ln t / N(a))``
  (Sutton & Barto, eq. 2.10; :func:`ucb_action`).

Q-learning driven by the exploration function also puts the optimism into its
target, ``r + gamma max_a' f(Q(s', a'), N(s', a'))``, so the bonus of unexplored
regions propagates back to the states that lead to them
(:func:`q_learning_exploration`).
"""

from __future__ import annotations

import numpy as np


def exploration_function(u: float, n: int, k: float) -> float:
    """Optimistic value ``u + k / (n + 1)`` of an action with estimate ``u`` tried ``n`` times."""
    return u + k / (n + 1)


def explore_action(Q: np.ndarray, N: np.ndarray, s: int, k: float) -> int:
    """``argmax_a f(Q[s, a], N[s, a])``, ties broken towards the lowest index."""
    return int(np.argmax(Q[s] + k / (N[s] + 1.0)))


def epsilon_schedule(t: int, eps_start: float, eps_end: float, decay_steps: int) -> float:
    """Linear decay from ``eps_start`` (t = 0) to ``eps_end`` (t >= decay_steps), constant after."""
    if decay_steps <= 0 or t >= decay_steps:
        return float(eps_end)
    return float(eps_start + (eps_end - eps_start) * t / decay_steps)


def ucb_action(Q: np.ndarray, N: np.ndarray, t: int, c: float) -> int:
    """Upper-confidence-bound action at time step ``t`` (1-based).

    An arm never tried (``N = 0``) is taken first, the lowest index among them;
    otherwise ``argmax_a Q(a) + c sqrt(ln t / N(a))`` (ties: lowest index).
    """
    N = np.asarray(N, dtype=float)
    untried = np.flatnonzero(N == 0)
    if untried.size:
        return int(untried[0])
    return int(np.argmax(np.asarray(Q, dtype=float) + c * np.sqrt(np.log(t) / N)))


def q_learning_exploration(
    env, n_episodes: int, *, alpha: float, gamma: float, k: float, seed: int
) -> np.ndarray:
    """Q-learning that acts by :func:`explore_action` and bootstraps on optimistic values.

    After each step, first ``N(s, a) += 1``, then
    ``Q(s, a) += alpha (r + gamma max_a' f(Q(s', a'), N(s', a')) - Q(s, a))``
    (target ``r`` when the step terminated).  The only randomness is the
    environment's, reset with ``seed`` before the first episode.
    Returns ``Q`` of shape ``(n_states, n_actions)``.
    """
    Q = np.zeros((env.observation_space.n, env.action_space.n))
    N = np.zeros_like(Q)
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        done = False
        while not done:
            a = explore_action(Q, N, s, k)
            s_next, r, terminated, truncated, _ = env.step(a)
            N[s, a] += 1
            optimistic = np.max(Q[s_next] + k / (N[s_next] + 1.0))
            target = r if terminated else r + gamma * optimistic
            Q[s, a] += alpha * (target - Q[s, a])
            s = s_next
            done = terminated or truncated
    return Q
