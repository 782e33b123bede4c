"""The kit's one seeding helper.

Every random function in the kit takes either a ``seed`` or an ``rng`` (a
:class:`numpy.random.Generator`).  This module turns a seed into a generator the
same way Gymnasium does (``gymnasium.utils.seeding.np_random``): the seed goes
through a :class:`numpy.random.SeedSequence`, so nearby seeds (0, 1, 2, ...) still
give independent streams.  Nothing here touches the global ``np.random`` or
``random`` state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["make_rng", "np_random", "spawn"]


def np_random(seed: int | None = None) -> tuple[np.random.Generator, int]:
    """Return ``(generator, seed_used)``, Gymnasium's ``np_random`` pattern.

    With ``seed=None`` fresh entropy is drawn and the seed actually used is
    returned, so that a run can always be repeated.
    """
    if seed is not None and (not isinstance(seed, int | np.integer) or seed < 0):
        raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
    seq = np.random.SeedSequence(None if seed is None else int(seed))
    used = int(seq.entropy)  # type: ignore[arg-type]
    return np.random.Generator(np.random.PCG64(seq)), used


def make_rng(seed: int | np.random.Generator | None = None) -> np.random.Generator:
    """A generator from ``seed``; a generator passed in is returned unchanged."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np_random(seed)[0]


def spawn(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators derived from one seed (one per run or worker)."""
    return [np.random.Generator(np.random.PCG64(s)) for s in np.random.SeedSequence(seed).spawn(n)]
