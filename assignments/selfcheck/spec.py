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
    "Expect",
    "Failure",
    "Fresh",
    "Named",
    "Property",
    "Replay",
    "call_text",
    "materialise",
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
    """An input built anew for every call (an environment, a generator)."""

    name: str
    make: Callable[[], Any]

    def __repr__(self) -> str:
        return self.name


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
    """What a failing property reports (every field is plain text)."""

    call: str
    expected: str
    got: str
    where: str = ""
    hint: str = ""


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


@dataclass(frozen=True)
class Property:
    """A check computed from the student's function alone: ``run(fn) -> Failure | None``."""

    name: str
    run: Callable[[Callable], Failure | None]
    hint: str = ""
