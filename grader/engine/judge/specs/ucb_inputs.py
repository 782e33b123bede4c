"""Hidden inputs of ``ucb_action`` that only the lecture's ``ln t`` gets right.

At small ``t`` the UCB bonus ``c * sqrt(ln t / N)`` changes fastest, so an input can
be found where ``ln(t - 1)`` (the count before this step) and ``ln(t + 1)`` each pick
another arm than ``ln t`` does.  Such inputs are rare among random ones, so they are
drawn and tested many at a time.
"""

from __future__ import annotations

import numpy as np


def _ucb_scores(Q, N, c, used, at) -> np.ndarray:
    """UCB scores of a batch of inputs (a row each; arms not ``used`` score -inf)."""
    return np.where(used, Q + c[:, None] * np.sqrt(np.log(at)[:, None] / N), -np.inf)


def small_t_inputs(rng: np.random.Generator, count: int, batch: int = 50_000) -> list:
    """``count`` inputs ``(Q, N, t, c)`` of 3 to 5 arms, each tried 1 to 3 times, whose
    UCB argmax at ``t`` is clear and differs from the argmax with ``ln(t - 1)`` and with
    ``ln(t + 1)``: only an implementation using ln t itself chooses right on all.  Such
    inputs are rare (about 4 in a million draws), so candidates are drawn and tested a
    batch at a time, with numpy, instead of one by one."""
    found: list = []
    arms = np.arange(5)
    while len(found) < count:
        k = rng.integers(3, 6, size=batch)
        N = rng.integers(1, 4, size=(batch, 5))
        Q = np.round(rng.normal(scale=0.3, size=(batch, 5)), 2)
        c = np.round(rng.uniform(0.5, 2, size=batch), 1)
        used = arms[None, :] < k[:, None]
        t = np.where(used, N, 0).sum(axis=1) + 1

        now = _ucb_scores(Q, N, c, used, t)
        best = now.argmax(axis=1)
        top = -np.sort(-now, axis=1)
        clear = (top[:, 0] == top[:, 1]) | (top[:, 0] - top[:, 1] > 1e-6)
        good = (
            clear
            & (_ucb_scores(Q, N, c, used, t - 1).argmax(axis=1) != best)
            & (_ucb_scores(Q, N, c, used, t + 1).argmax(axis=1) != best)
        )
        for i in np.flatnonzero(good)[: count - len(found)]:
            n = int(k[i])
            found.append((Q[i, :n].copy(), N[i, :n].copy(), int(t[i]), float(c[i])))
    return found
