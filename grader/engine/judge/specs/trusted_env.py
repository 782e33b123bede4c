"""A recorded run checked against a trusted environment of the grader's own.

The recording of a learning run is made in the student's process, so it is only a
claim: its seeds, resets and steps can be edited there.  Here the grader makes the
same environment itself (the same Gymnasium id and keyword arguments), resets it
with the case's seed at the first recorded reset and without a seed at every later
one (the protocol the notebooks state), takes the recorded actions, and requires
every recorded start state, next state, reward, ``terminated`` and ``truncated`` to
be what the trusted environment produced.  A run that reseeded (however it hid
that), drew from the environment's generator, or stepped an environment of its own
does not match; an honest run always does.

It is a replay after the fact, not a round trip per step, and it is cheap: for the
discrete environments of the course (the kit's grid worlds, ``CliffWalking``,
``FrozenLake``) the steps are replayed from the environment's own transition table
and its own generator, drawing one uniform per step in one call per episode,
exactly as their ``step`` does (a test checks this against the real environments);
any other environment is stepped for real.
"""

from __future__ import annotations

import bisect
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from grader.engine import profile
from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg
from grader.engine.judge.specs.replays import Trace

_FIX = (
    ": reset with the seed only at the first episode, never reseed, and draw your "
    "own random numbers from the rng you were given, not from the env"
)
MSG_START = (
    "episode {i}: the environment seeded once with seed={seed} starts in state {want}, "
    "your run recorded state {got}" + _FIX
)
MSG_STATE = (
    "step {t}: the environment seeded once with seed={seed} went to state {want}, "
    "your run recorded state {got}" + _FIX
)
MSG_OUTCOME = (
    "step {t}: the environment seeded once with seed={seed} gave reward {want} "
    "(terminated={te}, truncated={tr}), your run recorded reward {got} "
    "(terminated={gte}, truncated={gtr})" + _FIX
)
MSG_UNREPLAYABLE = (
    "the recording cannot be replayed in the environment (step {t}): "
    "use the env passed in, and only env.reset() and env.step(action)"
)
REASON_DIVERGED = (
    "the run is not what the environment seeded once gives: reseeded, or random "
    "numbers drawn from the env"
)


@dataclass
class _Trusted:
    """One environment of the grader's, with what its fast replay needs."""

    env: Any  #: the unwrapped environment
    limit: int | None  #: max_episode_steps (the TimeLimit the worker's env has)
    kind: str  #: "grid", "toy" (fast replays) or "real"
    cum: dict  #: (s, a) -> cumulative probabilities, as the env computes them
    out: dict  #: (s, a) -> [(next state, reward, terminated)]
    start_cum: list  #: the start distribution's cumulative probabilities ("toy")
    n_starts: int  #: number of start cells ("grid")
    starts: list  #: the start cells ("grid")


_CACHE: dict[tuple[EnvArg, int], _Trusted] = {}


def _fast_kind(u: Any) -> str:
    """Which fast replay reproduces ``u``'s resets and steps exactly ("real": none)."""
    from gymnasium.envs.toy_text.cliffwalking import CliffWalkingEnv
    from gymnasium.envs.toy_text.frozen_lake import FrozenLakeEnv

    from assignments.envs.gridworld import GridWorldEnv

    cls = type(u)
    if (
        isinstance(u, GridWorldEnv)
        and cls.step is GridWorldEnv.step
        and cls.reset is GridWorldEnv.reset
    ):
        return "grid"
    for base in (CliffWalkingEnv, FrozenLakeEnv):
        if isinstance(u, base) and cls.step is base.step and cls.reset is base.reset:
            return "toy"
    return "real"


def trusted(env: EnvArg) -> _Trusted:
    """The grader's own copy of ``env`` (memoised per thread: it carries state)."""
    key = (env, threading.get_ident())
    if key not in _CACHE:
        import gymnasium as gym

        import assignments  # noqa: F401  (registers the kit's environments)

        made = gym.make(env.env_id, disable_env_checker=True, **dict(env.kwargs))
        limit = made.spec.max_episode_steps if made.spec is not None else None
        u = made.unwrapped
        kind = _fast_kind(u)
        cum, out, start_cum, starts = {}, {}, [], []
        if kind != "real":
            for s, row in u.P.items():
                for a, transitions in row.items():
                    probs = [t[0] for t in transitions]
                    cum[int(s), int(a)] = np.cumsum(probs).tolist()
                    out[int(s), int(a)] = [
                        (int(t[1]), float(t[2]), bool(t[3])) for t in transitions
                    ]
        if kind == "toy":
            start_cum = np.cumsum(np.asarray(u.initial_state_distrib)).tolist()
        if kind == "grid":
            starts = [int(x) for x in u.start_states]
        _CACHE[key] = _Trusted(u, limit, kind, cum, out, start_cum, len(starts), starts)
    return _CACHE[key]


def _reset(tr: _Trusted, seed: int | None) -> int:
    """A reset of the trusted environment; its start state."""
    u = tr.env
    if seed is not None or tr.kind == "real":
        return int(u.reset(seed=seed)[0])
    g = u.np_random
    if tr.kind == "grid":  # GridWorldEnv.reset without options
        return tr.starts[int(g.integers(tr.n_starts))]
    x = g.random()  # categorical_sample(initial_state_distrib): the first cum > x, else 0
    i = bisect.bisect_right(tr.start_cum, x)
    return i if i < len(tr.start_cum) else 0


def replay(env: EnvArg, trace: Trace, seed: int) -> check.Verdict:
    """Every recorded outcome against the trusted environment seeded once with ``seed``.

    The trace's structure (steps chained, episodes complete) is checked before this
    (:func:`grader.engine.judge.specs.traces.check_episodes`); resets that start no
    episode are replayed too (they draw from the generator in the student's env)."""
    try:
        with profile.stage("trusted replay"):
            return _replay(trusted(env), trace, seed)
    except Exception:  # noqa: BLE001 -- the recorded actions came from the student
        return check.fail(MSG_UNREPLAYABLE.format(t="?"), REASON_DIVERGED)


def _replay(tr: _Trusted, trace: Trace, seed: int) -> check.Verdict:
    steps = trace.steps
    bounds = [r[0] for r in trace.resets] + [len(steps)]
    if bounds[0] != 0 or any(b > c for b, c in zip(bounds, bounds[1:], strict=False)):
        return check.fail(MSG_UNREPLAYABLE.format(t=0), REASON_DIVERGED)
    grid = tr.kind == "grid"
    cum, out, limit = tr.cum, tr.out, tr.limit
    for i, reset in enumerate(trace.resets):
        s0 = _reset(tr, seed if i == 0 else None)
        if s0 != reset[1]:
            return check.fail(
                MSG_START.format(i=i + 1, seed=seed, want=s0, got=reset[1]), REASON_DIVERGED
            )
        lo, hi = bounds[i], bounds[i + 1]
        if hi == lo:
            continue
        fast = tr.kind != "real"  # one uniform per step, as their step draws it
        draws = tr.env.np_random.random(hi - lo).tolist() if fast else None
        for k in range(hi - lo):
            s, a, r, s2, te, trunc = steps[lo + k]
            t = lo + k + 1
            if draws is None:
                try:
                    got = tr.env.step(a)
                    n2, rr, tte, ttr = int(got[0]), float(got[1]), bool(got[2]), bool(got[3])
                except Exception:  # noqa: BLE001 -- an action the environment refuses
                    return check.fail(MSG_UNREPLAYABLE.format(t=t), REASON_DIVERGED)
            else:
                c = cum.get((s, a))
                if c is None:
                    return check.fail(MSG_UNREPLAYABLE.format(t=t), REASON_DIVERGED)
                j = bisect.bisect_right(c, draws[k])
                if j >= len(c):
                    j = len(c) - 1 if grid else 0
                n2, rr, tte = out[s, a][j]
                ttr = False
            if limit is not None and k + 1 >= limit:
                ttr = True
            if n2 != s2:
                return check.fail(
                    MSG_STATE.format(t=t, seed=seed, want=n2, got=s2), REASON_DIVERGED
                )
            if rr != r or tte != te or ttr != trunc:
                return check.fail(
                    MSG_OUTCOME.format(
                        t=t,
                        seed=seed,
                        want=check.fmt(rr),
                        te=tte,
                        tr=ttr,
                        got=check.fmt(r),
                        gte=te,
                        gtr=trunc,
                    ),
                    REASON_DIVERGED,
                )
    return check.ok(message=f"every step is what the environment seeded with {seed} gives")
