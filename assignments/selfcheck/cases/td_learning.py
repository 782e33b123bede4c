"""Public cases of notebook 04, TD(0) and the exponential moving average."""

from __future__ import annotations

import numpy as np

import assignments  # noqa: F401 -- registers the environments
from assignments.episodes import CROSS_EPISODES, GRID_TRIALS, TD_EXAMPLE_V0
from assignments.selfcheck.cases.direct_evaluation import Cause, shifted
from assignments.selfcheck.compare import Tolerance, fmt_value
from assignments.selfcheck.messages import HINT_COPY_DICT, HINT_COPY_EPISODES
from assignments.selfcheck.resets import seeded_once
from assignments.selfcheck.spec import (
    Expect,
    Failure,
    Fresh,
    Inputs,
    Named,
    Property,
    call_text,
    inputs_unchanged,
)

# The notebook asks V(B) and V(C) of the lecture's TD example (alpha = 0.5, gamma = 1)
# and the weight of x0 for n = 10, alpha = 0.1 by hand: no case computes those.

_HINT_TD = (
    "only V(s) moves, a fraction alpha of the way from its old value to the target, the "
    "reward plus gamma times the value of s'; a state missing from V (a terminal one too) "
    "is worth 0; return the dict"
)
_NO_GAMMA = Cause("a missing discount: the value of s' added without gamma", variant="no_gamma")
_NO_OLD_VALUE = Cause(
    "the old value left out: V(s) set to alpha times the target instead of moved from its old "
    "value towards it",
    variant="no_old_value",
)
_NO_ALPHA = Cause(
    "a missing learning rate: V(s) replaced by the target instead of moved a fraction alpha "
    "towards it",
    variant="no_alpha",
)

_lecture_4x3 = Named("{(1,3): 0.84, (2,3): 0.92}", {(1, 3): 0.84, (2, 3): 0.92})

TD0_UPDATE = [
    Expect(
        "the lecture's 4x3 step (1,3) -> (2,3), alpha = 1: the new value is the target 0.88",
        args=(_lecture_4x3, (1, 3), -0.04, (2, 3), 1.0, 1.0),
        output="V",
        hint=_HINT_TD,
    ),
    Expect(
        "the same step with alpha = 0.5: halfway from 0.84 to the target",
        args=(_lecture_4x3, (1, 3), -0.04, (2, 3), 0.5, 1.0),
        output="V",
        hint=_HINT_TD,
        causes=(_NO_ALPHA, _NO_OLD_VALUE),
    ),
    Expect(
        "a state not yet in V counts as 0, gamma = 0.9",
        args=({"C": 2.0}, "B", -1.0, "C", 0.5, 0.9),
        output="V",
        hint=_HINT_TD,
        causes=(_NO_GAMMA, _NO_ALPHA),
    ),
    Expect(
        "into the terminal state x (value 0)",
        args=({"D": 8.0}, "D", 10.0, "x", 0.5, 0.9),
        output="V",
        hint=_HINT_TD,
        causes=(_NO_ALPHA, _NO_OLD_VALUE),
    ),
    Expect(
        "the lecture's (C, east, D), -2 from V(D) = 8, but with gamma = 0.9",
        args=(Named("TD_EXAMPLE_V0", TD_EXAMPLE_V0), "C", -2.0, "D", 0.5, 0.9),
        output="V",
        hint=_HINT_TD,
        causes=(_NO_GAMMA, _NO_ALPHA),
    ),
]

# ---------------------------------------------------------------------- td0_evaluate
_HINT_EVAL = (
    "start from a copy of V0 (or an empty dict) and apply td0_update to every step of every "
    "episode, in the order they happened, keeping what it returns"
)


_cross = Named("CROSS_EPISODES", CROSS_EPISODES)
_v0 = Named("TD_EXAMPLE_V0", TD_EXAMPLE_V0)

TD0_EVALUATE = [
    Expect(
        "the three 4x3 trials, alpha = 0.5, gamma = 1",
        args=(Named("GRID_TRIALS", GRID_TRIALS), 0.5, 1.0),
        output="V",
        hint=_HINT_EVAL,
    ),
    Expect(
        "the A-E episodes from TD_EXAMPLE_V0, alpha = 0.5, gamma = 1",
        args=(_cross, 0.5, 1.0, _v0),
        output="V",
        hint=_HINT_EVAL,
    ),
    inputs_unchanged(
        "V0 and the episodes are left unchanged",
        "td0_evaluate",
        Inputs((_cross, 0.5, 1.0, _v0)),
        {
            3: ("V0", HINT_COPY_DICT.format(name="V0")),
            0: ("CROSS_EPISODES", HINT_COPY_EPISODES),
        },
    ),
]

# ----------------------------------------------------------------------- td0_online
_N, _E, _S, _W = 0, 1, 2, 3
#: On the 4x3 world without noise: (1,1) north, (1,2) north, then east along the top.
#: States in reading order: (1,3) (2,3) (3,3) (4,3) (1,2) (3,2) (4,2) (1,1) (2,1) (3,1) (4,1) x.
TOP_PATH_POLICY = np.array([_E, _E, _E, _N, _N, _N, _N, _N, _W, _W, _W, _N])
_quiet_4x3 = Fresh.gym("rlcourse/GridWorld4x3-v0", noise=0.0)
_noisy_4x3 = Fresh.gym("rlcourse/GridWorld4x3-v0")
_quiet_cross = Fresh.gym("rlcourse/Cross-v0", noise=0.0)
#: Cross states A B C D E x: B east, C east, E north (A and D exit whatever the action).
CROSS_POLICY_ARRAY = np.array([_N, _E, _E, _N, _N, _N])
_HINT_ONLINE = (
    "seed the first reset only; act with the policy's action of the current state; after "
    "each step move V[s] a fraction alpha towards the target, the reward alone when the step "
    "terminated, else the reward plus gamma times V[s_next]; a truncated episode just stops"
)


_ONLINE_CAUSES = (
    Cause(
        "a target that bootstraps on V(s), the state just left, instead of V(s'), the state "
        "reached",
        variant="bootstraps_from_s",
    ),
)

_SAME_SEED = Inputs(
    (_noisy_4x3, Named("TOP_PATH_POLICY", TOP_PATH_POLICY), 30),
    {"alpha": 0.1, "gamma": 1.0, "seed": 4},
    times=2,
)


def _online_same_seed(fn):
    a = np.asarray(fn(*_SAME_SEED.values()[0], **_SAME_SEED.values()[1]), dtype=float)
    b = np.asarray(fn(*_SAME_SEED.values()[0], **_SAME_SEED.values()[1]), dtype=float)
    if a.shape != b.shape or not np.array_equal(a, b):
        return Failure(
            call_text("td0_online", _SAME_SEED.args, _SAME_SEED.kwargs) + ", twice",
            "the same V both times",
            f"{fmt_value(a)} and {fmt_value(b)}",
            hint="the only randomness is the environment's: seed it with env.reset(seed=seed)",
        )
    return None


TD0_ONLINE = [
    Expect(
        "the 4x3 world without noise, along the top, 5 episodes",
        args=(_quiet_4x3, Named("TOP_PATH_POLICY", TOP_PATH_POLICY), 5),
        kwargs={"alpha": 0.5, "gamma": 1.0, "seed": 0},
        output="V",
        tol=Tolerance(1e-9, 1e-9),
        hint=_HINT_ONLINE,
        causes=_ONLINE_CAUSES,
    ),
    Expect(
        "the A-E world without noise (starts in B or E), 8 episodes",
        args=(_quiet_cross, Named("CROSS_POLICY_ARRAY", CROSS_POLICY_ARRAY), 8),
        kwargs={"alpha": 0.5, "gamma": 0.9, "seed": 3},
        output="V",
        tol=Tolerance(1e-9, 1e-9),
        hint=_HINT_ONLINE,
        causes=_ONLINE_CAUSES,
    ),
    Expect(
        "a policy that bumps into the wall forever: episodes end by the time limit",
        args=(_quiet_4x3, Named("always_west", np.full(12, _W)), 3),
        kwargs={"alpha": 0.5, "gamma": 0.9, "seed": 0},
        output="V",
        tol=Tolerance(1e-9, 1e-9),
        hint="a truncated episode (truncated=True, terminated=False) stops, but its last "
        "target still bootstraps: r + gamma * V[s_next]",
    ),
    Property("one seed, one result (the noisy 4x3 world)", _online_same_seed, inputs=_SAME_SEED),
    seeded_once(
        "td0_online",
        _noisy_4x3,
        (Named("TOP_PATH_POLICY", TOP_PATH_POLICY), 6),
        {"alpha": 0.1, "gamma": 1.0, "seed": 4},
        6,
    ),
]

# ----------------------------------------------------------------------------- EMA
_HINT_EMA = (
    "start from x0; each sample moves the average a fraction alpha towards it, and the "
    "average after each sample is recorded (one value per sample, none for x0 itself)"
)
_EMA_CAUSES = (
    Cause(
        "a list shifted by one: the average before each sample recorded, not after it",
        shifted,
    ),
    Cause("alpha and 1 - alpha swapped: alpha is the weight of the NEW sample", variant="swapped"),
)


def _weights_sum_to_one(fn):
    n, alpha = 10, 0.1
    call = call_text("ema_weights", (n, alpha))
    w = np.asarray(fn(n, alpha), dtype=float)
    if w.shape != (n + 1,):
        return Failure(
            call,
            f"{n + 1} weights (x_n ... x_1, then x0)",
            f"shape {w.shape}",
            hint="n + 1 weights",
        )
    if not np.isclose(w.sum(), 1.0):
        where = f"they sum to {w.sum():.6g}; with x0's weight (the last one) they must sum to 1"
        return Failure(call, "weights that sum to 1", fmt_value(w), where, hint=_HINT_WEIGHTS)
    ratios = w[1:n] / w[: n - 1]
    if not np.allclose(ratios, 1 - alpha):
        return Failure(
            call,
            f"each sample weighs (1 - alpha) = {1 - alpha:g} times the one after it",
            fmt_value(w),
            f"ratios {fmt_value(ratios)}",
            hint=_HINT_WEIGHTS,
        )
    return None


_HINT_WEIGHTS = (
    "unroll m_n = (1 - alpha) m_{n-1} + alpha x_n: x_{n-j} weighs alpha (1 - alpha)^j and x0 "
    "what is left after n steps of forgetting"
)

EMA = [
    Expect(
        "xs = 1, 2, 3, 4 with alpha = 0.5",
        args=([1.0, 2.0, 3.0, 4.0], 0.5),
        hint=_HINT_EMA,
        causes=_EMA_CAUSES,
    ),
    Expect(
        "starting from x0 = 10",
        args=([0.0, 0.0, 6.0], 0.25),
        kwargs={"x0": 10.0},
        hint=_HINT_EMA,
        causes=_EMA_CAUSES,
    ),
    Expect(
        "alpha = 1 forgets everything but the last sample",
        args=([3.0, -1.0, 2.0], 1.0),
        hint=_HINT_EMA,
        causes=_EMA_CAUSES,
    ),
    Expect("no samples", args=([], 0.3), hint="one value per sample: none"),
]


def _without_x0(got, expected, args, kwargs) -> bool:
    return np.asarray(got).shape == (args[0],)


_WEIGHT_CAUSES = (Cause("x0's weight left out: n + 1 weights, the last one for x0", _without_x0),)

EMA_WEIGHTS = [
    Expect("n = 3, alpha = 0.5", args=(3, 0.5), hint=_HINT_WEIGHTS, causes=_WEIGHT_CAUSES),
    Expect("n = 0: only x0", args=(0, 0.3), hint=_HINT_WEIGHTS, causes=_WEIGHT_CAUSES),
    Expect("alpha = 1", args=(4, 1.0), hint=_HINT_WEIGHTS, causes=_WEIGHT_CAUSES),
    Property(
        "n = 10, alpha = 0.1: the weights sum to 1 and decay geometrically", _weights_sum_to_one
    ),
]

CASES = {
    "td_learning.td0_update": TD0_UPDATE,
    "td_learning.td0_evaluate": TD0_EVALUATE,
    "td_learning.td0_online": TD0_ONLINE,
    "td_learning.ema": EMA,
    "td_learning.ema_weights": EMA_WEIGHTS,
}
