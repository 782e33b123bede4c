"""The notebooks' experiments, run on the functions you wrote.

Each helper takes your functions as arguments, so that every curve in the
notebooks shows what *your* code does; nothing here learns on its own.

* :func:`play_bandit` -- many bandit problems at once (Figures 2.2-2.4, Exercise 2.5):
  your action choice per run, your update rule per run, the problems vectorised.
* :func:`constant_step_update` -- the update rule with a constant step size alpha
  (the exponential moving average of notebook 04), with the contract of
  ``update_sample_average``.
* :func:`record_episodes` -- episodes of a fixed policy as ``(s, a, r, s_next)`` steps.
* :func:`constant_alpha_mc` -- one episode of constant-alpha Monte Carlo, on your
  ``discounted_returns``.
* :func:`rms_curve` -- the RMS error of a value table after every episode of learning.

Randomness comes only from the seeds passed in (:func:`assignments.seeding.make_rng`).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any

import numpy as np

from assignments.envs.bandit import BanditBatch
from assignments.seeding import make_rng

__all__ = [
    "constant_alpha_mc",
    "constant_step_update",
    "play_bandit",
    "record_episodes",
    "rms_curve",
]

Step = tuple[Hashable, Any, float, Hashable]


def constant_step_update(alpha: float) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """An update rule like ``update_sample_average``, with the step 1/N replaced by alpha.

    ``N[a] += 1; Q[a] += alpha * (reward - Q[a])``: the estimate of each arm is the
    exponential moving average of its rewards, which forgets old rewards at the rate
    ``1 - alpha`` and so can follow values that drift.

    Args:
        alpha: The step size, in (0, 1].

    Returns:
        ``update(Q, N, action, reward) -> (Q, N)``, updating in place.
    """
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha must lie in (0, 1], got {alpha!r}")

    def update(Q: np.ndarray, N: np.ndarray, action: int, reward: float):
        N[action] += 1
        Q[action] += alpha * (reward - Q[action])
        return Q, N

    return update


def play_bandit(
    choose: Callable[[np.ndarray, np.ndarray, int, np.random.Generator], int],
    update: Callable[[np.ndarray, np.ndarray, int, float], Any],
    *,
    runs: int = 200,
    steps: int = 1000,
    k: int = 10,
    q0: float = 0.0,
    drift: float = 0.0,
    seed: int = 0,
    spread: bool = False,
) -> tuple[np.ndarray, ...]:
    """Play ``runs`` k-armed bandit problems side by side with one strategy.

    Every step, for every run ``i``: ``a = choose(Q[i], N[i], t, rng)`` (t counts
    from 1), all arms are pulled at once, then ``Q[i], N[i] = update(Q[i], N[i], a,
    r)``.  The update's *return value* is what is kept, so an update that returns new
    arrays works as well as one that changes them in place.

    The problems depend only on ``seed`` (not on the strategy), so two strategies
    played with one seed face the same problems.  With ``drift > 0`` the problem is
    nonstationary, as in Exercise 2.5: all ``q*(a)`` start at 0 and after every step
    each takes an independent step ``N(0, drift**2)``.

    Args:
        choose: The action rule, e.g. ``lambda Q, N, t, rng: epsilon_greedy(Q, 0.1, rng)``.
        update: The update rule with the contract of ``update_sample_average``.
        runs: Number of independent problems.
        steps: Steps per run.
        k: Arms per problem.
        q0: Initial estimates (5.0 for the optimistic agent of Figure 2.3).
        drift: Standard deviation of the random walk of ``q*`` per step.
        seed: Seeds the problems and, separately, the agent's ``rng``.
        spread: Also return the standard error of ``mean_reward`` at every step (the
            standard deviation of the rewards over the runs, over the square root of
            ``runs``): a band of two standard errors shows how much of a curve's
            wiggle is the noise of averaging only ``runs`` problems.

    Returns:
        ``(mean_reward, optimal_fraction)``, arrays of shape ``(steps,)``: the reward
        averaged over runs, and the fraction of runs whose arm was optimal, per step;
        with ``spread``, ``(mean_reward, optimal_fraction, reward_standard_error)``.
    """
    problems_rng, agent_rng = make_rng(seed), make_rng(10_000 + seed)
    bandit = BanditBatch(runs, k=k, rng=problems_rng)
    if drift > 0:
        bandit.q_star[:] = 0.0
    Q, N = np.full((runs, k), float(q0)), np.zeros((runs, k))
    Q_rows, N_rows = list(Q), list(N)  # row views: writing into them writes into Q and N
    mean_reward, optimal, error = np.empty(steps), np.empty(steps), np.empty(steps)
    for t in range(1, steps + 1):
        chosen = [choose(Q_rows[i], N_rows[i], t, agent_rng) for i in range(runs)]
        actions = np.array(chosen, dtype=int)
        rewards = bandit.pull(actions)
        optimal[t - 1] = bandit.is_optimal(actions).mean()
        mean_reward[t - 1] = rewards.mean()
        error[t - 1] = rewards.std(ddof=1) / np.sqrt(runs) if runs > 1 else 0.0
        for i, (a, r) in enumerate(zip(actions.tolist(), rewards.tolist(), strict=True)):
            q, n = update(Q_rows[i], N_rows[i], a, r)
            if q is not Q_rows[i]:  # an update that returns new arrays: keep them
                Q_rows[i][:] = q
            if n is not N_rows[i]:
                N_rows[i][:] = n
        if drift > 0:
            bandit.q_star += problems_rng.normal(0.0, drift, size=(runs, k))
    if spread:
        return mean_reward, optimal, error
    return mean_reward, optimal


def record_episodes(env: Any, policy: Sequence[int], n: int, seed: int) -> list[list[Step]]:
    """``n`` episodes following ``policy`` (an action per state), with labels for states.

    The environment is reset with ``seed`` before the first episode and without a
    seed before the others.  Steps are ``(label, action, reward, label_next)``; the
    action is written by name when the environment has ``action_names``.

    Args:
        env: A discrete Gymnasium environment whose ``unwrapped`` has ``label_of``.
        policy: An action per state index.
        n: Number of episodes.
        seed: Seeds the environment.

    Returns:
        A list of ``n`` episodes, each a list of steps.
    """
    world = env.unwrapped
    names = getattr(world, "action_names", None)
    episodes = []
    for i in range(n):
        s, _ = env.reset(seed=seed) if i == 0 else env.reset()
        steps, done = [], False
        while not done:
            a = int(policy[s])
            s_next, r, terminated, truncated, _ = env.step(a)
            name = names[a] if names is not None else a
            steps.append((world.label_of(s), name, float(r), world.label_of(s_next)))
            s, done = s_next, terminated or truncated
        episodes.append(steps)
    return episodes


def constant_alpha_mc(
    V: Mapping[Hashable, float],
    episode: Sequence[Step],
    alpha: float,
    discounted_returns: Callable[[Sequence[float], float], Sequence[float]],
    gamma: float = 1.0,
) -> dict[Hashable, float]:
    """One episode of constant-alpha Monte Carlo: ``V(S_t) += alpha (G_t - V(S_t))``.

    The returns ``G_t`` come from ``discounted_returns`` (yours, from notebook 03),
    and the states are updated in the order they were visited.

    Args:
        V: The values before the episode (not changed; a missing key means 0).
        episode: A list of steps ``(s, a, r, s_next)``.
        alpha: The step size.
        discounted_returns: ``discounted_returns(rewards, gamma) -> [G_0, G_1, ...]``.
        gamma: The discount factor.

    Returns:
        A new dict with the values after the episode.
    """
    V = dict(V)
    returns = discounted_returns([r for _, _, r, _ in episode], gamma)
    for (s, *_), G in zip(episode, returns, strict=True):
        V[s] = V.get(s, 0.0) + alpha * (float(G) - V.get(s, 0.0))
    return V


def rms_curve(
    learn: Callable[[dict, Sequence[Step]], Mapping[Hashable, float]],
    episodes: Sequence[Sequence[Step]],
    v_true: Mapping[Hashable, float],
    V0: Mapping[Hashable, float] | None = None,
) -> np.ndarray:
    """The RMS error over the states of ``v_true`` after every episode of learning.

    ``V = learn(V, episode)`` for each episode in turn, starting from ``V0``; after
    each one, ``sqrt(mean over s of (V(s) - v_true(s))**2)``, a missing key counting
    as 0.

    Args:
        learn: One episode of learning, e.g.
            ``lambda V, ep: td0_evaluate([ep], alpha=0.1, gamma=1.0, V0=V)``.
        episodes: The episodes, in order.
        v_true: The true value of every state the error is measured over.
        V0: The initial values (default: empty, all 0).

    Returns:
        Float array of shape ``(len(episodes),)``.
    """
    states = list(v_true)
    truth = np.array([v_true[s] for s in states], dtype=float)
    V: dict = dict(V0 or {})
    out = np.empty(len(episodes))
    for i, episode in enumerate(episodes):
        V = dict(learn(V, episode))
        estimate = np.array([V.get(s, 0.0) for s in states], dtype=float)
        out[i] = np.sqrt(np.mean((estimate - truth) ** 2))
    return out
