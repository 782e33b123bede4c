"""Topic 01 -- multi-armed bandits (Sutton & Barto, ch. 2; lecture: "10 armed bandit").

A k-armed bandit has one state and k actions ("arms").  Pulling arm ``a`` pays a
random reward whose mean ``q*(a)`` is unknown; the agent keeps estimates ``Q(a)``
and must trade off *exploiting* the arm that looks best against *exploring* the
others.  Epsilon-greedy does both: with probability epsilon it picks an arm
uniformly at random, otherwise a greedy one.

Functions, in the order the notebook asks for them:

- :func:`greedy_probability` -- Exercise 2.1.
- :func:`epsilon_greedy` -- one action choice.
- :func:`update_sample_average` -- the incremental mean, eq. (2.3).
- :func:`run_testbed` -- the 10-armed testbed, Figure 2.2, vectorised over runs.
"""

from __future__ import annotations

import numpy as np

from assignments.envs.bandit import BanditBatch
from assignments.seeding import make_rng


def greedy_probability(epsilon: float, k: int) -> float:
    """Probability that epsilon-greedy picks the (unique) greedy action.

    The greedy action is chosen on the exploit branch (probability ``1 - epsilon``)
    and also, by chance, on the explore branch, which picks each of the ``k`` actions
    with probability ``epsilon / k``.  Exercise 2.1 (k = 2, epsilon = 0.5) gives 0.75.
    """
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
    return 1.0 - epsilon + epsilon / k


def epsilon_greedy(Q: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """Choose an action epsilon-greedily from the value estimates ``Q`` (shape ``(k,)``).

    With probability ``epsilon`` return an action uniformly among all ``k``;
    otherwise return a greedy action (one with the largest ``Q``), breaking ties
    uniformly at random -- ``np.argmax`` alone would always prefer the lowest index,
    which biases the agent while all estimates are still 0.
    """
    Q = np.asarray(Q, dtype=float)
    if rng.random() < epsilon:
        return int(rng.integers(Q.size))
    best = np.flatnonzero(Q.max() == Q)
    return int(rng.choice(best))


def update_sample_average(
    Q: np.ndarray, N: np.ndarray, action: int, reward: float
) -> tuple[np.ndarray, np.ndarray]:
    """Add one observed ``reward`` of ``action`` to its running mean (eq. 2.3).

    ``N(A) <- N(A) + 1`` and ``Q(A) <- Q(A) + (R - Q(A)) / N(A)``: the new mean
    moves towards the reward by a step of ``1 / N(A)``, so ``Q(A)`` always equals
    the average of the rewards seen for ``A``, without storing them.  ``Q`` and
    ``N`` are updated in place and returned.
    """
    N[action] += 1
    Q[action] += (reward - Q[action]) / N[action]
    return Q, N


def run_testbed(
    epsilon: float, *, runs: int = 2000, steps: int = 1000, k: int = 10, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Sample-average epsilon-greedy on ``runs`` fresh k-armed problems (Figure 2.2).

    Every run draws its own ``q*(a) ~ N(0, 1)``, starts from ``Q = 0, N = 0`` and
    plays ``steps`` times.  All runs advance in lockstep: one step is a handful of
    numpy operations on arrays of shape ``(runs, k)``.

    Returns:
        ``(mean_reward, optimal_fraction)``, each of shape ``(steps,)``: the
        reward averaged over runs at every step, and the fraction of runs whose
        action at that step was an optimal arm ``argmax q*``.
    """
    rng = make_rng(seed)
    bandit = BanditBatch(runs, k=k, rng=rng)
    Q = np.zeros((runs, k))
    N = np.zeros((runs, k))
    rows = np.arange(runs)
    mean_reward = np.empty(steps)
    optimal_fraction = np.empty(steps)
    for t in range(steps):
        explore = rng.random(runs) < epsilon
        random_action = rng.integers(k, size=runs)
        # uniform tie-breaking: the largest random key among the maximal estimates
        is_best = Q.max(axis=1, keepdims=True) == Q
        greedy_action = np.argmax(np.where(is_best, rng.random((runs, k)), -1.0), axis=1)
        action = np.where(explore, random_action, greedy_action)
        reward = bandit.pull(action)
        N[rows, action] += 1
        Q[rows, action] += (reward - Q[rows, action]) / N[rows, action]
        mean_reward[t] = reward.mean()
        optimal_fraction[t] = np.mean(action == bandit.optimal_action)
    return mean_reward, optimal_fraction
