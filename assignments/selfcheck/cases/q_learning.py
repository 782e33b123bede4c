"""Public cases of notebook 05, Q-value iteration, Q-learning and SARSA."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import assignments  # noqa: F401 -- registers the environments
from assignments.mdp import model_from_env
from assignments.selfcheck.compare import EXACT, Tolerance, fmt_value
from assignments.selfcheck.resets import seeded_once
from assignments.selfcheck.spec import (
    Cause,
    Expect,
    Failure,
    Fresh,
    Inputs,
    Named,
    Property,
    call_text,
    threaded,
)
from assignments.selfcheck.stats import check_rng

# ------------------------------------------------------------------ q_value_iteration
#: The lecture's optimal values of the 4x3 world (gamma = 1), rounded to 3 digits.
LECTURE_4X3_VALUES = {(3, 3): 0.918, (1, 3): 0.812, (1, 1): 0.705, (4, 1): 0.388}

#: Two states, two actions: from 0, action 0 stays (reward 1), action 1 moves to 1 with
#: 0.9 (reward 0) or stays (reward 0); from 1, action 0 pays 2 and returns to 0, action 1
#: pays 0.5 and stays.
TWO_STATE_P = np.array(
    [[[1.0, 0.0], [0.1, 0.9]], [[1.0, 0.0], [0.0, 1.0]]],
)
TWO_STATE_R = np.array(
    [[[1.0, 0.0], [0.0, 0.0]], [[2.0, 0.0], [0.0, 0.5]]],
)

_HINT_QVI = (
    "start from Q = 0 and repeat Q_new = sum over s' of P[s, a, s'] * (R[s, a, s'] + gamma * "
    "max_a' Q[s', a']) until max |Q_new - Q| < tol; terminal states have all-zero rows and stay 0"
)


def _grid_model():
    env = gym.make("rlcourse/GridWorld4x3-v0")
    P, R = model_from_env(env)
    return env.unwrapped, P, R


_LECTURE_INPUTS = Inputs(
    (Fresh("P_4x3", lambda: _grid_model()[1]), Fresh("R_4x3", lambda: _grid_model()[2]), 1.0)
)


def _lecture_values(fn):
    grid, P, R = _grid_model()
    call = call_text("q_value_iteration", _LECTURE_INPUTS.args)
    Q = np.asarray(fn(P, R, 1.0), dtype=float)
    if Q.shape != P.shape[:2]:
        return Failure(call, f"Q of shape {P.shape[:2]}", f"shape {Q.shape}", hint=_HINT_QVI)
    for cell, want in LECTURE_4X3_VALUES.items():
        got = Q[grid.state_of(cell)].max()
        if abs(got - want) > 5e-4:
            return Failure(
                call,
                "the lecture's V*(3,3) = 0.918, V*(1,3) = 0.812, V*(1,1) = 0.705, V*(4,1) = 0.388",
                f"max_a Q[{cell}] = {got:.4f}",
                f"V*{cell}: expected {want}, got {got:.4f}",
                _HINT_QVI,
            )
    return None


_frozen = Fresh("gym.make('FrozenLake-v1')", lambda: gym.make("FrozenLake-v1"))

Q_VALUE_ITERATION = [
    Property("the lecture's 4x3 values, gamma = 1", _lecture_values, inputs=_LECTURE_INPUTS),
    Expect(
        "two states, gamma = 0.9",
        args=(Named("TWO_STATE_P", TWO_STATE_P), Named("TWO_STATE_R", TWO_STATE_R), 0.9),
        output="Q",
        tol=Tolerance(1e-6, 1e-6),
        hint=_HINT_QVI,
    ),
    Expect(
        "FrozenLake 4x4 (slippery), gamma = 0.95",
        args=(
            Fresh("P_frozen", lambda: model_from_env(_frozen.make())[0]),
            Fresh("R_frozen", lambda: model_from_env(_frozen.make())[1]),
            0.95,
        ),
        output="Q",
        tol=Tolerance(1e-6, 1e-6),
        hint=_HINT_QVI,
    ),
]

# ---------------------------------------------------------------------- greedy_policy
_TIES_Q = np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 0.0], [-1.0, -3.0, -0.5]])


def _best_actions(s: int) -> list[int]:
    return np.flatnonzero(_TIES_Q[s] == _TIES_Q[s].max()).tolist()


def _an_argmax(fn):
    call = call_text("greedy_policy", (_TIES_Q,))
    pi = np.asarray(fn(_TIES_Q.copy()))
    if pi.shape != (3,) or not np.issubdtype(pi.dtype, np.integer):
        return Failure(call, "an int array of shape (3,)", fmt_value(pi), hint="an int per row")
    for s, a in enumerate(pi):
        if not 0 <= a < 3 or _TIES_Q[s, a] != _TIES_Q[s].max():
            return Failure(
                call,
                f"for state {s} one of the actions {_best_actions(s)}",
                fmt_value(pi),
                f"policy[{s}] = {a}",
                "the greedy action of s maximises Q[s, a] over a",
            )
    return None


def _over_states(got, expected, args, kwargs) -> bool:
    return np.asarray(got).shape == np.asarray(args[0]).shape[1:]


GREEDY_POLICY = [
    Expect(
        "a unique best action in every state",
        args=(np.array([[0.0, 1.0], [3.0, -1.0], [0.5, 0.6]]),),
        output="policy",
        tol=EXACT,
        hint="one action per state: in every row of Q, the column of its largest value",
        causes=(
            Cause(
                "the argmax taken over the states (down the columns) instead of over the "
                "actions of each state",
                _over_states,
            ),
        ),
    ),
    Property("with ties, any maximising action", _an_argmax, inputs=Inputs((_TIES_Q,))),
]

# ------------------------------------------------------------------ replayed updates


def _record(env_id: str, n: int, seed: int) -> list[tuple]:
    """``n`` steps ``(s, a, r, s_next, terminated)`` of random play, episodes back to back."""
    env = gym.make(env_id)
    rng = check_rng(seed)
    s, _ = env.reset(seed=seed)
    steps = []
    for _ in range(n):
        a = int(rng.integers(env.action_space.n))
        s_next, r, terminated, truncated, _ = env.step(a)
        steps.append((int(s), a, float(r), int(s_next), bool(terminated)))
        s = s_next
        if terminated or truncated:
            s, _ = env.reset()
    return steps


#: 40 random steps in the A-E world (6 states x 4 actions), exits included.
CROSS_STEPS = _record("rlcourse/Cross-v0", 40, 21)
_Q0 = np.round(check_rng(22).normal(size=(6, 4)), 2)
_Q0[5] = 0.0  # the terminal state


def _read_q(out):
    if out is None:
        raise TypeError("your function returned None; return Q")
    return np.asarray(out, dtype=float)


def _sarsa_items():
    items = []
    for i, (s, a, r, s_next, terminated) in enumerate(CROSS_STEPS):
        a_next = CROSS_STEPS[i + 1][1] if i + 1 < len(CROSS_STEPS) and not terminated else 0
        items.append((s, a, r, s_next, a_next, terminated))
    return items


def _shown_step(step) -> str:
    s, a, r, s_next, *rest = step
    text = f"s={s}, a={a}, r={r:g}, s'={s_next}"
    if len(rest) == 2:
        text += f", a'={rest[0]}"
    return text + (", terminated" if rest[-1] else "")


_HINT_Q = (
    "the target is the reward alone when the step terminated, else the reward plus gamma "
    "times the best value of s_next; only Q[s, a] moves, a fraction alpha towards it; "
    "return Q"
)
_HINT_SARSA = (
    "the target is the reward alone when the step terminated, else the reward plus gamma "
    "times the value of the action actually taken next, a_next (not the best one); only "
    "Q[s, a] moves, a fraction alpha towards it; return Q"
)
_BOOTSTRAPS_TERMINAL = Cause(
    "a target that bootstraps after a terminal step: once terminated, there is no future "
    "value, the target is the reward alone",
    variant="bootstraps_terminal",
)
_MAX_TARGET = Cause(
    "Q-learning's target in SARSA: the best action of s_next used instead of a_next, the "
    "one actually taken",
    variant="max_target",
)
_Q_SMALL = np.array([[0.0, 0.0], [2.0, 4.0]])

Q_LEARNING_UPDATE = [
    Expect(
        "one step 0 -> 1 with reward -1, alpha = 0.5, gamma = 0.9",
        args=(_Q_SMALL, 0, 1, -1.0, 1, False, 0.5, 0.9),
        output="Q",
        hint=_HINT_Q,
    ),
    Expect(
        "a step that terminates: no future value",
        args=(_Q_SMALL, 0, 0, 5.0, 1, True, 0.5, 0.9),
        output="Q",
        hint=_HINT_Q,
        causes=(_BOOTSTRAPS_TERMINAL,),
    ),
    threaded(
        "40 recorded steps in the A-E world (CROSS_STEPS)",
        (_Q0,),
        CROSS_STEPS,
        (0.5, 0.9),
        read=_read_q,
        shown=_shown_step,
        call="Q = q_learning_update(Q, s, a, r, s_next, terminated, 0.5, 0.9) for each step",
        output="Q",
        hint=_HINT_Q,
        causes=(
            _BOOTSTRAPS_TERMINAL,
            Cause(
                "a target on the same action a in s_next instead of the best action there",
                variant="same_action",
            ),
        ),
    ),
]

SARSA_UPDATE = [
    Expect(
        "one step 0 -> 1 with reward -1, next action 0",
        args=(_Q_SMALL, 0, 1, -1.0, 1, 0, False, 0.5, 0.9),
        output="Q",
        hint=_HINT_SARSA,
        causes=(_MAX_TARGET,),
    ),
    Expect(
        "a step that terminates: no future value",
        args=(_Q_SMALL, 0, 0, 5.0, 1, 1, True, 0.5, 0.9),
        output="Q",
        hint=_HINT_SARSA,
    ),
    threaded(
        "40 recorded steps in the A-E world, with the next actions",
        (_Q0,),
        _sarsa_items(),
        (0.5, 0.9),
        read=_read_q,
        shown=_shown_step,
        call="Q = sarsa_update(Q, s, a, r, s_next, a_next, terminated, 0.5, 0.9) for each step",
        output="Q",
        hint=_HINT_SARSA,
        causes=(_MAX_TARGET, Cause(_BOOTSTRAPS_TERMINAL.means, variant="bootstraps_terminal")),
    ),
]

# ------------------------------------------------------------- q_learning and sarsa
_cliff = Fresh.gym("CliffWalking-v1")
_grid = Fresh.gym("rlcourse/GridWorld4x3-v0")
#: the learners' public runs (the grader replays them); the same-seed pair on CliffWalking,
#: where the behaviour is the only randomness, so a generator that ignores its seed shows
_SHAPE_SEED = Inputs((_cliff, 3), {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1, "seed": 3})
_PATH = Inputs((_cliff, 100), {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1, "seed": 0})
#: SARSA's run is judged by its table, not by a greedy policy: a shorter one will do
_SARSA_RUN = Inputs((_cliff, 50), _PATH.kwargs)


def greedy_return(Q, max_steps: int = 100) -> float:
    """The return of following ``argmax Q`` from CliffWalking's start (deterministic)."""
    env = _cliff.make()
    s, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(max_steps):
        s, r, terminated, truncated, _ = env.step(int(np.argmax(Q[s])))
        total += r
        if terminated or truncated:
            break
    return total


def _learner_shape_and_seed(name: str, hint: str):
    def run(fn):
        kwargs = _SHAPE_SEED.kwargs
        call = call_text(name, _SHAPE_SEED.args, kwargs)
        env, *rest = _SHAPE_SEED.args
        a = np.asarray(fn(env.make(), *rest, **kwargs), dtype=float)
        if a.shape != (48, 4):
            return Failure(call, "Q of shape (48, 4)", f"shape {a.shape}", hint=hint)
        b = np.asarray(fn(env.make(), *rest, **kwargs), dtype=float)
        if not np.array_equal(a, b):
            return Failure(
                call + ", twice",
                "the same Q both times",
                "different Q tables",
                hint="the behaviour's random numbers must come from one generator made from the "
                "seed, and the environment's from the seeded first reset",
            )
        return None

    return run


def _learns_path(name: str, want: str, ok, hint: str, inputs: Inputs = _PATH):
    def run(fn):
        kwargs = inputs.kwargs
        call = call_text(name, inputs.args, kwargs)
        env, *rest = inputs.args
        Q = np.asarray(fn(env.make(), *rest, **kwargs), dtype=float)
        if Q.shape != (48, 4):
            return Failure(call, "Q of shape (48, 4)", f"shape {Q.shape}", hint=hint)
        if ok is None:
            if not np.isfinite(Q).all() or not Q.any():
                return Failure(call, want, fmt_value(Q), hint=hint)
            return None
        G = greedy_return(Q)
        if not ok(G):
            return Failure(call, want, f"the greedy policy's return is {G:g}", hint=hint)
        return None

    return run


_HINT_QL = (
    "one generator from the seed for the whole run; in every episode, until a step is "
    "terminated or truncated: choose by epsilon_greedy on the row of the current state, "
    "step, update with q_learning_update, move on to s_next"
)
_HINT_SL = (
    "choose the first action before the episode's loop; in the loop: step, choose the next "
    "action by epsilon_greedy on the row of s_next, update with sarsa_update using that "
    "action, then carry both the state and the chosen action over"
)

_SEED_ONCE = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1, "seed": 2}
_TWICE = Inputs(_SHAPE_SEED.args, _SHAPE_SEED.kwargs, times=2)

Q_LEARNING = [
    Property(
        "Q has one row per state; one seed, one result",
        _learner_shape_and_seed("q_learning", _HINT_QL),
        inputs=_TWICE,
    ),
    Property(
        "CliffWalking: the greedy policy walks the optimal path (return -13)",
        _learns_path("q_learning", "return -13 along the cliff edge", lambda G: G == -13, _HINT_QL),
        inputs=_PATH,
    ),
    seeded_once("q_learning", _grid, (3,), _SEED_ONCE, 3),  # resets: short episodes do
]
#: SARSA's greedy policy is not judged by its return (the grader does not either: a
#: correct SARSA whose ties go to the lowest index may loop at the cliff's edge); the
#: learned table is, by the grader's replay of the same run
SARSA = [
    Property(
        "Q has one row per state; one seed, one result",
        _learner_shape_and_seed("sarsa", _HINT_SL),
        inputs=_TWICE,
    ),
    Property(
        "CliffWalking, 50 episodes: a finite Q that learned something",
        _learns_path(
            "sarsa",
            "a finite Q, not all zero",
            None,
            _HINT_SL,
            _SARSA_RUN,
        ),
        inputs=_SARSA_RUN,
    ),
    seeded_once("sarsa", _grid, (3,), _SEED_ONCE, 3),
]

CASES = {
    "q_learning.q_value_iteration": Q_VALUE_ITERATION,
    "q_learning.greedy_policy": GREEDY_POLICY,
    "q_learning.q_learning_update": Q_LEARNING_UPDATE,
    "q_learning.sarsa_update": SARSA_UPDATE,
    "q_learning.q_learning": Q_LEARNING,
    "q_learning.sarsa": SARSA,
}
