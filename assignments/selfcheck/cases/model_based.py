"""Public cases of notebook 02, MDP dynamics and model-based learning."""

from __future__ import annotations

import copy
from collections import defaultdict

import numpy as np

from assignments.episodes import CROSS_EPISODES
from assignments.selfcheck.compare import Tolerance, fmt_value
from assignments.selfcheck.messages import HINT_COPY_DICT, HINT_COPY_EPISODES
from assignments.selfcheck.spec import (
    Cause,
    Expect,
    Failure,
    Inputs,
    Named,
    Property,
    call_text,
    inputs_unchanged,
)
from assignments.selfcheck.stats import check_rng

# ------------------------------------------------------------- the dynamics p(s', r | s, a)
#: A two-state robot (states 0 "low", 1 "high"; actions 0 "wait", 1 "search") with
#: rewards [0, 1, -3]: the example worked by hand in the notebook.
ROBOT_REWARDS = np.array([0.0, 1.0, -3.0])
ROBOT_P = np.zeros((2, 2, 2, 3))
ROBOT_P[0, 0, 0, 0] = 1.0  # low, wait: stay low, reward 0
ROBOT_P[0, 1, 0, 1] = 0.6  # low, search: stay low, reward 1 ...
ROBOT_P[0, 1, 1, 2] = 0.4  # ... or get rescued to high, reward -3
ROBOT_P[1, 0, 1, 0] = 0.5  # high, wait: stay high, reward 0 or 1
ROBOT_P[1, 0, 1, 1] = 0.5
ROBOT_P[1, 1, 1, 1] = 0.7  # high, search: stay high with 1, drop to low with 1 or 0
ROBOT_P[1, 1, 0, 1] = 0.1
ROBOT_P[1, 1, 0, 0] = 0.2


def _random_dynamics(seed: int, shape=(4, 3, 4, 3)):
    rng = check_rng(seed)
    p = rng.random(shape)
    p[rng.random(shape[:3]) < 0.4] = 0.0
    p[:, :, 0, :] += 1e-3  # every (s, a) can happen
    return p / p.sum(axis=(2, 3), keepdims=True), np.round(rng.normal(size=shape[3]), 2)


_RANDOM_P, _RANDOM_REWARDS = _random_dynamics(10)
_robot = (Named("ROBOT_P", ROBOT_P),)
_robot_r = (Named("ROBOT_P", ROBOT_P), Named("ROBOT_REWARDS", ROBOT_REWARDS))
_random = (Named("p_random", _RANDOM_P),)
_random_r = (Named("p_random", _RANDOM_P), Named("rewards_random", _RANDOM_REWARDS))

_HINT_34 = "p(s'|s,a) forgets which reward came: add up the probabilities over the reward index"
_HINT_35 = "r(s,a) weights every reward by its probability, over every next state and every reward"
_HINT_36 = (
    "the expected reward of the next states that can happen, each divided by p(s'|s,a); "
    "where p(s'|s,a) = 0 there is nothing to divide, and the result is 0 there"
)


def _has_nan(result) -> str | None:
    arr = np.asarray(result, dtype=float)
    if np.isnan(arr).any():
        return "your result has nan where p(s'|s,a) = 0 (0/0); return 0 there. " + _HINT_36
    return None


def _rows_sum_to_one(fn):
    P = np.asarray(fn(_RANDOM_P.copy()), dtype=float)
    sums = P.sum(axis=-1) if P.ndim == 3 else None
    if sums is None or not np.allclose(sums, 1.0):
        return Failure(
            call_text("transition_probs", _random),
            "every P[s, a, :] sums to 1",
            f"sums {fmt_value(sums)}" if sums is not None else f"shape {P.shape}",
            hint=_HINT_34,
        )
    return None


def _reward_axis_kept(got, expected, args, kwargs) -> bool:
    p = np.asarray(args[0])
    return np.asarray(got).shape == p.shape[:2] + p.shape[3:]


_P_CAUSES = (
    Cause(
        "a sum over the next states instead of over the rewards: p(s'|s,a) keeps s' and "
        "forgets the reward",
        _reward_axis_kept,
    ),
)

TRANSITION_PROBS = [
    Expect("the two-state robot", args=_robot, output="P", hint=_HINT_34, causes=_P_CAUSES),
    Expect(
        "random dynamics, 4 states x 3 actions x 3 rewards",
        args=_random,
        output="P",
        hint=_HINT_34,
        causes=_P_CAUSES,
    ),
    Property("every row P[s, a, :] sums to 1", _rows_sum_to_one),
]
_UNWEIGHTED = (
    Cause(
        "an unweighted mean of the rewards: every reward must be weighted by its probability",
        variant="unweighted",
    ),
)
EXPECTED_REWARD = [
    Expect("the two-state robot", args=_robot_r, output="r", hint=_HINT_35, causes=_UNWEIGHTED),
    Expect("random dynamics", args=_random_r, output="r", hint=_HINT_35, causes=_UNWEIGHTED),
]
EXPECTED_REWARD_NEXT = [
    Expect(
        "the two-state robot (some s' impossible)",
        args=_robot_r,
        output="r",
        hint=_HINT_36,
        diagnose=_has_nan,
    ),
    Expect("random dynamics", args=_random_r, output="r", hint=_HINT_36, diagnose=_has_nan),
]

# ------------------------------------------------------------------- estimate_model
#: Three episodes in which ``s, go`` leads to ``t`` four times and to ``s`` once, with
#: different rewards on the same transition.
SPLIT_EPISODES = [
    [("s", "go", 1, "t"), ("t", "stop", 0, "x")],
    [("s", "go", 3, "t"), ("t", "stop", 5, "x")],
    [
        ("s", "go", -2, "s"),
        ("s", "go", 2, "t"),
        ("t", "go", 1, "s"),
        ("s", "go", 1, "t"),
        ("t", "stop", 0, "x"),
    ],
]


def _without_c_east(out):
    """The lecture's counts except those of ``(C, east)``, which notebook 02 asks by hand."""
    T_hat, R_hat = out
    keep = [key for key in _cross_keys() if key[:2] != ("C", "east")]
    return {k: T_hat.get(k, 0.0) for k in keep}, {k: R_hat.get(k, 0.0) for k in keep}


def _cross_keys():
    return list(dict.fromkeys((s, a, t) for ep in CROSS_EPISODES for s, a, _, t in ep))


def _pair(out):
    if not isinstance(out, tuple | list) or len(out) != 2:
        raise TypeError(f"expected the pair (T_hat, R_hat), got {fmt_value(out, 80)}")
    return tuple(out)


_HINT_MODEL = (
    "T_hat of a transition is how often it happened over how often its (s, a) was tried; "
    "R_hat is the mean of the rewards seen on that transition; key both by (s, a, s')"
)


def _normalised(fn):
    out = fn(copy.deepcopy(CROSS_EPISODES))
    T_hat, _ = _pair(out)
    sums: dict = defaultdict(float)
    for (s, a, _t), p in T_hat.items():
        sums[(s, a)] += p
    bad = {k: v for k, v in sums.items() if abs(v - 1.0) > 1e-9}
    if bad:
        key, total = next(iter(bad.items()))
        return Failure(
            call_text("estimate_model", (Named("CROSS_EPISODES", None),)),
            "for every (s, a), the T_hat[(s, a, s')] sum to 1 over s'",
            f"they sum to {total:.6g} for {key!r}",
            hint=_HINT_MODEL,
        )
    return None


ESTIMATE_MODEL = [
    Expect(
        "the lecture's A-E episodes (all but the (C, east) entries)",
        args=(Named("CROSS_EPISODES", CROSS_EPISODES),),
        select=lambda out: _without_c_east(_pair(out)),
        output="(T_hat, R_hat)",
        hint=_HINT_MODEL,
    ),
    Expect(
        "one transition with several outcomes and rewards",
        args=(Named("SPLIT_EPISODES", SPLIT_EPISODES),),
        select=_pair,
        output="(T_hat, R_hat)",
        hint=_HINT_MODEL,
        causes=(
            Cause(
                "R_hat as the sum of the rewards seen on a transition instead of their mean",
                variant="reward_sum",
            ),
        ),
    ),
    Property("T_hat is normalised per (s, a) on the A-E episodes", _normalised),
    inputs_unchanged(
        "the episodes are left unchanged",
        "estimate_model",
        Inputs((Named("SPLIT_EPISODES", SPLIT_EPISODES),)),
        {0: ("SPLIT_EPISODES", HINT_COPY_EPISODES)},
    ),
]

# ------------------------------------------------------------------ expected values
AGES = [20, 21, 21, 22, 25]
_MANY_AGES = check_rng(11).integers(18, 31, size=1000).tolist()
_HINT_MB = (
    "first the learned distribution, how often each distinct age came up over the number of "
    "samples, then the sum of every age times its probability"
)
_HINT_MF = "the sample mean: the sum of the samples over their number, as a float"


def _truncated(got, expected, args, kwargs) -> bool:
    return float(got) == float(int(expected)) != float(expected)


_INT_CAUSES = (
    Cause(
        "integer arithmetic: the mean of int samples truncated to an int (a numpy int "
        "array summed or averaged with integer division)",
        _truncated,
    ),
)


def _unique_mean(got, expected, args, kwargs) -> bool:
    return abs(float(got) - float(np.mean(np.unique(np.asarray(args[0], dtype=float))))) < 1e-9


def _median(got, expected, args, kwargs) -> bool:
    return abs(float(got) - float(np.median(np.asarray(args[0], dtype=float)))) < 1e-9


_MB_CAUSES = (
    Cause(
        "the mean of the distinct ages, each counted once: P_hat weights an age by how often "
        "it came up",
        _unique_mean,
    ),
)
_MF_CAUSES = (Cause("the median, the middle sample, instead of the mean", _median),)

EXPECTED_VALUE_MODEL_BASED = [
    Expect("five ages", args=(AGES,), hint=_HINT_MB, causes=_MB_CAUSES),
    Expect(
        "1000 ages between 18 and 30",
        args=(Named("ages_1000", _MANY_AGES),),
        hint=_HINT_MB,
        causes=_MB_CAUSES,
    ),
    Expect("a single sample", args=([30],), hint=_HINT_MB),
    Expect(
        "a numpy array of ints (as the notebook's survey passes them)",
        args=(np.array([20, 21, 21, 23]),),
        hint=_HINT_MB,
        causes=_INT_CAUSES,
    ),
]
EXPECTED_VALUE_MODEL_FREE = [
    Expect("five ages", args=(AGES,), hint=_HINT_MF, causes=_MF_CAUSES),
    Expect(
        "1000 ages between 18 and 30",
        args=(Named("ages_1000", _MANY_AGES),),
        hint=_HINT_MF,
        causes=_MF_CAUSES,
    ),
    Expect("a numpy array", args=(np.array([1.5, 2.5, 4.0]),), hint=_HINT_MF, causes=_MF_CAUSES),
    Expect(
        "a numpy array of ints (as the notebook's survey passes them)",
        args=(np.array([20, 21, 21, 23]),),
        hint=_HINT_MF,
        causes=_INT_CAUSES,
    ),
]

# -------------------------------------------------------------- evaluate_learned_model
#: A learned model of a three-cell corridor S -> M -> G (exit), with an action
#: ``back`` the policy never takes.
CORRIDOR_T = {
    ("S", "go", "M"): 0.75,
    ("S", "go", "S"): 0.25,
    ("S", "back", "S"): 1.0,
    ("M", "go", "G"): 0.5,
    ("M", "go", "S"): 0.5,
    ("G", "exit", "x"): 1.0,
}
CORRIDOR_R = {
    ("S", "go", "M"): -1.0,
    ("S", "go", "S"): -1.0,
    ("S", "back", "S"): 0.0,
    ("M", "go", "G"): -1.0,
    ("M", "go", "S"): -2.0,
    ("G", "exit", "x"): 10.0,
}
CORRIDOR_POLICY = {"S": "go", "M": "go", "G": "exit"}
_corridor = (
    Named("CORRIDOR_T", CORRIDOR_T),
    Named("CORRIDOR_R", CORRIDOR_R),
    Named("CORRIDOR_POLICY", CORRIDOR_POLICY),
)
_HINT_EVAL = (
    "iterate V(s) <- sum over s' of T_hat(s, pi(s), s') [R_hat(s, pi(s), s') + gamma V(s')] "
    "for every state until nothing changes; use only transitions of the policy's action; "
    "states without such a transition (the terminal 'x') keep value 0"
)

EVALUATE_LEARNED_MODEL = [
    Expect(
        "a learned corridor model, gamma = 1",
        args=(*_corridor, 1.0),
        output="V",
        tol=Tolerance(1e-6, 1e-6),
        hint=_HINT_EVAL,
    ),
    Expect(
        "the same, gamma = 0.9",
        args=(*_corridor, 0.9),
        output="V",
        tol=Tolerance(1e-6, 1e-6),
        hint=_HINT_EVAL,
        causes=(
            Cause(
                "a missing discount: the values of gamma = 1 for gamma = 0.9", variant="no_gamma"
            ),
        ),
    ),
    inputs_unchanged(
        "the model and the policy are left unchanged",
        "evaluate_learned_model",
        Inputs((*_corridor, 0.9)),
        {
            i: (name, HINT_COPY_DICT.format(name=name))
            for i, name in enumerate(("T_hat", "R_hat", "policy"))
        },
    ),
]

CASES = {
    "model_based.transition_probs": TRANSITION_PROBS,
    "model_based.expected_reward": EXPECTED_REWARD,
    "model_based.expected_reward_next": EXPECTED_REWARD_NEXT,
    "model_based.estimate_model": ESTIMATE_MODEL,
    "model_based.expected_value_model_based": EXPECTED_VALUE_MODEL_BASED,
    "model_based.expected_value_model_free": EXPECTED_VALUE_MODEL_FREE,
    "model_based.evaluate_learned_model": EVALUATE_LEARNED_MODEL,
}
