"""A run's graded update rule, judged from the run: the run replayed with the answers of
the student's own ``q_learning_update`` / ``sarsa_update``.  (:mod:`.callees` for the
rule; :mod:`.callee_runs` for ``epsilon_greedy``.)

``q_learning`` and ``sarsa`` are judged by replaying their recorded steps through the
reference's update (:mod:`.traces`).  When they call the student's update, as the
notebook asks, a wrong update makes the returned table differ from that replay
although the loop is right.  The worker records every call of the update, its table
by a digest and the entries the call changed (:mod:`grader.engine.worker.tables`).
Here the grader runs the reference's loop over the recorded steps with a stand-in
update that answers each call with what the student's update did to the same table and
arguments (:class:`Recorded`), keeping the table in place as the reference does, or
going on with the table the update returned (both are right with a correct update).
When every call the reference loop makes is the next recorded one and the returned
table is what that loop builds, the caller did exactly what the reference does with
that update: the update rule part passes naming the callee, the behaviour is judged
against the tables the update built, and a greedy policy short of the optimum is the
update's.  A run the grader stopped at its step cap is credited when the recorded
prefix was asked that way, the update built other tables than the reference rule, and
the behaviour was epsilon-greedy on them (a copying update that never changes ``Q``
leaves the agent wandering: that is the update's mistake).  A caller that passes other
arguments, updates the table itself besides, or calls the update twice is judged as
usual.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from grader.engine.judge import check
from grader.engine.judge.specs import traces
from grader.engine.judge.specs.callee_runs import FOLLOWED_PREFIX, epsilon_greedy_probe
from grader.engine.judge.specs.callees import Link, _key, creditable_links
from grader.engine.worker.tables import CHANGED, FROM, SAME, TABLE, digest

#: the update questions a learning run is replayed with (the rule's name)
UPDATES = {"q_learning.q_learning_update": "Q-learning", "q_learning.sarsa_update": "SARSA"}


class Miss(Exception):
    """The reference loop made a call the record does not answer."""


#: the ``a'`` of an episode's last step: any action (it is never taken)
ANY = object()


class Recorded:
    """The student's update as it answered, call after call: each call must be the next
    recorded one, with the same table (its digest) and the same other arguments."""

    def __init__(self, log: list, reference):
        self.log, self.i = log, 0
        self.signature = inspect.signature(reference)

    def __call__(self, Q: np.ndarray, *rest) -> np.ndarray | None:
        if self.i >= len(self.log):
            raise Miss
        record = self.log[self.i]
        self.i += 1
        try:
            args, kwargs, result, raised = record
            bound = self.signature.bind(*args, **kwargs).arguments
        except (TypeError, ValueError) as exc:
            raise Miss from exc
        if raised is not None or len(bound) != 1 + len(rest):
            raise Miss
        mark, *others = bound.values()
        if not isinstance(mark, dict) or mark.get(TABLE) != digest(Q):
            raise Miss
        for got, want in zip(others, rest, strict=True):
            if want is not ANY and _key(got) != _key(want):
                raise Miss
        before = Q.copy()
        _apply(Q, mark.get(CHANGED))
        if result is None:
            return None
        if isinstance(result, dict) and result.get(SAME) == 0:
            return Q
        if isinstance(result, dict) and result.get(FROM) == 0 and TABLE in result:
            new = _apply(before, result.get(CHANGED))
            if digest(new) != result[TABLE]:
                raise Miss
            return new
        raise Miss  # another value: nothing the reference loop could go on with


def _apply(Q: np.ndarray, changed: Any) -> np.ndarray:
    if not isinstance(changed, list):
        raise Miss
    flat = Q.reshape(-1)
    for entry in changed:
        try:
            i, v = entry
            flat[int(i)] = float(v)
        except (TypeError, ValueError, IndexError) as exc:
            raise Miss from exc
    return Q


def _log(link: Link, extra: Any) -> tuple[list | None, bool]:
    calls = extra.get("calls") if isinstance(extra, dict) else None
    log = calls.get("log") if isinstance(calls, dict) else None
    log = log.get(link.name) if isinstance(log, dict) else None
    return (log if isinstance(log, list) else None), bool(
        isinstance(calls, dict) and calls.get("complete") is True
    )


def _update_links(caller: str) -> list[Link]:
    return [link for link in creditable_links(caller) if link.callee in UPDATES]


def replay_with(link: Link, log: list, trace: traces.Trace, shape, alpha, gamma, assign: bool):
    """The reference loop over the recorded steps with the student's update answering:
    ``(Q, rows)``, or None where the record does not answer it call for call."""
    import solutions.q_learning as ref

    sarsa = UPDATES[link.callee] == "SARSA"
    stand_in = Recorded(log, ref.sarsa_update if sarsa else ref.q_learning_update)
    try:
        if sarsa:
            out = traces.replay_sarsa(
                trace, shape, alpha, gamma, update=stand_in, assign=assign, last_action=ANY
            )
        else:
            out = traces.replay_q(trace, shape, alpha, gamma, update=stand_in, assign=assign)
    except Exception:  # noqa: BLE001 -- a miss, or a record no correct caller makes
        return None
    if stand_in.i != len(log) or not isinstance(out[0], np.ndarray):
        return None  # more calls than the reference loop makes
    return out


def update_credit(caller: str, outcome, trace: traces.Trace, shape, alpha: float, gamma: float):
    """``(link, rows)`` when the returned table is what the reference loop builds with
    the student's update answering every call (its mistake, not the caller's); else None."""
    for link in _update_links(caller):
        log, complete = _log(link, outcome.extra)
        if not log or not complete:
            continue
        for assign in (False, True):
            out = replay_with(link, log, trace, shape, alpha, gamma, assign)
            if out is None:
                continue
            got = check.close_array(outcome.value, out[0], name="Q", rtol=1e-7, atol=1e-9)
            if got.passed:
                return link, out[1]
    return None


def stopped_credit(caller: str, outcome, env, alpha: float, gamma: float, eps: float, seed: int):
    """The update link of a run the grader stopped at its cap when its recorded prefix
    (all of it, or at least :data:`FOLLOWED_PREFIX` steps) was asked as the reference
    loop asks, the update built other tables than the reference rule there, the
    behaviour was epsilon-greedy on them and the first reset seeded; else None."""
    trace = traces.get_trace(outcome.extra, stopped=True)
    if isinstance(trace, check.Verdict) or traces._claimed_seeds(trace, seed) is not None:
        return None
    shape = traces.model(env)[0].shape[:2]
    for link in _update_links(caller):
        log, complete = _log(link, outcome.extra)
        if not log or (not complete and len(log) < FOLLOWED_PREFIX):
            continue
        n = min(len(log), len(trace.steps))
        prefix = traces.Trace([r for r in trace.resets if r[0] < n], trace.steps[:n])
        sarsa = UPDATES[link.callee] == "SARSA"
        reference = (traces.replay_sarsa if sarsa else traces.replay_q)(prefix, shape, alpha, gamma)
        for assign in (False, True):
            out = replay_with(link, log[:n], prefix, shape, alpha, gamma, assign)
            if out is None or np.array_equal(out[0], reference[0]):
                continue
            flags, probs = epsilon_greedy_probe(prefix, out[1], eps)
            if traces.greedy_rate(prefix, flags, probs, eps).passed:
                return link
    return None
