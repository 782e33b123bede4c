"""Specs of topic 06, exploration.

* ``exploration_function``, ``epsilon_schedule``: exact formulas, ``rtol = 1e-9``.
* ``explore_action``, ``ucb_action``: the exact action; inputs are built so that
  the best action is either unique by a clear margin or exactly tied (ties go to
  the lowest index), so no rounding difference can change the answer.
* ``q_learning_exploration``: on a recording environment.  Parts: the returned Q
  equals the update replayed over the run's own transitions (``rtol = 1e-7``;
  incrementing N(s, a) before or after forming the target are both accepted);
  every action is the argmax of ``f(Q, N)`` at that moment (lowest index among
  ties, within ``1e-9``); complete, once-seeded episodes; on CliffWalking the
  greedy policy of Q is optimal.  No randomness but the environment's, so any
  correct implementation passes; the value part's false-fail rate is in
  ``grader/README.md``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs import callee_runs, callees, stats, traces
from grader.engine.judge.specs.base import (
    Case,
    Outcome,
    Spec,
    call,
    gate_case,
    hidden_rng,
    hidden_seed,
)
from grader.engine.judge.specs.base import value_judge as vj
from grader.engine.judge.specs.public import selfcheck_public
from grader.engine.judge.specs.ucb_inputs import small_t_inputs

EXACT = {"rtol": 1e-9, "atol": 1e-12}
TIE_TOL = 1e-9
MSG_EXPLORE = traces.MSG_EXPLORE


HINT_SHIFT = (
    "the lecture's u + k / n divides by zero for an untried action (n = 0); the "
    "contract shifts the count by one, u + k / (n + 1), so an untried action gets the "
    "largest finite bonus k"
)


def _shift_judge(args: tuple):
    """Exact, with :data:`HINT_SHIFT` when the result is the unshifted ``u + k / n``."""
    u, n, k = args

    def judge(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok:
            v = check.raised(outcome.error or {})
            if (outcome.error or {}).get("type") == "ZeroDivisionError" and n == 0:
                v.hint = HINT_SHIFT
            return v
        v = check.close_number(outcome.value, expected, **EXACT)
        value = outcome.value
        unshifted = (n != 0 and check.close_number(value, u + k / n, **EXACT).passed) or (
            n == 0 and isinstance(value, float) and math.isinf(value)
        )
        if not v.passed and unshifted:
            v.hint = HINT_SHIFT
        return v

    return judge


def _exploration_function(variant: int) -> list[Case]:
    cases = selfcheck_public(
        "exploration.exploration_function", lambda e, plan: _shift_judge(e.args)
    )
    rng = hidden_rng("exploration.exploration_function", variant)
    for _ in range(3):
        args = (
            float(np.round(rng.normal() * 3, 2)),
            int(rng.integers(0, 50)),
            float(np.round(rng.uniform(0.1, 5), 2)),
        )
        cases.append(
            Case(
                "hidden",
                call(*args),
                _shift_judge(args),
                hidden_label="other u, n and k",
            )
        )
    return cases


def _clear_argmax(scores: np.ndarray) -> bool:
    """The best score is unique by a clear margin, or exactly tied."""
    top = np.sort(scores)[::-1]
    return top.size < 2 or top[0] == top[1] or top[0] - top[1] > 1e-6


def _explore_action(variant: int) -> list[Case]:
    def judge_for(*_):
        return vj(lambda g, w: check.exact_int(g, w, where="action"))

    cases = selfcheck_public("exploration.explore_action", judge_for)
    rng = hidden_rng("exploration.explore_action", variant)
    made = 0
    while made < 4:
        S, A = 3, int(rng.integers(3, 6))
        Q = np.round(rng.normal(size=(S, A)), 2)
        N = rng.integers(0, 6, size=(S, A)).astype(float)
        s, k = int(rng.integers(S)), float(np.round(rng.uniform(0.5, 3), 1))
        f = Q[s] + k / (N[s] + 1)
        if made == 3:  # an exact tie between two actions
            Q[s, A - 1], N[s, A - 1] = Q[s].max() + 1, 0
            Q[s, 0], N[s, 0] = Q[s, A - 1], 0
            f = Q[s] + k / (N[s] + 1)
        elif int(np.argmax(f)) == int(np.argmax(Q[s])):
            continue  # keep inputs where the bonus changes the choice
        if not _clear_argmax(f):
            continue
        cases.append(
            Case(
                "hidden",
                call(Q, N, s, k),
                judge_for(),
                hidden_label=f"{A} actions" + (", with a tie" if made == 3 else ""),
            )
        )
        made += 1
    # "ties go to the lowest index", for ties among 3 to 5 actions in several cases: a
    # random choice among the tied (np.random.choice, rng.choice) lands on the lowest
    # of all of them only by chance, (1/3)^6 or less
    for tied in (3, 3, 4, 4, 5, 5):
        A = tied + int(rng.integers(0, 2))
        Q = np.round(rng.normal(size=(2, A)), 2)
        N = rng.integers(0, 6, size=(2, A)).astype(float)
        s, k = int(rng.integers(2)), float(np.round(rng.uniform(0.5, 3), 1))
        where = np.sort(rng.choice(A, size=tied, replace=False))
        top = float(np.max(Q[s] + k / (N[s] + 1))) + 1.0
        Q[s, where], N[s, where] = top - k, 0.0  # f = Q + k / (N + 1) = top for each
        cases.append(
            Case(
                "hidden",
                call(Q, N, s, k),
                judge_for(),
                hidden_label=f"{A} actions, {tied} of them tied",
            )
        )
    return cases


def _epsilon_schedule(variant: int) -> list[Case]:
    judge = vj(lambda g, w: check.close_number(g, w, **EXACT))
    cases = selfcheck_public("exploration.epsilon_schedule", lambda e, plan: judge)
    # the docstring's rule "whenever decay_steps <= 0 return eps_end", judged too
    for t, decay in ((5, 0), (0, -10)):
        cases.append(
            Case(
                "hidden",
                call(t, 0.9, 0.05, decay),
                judge,
                hidden_label="decay_steps <= 0",
            )
        )
    rng = hidden_rng("exploration.epsilon_schedule", variant)
    for _ in range(4):
        decay = int(rng.integers(10, 1000))
        t = int(rng.integers(0, int(decay * 1.5)))
        start, end = (
            float(np.round(rng.uniform(0.5, 1), 2)),
            float(np.round(rng.uniform(0, 0.2), 2)),
        )
        cases.append(
            Case(
                "hidden",
                call(t, start, end, decay),
                judge,
                hidden_label="other t, eps_start, eps_end and decay_steps",
            )
        )
    return cases


def _ucb_action(variant: int) -> list[Case]:
    judge = vj(lambda g, w: check.exact_int(g, w, where="action"))
    cases = selfcheck_public("exploration.ucb_action", lambda e, plan: judge)
    rng = hidden_rng("exploration.ucb_action", variant)
    made = 0
    while made < 5:
        k = int(rng.integers(3, 10))
        N = rng.integers(1, 30, size=k)
        if made == 0:
            N[int(rng.integers(1, k))] = 0
        Q = np.round(rng.normal(size=k), 2)
        t, c = int(N.sum()) + 1, float(np.round(rng.uniform(0.5, 3), 1))
        if N.min() > 0:
            scores = Q + c * np.sqrt(np.log(t) / N)
            # keep inputs where the bonus matters and its square root does too
            plain, no_sqrt = int(np.argmax(Q)), int(np.argmax(Q + c * np.log(t) / N))
            if not _clear_argmax(scores) or int(np.argmax(scores)) in (plain, no_sqrt):
                continue
        cases.append(
            Case(
                "hidden",
                call(Q, N, t, c),
                judge,
                hidden_label=f"{k} arms" + (", one untried" if made == 0 else ""),
            )
        )
        made += 1
    # "ln t": inputs where ln(t - 1) (the count before this step) or ln(t + 1) would
    # choose another arm, at small t where the two differ most
    for Q, N, t, c in small_t_inputs(rng, 3):
        label = f"{len(Q)} arms, a small t"
        cases.append(Case("hidden", call(Q, N, t, c), judge, hidden_label=label))
    return cases


# ------------------------------------------------------------------------ learning
def _explore_behaviour(trace: traces.Trace, rows, k: float) -> check.Verdict:
    """Every action the argmax of f(Q, N) = Q + k / (N + 1) on the rows it saw (all
    steps at once: ``rows`` is a pair of arrays, a row per step)."""
    Qs, Ns = rows
    f = Qs + k / (Ns + 1.0)
    acts = np.fromiter((st[1] for st in trace.steps), dtype=np.int64, count=len(trace.steps))
    steps = np.arange(len(acts))
    fa = f[steps, acts]
    # accept any action within TIE_TOL of the max (rounding differs between correct
    # implementations), but an exact tie must go to the lowest index
    low = f.max(axis=1) - TIE_TOL > fa
    tie_below = ((f == fa[:, None]) & (np.arange(f.shape[1]) < acts[:, None])).any(axis=1)
    bad = np.flatnonzero(low | tie_below)
    if bad.size == 0:
        return check.ok(message="every action was the argmax of f(Q, N)")
    i = int(bad[0])
    s, a, fi = trace.steps[i][0], int(acts[i]), f[i]
    best = int(np.argmax(fi))
    want = int(np.flatnonzero(fi == fi[a])[0]) if fi[a] >= fi[best] - TIE_TOL else best
    return check.fail(
        MSG_EXPLORE.format(
            t=i + 1,
            s=s,
            want=want,
            fwant=check.fmt(float(fi[want])),
            got=a,
            fgot=check.fmt(float(fi[a])),
        ),
        "an action was not the argmax of f(Q, N)",
    )


def _learning_judge(
    env: EnvArg, n: int, alpha: float, gamma: float, k: float, seed: int, value: bool
):
    def judge(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok:  # stopped at the cap having taken what explore_action chose?
            stop = callee_runs.explore_stopped(_QLE, outcome, env, alpha, gamma, k)
            return stop or check.raised(outcome.error or {})
        run = traces.consistent_run(outcome, env)
        if isinstance(run, check.Verdict):
            return run
        trace, P, R, term = run
        shape = P.shape[:2]
        rule = "exploration-function Q-learning"

        # the contract's order of the count, the other order (also correct), then the
        # plain target (a mistake), so that behaviour is judged against the student's
        # own tables: each mistake once
        # (each replayed only when needed: a correct table matches the first)
        @functools.cache
        def replay(i: int):
            first, optimistic = i % 2 == 0, i < 2
            return traces.replay_exploration(
                trace, shape, alpha, gamma, k, count_first=first, optimistic=optimistic
            )

        v = traces.table_verdict(outcome.value, replay(0)[0], "Q", rule, len(trace.steps))
        if not v.passed:
            w = traces.table_verdict(outcome.value, replay(1)[0], "Q", rule, len(trace.steps))
            if w.passed:
                v = w
        fc = None  # right for the optimistic values its exploration_function gave?
        if not v.passed:
            fc = callee_runs.f_credit(
                _QLE, outcome.extra, trace, shape, alpha, gamma, k, outcome.value
            )
            v = callees.credited(fc[0]) if fc is not None else v
        v.label = "update rule"
        parts = [(3.0, v)]
        own = (fc[1], 0 if fc[3] else 1) if fc is not None else None
        own = own or traces.own_rows(outcome.value, (replay(i) for i in range(4)))
        link = None
        if own is None:
            b = traces.not_judged()
        else:
            b = _explore_behaviour(trace, own[0], k)
            if not b.passed:  # the actions its explore_action chose: that one's mistake
                f = fc[2] if fc is not None else None
                link = callee_runs.explored(
                    _QLE, outcome.extra, trace, shape, alpha, gamma, k, [own[1]], f
                )
                b = callees.credited(link) if link is not None else b
            if own[1] >= 2:
                b.message += traces.MSG_OWN_TABLES
        b.label = "behaviour"
        parts.append((1.0, b))
        e = traces.check_episodes(trace, n, seed, env)
        e.label = "episodes"
        parts.append((1.0, e))
        if value:
            g = traces.greedy_policy_check(outcome.value, env, gamma, 1e-6)
            link = link or (fc[0] if fc is not None else None)
            g = callees.credited(link) if not g.passed and link is not None else g
            g.label = "greedy policy"
            parts.append((2.0, g))
        return check.combine(parts)

    return judge


_QLE = "exploration.q_learning_exploration"


def exploration_setups():
    big = {"max_episode_steps": 10_000}
    return [
        (EnvArg.of("CliffWalking-v1", record=True), 100, 0.5, 1.0, 1.0, True, True),
        (
            EnvArg.of("rlcourse/GridWorld4x3-v0", record=True, **big),
            100,
            0.2,
            0.9,
            2.0,
            False,
            False,
        ),
        (
            EnvArg.of("rlcourse/Cross-v0", record=True, noise=0.0, **big),
            40,
            0.5,
            0.9,
            5.0,
            False,
            False,
        ),
    ]


def _q_learning_exploration(variant: int) -> list[Case]:
    qid = "exploration.q_learning_exploration"
    cases = []
    for i, (env, n, alpha, gamma, k, value, public) in enumerate(exploration_setups()):
        seed = hidden_seed(qid, variant, i)
        label = (
            f"{env.env_id}, n_episodes = {n}, alpha = {alpha}, gamma = {gamma}, k = {k}, "
            f"seed = {seed}"
        )
        cases.append(
            Case(
                label,
                call(env, n, alpha=alpha, gamma=gamma, k=k, seed=seed),
                _learning_judge(env, n, alpha, gamma, k, seed, value),
                public=public,
                weight=2.0,
                expect=lambda ref: None,
                hidden_label=f"{env.env_id}, k = {k}",
            )
        )
    cases.append(
        gate_case(
            "the same seed twice (GridWorld4x3, 5 episodes)",
            call(
                EnvArg.of("rlcourse/GridWorld4x3-v0"),
                5,
                alpha=0.5,
                gamma=0.9,
                k=1.0,
                seed=hidden_seed(qid, variant, 9),
                times=2,
            ),
            stats.same_twice_judge(
                "Q", "reset the environment with the seed before the first episode"
            ),
        )
    )
    return cases


SPECS = [
    Spec("exploration.exploration_function", _exploration_function),
    Spec("exploration.explore_action", _explore_action),
    Spec("exploration.epsilon_schedule", _epsilon_schedule),
    Spec("exploration.ucb_action", _ucb_action),
    Spec("exploration.q_learning_exploration", _q_learning_exploration, statistical=True),
]
