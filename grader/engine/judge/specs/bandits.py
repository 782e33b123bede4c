"""Specs of topic 01, bandits.

* ``greedy_probability``: exact formula, ``rtol = 1e-9``.
* ``epsilon_greedy``: statistical.  Each case draws ``N_DRAWS`` actions from one
  generator and tests every action's frequency against its exact probability
  (``epsilon / k`` plus ``(1 - epsilon) / |argmax|`` for the greedy ones) with a
  binomial z-test at 5 sigma; a probability of 0 or 1 exactly (``EXACT_DRAWS``);
  ``N_DRAWS`` sized for the subtlest planted mistake (8.9 sigma off: grader/README).  One
  case checks that the same seed gives the same draws (no hidden global state).
  Any correct use of the generator passes.
* ``update_sample_average``: replayed over a sequence of pulls, every ``(Q, N)``
  snapshot compared with ``rtol = 1e-9``.
* ``run_testbed``: statistical.  The curves are cut into ``BLOCKS`` blocks; each
  block's mean reward and optimal-action fraction must lie within ``Z_BAND``
  standard deviations of the reference's mean, both estimated from
  ``REPLICATES`` reference runs with other seeds.  One case checks reproducibility.
* ``ANSWER_EXERCISE_2_1``: ``atol = ANSWER_ATOL``.

False-fail rates measured with ``python -m grader calibrate`` are in
``grader/README.md``.
"""

from __future__ import annotations

import numpy as np

from grader.engine.judge import check
from grader.engine.judge.codec import RngArg
from grader.engine.judge.specs import stats
from grader.engine.judge.specs.base import (
    Case,
    Outcome,
    Spec,
    call,
    gate_case,
    hidden_rng,
    hidden_seed,
    repeat,
    sequence,
    unchanged_judge,
)
from grader.engine.judge.specs.base import value_judge as vj
from grader.engine.judge.specs.public import selfcheck_public

EXACT = {"rtol": 1e-9, "atol": 1e-12}
N_DRAWS = 1500
EXACT_DRAWS = 200
BLOCKS = 10
REPLICATES = 60
Z_BAND = 6.5


# ------------------------------------------------------------------- greedy_probability
def _greedy_probability(variant: int) -> list[Case]:
    judge = vj(lambda got, want: check.close_number(got, want, **EXACT))
    cases = selfcheck_public("bandits.greedy_probability", lambda e, plan: judge)
    rng = hidden_rng("bandits.greedy_probability", variant)
    # never the self-check's inputs nor Exercise 2.1's (0.5, 2): answers a student knows
    for eps, k in [
        (0.0, 4),
        (1.0, 5),
        (float(np.round(rng.uniform(0.05, 0.95), 3)), int(rng.integers(2, 20))),
        (float(np.round(rng.uniform(0.05, 0.95), 3)), 1),
    ]:
        cases.append(
            Case(
                f"epsilon = {eps}, k = {k}",
                call(eps, k),
                judge,
                hidden_label="another epsilon and k",
            )
        )
    return cases


# ------------------------------------------------------------------- epsilon_greedy
def _probs(Q: np.ndarray, eps: float) -> tuple[list[float], list[str]]:
    best = np.flatnonzero(Q.max() == Q)
    k = Q.size
    probs, why = [], []
    for a in range(k):
        p = eps / k + ((1 - eps) / best.size if a in best else 0.0)
        probs.append(float(p))
        why.append(
            f"Q[{a}] = {check.fmt(float(Q[a]))} is {'a' if a in best else 'not a'} "
            f"maximum and epsilon = {check.fmt(eps)}"
        )
    return probs, why


def _freq_judge(Q: np.ndarray, eps: float):
    probs, why = _probs(Q, eps)

    def judge(outcome: Outcome, expected) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        actions, bad = stats.as_actions(outcome.value, Q.size)
        if bad is not None:
            return bad
        v = stats.frequency_test(actions, probs, why)
        if not v.passed and eps == 0.0 and (Q.max() == Q).sum() > 1:
            v.hint = (
                "ties must be broken uniformly at random: np.argmax always returns the "
                "first maximum; choose among np.flatnonzero(Q == Q.max()) with the rng"
            )
        return v

    return judge


def _reproducible_judge(outcome: Outcome, expected) -> check.Verdict:
    if not outcome.ok:
        return check.raised(outcome.error or {})
    runs = outcome.value
    if not (isinstance(runs, list) and len(runs) == 2 and all(isinstance(r, list) for r in runs)):
        return check.fail(
            check.MSG_TYPE.format(want="two lists of actions", got=check.kind(runs)), "wrong type"
        )
    return stats.same_draws(*runs)


def _action_in_range(got, Q: np.ndarray) -> check.Verdict:
    return stats.as_actions([got], Q.size)[1] or check.ok()


def _public_epsilon_greedy(entry, plan: dict):
    """The self-check's draws judged by the binomial test, its seeded pair as the gate,
    its "Q is left unchanged" by the inputs the worker sends back."""
    Q, eps = np.asarray(entry.inputs.args[0], dtype=float), float(entry.inputs.args[1])
    if entry.inputs.times == 2:
        return gate_case(entry.name, plan, _reproducible_judge)
    if entry.inputs.unchanged:
        return unchanged_judge(lambda g, w: _action_in_range(g, Q), ["Q", "epsilon", "rng"], (0,))
    return Case(entry.name, plan, _freq_judge(Q, eps), public=True, expect=lambda ref: None)


def _epsilon_greedy(variant: int) -> list[Case]:
    qid = "bandits.epsilon_greedy"
    setups = [
        (np.array([0.2, 1.5, -0.3, 0.7]), 0.0, EXACT_DRAWS),
        (np.array([1.0, 3.0, 3.0, 0.0, 3.0]), 0.0, N_DRAWS),
        (np.array([1.0, 2.0, 0.0]), 0.3, N_DRAWS),
    ]
    rng = hidden_rng(qid, variant)
    setups += [
        (np.array([0.5, 0.1, 0.9, 0.3]), 1.0, N_DRAWS),
        (np.array([2.0, 2.0, 1.0, 0.0]), 0.2, N_DRAWS),
    ]
    for _ in range(2):
        k = int(rng.integers(3, 8))
        Q = np.round(rng.normal(size=k), 2)
        if rng.random() < 0.5:
            Q[rng.choice(k, 2, replace=False)] = Q.max()
        setups.append((Q, float(np.round(rng.uniform(0.1, 0.6), 2)), N_DRAWS))
    cases = selfcheck_public(qid, _public_epsilon_greedy)
    for i, (Q, eps, draws) in enumerate(setups):
        seed = hidden_seed(qid, variant, i)
        label = f"Q = {check.fmt(Q)}, epsilon = {eps}, {draws} draws from one rng"
        cases.append(
            Case(
                label,
                repeat(draws, Q, eps, RngArg(seed)),
                _freq_judge(Q, eps),
                expect=lambda ref: None,
                hidden_label=f"{Q.size} actions, epsilon = {eps}",
            )
        )
    return cases


# ------------------------------------------------------------------- update_sample_average
def _qn_compare(got, want) -> check.Verdict:
    return check.close_tuple(
        got,
        want,
        [
            ("Q", lambda g, w: check.close_array(g, w, name="Q", **EXACT)),
            ("N", lambda g, w: check.close_array(g, w, name="N", **EXACT)),
        ],
    )


def _replay_judge(steps_text: list[str]):
    def judge(outcome: Outcome, expected) -> check.Verdict:
        got = outcome.value if isinstance(outcome.value, list) else []
        if outcome.ok and not isinstance(outcome.value, list):
            return check.fail("malformed replay", "malformed replay")
        return check.snapshots(
            got, expected, steps_text, _qn_compare, None if outcome.ok else outcome.error
        )

    return judge


def _public_sample_average(entry, plan: dict):
    if plan["kind"] == "sequence":
        return _replay_judge([f"action {a}, reward {r}" for a, r in entry.items])
    return vj(_qn_compare)


def _update_sample_average(variant: int) -> list[Case]:
    cases = selfcheck_public("bandits.update_sample_average", _public_sample_average)
    pulls = [[0, 1.0], [0, 3.0], [2, -1.0], [0, 2.0], [1, 0.5]]
    text = [f"action {a}, reward {r}" for a, r in pulls]
    cases.append(
        Case(
            "hidden",
            sequence([np.zeros(3), np.zeros(3)], pulls),
            _replay_judge(text),
            hidden_label="5 pulls of 3 arms from Q = N = 0",
        )
    )
    rng = hidden_rng("bandits.update_sample_average", variant)
    for i in range(2):
        k = int(rng.integers(3, 8))
        Q0 = np.round(rng.normal(size=k), 3) if i else np.zeros(k)
        N0 = rng.integers(1, 5, size=k).astype(float) if i else np.zeros(k)
        steps = [[int(rng.integers(k)), float(np.round(rng.normal(1, 2), 3))] for _ in range(25)]
        text = [f"action {a}, reward {r}" for a, r in steps]
        cases.append(
            Case(
                "hidden",
                sequence([Q0, N0], steps),
                _replay_judge(text),
                hidden_label=f"{len(steps)} pulls of {k} arms"
                + (", starting from counts > 0" if i else ""),
            )
        )
    return cases


# ------------------------------------------------------------------- run_testbed
def _blocks(x: np.ndarray, blocks: int) -> np.ndarray:
    return x.reshape(blocks, -1).mean(axis=1)


def _band(params: dict, variant: int):
    def expect(ref) -> dict:
        stats_ = []
        per_step = []
        for r in range(REPLICATES):
            seed = 1_000_000 + 7919 * variant + r
            mean_reward, optimal = ref(
                params["epsilon"],
                runs=params["runs"],
                steps=params["steps"],
                k=params["k"],
                seed=seed,
            )
            stats_.append([_blocks(mean_reward, BLOCKS), _blocks(optimal, BLOCKS)])
            per_step.append([mean_reward, optimal])
        arr = np.array(stats_)  # replicate, statistic, block
        steps_arr = np.array(per_step)
        return {
            "mean": arr.mean(axis=0),
            "sd": arr.std(axis=0, ddof=1),
            "curve_mean": steps_arr.mean(axis=0),
            "curve_sd": steps_arr.std(axis=0, ddof=1),
        }

    return expect


MSG_BAND = (
    "{what} over steps {lo}-{hi}: expected {want:.3f} (reference band {blo:.3f} to "
    "{bhi:.3f}), got {got:.3f}"
)
NAMES = ("mean reward", "optimal-action fraction")


def _band_judge(params: dict):
    steps, blocks = params["steps"], BLOCKS
    size = steps // blocks

    def judge(outcome: Outcome, expected: dict) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        got = outcome.value
        if isinstance(got, list):
            got = tuple(got)
        if not isinstance(got, tuple) or len(got) != 2:
            return check.fail(
                check.MSG_TYPE.format(
                    want="a tuple (mean_reward, optimal_fraction)", got=check.kind(got)
                ),
                check.REASON_TYPE.format(want="a tuple of 2", got=check.kind(got)),
            )
        curves = []
        for name, g in zip(NAMES, got, strict=True):
            arr = check.as_float_array(g)
            if arr is None or arr.shape != (steps,):
                shape = "?" if arr is None else tuple(arr.shape)
                return check.fail(
                    f"{name}: " + check.MSG_SHAPE.format(want=(steps,), got=shape),
                    check.REASON_SHAPE.format(want=(steps,), got=shape),
                )
            if not np.isfinite(arr).all():
                return check.fail(f"{name} contains nan or inf", "not finite")
            curves.append(arr)
        if curves[1].min() < 0 or curves[1].max() > 1:
            return check.fail(
                "the optimal-action fraction must lie between 0 and 1 (a fraction "
                "of the runs, not a count)",
                "fraction outside [0, 1]",
                hint="divide the count of optimal choices by the number of runs",
            )
        mean, sd = np.asarray(expected["mean"]), np.asarray(expected["sd"])
        worst = None
        for s in range(2):
            got_blocks = _blocks(curves[s], blocks)
            z = np.abs(got_blocks - mean[s]) / np.maximum(sd[s], 1e-9)
            b = int(np.argmax(z))
            if z[b] > Z_BAND and (worst is None or z[b] > worst[0]):
                worst = (z[b], s, b, got_blocks[b])
        plot = {
            "kind": "testbed",
            "epsilon": params["epsilon"],
            "got": [c.tolist() for c in curves],
            "mean": np.asarray(expected["curve_mean"]).tolist(),
            "sd": np.asarray(expected["curve_sd"]).tolist(),
            "runs": params["runs"],
        }
        if worst is None:
            v = check.ok(message="both curves lie within the reference band")
            v.plot = plot
            return v
        _, s, b, g = worst
        text = MSG_BAND.format(
            what=NAMES[s],
            lo=b * size + 1,
            hi=(b + 1) * size,
            want=mean[s][b],
            blo=mean[s][b] - Z_BAND * sd[s][b],
            bhi=mean[s][b] + Z_BAND * sd[s][b],
            got=g,
        )
        return check.Verdict(0.0, text, f"{NAMES[s]} outside the reference band", plot=plot)

    return judge


def _public_testbed(variant: int):
    def judge_for(entry, plan: dict):
        if entry.inputs.times == 2:
            return gate_case(entry.name, plan, _SAME_TWICE)
        p = {"epsilon": entry.inputs.args[0], **entry.inputs.kwargs}
        return Case(
            entry.name,
            plan,
            _band_judge(p),
            public=True,
            expect=_band(p, variant),
            weight=2.0,
        )

    return judge_for


_SAME_TWICE = stats.same_twice_judge(
    "curves",
    "take every random number from the rng (or seed) you were given, not from np.random or random",
    hint="make every random number from make_rng(seed) (or the generator built from it)",
)


def _run_testbed(variant: int) -> list[Case]:
    qid = "bandits.run_testbed"
    setups = [
        {"epsilon": 0.1, "runs": 200, "steps": 500, "k": 10, "public": False},
        {"epsilon": 0.0, "runs": 200, "steps": 300, "k": 10, "public": False},
        {"epsilon": 0.2, "runs": 200, "steps": 300, "k": 5, "public": False},
    ]
    cases = selfcheck_public(qid, _public_testbed(variant))
    for i, p in enumerate(setups):
        seed = hidden_seed(qid, variant, i)
        kwargs = {"runs": p["runs"], "steps": p["steps"], "k": p["k"], "seed": seed}
        label = (
            f"epsilon = {p['epsilon']}, runs = {p['runs']}, steps = {p['steps']}, "
            f"k = {p['k']} against {REPLICATES} reference runs"
        )
        cases.append(
            Case(
                label,
                call(p["epsilon"], **kwargs),
                _band_judge(p),
                public=p["public"],
                expect=_band(p, variant),
                weight=2.0,
                hidden_label=f"epsilon = {p['epsilon']}, k = {p['k']}",
            )
        )
    return cases


SPECS = [
    Spec("bandits.greedy_probability", _greedy_probability),
    Spec("bandits.epsilon_greedy", _epsilon_greedy, statistical=True),
    Spec("bandits.update_sample_average", _update_sample_average),
    Spec("bandits.run_testbed", _run_testbed, statistical=True),
]
