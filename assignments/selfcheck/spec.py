"""The kinds of public case a self-check runs, as small declarative objects.

* :class:`Expect` -- call the function on fixed inputs and compare the result with
  the reference's, which ``python -m grader build-selfcheck`` stores in
  ``public_expected.json`` (the inputs are here; only outputs are generated).
* :class:`Replay` -- feed a recorded sequence into an update rule, the output of one
  step being the input of the next, and report the first step at which the student's
  state leaves the reference's (CS188's replayed transitions).
* :class:`Property` -- a check that needs no stored value: a probability that must
  come out at ``1 - eps + eps / k``, two runs with one seed that must agree, the
  lecture's own number.  It calls the student's function itself and returns a
  :class:`Failure` or ``None``.

Inputs are rebuilt for every call (:class:`Fresh`) or deep-copied, so a function that
mutates its arguments cannot spoil the next case, and they are shown to the student
by name (:class:`Named`) rather than dumped.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from assignments.selfcheck.compare import Tolerance, fmt_value

__all__ = [
    "Cause",
    "Expect",
    "Failure",
    "Fresh",
    "Inputs",
    "Named",
    "Property",
    "Replay",
    "call_text",
    "inputs_unchanged",
    "materialise",
    "threaded",
]


@dataclass(frozen=True)
class Named:
    """An input shown by name: ``mc_evaluate(CROSS_EPISODES, gamma=1.0)``."""

    name: str
    value: Any

    def __repr__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Fresh:
    """An input built anew for every call (an environment, a generator).

    ``env`` (an environment's id and keyword arguments) or ``seed`` (a generator's
    seed, :func:`assignments.seeding.make_rng`) say declaratively what ``make`` builds,
    so that the grader can build the very same input in its sandbox (the public cases
    are one list, shared by the self-check and the grader); any other fresh input is
    built by ``make`` and sent as plain data.
    """

    name: str
    make: Callable[[], Any]
    env: tuple[str, tuple[tuple[str, Any], ...]] | None = None
    seed: int | None = None

    def __repr__(self) -> str:
        return self.name

    @classmethod
    def gym(cls, env_id: str, **kwargs: Any) -> Fresh:
        """``gym.make(env_id, **kwargs)``, shown as the student would type it."""
        shown = "".join(f", {k}={v!r}" for k, v in kwargs.items())

        def make():
            import gymnasium

            import assignments  # noqa: F401 -- registers the kit's environments

            return gymnasium.make(env_id, **kwargs)

        return cls(f"gym.make({env_id!r}{shown})", make, env=(env_id, tuple(kwargs.items())))

    @classmethod
    def rng(cls, seed: int, name: str = "rng") -> Fresh:
        """``make_rng(seed)``: a generator of the checks' own, never the student's."""
        from assignments.seeding import make_rng

        return cls(name, lambda: make_rng(seed), seed=seed)


def materialise(x: Any) -> Any:
    """The value to pass for an input: built, unwrapped and deep-copied."""
    if isinstance(x, Fresh):
        return x.make()
    if isinstance(x, Named):
        return copy.deepcopy(x.value)
    return copy.deepcopy(x)


def _shown(x: Any) -> str:
    return repr(x) if isinstance(x, Named | Fresh) else fmt_value(x, 100)


def call_text(name: str, args: Sequence[Any] = (), kwargs: Mapping[str, Any] | None = None) -> str:
    """``name(arg, ..., key=value)`` as the student would type it."""
    parts = [_shown(a) for a in args] + [f"{k}={_shown(v)}" for k, v in (kwargs or {}).items()]
    return f"{name}({', '.join(parts)})"


def _identity(x: Any) -> Any:
    return x


@dataclass(frozen=True)
class Failure:
    """What a failing case reports (every field is plain text).

    ``cause`` names the mistake behind the failure when a case recognises it (a
    return shifted by one step, the visit counted after the update); ``hint`` says in
    words what the function must do, never the code of the fix.
    """

    call: str
    expected: str
    got: str
    where: str = ""
    hint: str = ""
    cause: str = ""


@dataclass(frozen=True)
class Cause:
    """A known mistake a failing case recognises, and what it means.

    Either ``test(got, expected, args, kwargs) -> bool`` recognises it from the
    student's result, the reference's result and the inputs (a shift by one step, a
    list in reverse order), or ``variant`` names a result stored beside the
    reference's: the result a known mistaken version gives on the same inputs
    (computed with the reference by ``python -m grader build-selfcheck``, from
    :mod:`grader.authoring.mistakes`; the code of a mistake never ships).

    Attributes:
        means: what the failure means, completing "this looks like ..." (``"a
            return shifted by one step: G_{t+1} stored for step t"``).
        test: the recogniser, or ``None`` with ``variant``.
        variant: the name of the stored result of the mistaken version.
    """

    means: str
    test: Callable[[Any, Any, tuple, dict], bool] | None = None
    variant: str = ""

    def key(self, case_key: str) -> str:
        """The key of the variant's stored result."""
        return f"{case_key}::{self.variant}"


@dataclass(frozen=True)
class Expect:
    """``fn(*args, **kwargs)``, compared with the stored reference result.

    Attributes:
        name: what the case is, shown to the student ("the lecture's A-E episodes").
        args, kwargs: the inputs (plain data, :class:`Named` or :class:`Fresh`).
        select: applied to the result before comparing (and before storing the
            reference's), e.g. to compare only some keys of a dict.
        tol: the tolerance of the comparison.
        output: how the result is named in messages (``"V"``, ``"Q"``).
        hint: the usual mistake behind a failure of this case.
        diagnose: optional ``result -> hint`` for a specific wrong result.
        mistakes: ``(other case name, hint)`` pairs: when the result equals the stored
            result of that other case of the question (first-visit values where
            every-visit ones were asked), the hint says so.
        causes: the known mistakes this case recognises (:class:`Cause`), the first
            that matches named in the failure.
        also: names of stored results of *other correct* versions (``Cause.variant``
            style, from :mod:`grader.authoring.mistakes`): a result equal to one of
            them passes too, as the grader accepts it (the visit counted after the
            target in exploration Q-learning).
    """

    name: str
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    select: Callable[[Any], Any] = _identity
    tol: Tolerance = Tolerance()
    output: str = "result"
    hint: str = ""
    diagnose: Callable[[Any], str | None] | None = None
    mistakes: tuple[tuple[str, str], ...] = ()
    causes: tuple[Cause, ...] = ()
    also: tuple[str, ...] = ()

    def inputs(self) -> tuple[tuple, dict]:
        return tuple(materialise(a) for a in self.args), {
            k: materialise(v) for k, v in self.kwargs.items()
        }


@dataclass(frozen=True)
class Replay:
    """Apply ``step(fn, state, item)`` for each item in turn; compare after each step.

    Attributes:
        name: what is replayed.
        start: builds the initial state.
        items: the recorded inputs, one per step.
        step: ``(fn, state, item) -> new state``; calls the student's ``fn``.
        shown: ``item -> text`` naming a step in messages.
        call: how the call of one step reads, for the "input" line.
        select: applied to the state before comparing (and storing).
    """

    name: str
    start: Callable[[], Any]
    items: Sequence[Any]
    step: Callable[[Callable, Any, Any], Any]
    shown: Callable[[Any], str]
    call: str
    select: Callable[[Any], Any] = _identity
    tol: Tolerance = Tolerance()
    output: str = "result"
    hint: str = ""
    #: the known mistakes the replay recognises (only stored variants: ``Cause.variant``)
    causes: tuple[Cause, ...] = ()
    #: ``(state, tail)``: every step is ``state = fn(*state, *item, *tail)`` on a copy of
    #: ``state`` (a tuple of arguments), so the grader replays it as a sequence plan
    threaded: tuple[tuple, tuple] | None = None


def threaded(
    name: str,
    state: tuple,
    items: Sequence[Any],
    tail: tuple = (),
    read: Callable[[Any], Any] = _identity,
    **kw: Any,
) -> Replay:
    """A :class:`Replay` that threads ``state`` through ``fn(*state, *item, *tail)``.

    ``read`` turns what ``fn`` returned into the next state (a tuple when ``state``
    holds several arguments).
    """

    def step(fn, current, item):
        args = current if len(state) > 1 else (current,)
        return read(fn(*copy.deepcopy(tuple(args)), *item, *tail))

    def start():
        return copy.deepcopy(state if len(state) > 1 else state[0])

    return Replay(name, start, items, step, threaded=(state, tail), **kw)


@dataclass(frozen=True)
class Inputs:
    """The call a :class:`Property` makes, declared so the grader makes it too.

    ``fn(*args, **kwargs)``, ``draws`` times in a row (one generator for all the
    draws), all of that ``times`` times (a reproducibility check); with
    ``unchanged``, the inputs must come back unchanged.  The grader attaches its own
    judge (a binomial test, a reference band, a replay of the run) to the same inputs.
    """

    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    draws: int = 1
    times: int = 1
    unchanged: bool = False

    def values(self) -> tuple[tuple, dict]:
        return tuple(materialise(a) for a in self.args), {
            k: materialise(v) for k, v in self.kwargs.items()
        }


@dataclass(frozen=True)
class Property:
    """A check computed from the student's function alone: ``run(fn) -> Failure | None``.

    ``inputs`` declares the call it makes when the grader judges the same inputs (a
    public case of both); without it the property is the self-check's own (a check
    over many calls, a lecture number) and the grader's hidden cases cover its rule.
    """

    name: str
    run: Callable[[Callable], Failure | None]
    hint: str = ""
    inputs: Inputs | None = None


def _same(a: Any, b: Any) -> bool:
    try:
        import numpy as np

        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return type(a) is type(b) and a.shape == b.shape and bool(np.array_equal(a, b))
        if isinstance(a, dict) and isinstance(b, dict):
            return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
        if isinstance(a, list | tuple) and isinstance(b, list | tuple):
            return (
                type(a) is type(b)
                and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b, strict=True))
            )
        return bool(a == b)
    except Exception:  # noqa: BLE001 -- an input the student's code replaced by anything
        return False


def inputs_unchanged(
    name: str, function: str, inputs: Inputs, protected: Mapping[int, tuple[str, str]]
) -> Property:
    """A property: ``function(*inputs)`` leaves the inputs ``protected`` (position ->
    ``(name, hint)``) as they were.  Its inputs are declared: the grader checks the
    same call (from the inputs its worker sends back)."""

    def run(fn):
        args, kwargs = inputs.values()
        before = copy.deepcopy(args)
        fn(*args, **kwargs)
        for i, (arg, hint) in protected.items():
            if not _same(args[i], before[i]):
                return Failure(
                    call_text(function, inputs.args, inputs.kwargs),
                    f"{arg} unchanged",
                    f"{arg} was changed by the call",
                    hint=hint,
                )
        return None

    return Property(name, run, inputs=Inputs(inputs.args, inputs.kwargs, unchanged=True))
