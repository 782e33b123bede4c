"""Public cases of notebook 06, exploration."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from assignments.selfcheck.compare import EXACT, Tolerance, fmt_value
from assignments.selfcheck.resets import seeded_once
from assignments.selfcheck.spec import Cause, Expect, Failure, Fresh, Property, call_text

_HINT_F = (
    "the bonus is k divided by the count plus one: the count is shifted by one, so an "
    "untried action (n = 0) gets the bonus k instead of a division by zero"
)


def _unshifted(got, expected, args, kwargs) -> bool:
    u, n, k = args
    return n != 0 and abs(float(got) - (u + k / n)) <= 1e-9


_UNSHIFTED = (Cause("the lecture's unshifted bonus k / n instead of k / (n + 1)", _unshifted),)

EXPLORATION_FUNCTION = [
    Expect("an untried action, n = 0", args=(0.5, 0, 2.0), hint=_HINT_F),
    Expect("tried three times", args=(1.0, 3, 2.0), hint=_HINT_F, causes=_UNSHIFTED),
    Expect("no bonus, k = 0", args=(-1.0, 9, 0.0), hint=_HINT_F),
]

_HINT_EXPLORE = (
    "compute the exploration function of every action of state s and return the action "
    "where it is largest, the lowest index among ties (what np.argmax does), as an int"
)
_Q3 = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.2], [1.0, 2.0, 0.5]])
_N3 = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 3.0], [4.0, 50.0, 1.0]])


def _greedy_on_q(got, expected, args, kwargs) -> bool:
    Q, _N, s, _k = args
    return int(got) == int(np.argmax(np.asarray(Q)[s]))


_NO_BONUS = (Cause("the bonus left out: the argmax of Q[s] alone", _greedy_on_q),)

EXPLORE_ACTION = [
    Expect(
        "an untried action beats a known good one",
        args=(_Q3, _N3, 1, 1.0),
        tol=EXACT,
        hint=_HINT_EXPLORE,
        causes=_NO_BONUS,
    ),
    Expect(
        "a large bonus for the rarely tried action",
        args=(_Q3, _N3, 2, 5.0),
        tol=EXACT,
        hint=_HINT_EXPLORE,
        causes=_NO_BONUS,
    ),
    Expect("k = 0 is greedy", args=(_Q3, _N3, 2, 0.0), tol=EXACT, hint=_HINT_EXPLORE),
    Expect("all tied: the lowest index", args=(_Q3, _N3, 0, 1.0), tol=EXACT, hint=_HINT_EXPLORE),
    Expect(
        "three of four actions tied for the best, behind a lower one: the lowest of the tied",
        args=(np.array([[0.0, 0.5, 0.5, 0.5]]), np.array([[0.0, 1.0, 1.0, 1.0]]), 0, 0.0),
        tol=EXACT,
        hint=_HINT_EXPLORE + "; a tie is never broken at random",
    ),
]

_HINT_EPS = (
    "a straight line from eps_start at t = 0 to eps_end at t = decay_steps, then eps_end "
    "for ever (and at once when decay_steps <= 0)"
)
_SCHEDULE = (1.0, 0.1, 100)


def _monotone(fn):
    values = [float(fn(t, *_SCHEDULE)) for t in range(0, 201)]
    call = "epsilon_schedule(t, 1.0, 0.1, 100) for t = 0 .. 200"
    steps = np.diff(values)
    if np.any(steps > 1e-12):
        t = int(np.argmax(steps > 1e-12))
        return Failure(
            call,
            "never increasing",
            f"{values[t]:g} at t = {t}, {values[t + 1]:g} at t = {t + 1}",
            hint=_HINT_EPS,
        )
    if any(abs(v - 0.1) > 1e-12 for v in values[100:]):
        return Failure(call, "0.1 for every t >= 100", fmt_value(values[100:106]), hint=_HINT_EPS)
    return None


def _not_held(got, expected, args, kwargs) -> bool:
    t, start, end, decay = args
    return decay > 0 and t > decay and abs(float(got) - (start + (end - start) * t / decay)) < 1e-9


_SCHEDULE_CAUSES = (
    Cause("a line that goes on past decay_steps instead of stopping at eps_end", _not_held),
)

EPSILON_SCHEDULE = [
    Expect("t = 0: the start", args=(0, *_SCHEDULE), hint=_HINT_EPS),
    Expect("halfway", args=(50, *_SCHEDULE), hint=_HINT_EPS),
    Expect("t = decay_steps: the end", args=(100, *_SCHEDULE), hint=_HINT_EPS),
    Expect(
        "after the decay: constant",
        args=(250, *_SCHEDULE),
        hint=_HINT_EPS,
        causes=_SCHEDULE_CAUSES,
    ),
    Expect("decay_steps = 0: eps_end at once", args=(0, 0.5, 0.05, 0), hint=_HINT_EPS),
    Property("never increasing, constant from decay_steps on", _monotone),
]

_HINT_UCB = (
    "untried arms first (the lowest index with N = 0); otherwise the arm with the largest "
    "estimate plus c times the square root of ln t over its count, ties to the lowest "
    "index; return an int"
)

UCB_ACTION = [
    Expect(
        "untried arms come first, lowest index",
        args=(np.array([5.0, 0.0, 1.0, 0.0]), np.array([3.0, 0.0, 2.0, 0.0]), 6, 2.0),
        tol=EXACT,
        hint=_HINT_UCB,
    ),
    Expect(
        "all tried: the bonus matters",
        args=(np.array([1.0, 1.2, 0.8]), np.array([10.0, 2.0, 5.0]), 17, 2.0),
        tol=EXACT,
        hint=_HINT_UCB,
    ),
    Expect(
        "c = 0 is greedy",
        args=(np.array([1.0, 1.2, 0.8]), np.array([10.0, 2.0, 5.0]), 17, 0.0),
        tol=EXACT,
        hint=_HINT_UCB,
    ),
    Expect(
        "the square root matters (without it the other arm wins)",
        args=(np.array([0.0, 0.3]), np.array([10.0, 40.0]), 51, 1.0),
        tol=EXACT,
        hint=_HINT_UCB,
        causes=(Cause("the square root left out of the bonus", variant="no_sqrt"),),
    ),
    Expect(
        "a tie goes to the lowest index",
        args=(np.array([0.5, 1.0, 1.0]), np.array([4.0, 4.0, 4.0]), 13, 1.0),
        tol=EXACT,
        hint=_HINT_UCB,
    ),
    Expect(
        "early on, ln t itself matters (t = 4, not t - 1)",
        args=(np.array([1.0, -2.26]), np.array([2.0, 1.0]), 4, 10.0),
        tol=EXACT,
        hint=_HINT_UCB,
        causes=(Cause("ln(t - 1) where the bound has ln t", variant="log_t_minus_1"),),
    ),
    Expect(
        "a large c favours the least tried arm",
        args=(np.array([1.0, 0.0, 0.5]), np.array([40.0, 30.0, 1.0]), 71, 10.0),
        tol=EXACT,
        hint=_HINT_UCB,
    ),
]

_HINT_QLX = (
    "act with explore_action; after each step count the visit first and only then form the "
    "target: the reward alone when the step terminated, else the reward plus gamma times "
    "the best exploration-function value of s_next; move Q[s, a] a fraction alpha towards "
    "it; seed the first reset only"
)
#: the docstring counts the visit first; counting it after the target is accepted too
#: (by the grader's replay as well), so a result equal to that order's passes
_QLX_ALSO = ("count_after",)
_QLX_CAUSES = (
    Cause(
        "a plain target: the best Q of s_next instead of the best exploration-function "
        "value f(Q, N) there",
        variant="plain_target",
    ),
)
_cliff = Fresh("gym.make('CliffWalking-v1')", lambda: gym.make("CliffWalking-v1"))
_lake = Fresh(
    "gym.make('FrozenLake-v1', is_slippery=False)",
    lambda: gym.make("FrozenLake-v1", is_slippery=False),
)
_slippery = Fresh("gym.make('FrozenLake-v1')", lambda: gym.make("FrozenLake-v1"))


def _same_seed(fn):
    kwargs = {"alpha": 0.2, "gamma": 0.95, "k": 0.5, "seed": 5}
    call = call_text("q_learning_exploration", (_slippery, 30), kwargs)
    a = np.asarray(fn(_slippery.make(), 30, **kwargs), dtype=float)
    b = np.asarray(fn(_slippery.make(), 30, **kwargs), dtype=float)
    if a.shape != (16, 4) or not np.array_equal(a, b):
        return Failure(
            call + ", twice",
            "the same Q, shape (16, 4), both times",
            f"shapes {a.shape}, {b.shape}" if a.shape != b.shape else "different Q tables",
            hint=_HINT_QLX,
        )
    return None


Q_LEARNING_EXPLORATION = [
    Expect(
        "CliffWalking (deterministic), 30 episodes",
        args=(_cliff, 30),
        kwargs={"alpha": 0.5, "gamma": 1.0, "k": 1.0, "seed": 0},
        output="Q",
        tol=Tolerance(1e-9, 1e-9),
        hint=_HINT_QLX,
        causes=_QLX_CAUSES,
        also=_QLX_ALSO,
    ),
    Expect(
        "FrozenLake without slipping, gamma = 0.9, 40 episodes",
        args=(_lake, 40),
        kwargs={"alpha": 0.5, "gamma": 0.9, "k": 0.5, "seed": 0},
        output="Q",
        tol=Tolerance(1e-9, 1e-9),
        hint=_HINT_QLX,
        causes=_QLX_CAUSES,
        also=_QLX_ALSO,
    ),
    Property("slippery FrozenLake: one seed, one result", _same_seed),
    seeded_once(
        "q_learning_exploration",
        _slippery,
        (8,),
        {"alpha": 0.2, "gamma": 0.95, "k": 0.5, "seed": 5},
        8,
    ),
]

CASES = {
    "exploration.exploration_function": EXPLORATION_FUNCTION,
    "exploration.explore_action": EXPLORE_ACTION,
    "exploration.epsilon_schedule": EPSILON_SCHEDULE,
    "exploration.ucb_action": UCB_ACTION,
    "exploration.q_learning_exploration": Q_LEARNING_EXPLORATION,
}
