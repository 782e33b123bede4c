"""Replays: the student's own recorded steps through an update rule.

The reference rule first; known mistakes (SARSA with Q-learning's target, the
exploration target without optimism) second, so that a learning function's
behaviour is judged against the tables its own run built and a wrong update is
charged once, on the update (:func:`own_rows`, :func:`not_judged`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from grader.engine.judge import check

MSG_REPLAY = (
    "replaying your own {n} steps through the {rule} update gives {detail}; "
    "so the table you returned was not built by that update"
)
MSG_NOT_JUDGED = "not judged (the update differs; fix it first)"
MSG_OWN_TABLES = "; judged against the tables your own update built"
REASON_REPLAY = "the returned table does not match the update rule applied to its own steps"


@dataclass
class Trace:
    resets: list[tuple[int, int, Any]]  #: (index of the next step, start state, seed)
    steps: list[tuple[int, int, float, int, bool, bool]]

    def episodes(self) -> list[list[tuple[int, int, float, int, bool, bool]]]:
        out = []
        bounds = [r[0] for r in self.resets] + [len(self.steps)]
        for i in range(len(self.resets)):
            out.append(self.steps[bounds[i] : bounds[i + 1]])
        return out


def replay_td0(trace: Trace, n_states: int, alpha: float, gamma: float) -> np.ndarray:
    V = np.zeros(n_states)
    for s, _a, r, s2, te, _tr in trace.steps:
        target = r if te else r + gamma * V[s2]
        V[s] += alpha * (target - V[s])
    return V


def replay_q(
    trace: Trace,
    shape: tuple[int, int],
    alpha: float,
    gamma: float,
    update: Callable | None = None,
    assign: bool = False,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Q-learning over the recorded steps: the final Q and, per step, the row of Q the
    behaviour saw when it chose that step's action (Q before the step's update).
    ``update``: another update rule than the reference's (the student's as it answered,
    :mod:`.callee_tables`); ``assign``: the loop goes on with the table it returns."""
    if update is None:
        from solutions.q_learning import q_learning_update as update

    Q = np.zeros(shape)
    rows = []
    for s, a, r, s2, te, _tr in trace.steps:
        rows.append(Q[s].copy())
        out = update(Q, s, a, r, s2, te, alpha, gamma)
        Q = out if assign else Q
    return Q, rows


def replay_sarsa(
    trace: Trace,
    shape: tuple[int, int],
    alpha: float,
    gamma: float,
    target: str = "sarsa",
    update: Callable | None = None,
    assign: bool = False,
    last_action: Any = 0,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """SARSA over the recorded steps, ``a'`` being the next recorded action.  The next
    action is chosen before the update (Sutton & Barto's order), so the row the
    behaviour saw for step t+1 is taken before update t.  ``target="max"``: the same
    loop with Q-learning's target (a common mistake, replayed to judge behaviour
    against the tables that mistake built).  ``update``, ``assign``: as for
    :func:`replay_q`; ``last_action``: the ``a'`` of an episode's last step (chosen but
    never taken, so not in the recording)."""
    from solutions.q_learning import q_learning_update, sarsa_update

    if update is None:
        update = sarsa_update
    Q = np.zeros(shape)
    rows = []
    for ep in trace.episodes():
        if ep:
            rows.append(Q[ep[0][0]].copy())
        for i, (s, a, r, s2, te, _tr) in enumerate(ep):
            a_next = ep[i + 1][1] if i + 1 < len(ep) else last_action
            if i + 1 < len(ep):
                rows.append(Q[s2].copy())
            if target == "max":
                q_learning_update(Q, s, a, r, s2, te, alpha, gamma)
            else:
                out = update(Q, s, a, r, s2, a_next, te, alpha, gamma)
                Q = out if assign else Q
    return Q, rows


def replay_exploration(
    trace: Trace,
    shape: tuple[int, int],
    alpha: float,
    gamma: float,
    k: float,
    count_first: bool = True,
    optimistic: bool = True,
    f: Callable | None = None,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Q-learning with the exploration function; and the ``Q[s]``, ``N[s]`` rows the
    behaviour saw at each step (two arrays, a row per step).  ``count_first``: N(s, a)
    is incremented before the target is formed (the contract); the other order is
    accepted too (it only matters when s' = s).  ``optimistic=False``: the plain
    ``max Q(s')`` target (a common mistake, replayed to judge behaviour against the
    tables that mistake built).  ``f``: the optimistic values from another function
    than ``u + k / (n + 1)`` (the student's, as it answered: :mod:`.callee_runs`).

    Plain Python floats, not numpy scalars: the same IEEE arithmetic in the same
    order (so the same table to the last bit), several times faster on rows of a
    few actions."""
    n_states, n_actions = shape
    Q = [[0.0] * n_actions for _ in range(n_states)]
    N = [[0.0] * n_actions for _ in range(n_states)]
    q_rows, n_rows = [], []
    for s, a, r, s2, te, _tr in trace.steps:
        q_rows.append(Q[s][:])
        n_rows.append(N[s][:])
        if count_first:
            N[s][a] += 1.0
        if te:
            target = r
        else:
            q2 = Q[s2]
            if optimistic and f is not None:  # the student's exploration function's answers
                best = max(f(q, m, k) for q, m in zip(q2, N[s2], strict=True))
            elif optimistic:
                best = max(q + k / (m + 1.0) for q, m in zip(q2, N[s2], strict=True))
            else:
                best = max(q2)
            target = r + gamma * best
        Q[s][a] += alpha * (target - Q[s][a])
        if not count_first:
            N[s][a] += 1.0
    rows = (
        np.array(q_rows, dtype=float).reshape(-1, n_actions),
        np.array(n_rows, dtype=float).reshape(-1, n_actions),
    )
    return np.array(Q, dtype=float).reshape(shape), rows


def table_verdict(got: Any, replayed: np.ndarray, name: str, rule: str, n: int) -> check.Verdict:
    """The returned table against the replay of its own steps."""
    v = check.close_array(got, replayed, name=name, rtol=1e-7, atol=1e-9)
    if v.passed:
        return check.ok(message=f"matches the {rule} update replayed over its {n} steps")
    if v.reason.startswith("wrong type") or v.reason.startswith("wrong shape"):
        return v
    return check.fail(
        MSG_REPLAY.format(n=n, rule=rule, detail=v.message),
        REASON_REPLAY,
        expected=v.expected,
        got=v.got,
    )


def own_rows(got: Any, replays: Iterable[tuple[np.ndarray, Any]]) -> tuple[Any, int] | None:
    """The per-step rows of the first replay (the reference rule, then known variants)
    that rebuilds the returned table, and its index; None if none does."""
    for i, (table, rows) in enumerate(replays):
        if check.close_array(got, table, name="Q", rtol=1e-7, atol=1e-9).passed:
            return rows, i
    return None


def not_judged() -> check.Verdict:
    """The behaviour part when the tables behind it cannot be known: not charged."""
    return check.ok(message=MSG_NOT_JUDGED)
