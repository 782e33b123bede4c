"""Before grading: does the sandbox work at this level?  Our failure, said as ours.

:func:`run_canary` starts one worker at the sandbox's level, runs a trivial plan
(``def canary(): return 41 + 1``) and checks the frame that comes back; if it
cannot, the run stops (:class:`grader.errors.CanaryError`, exit 2) before any
student is graded, saying which level failed, why, and how to choose another.
:func:`level_report` says for every level whether this machine offers it and, if
not, why (``python -m grader doctor`` prints it).
"""

from __future__ import annotations

import os
import shutil

from assignments.questions import get_question
from grader.engine.intake import Submission
from grader.engine.judge.score import empty
from grader.engine.results import GRADER_ERROR, MSG_GRADER_ERROR, QuestionGrade, StudentGrade
from grader.engine.sandbox import LEVELS, NAMESPACE, PROCESS, UID, Sandbox, WorkerStartError
from grader.engine.sandbox.interpreter import blocked_for_others, worker_python
from grader.errors import CanaryError, IsolationFallbackError, ReadableSubmissionsError

MSG_CANARY = (
    "the sandbox does not work at the {level!r} isolation level: {why}. Nothing was "
    "graded. `python -m grader doctor` shows what this machine offers; choose another "
    "level with --isolation {others}."
)
MSG_FALLBACK = (
    "only the 'process' isolation level works on this machine ({why}); it keeps "
    "honest mistakes apart but does not stop a cheat. Pass --isolation process to "
    "grade at that level anyway, or run as root where namespaces or setpriv exist."
)
CANARY_SOURCE = "def canary():\n    return 41 + 1\n"
CANARY_PLAN = {
    "qid": "canary.canary",
    "kind": "function",
    "name": "canary",
    "cases": [{"kind": "call", "args": [], "kwargs": {}}],
}


def uid_obstacle(sandbox: Sandbox) -> str | None:
    """At the ``uid`` level: the interpreter or a library folder the uid cannot reach."""
    if sandbox.level != UID:
        return None
    python = worker_python(UID)
    why = blocked_for_others(python, "x")
    for path in [] if why else [p for p in sandbox.sys_path_for(UID)[1:] if os.path.exists(p)]:
        why = why or blocked_for_others(path, "r")
    return why


def canary_failure(sandbox: Sandbox) -> str | None:
    """Why a trivial plan does not come back from a worker at ``sandbox.level`` (None: it does)."""
    try:
        obstacle = uid_obstacle(sandbox)
    except WorkerStartError as exc:
        return str(exc)
    if obstacle:
        return obstacle
    statements = [{"cell": 1, "lineno": 1, "source": CANARY_SOURCE, "names": ["canary"]}]
    try:
        result = sandbox.run(statements, [CANARY_PLAN], {"canary.canary": 30.0})
    except WorkerStartError as exc:
        return str(exc)
    except OSError as exc:
        return f"the worker could not be started: {exc}"
    run = result.questions.get("canary.canary")
    if run is None:
        return "the worker sent nothing back"
    if run.ended != "done":
        return f"the worker ended with {run.ended}: {run.detail}"
    frame = run.cases.get(0) or {}
    if not frame.get("ok") or frame.get("value") != 42:
        return f"the trivial plan came back wrong: {str(frame)[:200]}"
    return None


def run_canary(sandbox: Sandbox) -> None:
    """Raise :class:`CanaryError` unless a trivial plan runs at ``sandbox.level``."""
    why = canary_failure(sandbox)
    if why is not None:
        others = " or ".join(f"'{lv}'" for lv in LEVELS if lv != sandbox.level)
        raise CanaryError(MSG_CANARY.format(level=sandbox.level, why=why, others=others))


def unavailable(level: str) -> str | None:
    """Why ``level`` cannot be used on this machine, judged without starting anything."""
    if level == PROCESS:
        return None
    if os.geteuid() != 0:
        return f"needs root (the grader runs as uid {os.geteuid()})"
    if not shutil.which("setpriv"):
        return "setpriv is not installed"
    if level == NAMESPACE and not shutil.which("unshare"):
        return "unshare is not installed"
    return None


def level_report(sandbox: Sandbox) -> dict[str, str | None]:
    """Every level: None if a worker starts there and runs the canary, else why not."""
    out: dict[str, str | None] = {}
    original = sandbox.level
    try:
        for level in LEVELS:
            why = unavailable(level)
            if why is None:
                sandbox.level = level
                try:
                    why = canary_failure(sandbox)
                except Exception as exc:  # noqa: BLE001 -- any failure is a reason
                    why = f"{type(exc).__name__}: {exc}"
            out[level] = why
    finally:
        sandbox.level = original
    return out


def refuse_silent_fallback(sandbox: Sandbox, requested: str | None) -> None:
    """A detected ``process`` level needs to be asked for (``--isolation process``)."""
    if sandbox.level != PROCESS or requested == PROCESS:
        return
    if os.environ.get("RLGRADER_ISOLATION") == PROCESS:
        return
    reasons = level_report(sandbox)
    why = "; ".join(f"{lv}: {r}" for lv, r in reasons.items() if lv != PROCESS and r)
    raise IsolationFallbackError(MSG_FALLBACK.format(why=why or "no stronger level started"))


MSG_READABLE_SUBMISSIONS = (
    "at the uid level a student's code runs as another user on this machine, and "
    "{path} can be listed by every user: a student could read a classmate's "
    "notebooks. Make it private (chmod -R go-rwx {path}) or grade at the namespace "
    "level (--isolation namespace)"
)


def refuse_readable_submissions(sandbox: Sandbox, submissions: str | os.PathLike) -> None:
    """At the ``uid`` level, stop before anyone is graded if another user could list
    the submissions folder (the namespace level never shows it to a worker at all)."""
    if sandbox.level != UID:
        return
    path = os.path.realpath(submissions)
    if blocked_for_others(path, "r") is None:
        raise ReadableSubmissionsError(MSG_READABLE_SUBMISSIONS.format(path=path))


def grader_error_questions(qids: list[str], why: str) -> dict[str, QuestionGrade]:
    """``qids`` as ``grader_error`` with ``why``: zero points, nothing charged."""
    return {
        qid: empty(get_question(qid), GRADER_ERROR, MSG_GRADER_ERROR.format(detail=why))
        for qid in qids
    }


def grader_error_grade(sub: Submission, qids: list[str], key: str, why: str) -> StudentGrade:
    """A student the grader failed on: every question ``grader_error``, nothing charged."""
    return StudentGrade(
        sub.student, key, grader_error_questions(qids, why), {}, [f"grader error: {why}"]
    )
