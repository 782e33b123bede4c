"""A run's graded callee, judged from the run: did the run take what its epsilon-greedy
callee answered?  (:mod:`.callees` for the rule; this module for the learning runs.)

``q_learning`` and ``sarsa`` are judged by their recorded runs (:mod:`.traces`), not
against a reference value, so a wrong ``epsilon_greedy`` shows in their behaviour.
The worker records every call of it during the run; when every action the run took was
the answer of a call asked with the Q row the run's own update had built at that step
and the case's epsilon (:func:`followed`), the actions are the callee's, and a behaviour
that is not epsilon-greedy, a greedy policy that explored too little or a run the grader
stopped at its step cap is the callee's mistake, charged in its own question.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from grader.engine.judge import check
from grader.engine.judge.specs import traces
from grader.engine.judge.specs.callees import Link, creditable_links, credited

EPSILON_GREEDY = "bandits.epsilon_greedy"
GREEDY_TOL = 1e-9  #: actions whose Q is within this of the max count as greedy


def epsilon_greedy_probe(trace: traces.Trace, Q_before: list[np.ndarray], eps: float):
    """Per step: was the action greedy, and with which probability epsilon-greedy is."""
    if not trace.steps:  # (the replays give one row per step)
        return [], []
    rows = np.asarray(Q_before, dtype=float)  # all steps at once: a row per step
    acts = np.fromiter((st[1] for st in trace.steps), dtype=np.int64, count=len(trace.steps))
    greedy = rows >= rows.max(axis=1, keepdims=True) - GREEDY_TOL
    g = greedy.sum(axis=1)
    flags = greedy[np.arange(len(acts)), acts].tolist()
    probs = ((1 - eps) + eps * g / rows.shape[1]).tolist()
    return flags, probs


def stopped(caller: str, outcome, env, alpha: float, gamma: float, eps: float, rule: str):
    """A run the grader stopped at its cap because its epsilon_greedy, which it asked
    with the reference rule's Q rows and followed, does not explore as it should: the
    credited verdict, or None."""
    trace = traces.get_trace(outcome.extra, stopped=True)
    if isinstance(trace, check.Verdict):
        return None
    shape = traces.model(env)[0].shape[:2]
    replay = traces.replay_q if rule == "Q-learning" else traces.replay_sarsa
    _Q, rows = replay(trace, shape, alpha, gamma)
    flags, probs = epsilon_greedy_probe(trace, rows, eps)
    if traces.greedy_rate(trace, flags, probs, eps).passed:
        return None
    actions = [st[1] for st in trace.steps]
    link = followed(caller, outcome.extra, actions, rows, eps, len(trace.resets))
    return credited(link) if link is not None else None


def followed(
    caller: str, extra: Any, actions: list[int], rows: Any, eps: float, episodes: int
) -> Link | None:
    """The epsilon-greedy callee of ``caller`` when the run asked it for every action it
    took, with the Q row of the table its own update built at that step and the case's
    epsilon, and took what it answered (calls whose answer was not taken, such as SARSA's
    after the last step of an episode, are allowed, one per episode and one more): then
    the actions are the callee's, and a behaviour that is not epsilon-greedy is its
    mistake, charged in its own question.  A record cut short (a run of more calls than
    the worker keeps) must cover at least :data:`FOLLOWED_PREFIX` steps."""
    calls = extra.get("calls") if isinstance(extra, dict) else None
    if not isinstance(calls, dict):
        return None
    complete = calls.get("complete") is True
    log_of = calls.get("log")
    for link in creditable_links(caller):
        if link.callee != EPSILON_GREEDY:
            continue
        log = log_of.get(link.name) if isinstance(log_of, dict) else None
        if not isinstance(log, list):
            continue
        skips = max(len(log) - len(actions), 0) if complete else episodes + 1
        matched = _asked_for_each(log, actions, rows, eps, min(skips, episodes + 1), complete)
        if matched == len(actions) or (not complete and matched >= FOLLOWED_PREFIX):
            return link
    return None


#: the steps a cut-short record of callee calls must cover to show the run followed it
FOLLOWED_PREFIX = 3_000


def _asked_for_each(
    log: list, actions: list[int], rows: Any, eps: float, skips_left: int, complete: bool
) -> int:
    """How many of the first actions were each the answer of a call with their row and
    epsilon, in order, with at most ``skips_left`` answers not taken (-1 when one was
    not)."""
    rows = np.asarray(rows, dtype=float)
    if len(actions) == 0 or rows.shape[0] != len(actions):
        return -1
    j = 0
    for t, a in enumerate(actions):
        while j < len(log):
            record = log[j]
            j += 1
            if _asked(record, rows[t], eps, a):
                break
            skips_left -= 1
            if skips_left < 0:
                return -1
        else:
            return -1 if complete else t
    return len(actions)


def _asked(record: Any, row: np.ndarray, eps: float, action: int) -> bool:
    try:
        args, kwargs, result, raised = record
        Q = args[0] if len(args) > 0 else kwargs["Q"]
        epsilon = args[1] if len(args) > 1 else kwargs["epsilon"]
        Q = np.asarray(Q, dtype=float)
    except (TypeError, ValueError, KeyError, IndexError):
        return False
    return (
        raised is None
        and isinstance(result, int | np.integer)
        and not isinstance(result, bool)
        and int(result) == action
        and isinstance(epsilon, numbers.Real)
        and float(epsilon) == float(eps)
        and Q.shape == row.shape
        and bool(np.allclose(Q, row, rtol=1e-7, atol=1e-9))
    )


# ------------------------------------------------------------- explore_action in a run
EXPLORE_ACTION = "exploration.explore_action"


EXPLORATION_FUNCTION = "exploration.exploration_function"


class _Miss(Exception):
    """The student's exploration function was never asked this."""


def recorded_f(log: list):
    """The student's exploration function as it answered the run's calls, by their
    arguments (bound to ``(u, n, k)``; numbers as numbers, an int count as its float)."""
    import inspect

    import solutions.exploration as ref
    from grader.engine.judge.specs.callees import _key

    signature, answers = inspect.signature(ref.exploration_function), {}
    for record in log:
        try:
            args, kwargs, result, raised = record
            bound = signature.bind(*args, **kwargs).arguments
        except (TypeError, ValueError):
            continue
        if raised is None and type(result) is float:
            answers.setdefault(tuple(_key(v) for v in bound.values()), result)

    def f(u, n, k):
        found = answers.get((_key(u), _key(n), _key(k)))
        if found is None:
            raise _Miss
        return found

    return f


def f_credit(caller: str, extra: Any, trace: traces.Trace, shape, alpha, gamma, k, got):
    """``(link, rows, f, count_first)`` when the returned table is what the reference
    update builds with the optimistic values the student's exploration function gave
    (every one it was asked), in either order of the count; else None."""
    calls = extra.get("calls") if isinstance(extra, dict) else None
    if not isinstance(calls, dict) or calls.get("complete") is not True:
        return None
    for link in creditable_links(caller):
        log = calls["log"].get(link.name) if link.callee == EXPLORATION_FUNCTION else None
        if not isinstance(log, list) or not log:
            continue
        f = recorded_f(log)
        for count_first in (True, False):
            try:
                Q, rows = traces.replay_exploration(
                    trace, shape, alpha, gamma, k, count_first=count_first, f=f
                )
            except Exception:  # noqa: BLE001 -- a value never asked, or no number
                continue
            if check.close_array(got, Q, name="Q", rtol=1e-7, atol=1e-9).passed:
                return link, rows, f, count_first
    return None


def exploration_tables(
    trace: traces.Trace, shape, alpha: float, gamma: float, k: float, i: int, f=None
):
    """Per step, the digests of the Q and N tables the behaviour saw (before the step's
    update), replaying variant ``i`` of :func:`traces.replay_exploration`'s loop (``i``
    as the judge numbers them: even counts the visit first, below 2 is optimistic)."""
    from grader.engine.worker.tables import digest

    count_first, optimistic = i % 2 == 0, i < 2
    Q, N = np.zeros(shape), np.zeros(shape)
    out = []
    for s, a, r, s2, te, _tr in trace.steps:
        out.append((digest(Q), digest(N)))
        if count_first:
            N[s, a] += 1.0
        if te:
            target = r
        else:
            q2, n2 = Q[s2].tolist(), N[s2].tolist()
            if optimistic and f is not None:
                best = max(f(q, m, k) for q, m in zip(q2, n2, strict=True))
            elif optimistic:
                best = max(q + k / (m + 1.0) for q, m in zip(q2, n2, strict=True))
            else:
                best = max(q2)
            target = r + gamma * best
        Q[s, a] = float(Q[s, a]) + alpha * (target - float(Q[s, a]))
        if not count_first:
            N[s, a] += 1.0
    return out


def explored(
    caller: str, extra: Any, trace: traces.Trace, shape, alpha, gamma, k, variants, f=None
):
    """The explore_action callee of ``caller`` when every action the run took was the
    answer of a call asked with the Q and N tables the run's own update had built at
    that step (their digests), the step's state and the case's ``k``, in order, one call
    a step (a record cut short: at least :data:`FOLLOWED_PREFIX` steps of it); else None."""
    import inspect

    import solutions.exploration as ref
    from grader.engine.judge.specs.callees import _key
    from grader.engine.worker.tables import TABLE

    calls = extra.get("calls") if isinstance(extra, dict) else None
    log_of = calls.get("log") if isinstance(calls, dict) else None
    if not isinstance(log_of, dict):
        return None
    complete = calls.get("complete") is True
    signature = inspect.signature(ref.explore_action)
    for link in creditable_links(caller):
        log = log_of.get(link.name) if link.callee == EXPLORE_ACTION else None
        # (one call a step, and one more in a run stopped in the step it chose)
        if not isinstance(log, list) or (complete and not 0 <= len(log) - len(trace.steps) <= 1):
            continue
        n = min(len(log), len(trace.steps))
        if not complete and n < FOLLOWED_PREFIX:
            continue
        for i in variants:
            try:
                prefix = traces.Trace(trace.resets, trace.steps[:n])
                tables = exploration_tables(prefix, shape, alpha, gamma, k, i, f)
            except Exception:  # noqa: BLE001 -- a value never asked, or no number
                continue
            ok = True
            for t in range(n):
                try:
                    args, kwargs, result, raised = log[t]
                    got = signature.bind(*args, **kwargs).arguments
                    Qm, Nm = got["Q"], got["N"]
                    ok = (
                        raised is None
                        and type(result) is int
                        and result == trace.steps[t][1]
                        and Qm.get(TABLE) == tables[t][0]
                        and Nm.get(TABLE) == tables[t][1]
                        and _key(got["s"]) == _key(trace.steps[t][0])
                        and _key(got["k"]) == _key(k)
                    )
                except (TypeError, ValueError, KeyError, AttributeError):
                    ok = False
                if not ok:
                    break
            if ok:
                return link
    return None


def explore_stopped(caller: str, outcome, env, alpha: float, gamma: float, k: float):
    """A run the grader stopped at its cap after taking, step after step, what its
    explore_action answered on the tables its loop built: that callee's mistake (the
    credited verdict), or None."""
    trace = traces.get_trace(outcome.extra, stopped=True)
    if not traces.stopped_by_grader(outcome.extra) or isinstance(trace, check.Verdict):
        return None
    shape = traces.model(env)[0].shape[:2]
    link = explored(caller, outcome.extra, trace, shape, alpha, gamma, k, [0, 1])
    return credited(link) if link is not None else None
