"""The 10-armed testbed of Sutton & Barto, section 2.3.

A k-armed bandit problem has true action values ``q*(a) ~ N(0, 1)``, drawn once per
problem; pulling arm ``a`` pays a reward ``~ N(q*(a), 1)``.  Two forms:

* :class:`TenArmedTestbedEnv`: one problem as a Gymnasium environment (registered as
  ``rlcourse/TenArmedTestbed-v0``, truncated after 1000 steps).  Each ``reset`` draws a
  new problem.
* :class:`BanditBatch`: ``runs`` independent problems at once, vectorised with numpy,
  for Figure 2.2 (2000 runs x 1000 steps).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from assignments.seeding import make_rng

__all__ = ["BanditBatch", "TenArmedTestbedEnv"]


def _check_k(k: int) -> int:
    if not isinstance(k, int | np.integer) or isinstance(k, bool) or k < 1:
        raise ValueError(f"k (the number of arms) must be a positive int, got {k!r}")
    return int(k)


class TenArmedTestbedEnv(gym.Env):
    """One k-armed bandit problem as a Gymnasium environment.

    ``reset`` draws ``q_star = self.np_random.normal(size=k)`` (a new problem per
    episode); ``step(a)`` pays ``self.np_random.normal(q_star[a], 1.0)``.  There is one
    observation (always 0) and the episode never terminates; the registered id adds a
    time limit of 1000 steps (``truncated=True`` at step 1000).

    Attributes:
        k: Number of arms.
        q_star: True action values of the current problem, shape ``(k,)`` (None before
            the first ``reset``).
        optimal_action: ``argmax(q_star)``.

    Args:
        k: Number of arms (default 10).
        render_mode: Must be None (nothing to render).
    """

    metadata = {"render_modes": []}

    def __init__(self, k: int = 10, render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"TenArmedTestbed has no render modes, got {render_mode!r}")
        self.k = _check_k(k)
        self.render_mode = None
        self.observation_space = spaces.Discrete(1)
        self.action_space = spaces.Discrete(self.k)
        self.q_star: np.ndarray | None = None

    @property
    def optimal_action(self) -> int:
        """The arm with the largest true value in the current problem."""
        if self.q_star is None:
            raise gym.error.ResetNeeded("call reset() to draw a problem first")
        return int(np.argmax(self.q_star))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        """Draw a new problem.

        Args:
            seed: Seeds ``self.np_random`` (Gymnasium's convention).
            options: ``{"q_star": array of shape (k,)}`` fixes the problem instead.

        Returns:
            ``(0, {})``.
        """
        super().reset(seed=seed)
        q_star = (options or {}).get("q_star")
        if q_star is None:
            self.q_star = self.np_random.normal(size=self.k)
        else:
            q_star = np.array(q_star, dtype=float)
            if q_star.shape != (self.k,):
                raise ValueError(
                    f"options['q_star'] must have shape ({self.k},), got {q_star.shape}"
                )
            self.q_star = q_star
        return 0, {}

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """Pull arm ``action``.

        Returns:
            ``(0, reward, False, False, {"optimal": bool})``, ``optimal`` telling whether
            ``action`` was an optimal arm.
        """
        if self.q_star is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in [0, {self.k}), got {action!r}")
        a = int(action)
        reward = float(self.np_random.normal(self.q_star[a], 1.0))
        optimal = bool(self.q_star[a] == self.q_star.max())
        return 0, reward, False, False, {"optimal": optimal}


class BanditBatch:
    """``runs`` independent k-armed problems, pulled all at once.

    Randomness, in order: at construction ``q_star = rng.normal(size=(runs, k))``; then
    each :meth:`pull` makes exactly one call ``rng.standard_normal(runs)`` (the same
    numbers as ``rng.normal(size=runs)``) and pays ``q_star[i, actions[i]] + noise[i]``.
    Nothing else draws from ``rng``.

    Args:
        runs: Number of problems.
        k: Number of arms (default 10).
        rng: A ``np.random.Generator`` (or an int seed; None draws fresh entropy).

    Attributes:
        q_star: True values, shape ``(runs, k)``.
        optimal_action: ``argmax`` per problem, shape ``(runs,)``.
    """

    def __init__(
        self, runs: int, k: int = 10, rng: np.random.Generator | int | None = None
    ) -> None:
        if not isinstance(runs, int | np.integer) or isinstance(runs, bool) or runs < 1:
            raise ValueError(f"runs must be a positive int, got {runs!r}")
        self.runs = int(runs)
        self.k = _check_k(k)
        self.rng = make_rng(rng)
        self.q_star: np.ndarray = self.rng.normal(size=(self.runs, self.k))
        self.optimal_action: np.ndarray = np.argmax(self.q_star, axis=1)
        self._rows = np.arange(self.runs)

    def _check_actions(self, actions: np.ndarray) -> np.ndarray:
        actions = np.asarray(actions)
        if actions.shape != (self.runs,):
            raise ValueError(f"actions must have shape ({self.runs},), got {actions.shape}")
        if not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"actions must be integers, got dtype {actions.dtype}")
        if actions.size and (actions.min() < 0 or actions.max() >= self.k):
            raise ValueError(f"actions must lie in [0, {self.k})")
        return actions

    def pull(self, actions: np.ndarray) -> np.ndarray:
        """Pull arm ``actions[i]`` in problem ``i`` for every ``i``.

        Args:
            actions: Int array of shape ``(runs,)``.

        Returns:
            Rewards, float array of shape ``(runs,)``.
        """
        actions = self._check_actions(actions)
        return self.q_star[self._rows, actions] + self.rng.standard_normal(self.runs)

    def is_optimal(self, actions: np.ndarray) -> np.ndarray:
        """Bool array ``(runs,)``: whether ``actions[i]`` is optimal in problem ``i``."""
        actions = self._check_actions(actions)
        return self.q_star[self._rows, actions] == self.q_star.max(axis=1)
