"""Judging learning algorithms by what they did, not by which random numbers they drew.

The worker hands a learning function an environment that records every reset and
step (:mod:`grader.engine.worker`).  Here the grader

* checks the recording against the environment's model (every step possible, the
  rewards right, states chained, episodes complete) and then against a trusted
  environment of its own, seeded once (:mod:`.trusted_env`): the recording is
  the student's claim, the replay decides,
* replays the student's own transitions through the reference's update rule and
  compares the result with what the student returned -- exact, whatever random
  numbers the student drew,
* tests the behaviour (following a policy, epsilon-greedy, argmax of the
  exploration function) step by step against the replayed tables, and
* judges the learned table by exact values under the model
  (:func:`policy_value`, :func:`optimal_value`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs import stats, trusted_env
from grader.engine.judge.specs.replays import (  # noqa: F401  (traces.X for the judges)
    MSG_NOT_JUDGED,
    MSG_OWN_TABLES,
    MSG_REPLAY,
    REASON_REPLAY,
    Trace,
    not_judged,
    own_rows,
    replay_exploration,
    replay_q,
    replay_sarsa,
    replay_td0,
    table_verdict,
)

MSG_NO_STEPS = "the environment was never stepped: use the env passed in"
MSG_EPISODES = "expected {want} episodes, got {got}"
MSG_FIRST_SEED = (
    "the first env.reset must use seed={want} (got {got}) so that a run can be repeated"
)
MSG_RESEEDED = (
    "episode {i} reset with seed={seed} again, so every episode replays the same "
    "random outcomes: reset with the seed only before the first episode"
)
MSG_UNFINISHED = (
    "episode {i} stopped after {n} steps without terminating or being truncated: "
    "run every episode until terminated or truncated"
)
MSG_CLAIMED_NOTE = (
    " (note: {msg}; this environment has no randomness for it to change, so it costs nothing here)"
)
MSG_AFTER_END = "step {t} was taken after the episode ended, without env.reset()"
MSG_IMPOSSIBLE = "step {t} ({s}, {a}) -> {s2} is not possible in this environment"
MSG_POLICY = "step {t}: in state {s} the policy says action {want}, but action {got} was taken"
MSG_GREEDY_RATE = (
    "{got} of {n} actions were greedy with respect to the Q-table at the time; "
    "epsilon-greedy with epsilon = {eps} takes about {want:.0f} greedy actions "
    "(allowed {lo:.0f} to {hi:.0f})"
)
MSG_EXPLORE = (
    "step {t}: in state {s} the argmax of f(Q, N) is action {want} "
    "(f = {fwant}), but action {got} was taken (f = {fgot})"
)
MSG_NOT_OPTIMAL = (
    "the greedy policy of your Q is worth {got} from the start, the optimal "
    "policy {want} (allowed: at least {lo})"
)
MSG_IMPROPER = (
    "the greedy policy of your Q never reaches the end of an episode from the "
    "start state (it loops forever)"
)
MSG_V_PI = (
    "{where}: the exact value of the policy is {want}; after these episodes TD(0) "
    "should be within {tol} of it, got {got}"
)


def stopped_by_grader(extra: Any) -> bool:
    """Did the grader's recording environment stop the run at its step cap?  (What the
    grader's own wrapper recorded, not what the student's code says.)"""
    traces = extra.get("traces") if isinstance(extra, dict) else None
    return isinstance(traces, list) and any(
        isinstance(t, dict) and t.get("overflow") is True for t in traces
    )


def get_trace(extra: Any, stopped: bool = False) -> Trace | check.Verdict:
    """The first recorded environment of a case, validated as plain ints and floats
    (``stopped``: also the steps of a run the grader stopped at its cap)."""
    traces = extra.get("traces") if isinstance(extra, dict) else None
    if not isinstance(traces, list) or not traces or not isinstance(traces[0], dict):
        return check.fail(MSG_NO_STEPS, "no environment steps")
    raw = traces[0]
    try:
        resets = [(int(i), int(s), seed) for i, s, seed in raw["resets"]]
        steps = [
            (int(s), int(a), float(r), int(s2), bool(te), bool(tr))
            for s, a, r, s2, te, tr in raw["steps"]
        ]
    except (KeyError, TypeError, ValueError):
        return check.fail(
            "the recording of the environment could not be read", "unreadable recording"
        )
    if raw.get("overflow") and not stopped:
        return check.fail("far more steps than expected were taken", "too many steps")
    if not steps:
        return check.fail(MSG_NO_STEPS, "no environment steps")
    return Trace(resets, steps)


def check_episodes(trace: Trace, n_episodes: int, seed: int, env: EnvArg) -> check.Verdict:
    """``n_episodes`` complete episodes, and every outcome what the environment seeded once
    with ``seed`` gives (:func:`trusted_env.replay`).  Resets that start no episode (a
    spare reset after the last episode, a double reset) are harmless and ignored.

    The seeds the recording claims are the student's word: they never earn a point,
    they only explain a run that does not match (a run that claims to reseed and still
    matches, as in an environment without randomness, passes with a note)."""
    if not trace.resets or trace.resets[0][0] != 0:
        return check.fail("the environment was stepped before its first reset", "no reset")
    k = 0
    for i, ep in enumerate(trace.episodes()):
        if not ep:
            continue
        k += 1
        start = trace.resets[i][0]
        for t, step in enumerate(ep[:-1]):
            if step[4] or step[5]:
                return check.fail(
                    MSG_AFTER_END.format(t=start + t + 2), "stepped after the end of an episode"
                )
        if not (ep[-1][4] or ep[-1][5]):
            return check.fail(MSG_UNFINISHED.format(i=k, n=len(ep)), "unfinished episode")
    if k != n_episodes:
        return check.fail(MSG_EPISODES.format(want=n_episodes, got=k), "wrong number of episodes")
    claimed = _claimed_seeds(trace, seed)
    replayed = trusted_env.replay(env, trace, seed)
    if not replayed.passed:
        return replayed if claimed is None else check.fail(claimed[0], claimed[1])
    if claimed is not None:
        return check.ok(
            message=f"{n_episodes} complete episodes" + MSG_CLAIMED_NOTE.format(msg=claimed[0])
        )
    return check.ok(message=f"{n_episodes} complete episodes, seeded once")


def _claimed_seeds(trace: Trace, seed: int) -> tuple[str, str] | None:
    """What the recording says about seeding, if it says it was wrong (message, reason)."""
    first = trace.resets[0][2]
    if first != seed:
        return MSG_FIRST_SEED.format(want=seed, got=first), "first reset unseeded"
    k = 0
    for i, ep in enumerate(trace.episodes()):
        if not ep:
            continue
        k += 1
        if k > 1 and trace.resets[i][2] is not None and trace.resets[i][2] == seed:
            return MSG_RESEEDED.format(i=k, seed=seed), "reseeded every episode"
    return None


def consistent_run(outcome: Any, env: Any) -> tuple | check.Verdict:
    """A finished case's recorded run and its environment's model, ``(trace, P, R,
    term)``, when the recording reads and every step is one the environment can make;
    else the verdict saying why not (:func:`get_trace`, :func:`check_consistent`)."""
    trace = get_trace(outcome.extra)
    if isinstance(trace, check.Verdict):
        return trace
    P, R, term, _start = model(env)
    consistent = check_consistent(trace, P, R, term)
    if not consistent.passed:
        return consistent
    return trace, P, R, term


def check_consistent(
    trace: Trace, P: np.ndarray, R: np.ndarray, terminal: np.ndarray
) -> check.Verdict:
    """Every recorded step possible under the model, chained, rewards right."""
    S = P.shape[0]
    for e, (ep, reset) in enumerate(zip(trace.episodes(), trace.resets, strict=True)):
        prev = reset[1]
        for t, (s, a, r, s2, _te, _tr) in enumerate(ep):
            index = reset[0] + t + 1
            if s != prev or not (0 <= s < S and 0 <= s2 < S and 0 <= a < P.shape[1]):
                return check.fail(
                    f"the recording is inconsistent at step {index}", "inconsistent recording"
                )
            if not terminal[s] and (P[s, a, s2] <= 0 or abs(R[s, a, s2] - r) > 1e-9):
                return check.fail(
                    MSG_IMPOSSIBLE.format(t=index, s=s, a=a, s2=s2), "inconsistent recording"
                )
            prev = s2
        del e
    return check.ok()


# ------------------------------------------------------------------------ models
_MODELS: dict[EnvArg, tuple] = {}


def model(env: EnvArg) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(P, R, terminal mask, start distribution)`` of an environment (memoised)."""
    if env not in _MODELS:
        from assignments.mdp import model_from_env, terminal_mask

        e = env.make()
        P, R = model_from_env(e)
        u = e.unwrapped
        term = terminal_mask(u.P, n_states=P.shape[0])
        start = np.zeros(P.shape[0])
        if hasattr(u, "initial_state_distrib"):
            start = np.asarray(u.initial_state_distrib, dtype=float)
        elif hasattr(u, "start_states"):
            start[list(u.start_states)] = 1.0 / len(u.start_states)
        else:
            start[0] = 1.0
        e.close()
        _MODELS[env] = (P, R, term, start)
    return _MODELS[env]


def policy_value(P: np.ndarray, R: np.ndarray, policy: np.ndarray, gamma: float) -> np.ndarray:
    """Exact ``v_pi`` of a deterministic policy; ``-inf`` where it never terminates."""
    S = P.shape[0]
    idx = np.arange(S)
    P_pi = P[idx, policy]
    r_pi = (P_pi * R[idx, policy]).sum(axis=1)
    if gamma < 1.0:
        return np.linalg.solve(np.eye(S) - gamma * P_pi, r_pi)
    # gamma = 1: only states that end with probability 1 have a finite value.  A state
    # fails to end for sure iff it can reach a state from which no terminal is reachable.
    edges = P_pi > 0
    ends = P_pi.sum(axis=1) < 1.0 - 1e-12  # terminal rows are all zero
    can_end = ends.copy()
    for _ in range(S):
        grown = can_end | (edges & can_end[None, :]).any(axis=1)
        if (grown == can_end).all():
            break
        can_end = grown
    stuck = ~can_end
    improper = stuck.copy()
    for _ in range(S):
        grown = improper | (edges & improper[None, :]).any(axis=1)
        if (grown == improper).all():
            break
        improper = grown
    proper = ~improper
    V = np.full(S, -np.inf)
    if proper.any():
        sub = np.ix_(proper, proper)
        V[proper] = np.linalg.solve(np.eye(int(proper.sum())) - P_pi[sub], r_pi[proper])
    return V


def optimal_q(P: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    from solutions.q_learning import q_value_iteration

    return q_value_iteration(P, R, gamma, tol=1e-10)


def follows_policy(trace: Trace, policy: np.ndarray, terminal: np.ndarray) -> check.Verdict:
    for t, (s, a, *_rest) in enumerate(trace.steps, start=1):
        if not terminal[s] and a != int(policy[s]):
            return check.fail(
                MSG_POLICY.format(t=t, s=s, want=int(policy[s]), got=a), "did not follow the policy"
            )
    return check.ok(message="every action followed the policy")


def greedy_rate(
    trace: Trace, greedy_flags: list[bool], probs: list[float], eps: float
) -> check.Verdict:
    """Count of greedy actions against its exact Poisson-binomial distribution."""
    n = len(greedy_flags)
    got = int(sum(greedy_flags))
    p = np.asarray(probs)
    z = stats.poisson_binomial_z(got, p)
    mean, sd = float(p.sum()), math.sqrt(float((p * (1 - p)).sum()))
    if abs(z) > stats.Z_LIMIT:
        return check.fail(
            MSG_GREEDY_RATE.format(
                got=got,
                n=n,
                eps=eps,
                want=mean,
                lo=mean - stats.Z_LIMIT * sd,
                hi=mean + stats.Z_LIMIT * sd,
            ),
            "not epsilon-greedy",
        )
    return check.ok(message=f"{got} of {n} actions greedy, as epsilon-greedy should be")


def greedy_policy_check(got_Q: Any, env: EnvArg, gamma: float, slack: float) -> check.Verdict:
    """The exact start value of ``argmax Q`` within ``slack`` of the optimum."""
    P, R, term, start = model(env)
    arr = check.as_float_array(got_Q)
    if arr is None or arr.shape != P.shape[:2] or not np.isfinite(arr).all():
        return check.fail(
            "the returned Q cannot be evaluated (wrong shape or not finite)", "not a finite Q table"
        )
    V = policy_value(P, R, np.argmax(arr, axis=1), gamma)
    V_star = optimal_q(P, R, gamma).max(axis=1)
    reach = start > 0
    if not np.isfinite(V[reach]).all():
        return check.fail(MSG_IMPROPER, "greedy policy never ends")
    got, want = float(start[reach] @ V[reach]), float(start[reach] @ V_star[reach])
    if got < want - slack:
        return check.fail(
            MSG_NOT_OPTIMAL.format(
                got=check.fmt(got), want=check.fmt(want), lo=check.fmt(want - slack)
            ),
            "greedy policy not good enough",
        )
    return check.ok(
        message=f"the greedy policy is worth {check.fmt(got)} (optimal {check.fmt(want)})"
    )


def visited_enough(
    P: np.ndarray,
    start: np.ndarray,
    policy: np.ndarray,
    terminal: np.ndarray,
    n_episodes: int,
    min_visits: float,
) -> np.ndarray:
    """States whose expected number of visits over the run is at least ``min_visits``."""
    S = P.shape[0]
    P_pi = P[np.arange(S), policy]
    visits = np.linalg.solve((np.eye(S) - P_pi).T + 1e-12 * np.eye(S), start)
    return (visits * n_episodes >= min_visits) & ~terminal
