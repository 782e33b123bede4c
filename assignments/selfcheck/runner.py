"""Run the public cases of questions against the functions a student defined.

The runner lives in the student's kernel, so it is careful:

* it never stops the notebook: a stub reports "not attempted", any exception of the
  student's code (or an unreadable result) becomes a failing case with its message;
* it never consumes the student's random stream: cases draw from the self-checks'
  own generators, and the global ``np.random`` / ``random`` states are restored
  afterwards in case the student's code used them;
* it stops a case that runs past the grader's time limit (where the platform allows
  a timer: the main thread of a POSIX process, as in a Jupyter kernel).
"""

from __future__ import annotations

import contextlib
import dataclasses
import linecache
import random
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from assignments.questions import Question
from assignments.selfcheck import messages as msg
from assignments.selfcheck.compare import compare, fmt_value
from assignments.selfcheck.marked import MARK, MARKED_LEGEND
from assignments.selfcheck.spec import Cause, Expect, Failure, Property, Replay, call_text

__all__ = ["CaseResult", "QuestionResult", "run_question", "protected_random_state"]

PASSED, FAILED, NOT_ATTEMPTED, MISSING, FORM_OK, BLOCKED = (
    "passed",
    "failed",
    "not attempted",
    "missing",
    "form ok",
    "blocked",  # it calls a graded function that fails its own checks
)

_PACKAGE_DIR = str(Path(__file__).resolve().parents[1])


class CheckTimeout(BaseException):  # noqa: N818 -- not an Exception: a student's
    """The time budget of a question ran out (``except Exception`` in their code won't catch it)."""


class _Raised(Exception):  # noqa: N818
    """The student's function raised ``error``."""

    def __init__(self, error: BaseException):
        super().__init__(str(error))
        self.error = error


@dataclass
class CaseResult:
    """One public case: its name and, when it failed, what to tell the student."""

    name: str
    failure: Failure | None = None

    @property
    def ok(self) -> bool:
        return self.failure is None

    def lines(self) -> list[str]:
        if self.failure is None:
            return []
        f = self.failure
        out = [msg.CASE_FAILED.format(case=self.name)]
        fields = (
            (msg.CASE_INPUT, "call", f.call),
            (msg.CASE_EXPECTED, "expected", f.expected),
            (msg.CASE_GOT, "got", f.got),
            (msg.CASE_WHERE, "where", f.where),
            (msg.CASE_CAUSE, "cause", f.cause),
            (msg.CASE_HINT, "hint", f.hint),
        )
        for template, name, text in fields:
            if text:
                out.extend(_laid_out(template, name, text))
            if name == "got" and _has_marks(text):
                out.append(msg.CASE_LEGEND.format(legend=MARKED_LEGEND))
        return out


def _has_marks(text: str) -> bool:
    opening, closing = MARK.split("{}")
    return opening in text and closing in text.split(opening, 1)[1]


def _laid_out(template: str, name: str, text: str) -> list[str]:
    """A field of several lines (a table) as its first line and indented others."""
    first, *rest = text.split("\n")
    head = template.format(**{name: first})
    pad = " " * (len(template.format(**{name: ""})))
    return [head] + [pad + line for line in rest]


@dataclass
class QuestionResult:
    """The verdict on one question and the cases behind it."""

    qid: str
    status: str
    detail: str = ""
    cases: list[CaseResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return self.status in (PASSED, FORM_OK)

    def lines(self) -> list[str]:
        label = {
            PASSED: msg.PASS,
            FAILED: msg.FAIL,
            NOT_ATTEMPTED: msg.NOT_ATTEMPTED,
            MISSING: msg.MISSING,
            FORM_OK: msg.FORM_OK,
            BLOCKED: msg.BLOCKED,
        }[self.status]
        dots = "." * max(3, msg.LINE_WIDTH - len(self.qid))
        head = msg.LINE.format(qid=self.qid, dots=dots, status=label, detail=self.detail)
        return [head] + [line for case in self.cases for line in case.lines()]


# ---------------------------------------------------------------- random state, timer
@contextlib.contextmanager
def protected_random_state() -> Iterator[None]:
    """Restore the global ``np.random`` and ``random`` states on exit."""
    np_state = np.random.get_state()  # noqa: NPY002 -- restoring it is the point
    py_state = random.getstate()
    try:
        yield
    finally:
        np.random.set_state(np_state)  # noqa: NPY002
        random.setstate(py_state)


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    usable = (
        hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
        and seconds > 0
    )
    if not usable:
        yield
        return

    def _expire(signum, frame):
        raise CheckTimeout()

    previous = signal.signal(signal.SIGALRM, _expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _guarded(fn: Callable) -> Callable:
    """``fn`` with its exceptions wrapped in :class:`_Raised` (the timer's passes through)."""

    def call(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except CheckTimeout:
            raise
        except Exception as error:
            raise _Raised(error) from error

    call.__wrapped__ = fn
    return call


# ----------------------------------------------------------------------- messages
def _student_frame(error: BaseException) -> str:
    """``line 4 of your code: return Q[s] + ...`` for the innermost frame outside libraries."""
    best = None
    for frame in traceback.extract_tb(error.__traceback__):
        name = frame.filename
        if name.startswith(_PACKAGE_DIR) or "site-packages" in name or "/lib/python3" in name:
            continue
        best = frame
    if best is None:
        return ""
    line = (best.line or linecache.getline(best.filename, best.lineno)).strip()
    where = f"{best.name}, line {best.lineno}" + (f": {line}" if line else "")
    return msg.ERROR_AT.format(where=where)


def _stub_qid(error: BaseException) -> str | None:
    """The question id a stub's ``NotImplementedError("<qid>: ...")`` names, or ``""``."""
    if not isinstance(error, NotImplementedError):
        return None
    text = str(error)
    head = text.split(":", 1)[0].strip()
    return head if "." in head and " " not in head else ""


def _error_failure(call: str, error: BaseException, hint: str) -> Failure:
    text = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
    where = msg.ERROR_RAISED.format(error=text) + _student_frame(error)
    return Failure(call, "", "", where, hint)


# -------------------------------------------------------------------------- cases
def _run_expect(
    case: Expect, fn: Callable, name: str, store: Mapping[str, Any], qid: str
) -> Failure | None:
    expected = store[f"{qid}::{case.name}"]
    args, kwargs = case.inputs()
    call = call_text(name, case.args, case.kwargs)
    got = fn(*args, **kwargs)
    try:
        selected = case.select(got)
    except Exception as error:  # the result is not of the expected form
        return Failure(
            call, fmt_value(expected), fmt_value(got), f"cannot read: {error}", case.hint
        )
    diff = compare(expected, selected, case.tol, case.output)
    if diff is None:
        return None
    for other in case.also:  # another correct version's result, accepted as the grader does
        stored = store.get(f"{qid}::{case.name}::{other}")
        if stored is not None and compare(stored, selected, case.tol) is None:
            return None
    hint = (case.diagnose(selected) if case.diagnose else None) or case.hint
    for other, mistake in case.mistakes:
        if compare(store[f"{qid}::{other}"], selected, case.tol) is None:
            hint = mistake
    key = f"{qid}::{case.name}"
    cause = _cause(case.causes, selected, expected, case.inputs, store, key, case.tol)
    return Failure(call, diff.expected, diff.got, diff.where, hint, cause)


def _cause(
    causes: tuple[Cause, ...],
    got: Any,
    expected: Any,
    inputs: Callable[[], tuple[tuple, dict]],
    store: Mapping[str, Any],
    key: str,
    tol,
    step: int | None = None,
) -> str:
    """What the first recognised mistake means, or ``""``."""
    for cause in causes:
        try:
            if cause.variant:
                stored = store.get(cause.key(key))
                if stored is None:
                    continue
                if step is not None:
                    stored = stored[step]
                if compare(stored, got, tol) is None:
                    return msg.CAUSE.format(means=cause.means)
            elif cause.test is not None:
                args, kwargs = inputs()
                if cause.test(got, expected, args, kwargs):
                    return msg.CAUSE.format(means=cause.means)
        except Exception:  # noqa: BLE001 -- a recogniser never turns a failure into an error
            continue
    return ""


def _run_replay(
    case: Replay, fn: Callable, expected: list, store: Mapping[str, Any], key: str
) -> Failure | None:
    state = case.start()
    for i, (item, want) in enumerate(zip(case.items, expected, strict=True)):
        try:
            state = case.step(fn, state, item)
            selected = case.select(state)
        except _Raised:
            raise
        except Exception as error:
            return Failure(
                case.call, "", "", f"step {i + 1}: cannot read your result: {error}", case.hint
            )
        diff = compare(want, selected, case.tol, case.output)
        if diff is not None:
            where = msg.WHERE_STEP.format(step=i + 1, step_input=case.shown(item), where=diff.where)
            cause = _cause(case.causes, selected, want, _no_inputs, store, key, case.tol, step=i)
            return Failure(case.call, diff.expected, diff.got, where, case.hint, cause)
    return None


def _no_inputs() -> tuple[tuple, dict]:
    return (), {}


def _run_case(case, fn: Callable, name: str, store: Mapping[str, Any], qid: str) -> Failure | None:
    if isinstance(case, Expect):
        return _run_expect(case, fn, name, store, qid)
    if isinstance(case, Replay):
        key = f"{qid}::{case.name}"
        return _run_replay(case, fn, store[key], store, key)
    if isinstance(case, Property):
        failure = case.run(fn)
        if failure is not None and not failure.hint and case.hint:
            failure = dataclasses.replace(failure, hint=case.hint)
        return failure
    raise TypeError(f"unknown case type {type(case).__name__}")


def _case_call(case, name: str) -> str:
    if isinstance(case, Expect):
        return call_text(name, case.args, case.kwargs)
    if isinstance(case, Replay):
        return case.call
    return ""


def _not_run_after(failure: Failure, case, cases: list) -> Failure:
    left = len(cases) - cases.index(case) - 1
    if not left:
        return failure
    where = failure.where + msg.NOT_RUN.format(n=left, s="" if left == 1 else "s")
    return dataclasses.replace(failure, where=where)


def run_question(
    question: Question, fn: Callable, cases: list, store: Mapping[str, Any]
) -> QuestionResult:
    """Run ``cases`` of a function question against the student's ``fn``."""
    results: list[CaseResult] = []
    guarded = _guarded(fn)
    start = time.perf_counter()
    with protected_random_state():
        for case in cases:
            remaining = question.time_limit - (time.perf_counter() - start)
            try:
                with _time_limit(max(remaining, 0.01)):
                    failure = _run_case(case, guarded, question.name, store, question.id)
            except CheckTimeout:
                where = msg.ERROR_TIMEOUT.format(
                    seconds=question.time_limit, limit=question.time_limit
                )
                failure = Failure(_case_call(case, question.name), "", "", where)
                results.append(CaseResult(case.name, _not_run_after(failure, case, cases)))
                break
            except _Raised as raised:
                error = raised.error
                stub = _stub_qid(error)
                if stub is not None and stub in ("", question.id):
                    return QuestionResult(question.id, NOT_ATTEMPTED, msg.DETAIL_NOT_ATTEMPTED)
                if stub:
                    where = msg.ERROR_NOT_IMPLEMENTED_INSIDE.format(qid=stub)
                    failure = Failure(_case_call(case, question.name), "", "", where)
                else:
                    failure = _error_failure(_case_call(case, question.name), error, case.hint)
                results.append(CaseResult(case.name, _not_run_after(failure, case, cases)))
                break
            except Exception as error:  # the result could not be used (or a stale data file)
                where = msg.ERROR_UNUSABLE.format(error=f"{type(error).__name__}: {error}")
                failure = Failure(_case_call(case, question.name), "", "", where, case.hint)
            results.append(CaseResult(case.name, failure))
    seconds = time.perf_counter() - start
    passed = sum(r.ok for r in results)
    detail = msg.DETAIL_CASES.format(passed=passed, total=len(cases))
    status = PASSED if passed == len(cases) else FAILED
    failing = [r for r in results if not r.ok]
    return QuestionResult(question.id, status, detail, failing, seconds)
