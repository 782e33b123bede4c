"""Public cases of notebook 03, direct (Monte Carlo) evaluation."""

from __future__ import annotations

import numpy as np

from assignments.episodes import CROSS_EPISODES, GRID_TRIALS
from assignments.selfcheck.messages import HINT_COPY_EPISODES
from assignments.selfcheck.spec import Cause, Expect, Inputs, Named, inputs_unchanged

# The notebook asks V(C) of the A-E episodes and v(3, 2) of the three 4x3 trials by
# hand, so no case stores those two numbers (nor Q of the same pairs).
_NOT_ASKED_CROSS = {"C", ("C", "east")}
_ASKED_GRID = {(3, 2), ((3, 2), "north")}

#: Episodes with repeated states and discounting, where every- and first-visit differ.
LOOP_EPISODES = [
    [("a", "r", 1, "b"), ("b", "l", 0, "a"), ("a", "r", 2, "b"), ("b", "r", 4, "x")],
    [("b", "l", -1, "a"), ("a", "r", 0, "b"), ("b", "r", 3, "x")],
]

_HINT_G = (
    "G_t is the reward that follows step t plus gamma times G_{t+1}, the return of the next "
    "step (0 after the last one); one return per reward, in the order of the steps"
)
_HINT_EVERY = (
    "every-visit (the default) averages the returns of ALL visits of a state; first_visit=True "
    "only the return after its first visit in each episode"
)


def _floats(x) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def _near(a, b) -> bool:
    return len(a) == len(b) and np.allclose(a, b, rtol=1e-7, atol=1e-9)


def shifted(got, expected, args, kwargs) -> bool:
    """G_{t+1} (or G_{t-1}) stored for step t: the expected list moved by one place."""
    g, e = _floats(got), _floats(expected)
    return len(e) > 1 and (_near(g[:-1], e[1:]) or _near(g[1:], e[:-1]))


def _undiscounted(got, expected, args, kwargs) -> bool:
    """The rewards from t on summed without gamma."""
    rewards, gamma = _floats(args[0]), args[1]
    sums = list(np.cumsum(rewards[::-1])[::-1])
    return gamma != 1 and _near(_floats(got), sums)


def _reversed(got, expected, args, kwargs) -> bool:
    g, e = _floats(got), _floats(expected)
    return len(e) > 1 and e != e[::-1] and _near(g, e[::-1])


def _forward(got, expected, args, kwargs) -> bool:
    """Summed from the start: the rewards BEFORE step t, discounted or not."""
    rewards, gamma = _floats(args[0]), args[1]
    plain, discounted, acc = list(np.cumsum(rewards)), [], 0.0
    for i, r in enumerate(rewards):
        acc += gamma**i * r
        discounted.append(acc)
    g = _floats(got)
    return _near(g, plain) or _near(g, discounted)


def _discounts_first(got, expected, args, kwargs) -> bool:
    """gamma applied to the first reward too: gamma * G_t."""
    gamma = args[1]
    return gamma not in (0, 1) and _near(_floats(got), [gamma * v for v in _floats(expected)])


RETURN_CAUSES = (
    Cause("a return shifted by one step: the return of step t + 1 stored for step t", shifted),
    Cause("a missing discount: the rewards after t summed without gamma", _undiscounted),
    Cause("the returns in reverse order (the last step's return first)", _reversed),
    Cause("a sum from the start of the episode: the rewards before t, not after", _forward),
    Cause("the discount applied to the first reward as well (gamma times G_t)", _discounts_first),
)


def _keys_except(asked: set):
    def select(V):
        if not hasattr(V, "items"):
            raise TypeError(f"expected a dict, got {type(V).__name__}")
        return {k: v for k, v in V.items() if k not in asked}

    return select


_FIRST_INSTEAD = "these are the first-visit values: " + _HINT_EVERY
_EVERY_INSTEAD = "these are the every-visit values: " + _HINT_EVERY


_cross = (Named("CROSS_EPISODES", CROSS_EPISODES),)
_trial_1 = (Named("GRID_TRIALS[:1]", GRID_TRIALS[:1]),)
_trials = (Named("GRID_TRIALS", GRID_TRIALS),)
_loops = (Named("LOOP_EPISODES", LOOP_EPISODES),)

DISCOUNTED_RETURNS = [
    Expect(
        "the rewards of 4x3 trial 1, gamma = 1",
        args=([-0.04] * 7 + [1.0], 1.0),
        output="G",
        hint=_HINT_G,
        causes=RETURN_CAUSES,
    ),
    Expect(
        "rewards 1, 2, 3 with gamma = 0.5",
        args=([1.0, 2.0, 3.0], 0.5),
        output="G",
        hint=_HINT_G,
        causes=RETURN_CAUSES,
    ),
    Expect(
        "gamma = 0: every G_t is just R_{t+1}",
        args=([4.0, -1.0, 2.0], 0.0),
        output="G",
        hint=_HINT_G,
        causes=RETURN_CAUSES,
    ),
    Expect(
        "rewards as a numpy array (the docstring allows a list or an array), gamma = 0.9",
        args=(np.array([0.0, -1.0, 2.0, 0.5]), 0.9),
        output="G",
        hint="rewards may be a numpy array: take its length with len(rewards) and read it by "
        "index or in a for loop (the truth value of an array is an error)",
        causes=RETURN_CAUSES,
    ),
    Expect("an empty episode", args=([], 0.9), output="G", hint="no rewards, no returns: []"),
]

HINT_EPISODES_UNCHANGED = HINT_COPY_EPISODES


def _episodes_unchanged(name: str):
    return inputs_unchanged(
        "the episodes are left unchanged",
        name,
        Inputs((Named("CROSS_EPISODES", CROSS_EPISODES), 1.0)),
        {0: ("CROSS_EPISODES", HINT_EPISODES_UNCHANGED)},
    )


MC_EVALUATE = [
    Expect(
        "the lecture's A-E episodes, gamma = 1 (all states but C)",
        args=_cross,
        select=_keys_except(_NOT_ASKED_CROSS),
        output="V",
        hint=_HINT_EVERY,
    ),
    Expect(
        "4x3 trial 1 (every-visit): the lecture's V(1,3) = 0.84, V(2,3) = 0.92",
        args=_trial_1,
        output="V",
        hint=_HINT_EVERY,
        mistakes=(("4x3 trial 1, first_visit=True", _FIRST_INSTEAD),),
    ),
    Expect(
        "4x3 trial 1, first_visit=True",
        args=_trial_1,
        kwargs={"first_visit": True},
        output="V",
        hint=_HINT_EVERY,
        mistakes=(
            (
                "4x3 trial 1 (every-visit): the lecture's V(1,3) = 0.84, V(2,3) = 0.92",
                _EVERY_INSTEAD,
            ),
        ),
    ),
    Expect(
        "the three 4x3 trials (all states but (3, 2))",
        args=_trials,
        select=_keys_except(_ASKED_GRID),
        output="V",
        hint=_HINT_EVERY,
    ),
    Expect(
        "repeated states, gamma = 0.9, every-visit",
        args=(*_loops, 0.9),
        output="V",
        hint=_HINT_EVERY,
        mistakes=(("repeated states, gamma = 0.9, first_visit=True", _FIRST_INSTEAD),),
    ),
    Expect(
        "repeated states, gamma = 0.9, first_visit=True",
        args=(*_loops, 0.9),
        kwargs={"first_visit": True},
        output="V",
        hint=_HINT_EVERY,
        mistakes=(("repeated states, gamma = 0.9, every-visit", _EVERY_INSTEAD),),
    ),
    _episodes_unchanged("mc_evaluate"),
]

MC_EVALUATE_Q = [
    Expect(
        "the A-E episodes (all pairs but (C, east))",
        args=_cross,
        select=_keys_except(_NOT_ASKED_CROSS),
        output="Q",
        hint="key the returns by the pair (s, a): Q[(s, a)]",
    ),
    Expect("4x3 trial 1", args=_trial_1, output="Q", hint=_HINT_EVERY),
    Expect("repeated pairs, gamma = 0.9", args=(*_loops, 0.9), output="Q", hint=_HINT_EVERY),
    Expect(
        "repeated pairs, gamma = 0.9, first_visit=True",
        args=(*_loops, 0.9),
        kwargs={"first_visit": True},
        output="Q",
        hint=_HINT_EVERY,
    ),
    _episodes_unchanged("mc_evaluate_q"),
]

CASES = {
    "direct_evaluation.discounted_returns": DISCOUNTED_RETURNS,
    "direct_evaluation.mc_evaluate": MC_EVALUATE,
    "direct_evaluation.mc_evaluate_q": MC_EVALUATE_Q,
}
