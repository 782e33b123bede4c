"""Known mistakes, as code, whose results the self-checks recognise (never shipped).

A self-check case names the cause of a failure when the student's result equals
what a known mistaken version gives on the same inputs (a TD update without the
discount, Q-learning's max in SARSA's target, the visit counted after the update).
Those results are computed here, once, by ``python -m grader build-selfcheck``, and
stored beside the reference's in ``public_expected.json`` under
``"<qid>::<case>::<variant>"`` (:class:`assignments.selfcheck.spec.Cause`); the
code of a mistake stays with the grader, as the reference does.

``VARIANTS[qid][name]`` is the mistaken function; every variant a case names must
be here (the build fails otherwise), and each must differ from the reference on the
case that names it (a test checks it).  A few entries are *other correct* versions
the grader accepts as well (``Expect.also``: the visit counted after the target in
exploration Q-learning), so that the self-check accepts them too.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

import numpy as np

from solutions import exploration as _exploration
from solutions import model_based as _model_based
from solutions import td_learning as _td_learning


def _evaluate_no_gamma(T_hat, R_hat, policy, gamma):
    return _model_based.evaluate_learned_model(T_hat, R_hat, policy, 1.0)


def _expected_reward_unweighted(p, rewards):
    P = np.asarray(p).sum(axis=-1)
    return P.sum(axis=-1) * np.mean(rewards)


def _td0_no_old_value(V, s, r, s_next, alpha, gamma):
    V = dict(V)
    V[s] = alpha * (r + gamma * V.get(s_next, 0.0))
    return V


def _td0_online_bootstraps_from_s(env, policy, n_episodes, *, alpha, gamma, seed):
    V = np.zeros(env.observation_space.n)
    s, _ = env.reset(seed=seed)
    for episode in range(n_episodes):
        if episode > 0:
            s, _ = env.reset()
        while True:
            s_next, r, terminated, truncated, _ = env.step(int(policy[s]))
            target = r if terminated else r + gamma * V[s]
            V[s] += alpha * (target - V[s])
            s = s_next
            if terminated or truncated:
                break
    return V


def _ema_swapped(xs, alpha, x0=0.0):
    return _td_learning.ema(xs, 1.0 - alpha, x0)


def _q_same_action(Q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * Q[s_next, a]
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


def _ucb_no_sqrt(Q, N, t, c):
    N = np.asarray(N, dtype=float)
    if (N == 0).any():
        return int(np.flatnonzero(N == 0)[0])
    return int(np.argmax(np.asarray(Q) + c * np.log(t) / N))


def _td0_no_gamma(V, s, r, s_next, alpha, gamma):
    V = dict(V)
    v = V.get(s, 0.0)
    V[s] = v + alpha * (r + V.get(s_next, 0.0) - v)
    return V


def _td0_no_alpha(V, s, r, s_next, alpha, gamma):
    V = dict(V)
    V[s] = r + gamma * V.get(s_next, 0.0)
    return V


def _q_bootstraps_terminal(Q, s, a, r, s_next, terminated, alpha, gamma):
    Q[s, a] += alpha * (r + gamma * np.max(Q[s_next]) - Q[s, a])
    return Q


def _sarsa_max_target(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * np.max(Q[s_next])
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


def _sarsa_bootstraps_terminal(Q, s, a, r, s_next, a_next, terminated, alpha, gamma):
    Q[s, a] += alpha * (r + gamma * Q[s_next, a_next] - Q[s, a])
    return Q


def _estimate_model_reward_sum(episodes):
    counts, tried, reward_sum = defaultdict(int), defaultdict(int), defaultdict(float)
    for episode in episodes:
        for s, a, r, s_next in episode:
            counts[(s, a, s_next)] += 1
            tried[(s, a)] += 1
            reward_sum[(s, a, s_next)] += r
    T_hat = {key: n / tried[key[:2]] for key, n in counts.items()}
    return T_hat, dict(reward_sum)


def _ucb_log_t_minus_1(Q, N, t, c):
    untried = np.flatnonzero(np.asarray(N) == 0)
    if untried.size:
        return int(untried[0])
    return int(np.argmax(Q + c * np.sqrt(np.log(max(t - 1, 1)) / N)))


def _qlx(count_first: bool, optimistic: bool = True, counts: bool = True):
    def run(env, n_episodes, *, alpha, gamma, k, seed):
        Q = np.zeros((env.observation_space.n, env.action_space.n))
        N = np.zeros_like(Q)
        s, _ = env.reset(seed=seed)
        for episode in range(n_episodes):
            if episode > 0:
                s, _ = env.reset()
            done = False
            while not done:
                a = _exploration.explore_action(Q, N, s, k)
                s_next, r, terminated, truncated, _ = env.step(a)
                if count_first and counts:
                    N[s, a] += 1
                best = np.max(Q[s_next] + k / (N[s_next] + 1.0)) if optimistic else Q[s_next].max()
                target = r if terminated else r + gamma * best
                Q[s, a] += alpha * (target - Q[s, a])
                if not count_first and counts:
                    N[s, a] += 1
                s = s_next
                done = terminated or truncated
        return Q

    return run


VARIANTS: dict[str, dict[str, Callable]] = {
    "model_based.expected_reward": {"unweighted": _expected_reward_unweighted},
    "model_based.evaluate_learned_model": {"no_gamma": _evaluate_no_gamma},
    "td_learning.td0_update": {
        "no_gamma": _td0_no_gamma,
        "no_alpha": _td0_no_alpha,
        "no_old_value": _td0_no_old_value,
    },
    "td_learning.td0_online": {"bootstraps_from_s": _td0_online_bootstraps_from_s},
    "td_learning.ema": {"swapped": _ema_swapped},
    "q_learning.q_learning_update": {
        "bootstraps_terminal": _q_bootstraps_terminal,
        "same_action": _q_same_action,
    },
    "q_learning.sarsa_update": {
        "max_target": _sarsa_max_target,
        "bootstraps_terminal": _sarsa_bootstraps_terminal,
    },
    "model_based.estimate_model": {"reward_sum": _estimate_model_reward_sum},
    "exploration.ucb_action": {"log_t_minus_1": _ucb_log_t_minus_1, "no_sqrt": _ucb_no_sqrt},
    "exploration.q_learning_exploration": {
        "count_after": _qlx(count_first=False),  # correct too: the grader accepts it
        "plain_target": _qlx(count_first=True, optimistic=False),
    },
}


def variant(qid: str, name: str) -> Callable:
    """The mistaken version ``name`` of question ``qid``."""
    try:
        return VARIANTS[qid][name]
    except KeyError:
        raise KeyError(
            f"{qid}: no known mistake named {name!r} in grader.authoring.mistakes"
        ) from None
