"""From Gymnasium's toy-text model ``P`` to the arrays of the Bellman equations.

Gymnasium's small environments (``FrozenLake-v1``, ``CliffWalking-v1``, ``Taxi-v3``) and
the kit's grid worlds describe their dynamics as a nested dict ``env.unwrapped.P``::

    P[s][a] = [(prob, s_next, reward, terminated), ...]

one tuple per possible outcome of taking action ``a`` in state ``s``.  Dynamic
programming is easier with two arrays indexed by ``[s, a, s_next]``:

* ``P_arr[s, a, s']`` = p(s' | s, a), the probability of landing in ``s'``
  (Sutton & Barto eq. 3.4);
* ``R_arr[s, a, s']`` = r(s, a, s'), the expected reward of that transition (eq. 3.6).

so that, e.g., one Bellman optimality backup is::

    Q = (P_arr * (R_arr + gamma * V[None, None, :])).sum(axis=2)
    V = Q.max(axis=1)

**Terminal states.**  A state is *terminal* if some transition of positive
probability reaches it with ``terminated=True``.  No reward can be earned after an
episode ends, so its value is 0.  Gymnasium does not always say so in ``P``:
FrozenLake's goal and holes loop back to themselves, and ``CliffWalking-v1`` even
lets its goal (state 47) move on, paying -1 per step.  :func:`model_arrays` therefore
sets every terminal state's rows ``P_arr[t, :, :]`` (and ``R_arr[t, :, :]``) to zero:
the backup above then gives ``Q[t, :] = 0`` and ``V[t] = 0`` without any special case.
Termination is thus treated as a property of the state reached: a transition into a
terminal state ends the episode even if its own flag says ``False`` (this only happens
in ``Taxi``, from states an episode can never visit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np

__all__ = ["model_arrays", "model_from_env", "terminal_mask"]

#: How far the probabilities of one (s, a) may sum away from 1.
PROB_TOL = 1e-6


def _is_int(x: Any) -> bool:
    return isinstance(x, Integral) and not isinstance(x, bool | np.bool_)


def _rows(P: Any) -> list[tuple[int, Any]]:
    """``(s, P[s])`` pairs of a dict or a list of per-state entries."""
    if isinstance(P, Mapping):
        items = list(P.items())
    elif isinstance(P, Sequence) and not isinstance(P, str | bytes):
        items = list(enumerate(P))
    else:
        raise ValueError(f"P must be a dict (or list) of per-state dicts, got {type(P).__name__}")
    for s, _ in items:
        if not _is_int(s):
            raise ValueError(f"the states (keys of P) must be ints, got {s!r}")
    return [(int(s), row) for s, row in items]


def _parse(
    P: Any, n_states: int | None, n_actions: int | None
) -> tuple[int, int, list[tuple[int, int, float, int, float, bool]]]:
    """Validate ``P`` and flatten it to ``(s, a, prob, s_next, reward, terminated)``."""
    rows = _rows(P)
    if not rows:
        raise ValueError("P is empty")
    if n_states is None:
        n_states = len(rows)
    if not _is_int(n_states) or n_states < 1:
        raise ValueError(f"n_states must be a positive int, got {n_states!r}")
    present = {s for s, _ in rows}
    for s in sorted(present):
        if not 0 <= s < n_states:
            raise ValueError(f"P has state {s}, outside [0, {n_states})")
    missing = sorted(set(range(n_states)) - present)
    if missing:
        raise ValueError(f"P has no entry for state(s) {missing[:10]} (n_states={n_states})")

    for s, row in rows:
        if not isinstance(row, Mapping | Sequence) or isinstance(row, str | bytes):
            raise ValueError(f"P[{s}] must be a dict (or list) of actions, got {type(row)}")
    if n_actions is None:
        n_actions = max(len(row) for _, row in rows)
    if not _is_int(n_actions) or n_actions < 1:
        raise ValueError(f"n_actions must be a positive int, got {n_actions!r}")

    flat: list[tuple[int, int, float, int, float, bool]] = []
    for s, row in rows:
        actions = row if isinstance(row, Mapping) else dict(enumerate(row))
        for a in actions:
            if not (_is_int(a) and 0 <= a < n_actions):
                raise ValueError(f"P[{s}] has action {a!r}, outside [0, {n_actions})")
        for a in range(n_actions):
            if a not in actions:
                raise ValueError(f"P[{s}] has no entry for action {a}")
            outcomes = actions[a]
            if not isinstance(outcomes, Sequence) or isinstance(outcomes, str) or not outcomes:
                raise ValueError(f"P[{s}][{a}] must be a non-empty list of 4-tuples")
            total = 0.0
            for entry in outcomes:
                if not isinstance(entry, Sequence) or len(entry) != 4:
                    raise ValueError(
                        f"P[{s}][{a}] entries must be (prob, s_next, reward, terminated), "
                        f"got {entry!r}"
                    )
                prob, s_next, reward, terminated = entry
                if not (isinstance(prob, Real) and math.isfinite(prob) and 0.0 <= prob <= 1.0):
                    raise ValueError(f"P[{s}][{a}]: probability must be in [0, 1], got {prob!r}")
                if not (_is_int(s_next) and 0 <= s_next < n_states):
                    raise ValueError(
                        f"P[{s}][{a}]: s_next must be an int in [0, {n_states}), got {s_next!r}"
                    )
                if not (isinstance(reward, Real) and math.isfinite(reward)):
                    raise ValueError(f"P[{s}][{a}]: reward must be a finite number, got {reward!r}")
                if not (
                    isinstance(terminated, bool | np.bool_)
                    or (_is_int(terminated) and terminated in (0, 1))
                ):
                    raise ValueError(f"P[{s}][{a}]: terminated must be a bool, got {terminated!r}")
                total += float(prob)
                flat.append((s, a, float(prob), int(s_next), float(reward), bool(terminated)))
            if abs(total - 1.0) > PROB_TOL:
                raise ValueError(f"P[{s}][{a}]: probabilities sum to {total!r}, expected 1")
    return n_states, n_actions, flat


def _terminal(n_states: int, flat: list[tuple[int, int, float, int, float, bool]]) -> np.ndarray:
    mask = np.zeros(n_states, dtype=bool)
    for _, _, prob, s_next, _, terminated in flat:
        if terminated and prob > 0.0:
            mask[s_next] = True
    return mask


def terminal_mask(P: Any, n_states: int | None = None) -> np.ndarray:
    """Which states are terminal.

    A state is terminal if a transition of positive probability reaches it with
    ``terminated=True``.

    Args:
        P: A toy-text model, ``P[s][a] = [(prob, s_next, reward, terminated), ...]``.
        n_states: Number of states (default: ``len(P)``).

    Returns:
        Bool array of shape ``(n_states,)``.

    Raises:
        ValueError: If ``P`` is malformed (see :func:`model_arrays`).
    """
    n_states, _, flat = _parse(P, n_states, None)
    return _terminal(n_states, flat)


def model_arrays(
    P: Any, n_states: int | None = None, n_actions: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Convert a toy-text model ``P`` to the arrays ``P_arr[s, a, s']`` and ``R_arr[s, a, s']``.

    * ``P_arr[s, a, s']`` sums the probabilities of all entries of ``P[s][a]`` that
      lead to ``s'`` (FrozenLake lists the same ``s'`` several times when slipping
      bumps into a border).
    * ``R_arr[s, a, s']`` is the expected reward given that ``s'`` is reached: the
      probability-weighted mean of those entries' rewards, and 0 where ``s'`` cannot
      be reached.  So ``sum_s' P_arr * R_arr`` is the expected reward r(s, a).
    * The rows of terminal states (:func:`terminal_mask`) are all zero in both arrays,
      so any Bellman backup gives them value 0.  Every other row ``P_arr[s, a, :]``
      sums to 1.

    Args:
        P: ``P[s][a] = [(prob, s_next, reward, terminated), ...]`` with states
            ``0..n_states-1`` and actions ``0..n_actions-1`` (a dict of dicts as in
            Gymnasium, or lists).
        n_states: Number of states (default: ``len(P)``).
        n_actions: Number of actions (default: the most actions of any state).

    Returns:
        ``(P_arr, R_arr)``, both float64 of shape ``(n_states, n_actions, n_states)``.

    Raises:
        ValueError: If a state or action is missing or out of range, an entry is not a
            4-tuple, a probability is outside [0, 1], or the probabilities of some
            ``(s, a)`` do not sum to 1.
    """
    n_states, n_actions, flat = _parse(P, n_states, n_actions)
    terminal = _terminal(n_states, flat)
    P_arr = np.zeros((n_states, n_actions, n_states))
    PR = np.zeros((n_states, n_actions, n_states))
    for s, a, prob, s_next, reward, _ in flat:
        P_arr[s, a, s_next] += prob
        PR[s, a, s_next] += prob * reward
    R_arr = np.divide(PR, P_arr, out=np.zeros_like(PR), where=P_arr > 0.0)
    P_arr[terminal] = 0.0
    R_arr[terminal] = 0.0
    return P_arr, R_arr


def model_from_env(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`model_arrays` of an environment's ``env.unwrapped.P``.

    Args:
        env: A Gymnasium environment (wrapped or not) with ``Discrete`` observation and
            action spaces and a toy-text model ``P``, e.g.
            ``gymnasium.make("FrozenLake-v1")`` or ``gymnasium.make("rlcourse/Cross-v0")``.

    Returns:
        ``(P_arr, R_arr)`` of shape ``(n_states, n_actions, n_states)``.

    Raises:
        ValueError: If the environment has no ``P`` or its spaces are not ``Discrete``.
    """
    from gymnasium import spaces

    unwrapped = getattr(env, "unwrapped", env)
    name = type(unwrapped).__name__
    for attr in ("observation_space", "action_space"):
        space = getattr(unwrapped, attr, None)
        if not isinstance(space, spaces.Discrete) or int(space.start) != 0:
            raise ValueError(f"{name}: {attr} must be Discrete(n) starting at 0, got {space!r}")
    P = getattr(unwrapped, "P", None)
    if P is None:
        raise ValueError(
            f"{name} has no model env.unwrapped.P; only toy-text style environments "
            "(FrozenLake, CliffWalking, Taxi, the kit's grid worlds) have one"
        )
    return model_arrays(
        P, n_states=int(unwrapped.observation_space.n), n_actions=int(unwrapped.action_space.n)
    )
