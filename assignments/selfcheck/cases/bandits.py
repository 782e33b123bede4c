"""Public cases of notebook 01, multi-armed bandits."""

from __future__ import annotations

from collections import Counter

import numpy as np

from assignments.selfcheck.compare import fmt_value
from assignments.selfcheck.messages import CAUSE, HINT_COPY_ARRAY
from assignments.selfcheck.spec import (
    Cause,
    Expect,
    Failure,
    Fresh,
    Inputs,
    Property,
    call_text,
    threaded,
)
from assignments.selfcheck.stats import (
    FALSE_FAIL,
    SEED_BASE,
    binomial_bounds,
    check_rng,
    count_text,
)

_RNG = "rng=<the check's own generator>"
_CHANCE = f"a correct function fails this with probability {FALSE_FAIL:.1g}"

# -------------------------------------------------------------- greedy_probability
_HINT_GREEDY_P = (
    "the explore branch (probability epsilon) picks every action with probability 1/k, "
    "the greedy one included, so it adds epsilon / k to the 1 - epsilon of the greedy branch"
)


def _explore_branch_left_out(got, expected, args, kwargs) -> bool:
    return abs(float(got) - (1 - kwargs["epsilon"])) <= 1e-9


_GREEDY_P_CAUSES = (
    Cause(
        "the explore branch's own chance of the greedy action left out (only 1 - epsilon)",
        _explore_branch_left_out,
    ),
)

GREEDY_PROBABILITY = [
    Expect(
        "ten arms, epsilon = 0.1",
        kwargs={"epsilon": 0.1, "k": 10},
        hint=_HINT_GREEDY_P,
        causes=_GREEDY_P_CAUSES,
    ),
    Expect("never explore, epsilon = 0", kwargs={"epsilon": 0.0, "k": 5}, hint=_HINT_GREEDY_P),
    Expect("always explore, epsilon = 1", kwargs={"epsilon": 1.0, "k": 4}, hint=_HINT_GREEDY_P),
    Expect("a single arm, k = 1", kwargs={"epsilon": 0.3, "k": 1}, hint=_HINT_GREEDY_P),
]

# ------------------------------------------------------------------ epsilon_greedy


def _draw(fn, Q, epsilon, n, seed):
    rng = check_rng(seed)
    return [fn(np.array(Q, dtype=float), epsilon, rng) for _ in range(n)]


def _bad_action(actions, k):
    for a in actions:
        if isinstance(a, bool) or not isinstance(a, int | np.integer) or not 0 <= a < k:
            return a
    return None


def _fits(counts, n, probs) -> bool:
    for a, p in enumerate(probs):
        lo, hi = binomial_bounds(n, p)
        if not lo <= counts[a] <= hi:
            return False
    return True


def _frequencies(name, Q, epsilon, n, seed, probs, hint, causes=()):
    """A property: over ``n`` draws, action ``a`` comes up about ``probs[a] * n`` times.

    ``causes`` are ``(other probabilities, what they mean)``: counts that fit those
    name the mistake.  Its inputs are declared: the grader draws the same ``n``
    actions from the same generator and judges them with its own binomial test."""

    def run(fn):
        call = call_text("epsilon_greedy", (np.array(Q, dtype=float), epsilon)) + f" with {_RNG}"
        actions = _draw(fn, Q, epsilon, n, seed)
        bad = _bad_action(actions, len(Q))
        if bad is not None:
            return Failure(
                call,
                f"an int action in range({len(Q)})",
                f"{bad!r} ({type(bad).__name__})",
                hint="return int(action): an index into Q",
            )
        counts = Counter(int(a) for a in actions)
        for a, p in enumerate(probs):
            lo, hi = binomial_bounds(n, p)
            if not lo <= counts[a] <= hi:
                got = ", ".join(f"{b}: {counts[b]}" for b in range(len(Q)))
                cause = next(
                    (CAUSE.format(means=m) for alt, m in causes if _fits(counts, n, alt)), ""
                )
                return Failure(
                    f"{n} calls of {call}",
                    f"action {a} {count_text(n, p)}" if p > 0 else f"action {a} never",
                    f"counts {{{got}}}",
                    f"action {a} came up {counts[a]} times ({_CHANCE})",
                    hint,
                    cause,
                )
        return None

    rng = Fresh.rng(SEED_BASE + seed)
    return Property(name, run, inputs=Inputs((np.array(Q, dtype=float), epsilon, rng), draws=n))


_SAME_Q = np.array([0.2, -0.1, 0.5, 0.5, 0.0])


def _same_seed_same_actions(fn):
    Q = _SAME_Q
    first = _draw(fn, Q, 0.3, 60, seed=7)
    second = _draw(fn, Q, 0.3, 60, seed=7)
    if [int(a) for a in first] != [int(a) for a in second]:
        i = next(i for i, (a, b) in enumerate(zip(first, second, strict=True)) if a != b)
        return Failure(
            "60 calls of " + call_text("epsilon_greedy", (Q, 0.3)) + ", twice, with generators "
            "made from the same seed",
            "the same 60 actions both times",
            f"call {i}: {first[i]} the first time, {second[i]} the second",
            hint="draw every random number from the generator passed in as rng, so that a "
            "seed repeats a run",
            cause=CAUSE.format(
                means="random numbers drawn from np.random or random instead of the rng passed in"
            ),
        )
    return None


_KEEP_Q = np.array([1.0, 2.0, 2.0])


def _q_unchanged(fn):
    Q = _KEEP_Q.copy()
    before = Q.copy()
    fn(Q, 0.5, check_rng(3))
    if not np.array_equal(Q, before):
        return Failure(
            call_text("epsilon_greedy", (before, 0.5)) + f" with {_RNG}",
            f"Q unchanged, {fmt_value(before)}",
            f"Q = {fmt_value(Q)} afterwards",
            hint="choosing an action must not change the estimates: "
            + HINT_COPY_ARRAY.format(name="Q"),
        )
    return None


_EPS, _K = 0.3, 4
_P_GREEDY = 1 - _EPS + _EPS / _K

EPSILON_GREEDY = [
    _frequencies(
        "epsilon = 0 with a unique best action always picks it",
        [0.1, 0.9, -0.3],
        0.0,
        200,
        0,
        [0, 1, 0],
        "with epsilon = 0, never explore",
    ),
    _frequencies(
        "epsilon = 0 breaks ties uniformly at random",
        [1.0, 3.0, 3.0, 0.0, 3.0],
        0.0,
        1500,
        1,
        [0, 1 / 3, 1 / 3, 0, 1 / 3],
        "choose uniformly at random, with rng, among all the actions whose estimate equals "
        "the largest one",
        causes=(
            ([0, 1, 0, 0, 0], "ties always given to the first best action (what np.argmax does)"),
            ([0, 0, 0, 0, 1], "ties always given to the last best action"),
        ),
    ),
    _frequencies(
        f"the greedy action comes up with probability 1 - eps + eps/k (eps = {_EPS}, k = {_K})",
        [0.0, -1.0, 2.0, 1.0],
        _EPS,
        2000,
        2,
        [_EPS / _K, _EPS / _K, _P_GREEDY, _EPS / _K],
        "explore with probability epsilon by choosing uniformly among ALL k actions "
        "(the greedy one included), otherwise choose greedily",
        causes=(
            (
                [_EPS / (_K - 1), _EPS / (_K - 1), 1 - _EPS, _EPS / (_K - 1)],
                "exploring only among the other actions: the greedy action left out of the "
                "random choice",
            ),
            ([0, 0, 1, 0], "never exploring: epsilon is not used"),
            ([_EPS, 0, 1 - _EPS, 0], "exploring always with the same action"),
            (
                [(1 - _EPS) / _K, (1 - _EPS) / _K, _EPS + (1 - _EPS) / _K, (1 - _EPS) / _K],
                "the two branches swapped: exploring with probability 1 - epsilon",
            ),
        ),
    ),
    _frequencies(
        "epsilon = 1 chooses uniformly among all actions",
        [5.0, 0.0, 0.0],
        1.0,
        1500,
        4,
        [1 / 3] * 3,
        "with epsilon = 1 every action is a random one, the greedy one no likelier than the others",
        causes=(([1, 0, 0], "never exploring: epsilon is not used"),),
    ),
    Property(
        "two generators from one seed give the same actions",
        _same_seed_same_actions,
        inputs=Inputs((_SAME_Q, 0.3, Fresh.rng(SEED_BASE + 7)), draws=60, times=2),
    ),
    Property(
        "Q is left unchanged",
        _q_unchanged,
        inputs=Inputs((_KEEP_Q, 0.5, Fresh.rng(SEED_BASE + 3)), unchanged=True),
    ),
]

# ----------------------------------------------------------- update_sample_average
_HINT_MEAN = (
    "count the new reward first, then move the action's estimate towards the reward by one "
    "over the new count; only that action changes; return the pair (Q, N)"
)


def _pair_parts(got, args):
    Q0, N0, a, r = args
    Q, N = (np.asarray(x, dtype=float) for x in got)
    return np.asarray(Q0, dtype=float), np.asarray(N0, dtype=float), int(a), float(r), Q, N


def _counted_after(got, expected, args, kwargs) -> bool:
    Q0, N0, a, r, Q, N = _pair_parts(got, args)
    if N0[a] == 0:
        return not np.isfinite(Q[a])
    return bool(np.isclose(Q[a], Q0[a] + (r - Q0[a]) / N0[a]))


def _not_counted(got, expected, args, kwargs) -> bool:
    Q0, N0, a, r, Q, N = _pair_parts(got, args)
    return bool(np.array_equal(N, N0))


def _replaced(got, expected, args, kwargs) -> bool:
    Q0, N0, a, r, Q, N = _pair_parts(got, args)
    return N0[a] > 0 and bool(np.isclose(Q[a], r))


_MEAN_CAUSES = (
    Cause(
        "the visit counted after the update: the step divides by the old count (0 on an "
        "arm's first pull)",
        _counted_after,
    ),
    Cause("a count that never grows: N is returned unchanged", _not_counted),
    Cause(
        "the estimate replaced by the reward instead of averaged with the earlier ones", _replaced
    ),
)


def _pair_of_arrays(out):
    if not isinstance(out, tuple | list) or len(out) != 2:
        raise TypeError(f"expected the pair (Q, N), got {fmt_value(out)}")
    return np.array(out[0], dtype=float), np.array(out[1], dtype=float)


UPDATE_SAMPLE_AVERAGE = [
    Expect(
        "one reward of 2 for action 1",
        args=(np.zeros(3), np.zeros(3), 1, 2.0),
        output="(Q, N)",
        hint=_HINT_MEAN,
        causes=_MEAN_CAUSES,
    ),
    Expect(
        "a third reward: Q[0] = 2 after 2 pulls, reward 5",
        args=(np.array([2.0, 0.0]), np.array([2.0, 0.0]), 0, 5.0),
        output="(Q, N)",
        hint=_HINT_MEAN,
        causes=_MEAN_CAUSES,
    ),
    threaded(
        "rewards 1, 3, 2 for arm 0, then 4 for arm 2: the running means",
        (np.zeros(3), np.zeros(3)),
        [(0, 1.0), (0, 3.0), (0, 2.0), (2, 4.0)],
        read=_pair_of_arrays,
        shown=lambda item: f"action={item[0]}, reward={item[1]:g}",
        call="update_sample_average(Q, N, action, reward), starting from Q = N = zeros(3)",
        output="(Q, N)",
        hint=_HINT_MEAN,
    ),
]

CASES = {
    "bandits.greedy_probability": GREEDY_PROBABILITY,
    "bandits.epsilon_greedy": EPSILON_GREEDY,
    "bandits.update_sample_average": UPDATE_SAMPLE_AVERAGE,
}
