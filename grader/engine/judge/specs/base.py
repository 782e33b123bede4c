"""The building blocks of a question spec: cases, plans, judges, expected values.

A :class:`Spec` is data: the question id (points and time limit come from
:mod:`assignments.questions`), a version, and a function that builds the
question's :class:`Case` list for a *variant* (variant 0 is what students are
graded on; other variants reseed the hidden cases and the random arguments, which
is how :mod:`grader.commands.calibrate` measures false-fail rates).  A case carries the
plan the worker runs (:mod:`grader.engine.worker`), how its expected value is obtained
(by default: run the reference through the same plan, in the grader's process)
and the judge that turns the student's outcome and the expectation into a
:class:`~grader.engine.judge.check.Verdict`.

Hidden cases draw their inputs from :func:`hidden_rng`, seeded from
:data:`HIDDEN_SALT` and the course's secret (:mod:`grader.engine.judge.secret`,
never in the repository or the bundle), so every course has its own.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import json
import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from assignments.questions import Question, get_question
from assignments.selfcheck import messages as selfcheck_messages
from grader.engine import worker
from grader.engine.judge import check, secret
from grader.engine.judge.codec import EnvArg, RngArg, decode, encode_arg
from grader.engine.judge.specs.callees import watching

#: Mixed into every hidden seed.  Changing it changes every hidden case.
HIDDEN_SALT = 0x5EED_2024_C0DE


def hidden_rng(qid: str, variant: int, stream: int = 0) -> np.random.Generator:
    """The generator of a question's hidden inputs (deterministic per variant)."""
    seq = np.random.SeedSequence(
        [HIDDEN_SALT, *secret.words(), zlib.crc32(qid.encode()), variant, stream]
    )
    return np.random.Generator(np.random.PCG64(seq))


def hidden_seed(qid: str, variant: int, stream: int = 0) -> int:
    """A seed for a random argument (``seed=...`` or an rng) of a hidden case."""
    return int(hidden_rng(qid, variant, 1000 + stream).integers(2**31))


# --------------------------------------------------------------------------- outcomes
@dataclass
class Outcome:
    """A case's result, decoded: the value (or the error) and any extra data."""

    ok: bool
    value: Any = None
    extra: dict = field(default_factory=dict)
    error: dict | None = None
    secs: float = 0.0

    @classmethod
    def from_frame(cls, frame: Any) -> Outcome:
        """Decode a worker frame; anything malformed is an error outcome."""
        if not isinstance(frame, dict):
            return cls(
                False, error={"type": "ProtocolError", "message": "malformed result", "where": ""}
            )
        error = frame.get("error")
        if error is not None and not isinstance(error, dict):
            error = {"type": "ProtocolError", "message": "malformed error", "where": ""}
        if error is not None:
            error = {
                k: (v[:1500] if isinstance(v, str) else v)
                for k, v in error.items()
                if k in ("type", "message", "where", "step")
            }
            if "step" in error and not isinstance(error["step"], int):
                error.pop("step")
        extra = frame.get("extra")
        secs = frame.get("secs")
        try:
            value = decode(frame.get("value"))
            extra = decode(extra) if isinstance(extra, dict) else {}
        except RecursionError:
            return cls(
                False,
                error={
                    "type": "ValueTooLarge",
                    "where": "",
                    "message": "the result is nested too deeply",
                },
            )
        return cls(
            ok=frame.get("ok") is True,
            value=value,
            extra=extra,
            error=error,
            secs=_seconds(secs),
        )


def _seconds(x: Any) -> float:
    """A duration the worker reported, if it is a sane one (else 0): it is only shown."""
    if isinstance(x, int | float) and not isinstance(x, bool) and 0 <= x <= 1e6:
        return float(x)
    return 0.0


def run_reference(fn: Callable, plan: dict) -> Outcome:
    """The reference through ``plan`` in this process, decoded like a student's result."""
    out = worker.run_plan(fn, plan)
    return Outcome.from_frame(json.loads(json.dumps(out)))


# --------------------------------------------------------------------------- plans
def call(*args: Any, times: int = 1, check_unchanged: bool = False, **kwargs: Any) -> dict:
    plan = {"kind": "call", "args": encode_arg(list(args)), "kwargs": encode_arg(kwargs)}
    if times != 1:
        plan["times"] = times
    if check_unchanged:
        plan["check_unchanged"] = True
    return plan


def repeat(n: int, *args: Any, times: int = 1, **kwargs: Any) -> dict:
    plan = {"kind": "repeat", "n": n, "args": encode_arg(list(args)), "kwargs": encode_arg(kwargs)}
    if times != 1:
        plan["times"] = times
    return plan


def sequence(state: list, steps: list[list], **kwargs: Any) -> dict:
    return {
        "kind": "sequence",
        "state": encode_arg(state),
        "steps": encode_arg(steps),
        "kwargs": encode_arg(kwargs),
    }


def variable(name: str) -> dict:
    return {"kind": "variable", "name": name}


__all__ = ["EnvArg", "RngArg"]


# --------------------------------------------------------------------------- cases
Judge = Callable[[Outcome, Any], check.Verdict]


@dataclass
class Case:
    """One graded input: a plan, how to get its expectation and how to judge it."""

    label: str  #: the input in words (shown for public cases)
    plan: dict
    judge: Judge
    public: bool = False
    weight: float = 1.0
    expect: Callable[[Callable], Any] | None = None  #: reference fn -> expectation
    #: a requirement of the whole question (reproducibility with one seed): passing
    #: it earns nothing by itself, failing it halves the question's points
    gate: bool = False
    hidden_label: str = ""  #: what kind of input a hidden case is, without values


def _input_key(plan: dict) -> str:
    """A plan's inputs, whatever it asks the worker to send back."""
    return json.dumps({k: v for k, v in plan.items() if k != "check_unchanged"}, sort_keys=True)


def without_known_inputs(cases: list[Case]) -> list[Case]:
    """Drop every hidden case whose input is also a public case's: its answer is one the
    student can know (the self-check shows it), so returning it blindly would earn
    the points that hidden cases are for.  (Hidden cases are also never the lecture's
    worked examples; tests/grader/test_stated_judged.py keeps both true.)"""
    public = {_input_key(c.plan) for c in cases if c.public}
    return [c for c in cases if c.public or _input_key(c.plan) not in public]


def gate_case(label: str, plan: dict, judge: Judge) -> Case:
    """A reproducibility requirement ("the same seed twice"): public, a gate of its
    question (see :attr:`Case.gate`), and where the reference's result depends on the
    seed, another seed must change the student's too (:mod:`.seeds`)."""
    from grader.engine.judge.specs import seeds

    plan = seeds.marked(plan)
    return Case(
        label,
        plan,
        seeds.must_matter(judge),
        public=True,
        gate=True,
        expect=lambda ref: seeds.matters(lambda p: run_reference(ref, p), plan),
    )


def value_judge(compare: Callable[[Any, Any], check.Verdict]) -> Judge:
    """Judge the returned value with ``compare(got, expected)`` (errors fail the case)."""

    def judge(outcome: Outcome, expected: Any) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        return compare(outcome.value, expected)

    return judge


#: how to leave an input alone, for the input at hand (a list of episodes is not a
#: dict, an array is copied with .copy()); the self-check's hints are the same text
HINT_COPY_DICT = selfcheck_messages.HINT_COPY_DICT
HINT_COPY_ARRAY = selfcheck_messages.HINT_COPY_ARRAY
HINT_COPY_EPISODES = selfcheck_messages.HINT_COPY_EPISODES
COPY_HINTS = {"episodes": HINT_COPY_EPISODES, "Q": HINT_COPY_ARRAY}


def unchanged_judge(
    compare: Callable[[Any, Any], check.Verdict],
    arg_names: list[str],
    must_not_mutate: tuple[int, ...],
) -> Judge:
    """Like :func:`value_judge`, and the case fails if a protected input changed.

    The contract promises callers that these functions leave their arguments
    alone; right values computed by overwriting the caller's data break it.
    """

    def judge(outcome: Outcome, expected: Any) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        v = compare(outcome.value, expected)
        mutated = outcome.extra.get("mutated") if isinstance(outcome.extra, dict) else None
        bad = [i for i in (mutated or []) if isinstance(i, int) and i in must_not_mutate]
        if bad:
            name = arg_names[bad[0]] if bad[0] < len(arg_names) else f"#{bad[0]}"
            m = check.fail(
                check.MSG_MUTATED.format(arg=name),
                check.REASON_MUTATED,
                hint=COPY_HINTS.get(name, HINT_COPY_DICT).format(name=name),
            )
            v.label, m.label = "result", "inputs"
            return check.combine([(0.0, v), (1.0, m)])
        return v

    return judge


#: marks a plan whose inputs come back to judge "in place" (not "leave them alone")
IN_PLACE = {"in_place": True}
MSG_NOT_IN_PLACE = (
    "the table passed in was not updated: the docstring asks for the update in place "
    "(Q[s, a] += ...), and callers rely on it"
)
REASON_NOT_IN_PLACE = "did not update its input in place"
HINT_IN_PLACE = "change Q itself (Q[s, a] += ...) instead of a copy, then return it"


def in_place_judge(compare: Callable[[Any, Any], check.Verdict]) -> Judge:
    """The returned value, and the first argument as the call left it, must both be the
    expected table: "in place; returns Q" (``call(..., check_unchanged=True)``)."""

    def judge(outcome: Outcome, expected: Any) -> check.Verdict:
        if not outcome.ok:
            return check.raised(outcome.error or {})
        v = compare(outcome.value, expected)
        after = outcome.extra.get("args_after") if isinstance(outcome.extra, dict) else None
        if isinstance(after, list) and after and compare(after[0], expected).passed:
            return v
        m = check.fail(MSG_NOT_IN_PLACE, REASON_NOT_IN_PLACE, hint=HINT_IN_PLACE)
        v.label, m.label = "result", "in place"
        return check.combine([(1.0, v), (1.0, m)])

    return judge


# --------------------------------------------------------------------------- specs
@dataclass
class Spec:
    """The hidden half of a question (the public half is :class:`Question`)."""

    qid: str
    build: Callable[[int], list[Case]]
    version: int = 1
    statistical: bool = False
    doc: str = ""  #: tolerances and measured false-fail rates, for the README
    _cases: dict[int, list[Case]] = field(default_factory=dict, repr=False)
    _expected: dict[int, list[Any]] = field(default_factory=dict, repr=False)

    @property
    def question(self) -> Question:
        return get_question(self.qid)

    def reference(self) -> Callable:
        """The reference function (``solutions.<topic>.<name>``)."""
        q = self.question
        return getattr(importlib.import_module(f"solutions.{q.topic}"), q.name)

    def cases(self, variant: int = 0) -> list[Case]:
        """The question's cases, without any hidden case whose input is a public one
        (:func:`without_known_inputs`), each watching the graded callees of the question
        (:mod:`.callees`)."""
        if variant not in self._cases:
            cases = without_known_inputs(self.build(variant))
            for case in cases:  # a graded callee's mistake is charged in its own question
                watching(self.qid, case)
            self._cases[variant] = cases
        return self._cases[variant]

    def expected(self, variant: int = 0) -> list[Any]:
        """Expectation of every case, from the reference (memoised; cached on disk)."""
        if variant in self._expected:
            return self._expected[variant]
        cases = self.cases(variant)
        path = _cache_path(self, variant, cases) if variant == 0 else None
        if path is not None and path.is_file():
            try:
                self._expected[variant] = [decode(v) for v in json.loads(path.read_text())]
                return self._expected[variant]
            except (OSError, ValueError):
                pass
        ref = self.reference() if self.question.kind == "function" else None
        values = []
        for case in cases:
            if case.expect is not None:
                values.append(case.expect(ref))
            else:
                out = run_reference(ref, case.plan)
                if not out.ok:
                    raise RuntimeError(
                        f"the reference fails {self.qid} / {case.label}: {out.error}"
                    )
                values.append(out.value)
        if path is not None:
            _write_cache(path, values)
        self._expected[variant] = values
        return values


def cache_dir() -> Path:
    """Where expected values are cached (never visible inside the sandbox)."""
    base = os.environ.get("RLGRADER_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "rlcourse-grader"
    )
    return Path(base)


def _cache_path(spec: Spec, variant: int, cases: list[Case]) -> Path | None:
    if os.environ.get("RLGRADER_NO_CACHE"):
        return None
    h = hashlib.sha256()
    q = spec.question
    h.update(f"{spec.qid}|{spec.version}|{variant}|{np.__version__}".encode())
    h.update(secret.fingerprint().encode())
    h.update(json.dumps([c.plan for c in cases], sort_keys=True).encode())
    if q.kind == "function":
        h.update(inspect.getsource(importlib.import_module(f"solutions.{q.topic}")).encode())
    src = inspect.getsourcefile(spec.build)
    if src:
        h.update(Path(src).read_bytes())
    return cache_dir() / f"{spec.qid}-{h.hexdigest()[:20]}.json"


def _write_cache(path: Path, values: list[Any]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps([worker.encode(v) for v in values]))
        os.replace(tmp, path)
    except (OSError, TypeError, ValueError, worker.ValueTooLarge):
        pass
