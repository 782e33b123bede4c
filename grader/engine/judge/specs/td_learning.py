"""Specs of topic 04, TD(0) and the exponential moving average.

* ``td0_update``: replayed over sequences of transitions (the lecture's and
  random ones, with unseen and terminal next states); every snapshot of ``V``
  compared key by key (a missing key is 0), ``rtol = 1e-9``.  Updating the dict in
  place or returning a new one are both fine.
* ``td0_evaluate``: ``rtol = 1e-9``; a ``V0`` passed in must not be modified.
* ``td0_online``: on a recording environment.  Parts: the returned ``V`` equals
  TD(0) replayed over the run's own transitions (``rtol = 1e-7``); every action
  follows the policy; ``n_episodes`` complete episodes with one seeded reset;
  and, on states the policy visits often, ``V`` is within ``V_PI_TOL`` of the
  exact ``v_pi`` (tolerance set from the reference's errors over 400 seeds, see
  ``grader/README.md``).  A further case checks that one seed gives one result.
* ``ema`` / ``ema_weights``: ``rtol = 1e-9``; a list is accepted for an array.
"""

from __future__ import annotations

import numpy as np

import assignments
from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs import stats, traces
from grader.engine.judge.specs.base import (
    Case,
    Outcome,
    Spec,
    call,
    gate_case,
    hidden_rng,
    hidden_seed,
    sequence,
    unchanged_judge,
)
from grader.engine.judge.specs.base import value_judge as vj
from grader.engine.judge.specs.model_based import random_episodes
from grader.engine.judge.specs.public import grader_arg, selfcheck_public

EXACT = {"rtol": 1e-9, "atol": 1e-12}
#: |V(s) - v_pi(s)| allowed on well-visited states, per environment (see the docstring)
V_PI_TOL = {"rlcourse/Cross-v0": 4.5, "rlcourse/GridWorld4x3-v0": 0.6, "FrozenLake-v1": 0.35}
MIN_VISITS = 100


def _dict_compare(name: str):
    return lambda g, w: check.close_mapping(g, w, name=name, **EXACT)


def _replay_judge(steps_text: list[str]):
    def judge(outcome: Outcome, expected) -> check.Verdict:
        got = outcome.value if isinstance(outcome.value, list) else []
        return check.snapshots(
            got, expected, steps_text, _dict_compare("V"), None if outcome.ok else outcome.error
        )

    return judge


def _td0_update(variant: int) -> list[Case]:
    judge = vj(_dict_compare("V"))
    cases = selfcheck_public("td_learning.td0_update", lambda e, plan: judge)
    # not the lecture's TD example (V(B) = -1, V(C) = 3: answers a student knows)
    V0 = {(1, 3): 0.84, (2, 3): 0.92, (3, 3): 0.96, (4, 3): 1.0}
    step = [[(1, 3), -0.04, (2, 3), 0.5, 1.0], [(4, 3), 1.0, "x", 0.5, 1.0]]
    cases.append(
        Case(
            "4x3: V = {(1,3): 0.84, (2,3): 0.92, (3,3): 0.96, (4,3): 1.0}, then "
            "((1,3), -0.04, (2,3)) and ((4,3), +1, 'x'), alpha = 0.5, gamma = 1",
            sequence([V0], step),
            _replay_judge(["(1,3) -> (2,3)", "(4,3) -> x"]),
            hidden_label="two 4x3 steps, one into the terminal state",
        )
    )
    steps = [["B", -1.0, "C", 0.1, 0.9], ["C", 10.0, "D", 0.1, 0.9], ["D", 10.0, "x", 0.1, 0.9]]
    cases.append(
        Case(
            "V = {'C': 2, 'D': 8}, then (B, -1, C), (C, 10, D), (D, 10, 'x'), "
            "alpha = 0.1, gamma = 0.9",
            sequence([{"C": 2.0, "D": 8.0}], steps),
            _replay_judge(["B -> C", "C -> D", "D -> x"]),
            hidden_label="three steps from a V missing B, alpha = 0.1, gamma = 0.9",
        )
    )
    rng = hidden_rng("td_learning.td0_update", variant)
    for style, gamma in (("str", 0.9), ("tuple", 1.0), ("int", 0.5)):
        episodes = random_episodes(rng, style, 3)
        flat = [st for ep in episodes for st in ep][:30]
        V0 = {flat[0][0]: 1.5}
        alpha = float(np.round(rng.uniform(0.05, 0.9), 2))
        steps = [[s, r, s2, alpha, gamma] for s, _a, r, s2 in flat]
        text = [f"step {i + 1}" for i in range(len(steps))]
        cases.append(
            Case(
                "hidden",
                sequence([V0], steps),
                _replay_judge(text),
                hidden_label=f"{len(steps)} random transitions ({style} states), gamma = {gamma}",
            )
        )
    return cases


def _td0_evaluate(variant: int) -> list[Case]:
    judge = unchanged_judge(_dict_compare("V"), ["episodes", "alpha", "gamma", "V0"], (0, 3))
    grid = assignments.GRID_TRIALS
    cases = selfcheck_public("td_learning.td0_evaluate", lambda e, plan: judge, unchanged=True)
    # not the lecture's A-E episodes with alpha = 0.5, gamma = 1: the TD example, known
    rng = hidden_rng("td_learning.td0_evaluate", variant)
    cases.append(
        Case(
            "hidden",
            call(grid, 0.1, 1.0, check_unchanged=True),
            judge,
            hidden_label="the 4x3 trials, alpha = 0.1, gamma = 1",
        )
    )
    for style, gamma in (("str", 0.9), ("tuple", 1.0)):
        eps = random_episodes(rng, style, 5)
        V0 = {eps[0][0][0]: -2.0}
        cases.append(
            Case(
                "hidden",
                call(eps, 0.2, gamma, V0, check_unchanged=True),
                judge,
                hidden_label=f"random episodes ({style} states), gamma = {gamma}, with V0",
            )
        )
    return cases


# ------------------------------------------------------------------------ td0_online
def _online_judge(env: EnvArg, policy: np.ndarray, n: int, alpha: float, gamma: float, seed: int):
    def judge(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        run = traces.consistent_run(outcome, env)
        if isinstance(run, check.Verdict):
            return run
        trace, P, R, term = run
        S = P.shape[0]
        parts = []
        replayed = traces.replay_td0(trace, S, alpha, gamma)
        v = traces.table_verdict(outcome.value, replayed, "V", "TD(0)", len(trace.steps))
        v.label = "update rule"
        parts.append((3.0, v))
        v = traces.follows_policy(trace, policy, term)
        v.label = "behaviour"
        parts.append((1.0, v))
        v = traces.check_episodes(trace, n, seed, env)
        v.label = "episodes"
        parts.append((1.0, v))
        v = _near_v_pi(outcome.value, env, policy, gamma, n)
        v.label = "values"
        parts.append((1.0, v))
        return check.combine(parts)

    return judge


def _near_v_pi(got, env: EnvArg, policy: np.ndarray, gamma: float, n: int) -> check.Verdict:
    P, R, term, start = traces.model(env)
    arr = check.as_float_array(got)
    if arr is None or arr.shape != (P.shape[0],):
        return check.fail(
            check.MSG_TYPE.format(want=f"an array of shape ({P.shape[0]},)", got=check.kind(got)),
            "wrong type",
        )
    v_pi = traces.policy_value(P, R, policy, gamma)
    states = traces.visited_enough(P, start, policy, term, n, MIN_VISITS)
    tol = V_PI_TOL[env.env_id]
    for s in np.flatnonzero(states):
        if not abs(arr[s] - v_pi[s]) <= tol:
            return check.fail(MSG_V_PI_FMT(s, v_pi[s], tol, arr[s]), "values far from v_pi")
    return check.ok(message=f"within {tol} of v_pi on the {int(states.sum())} states visited most")


def MSG_V_PI_FMT(s, want, tol, got) -> str:  # noqa: N802 -- a template, like the others
    return traces.MSG_V_PI.format(
        where=f"V[{s}]", want=check.fmt(float(want)), tol=tol, got=check.fmt(float(got))
    )


def online_setups():
    """(env, policy, n_episodes, alpha, gamma) of the td0_online cases."""
    cross = EnvArg.of("rlcourse/Cross-v0", record=True)
    grid = EnvArg.of("rlcourse/GridWorld4x3-v0", record=True)
    lake = EnvArg.of("FrozenLake-v1", record=True)
    cross_pi = cross.make().unwrapped.policy_array(assignments.CROSS_POLICY)
    grid_pi = grid.make().unwrapped.policy_array(assignments.GRID_POLICY)
    # FrozenLake 4x4: an optimal policy (slippery) -- left/up heavy, it reaches the goal
    lake_pi = np.array([0, 3, 3, 3, 0, 0, 0, 0, 3, 1, 0, 0, 0, 2, 1, 0])
    return [
        (cross, cross_pi, 200, 0.05, 0.9, False),
        (grid, grid_pi, 300, 0.05, 1.0, False),
        (lake, lake_pi, 200, 0.05, 0.95, False),
    ]


def _public_online(entry, plan: dict):
    """The self-check's runs, judged by the replay of the run (its seeded pair: the gate)."""
    if plan.get("times") == 2:
        return gate_case(
            entry.name,
            plan,
            stats.same_twice_judge(
                "V", "reset the environment with the seed before the first episode"
            ),
        )
    env, policy, n = (grader_arg(a, record=True) for a in entry.args)
    kw = entry.kwargs
    return Case(
        entry.name,
        plan,
        _online_judge(env, policy, n, kw["alpha"], kw["gamma"], kw["seed"]),
        public=True,
        weight=2.0,
        expect=lambda ref: None,
    )


def _td0_online(variant: int) -> list[Case]:
    qid = "td_learning.td0_online"
    cases = selfcheck_public(qid, _public_online, record=True)
    for i, (env, policy, n, alpha, gamma, public) in enumerate(online_setups()):
        seed = hidden_seed(qid, variant, i)
        label = (
            f"{env.env_id}, a fixed policy, n_episodes = {n}, alpha = {alpha}, "
            f"gamma = {gamma}, seed = {seed}"
        )
        cases.append(
            Case(
                label,
                call(env, policy, n, alpha=alpha, gamma=gamma, seed=seed),
                _online_judge(env, policy, n, alpha, gamma, seed),
                public=public,
                weight=2.0,
                expect=lambda ref: None,
                hidden_label=f"{env.env_id}, a fixed policy, gamma = {gamma}",
            )
        )
    return cases


# ------------------------------------------------------------------------ ema
def _ema(variant: int) -> list[Case]:
    judge = vj(lambda g, w: check.close_array(g, w, name="m", **EXACT))
    cases = selfcheck_public("td_learning.ema", lambda e, plan: judge)
    cases += [
        Case("hidden", call([1.0, 2.0, 3.0], 0.5), judge, hidden_label="3 samples, alpha = 0.5"),
        Case("hidden", call([10.0, 10.0], 0.1, 5.0), judge, hidden_label="2 samples and x0"),
    ]
    rng = hidden_rng("td_learning.ema", variant)
    for n, alpha in ((20, 0.3), (1, 0.9), (50, 0.05)):
        xs = [float(v) for v in np.round(rng.normal(size=n) * 4, 3)]
        cases.append(
            Case(
                "hidden",
                call(xs, alpha, float(np.round(rng.normal(), 2))),
                judge,
                hidden_label=f"{n} sample{'s' if n != 1 else ''}, alpha = {alpha}, some x0",
            )
        )
    return cases


def _ema_weights(variant: int) -> list[Case]:
    judge = vj(lambda g, w: check.close_array(g, w, name="w", **EXACT))
    cases = selfcheck_public("td_learning.ema_weights", lambda e, plan: judge)
    cases += [
        Case("hidden", call(3, 0.5), judge, hidden_label="n = 3, alpha = 0.5"),
        Case("hidden", call(10, 0.1), judge, hidden_label="n = 10, alpha = 0.1"),
    ]
    rng = hidden_rng("td_learning.ema_weights", variant)
    for n in (0, 1, int(rng.integers(5, 40))):
        alpha = float(np.round(rng.uniform(0.05, 0.95), 2))
        cases.append(Case("hidden", call(n, alpha), judge, hidden_label=f"n = {n}, some alpha"))
    return cases


SPECS = [
    Spec("td_learning.td0_update", _td0_update),
    Spec("td_learning.td0_evaluate", _td0_evaluate),
    Spec("td_learning.td0_online", _td0_online, statistical=True),
    Spec("td_learning.ema", _ema),
    Spec("td_learning.ema_weights", _ema_weights),
]
