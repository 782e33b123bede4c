"""One student's data can stop only that student's grading, and never as their fault.

Everything the grader does with a submission in its own process (intake's
matching, extraction, the sandbox's bookkeeping, judging, the report) is code of
ours running on data of theirs.  Each stage bounds its own work; this module is
the last line behind those bounds:

* :func:`stage_of` names the stage an exception came from, from the engine
  module it was raised in (``grader.engine.judge...`` is the judge);
* :func:`cpu_budget` stops the grader's own work on one student after
  :data:`CPU_SECONDS` of its CPU time (the workers' time is theirs, limited by
  the sandbox), raising :class:`BudgetExceeded`;
* :func:`describe` turns either into one bounded line for the student's
  ``grader_error`` (it names the stage and says it is ours);
* :func:`log_failure` appends what it takes to reproduce it (student, source,
  stage, the traceback and the command) to ``OUT/grader-errors.log``.

The pipeline applies them per notebook (a failure costs that notebook's
questions a grade, which the next run retries) and per student (the report).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

#: the grader's own CPU seconds for one student (a correct one takes about 2)
CPU_SECONDS = float(os.environ.get("RLGRADER_GRADER_CPU_SECONDS", "120"))
LOG_NAME = "grader-errors.log"
#: engine modules -> stage names, most specific first
STAGES = (
    ("grader.engine.intake", "intake"),
    ("grader.engine.extract", "extract"),
    ("grader.engine.cells", "extract"),
    ("grader.engine.needs", "extract"),
    ("grader.engine.sandbox", "sandbox"),
    ("grader.engine.judge", "judge"),
    ("grader.engine.report", "report"),
    ("grader.engine.notebook", "notebook"),
    ("grader.engine.pipeline", "pipeline"),
)
MSG_STAGE = "the grader's {stage} stage failed on {what} ({type}: {message})"
MSG_BUDGET = (
    "the grader's own work on this submission took more than {seconds:g} s of CPU time "
    "(in its {stage} stage)"
)
MSG_REPRODUCE = (
    "reproduce: python -m grader grade SUBMISSIONS --out {out} --student {student} --force"
)
#: a message's characters kept in the one-line description
MAX_MESSAGE = 300


class BudgetExceeded(BaseException):
    """The grader spent more than a budget of its CPU time (``budget``: which one).

    Not an :class:`Exception`: the judge's own ``except Exception`` (a value no
    comparator foresaw fails its case) must never take a budget running out for a
    failing case; only the budget's owners catch it (:data:`GUARDED`)."""

    def __init__(self, seconds: float, budget: Budget | None = None):
        super().__init__(f"more than {seconds:g} s of the grader's CPU time")
        self.seconds, self.budget = seconds, budget


#: what a guard catches: any failure of ours, and a budget of ours running out
GUARDED = (Exception, BudgetExceeded)


@dataclass(eq=False)
class Budget:
    """One :func:`cpu_budget` in force: its seconds and the process CPU time it ends at."""

    seconds: float
    ends_at: float


#: the budgets in force in this process, outermost first (they nest: a question's
#: judging inside its notebook's), all kept by the one ITIMER_PROF
_ACTIVE: list[Budget] = []


def stage_of(exc: BaseException) -> str:
    """The engine stage whose code raised ``exc`` (the innermost engine frame)."""
    stage = "pipeline"
    tb = exc.__traceback__
    while tb is not None:
        module = tb.tb_frame.f_globals.get("__name__", "")
        for prefix, name in STAGES:
            if module == prefix or module.startswith(prefix + "."):
                stage = name
                break
        tb = tb.tb_next
    return stage


def _safe(text: object, limit: int = MAX_MESSAGE) -> str:
    """``text`` as one printable line of at most ``limit`` characters, whatever it holds."""
    try:
        s = str(text)
    except Exception:  # noqa: BLE001 -- a str() that raises is data we cannot trust
        s = "(unprintable)"
    s = s.encode("utf-8", "backslashreplace").decode("utf-8")
    s = " ".join(s.split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def describe(exc: BaseException, what: str) -> str:
    """One bounded line for a student's ``grader_error``: which stage, on what, why."""
    stage = stage_of(exc)
    if isinstance(exc, BudgetExceeded):
        return MSG_BUDGET.format(seconds=exc.seconds, stage=stage)
    return MSG_STAGE.format(
        stage=stage, what=what, type=type(exc).__name__, message=_safe(exc) or "no message"
    )


def log_failure(out: str | os.PathLike, student: str, source: str, what: str, exc) -> Path:
    """Append the failure, its traceback and the command that reproduces it to
    ``OUT/grader-errors.log`` (0600, one write per record, so that parallel
    processes do not interleave); returns the log's path."""
    path = Path(out) / LOG_NAME
    lines = traceback.format_exception(type(exc), exc, exc.__traceback__)
    text = "".join(lines)
    if len(text) > 20_000:  # the innermost frames are the ones that say why
        text = "... (earlier frames cut)\n" + text[-20_000:]
    record = (
        f"=== {time.strftime('%Y-%m-%d %H:%M:%S')} student {_safe(student)} "
        f"(from {_safe(source)}), {_safe(what)}, stage {stage_of(exc)}\n"
        f"{MSG_REPRODUCE.format(out=out, student=_safe(student))}\n{text}\n"
    )
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        try:
            os.write(fd, record.encode("utf-8", "backslashreplace"))
        finally:
            os.close(fd)
    return path


@contextlib.contextmanager
def cpu_budget(seconds: float | None = None) -> Iterator[Budget | None]:
    """Raise :class:`BudgetExceeded` inside the block once this process has spent
    ``seconds`` (default :data:`CPU_SECONDS`) of CPU time in it (``ITIMER_PROF``;
    main thread only, elsewhere a no-op yielding ``None``).  Budgets nest: the one
    that runs out first raises, carrying itself as ``budget`` (so a handler of an
    inner budget lets an outer one's pass); the timer and the previous handler
    come back afterwards."""
    seconds = CPU_SECONDS if seconds is None else seconds
    if threading.current_thread() is not threading.main_thread() or seconds <= 0:
        yield None
        return
    budget = Budget(seconds, time.process_time() + seconds)
    previous = signal.signal(signal.SIGPROF, _expired) if not _ACTIVE else None
    _ACTIVE.append(budget)
    _arm()
    try:
        yield budget
    finally:
        _ACTIVE.remove(budget)
        if _ACTIVE:
            _arm()
        else:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, signal.SIG_DFL if previous is None else previous)


def _arm() -> None:
    """The timer set for the budget in force that ends first."""
    left = min(b.ends_at for b in _ACTIVE) - time.process_time()
    signal.setitimer(signal.ITIMER_PROF, max(left, 1e-3))


def _expired(signum: int, frame: object) -> None:
    now = time.process_time()
    due = [b for b in _ACTIVE if b.ends_at <= now + 0.01]
    if not due:  # the timer's granularity: not yet
        _arm()
        return
    raise BudgetExceeded(due[0].seconds, due[0])
