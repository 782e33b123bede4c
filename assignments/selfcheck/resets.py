"""A public case for the rule "seed the environment once, before the first episode".

The learners of notebooks 04 to 06 reset their environment with ``seed`` before the
first episode and without a seed before the others.  A learner that reseeds every
episode still returns a table of the right shape, and two runs with one seed still
agree, so no comparison of results sees it; its episodes, though, all replay the
first one's random draws.  :func:`seeded_once` hands the learner an environment
that records every ``reset`` and judges the seeds it was given, the rule the
grader's episode check applies to the recorded run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium

from assignments.selfcheck.messages import CAUSE
from assignments.selfcheck.spec import Failure, Fresh, Property, call_text, materialise

__all__ = ["ResetLog", "seeded_once"]

EXPECTED = "env.reset(seed={seed}) in the first reset and env.reset() in every later one"
GOT_RESEEDED = "reset number {i} also passed seed={seed!r}"
GOT_UNSEEDED = "the first reset was env.reset({shown})"
GOT_NO_RESET = "no env.reset() at all"
CAUSE_RESEEDED = CAUSE.format(
    means="a reseed every episode: each episode then replays the first one's random draws "
    "(the same slips, the same starts), so the agent sees one episode's luck over and over"
)
CAUSE_UNSEEDED = CAUSE.format(
    means="the environment not seeded with the seed argument, so a seed repeats nothing"
)
HINT = (
    "seed the environment in the reset of the first episode only, with the seed argument; "
    "reset it without a seed before every other episode"
)


class ResetLog(gymnasium.Wrapper):
    """An environment that remembers the ``seed`` of every ``reset`` call."""

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self.seeds: list[Any] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.seeds.append(seed)
        return self.env.reset(seed=seed, options=options)


def seeded_once(
    name: str,
    env: Fresh,
    args: tuple,
    kwargs: Mapping[str, Any],
    n_episodes: int,
    hint: str = HINT,
) -> Property:
    """A property: ``name(env, *args, **kwargs)``, asked for ``n_episodes`` episodes,
    seeds the first reset only (with ``kwargs["seed"]``); how many resets it makes is
    its own business (a reset before the loop and one per episode is fine)."""
    seed = kwargs["seed"]

    def run(fn):
        log = ResetLog(env.make())
        fn(log, *(materialise(a) for a in args), **{k: materialise(v) for k, v in kwargs.items()})
        call = call_text(name, (env, *args), kwargs)
        expected = EXPECTED.format(seed=seed)
        seeds = log.seeds
        if not seeds:
            return Failure(call, expected, GOT_NO_RESET, hint=hint, cause=CAUSE_UNSEEDED)
        if seeds[0] != seed:
            shown = "" if seeds[0] is None else f"seed={seeds[0]!r}"
            got = GOT_UNSEEDED.format(shown=shown)
            return Failure(call, expected, got, hint=hint, cause=CAUSE_UNSEEDED)
        again = [i for i, s in enumerate(seeds[1:], start=2) if s is not None]
        if again:
            got = GOT_RESEEDED.format(i=again[0], seed=seeds[again[0] - 1])
            return Failure(call, expected, got, hint=hint, cause=CAUSE_RESEEDED)
        return None

    return Property("the environment is seeded once, before the first episode", run)
