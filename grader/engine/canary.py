"""Before grading: does the sandbox work at this level?  Our failure, said as ours.

:func:`run_canary` starts one worker at the sandbox's level, runs a trivial plan
(``def canary(): return 41 + 1``) and checks the frame that comes back; if it
cannot, the run stops (:class:`grader.errors.CanaryError`, exit 2) before any
student is graded, saying which level failed, why, and how to choose another.
:func:`level_report` says for every level whether this machine offers it and, if
not, why (``python -m grader doctor`` prints it).
"""

from __future__ import annotations

import ast
import glob
import os
import re
import shutil

from assignments.questions import get_question
from grader.engine.intake import Submission
from grader.engine.judge.score import empty
from grader.engine.results import GRADER_ERROR, MSG_GRADER_ERROR, QuestionGrade, StudentGrade
from grader.engine.sandbox import LEVELS, NAMESPACE, PROCESS, UID, Sandbox, WorkerStartError
from grader.engine.sandbox.interpreter import blocked_for_others, worker_python
from grader.errors import (
    CanaryError,
    IsolationFallbackError,
    ReadableGraderFilesError,
    ReadableSubmissionsError,
)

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
    """Raise :class:`CanaryError` unless a trivial plan runs at ``sandbox.level``, and
    :class:`ReadableGraderFilesError` if, at the ``uid`` level, the sandbox uid could
    read what the grader keeps from students (:func:`refuse_readable_grader_files`)."""
    why = canary_failure(sandbox)
    if why is not None:
        others = " or ".join(f"'{lv}'" for lv in LEVELS if lv != sandbox.level)
        raise CanaryError(MSG_CANARY.format(level=sandbox.level, why=why, others=others))
    refuse_readable_grader_files(sandbox)


MSG_READABLE_GRADER = (
    "at the uid level a student's code runs as another user on this machine, and "
    "{path} ({what}) can be read by every user: a student's code could read it and run "
    "or copy the reference. Make it root-only (chmod -R go-rwx {top}; the Gradescope "
    "setup.sh does) or grade at the namespace level (--isolation namespace)"
)
#: files looked at per folder at most (a readable one is found among the first)
MAX_FILES_LOOKED_AT = 5000


def _editable_roots(folders: list[str]) -> list[str]:
    """The folders an editable install maps packages to (its ``__editable__`` import
    finder's ``MAPPING``, the paths its ``.pth`` files add), found in ``folders``, which
    the sandbox uid reads: a worker can import or open what they name."""
    out: list[str] = []
    for folder in folders:
        for path in glob.glob(os.path.join(glob.escape(folder), "__editable__*")):
            try:
                text = open(path, encoding="utf-8", errors="replace").read(200_000)  # noqa: SIM115
            except OSError:
                continue
            found = re.search(r"^MAPPING\b[^=]*=\s*(\{.*?\})\s*$", text, re.M)
            with_mapping: object = {}
            if found:
                try:
                    with_mapping = ast.literal_eval(found.group(1))
                except (ValueError, SyntaxError):
                    with_mapping = {}
            if isinstance(with_mapping, dict):
                out += [v for v in with_mapping.values() if isinstance(v, str)]
            if path.endswith(".pth"):
                out += [line.strip() for line in text.splitlines() if line.startswith("/")]
    return out


def readable_grader_files(sandbox: Sandbox) -> list[tuple[str, str, str]]:
    """What the grader keeps from students that every user can read: ``(file, what,
    top folder)`` for the first readable file of the reference and the grader (where
    they are imported from, and where any editable install maps them), the cache of
    expected values and the course secret."""
    from grader.engine.judge import secret
    from grader.engine.judge.specs.base import cache_dir
    from grader.engine.sandbox.jail import _package_dirs

    tops = [(d, "the reference or the grader") for d in _package_dirs("solutions", "grader")]
    for root in _editable_roots(sandbox.sys_path_for(UID)[1:]):
        for name in ("solutions", "grader"):
            for cand in (root, os.path.join(root, name)):
                if os.path.basename(cand) == name and os.path.isdir(cand):
                    tops.append((os.path.realpath(cand), "mapped by an editable install"))
    tops.append((str(cache_dir()), "the cache of expected values"))
    if not os.environ.get(secret.ENV_SECRET):
        tops.append((str(secret.secret_path()), "the course secret"))
    found, seen = [], set()
    for top, what in tops:
        if top in seen or not os.path.exists(top):
            continue
        seen.add(top)
        files = [top] if os.path.isfile(top) else []
        for folder, _, names in os.walk(top) if not files else ():
            files += [os.path.join(folder, n) for n in names]
            if len(files) >= MAX_FILES_LOOKED_AT:
                break
        for path in files:
            try:
                readable = blocked_for_others(path, "r") is None
            except OSError:
                continue
            if readable:
                found.append((path, what, top))
                break
    return found


def refuse_readable_grader_files(sandbox: Sandbox) -> None:
    """At the ``uid`` level, stop before anyone is graded if the sandbox uid could read
    the reference, the grader, the cache or the secret (the namespace level never
    shows them to a worker)."""
    if sandbox.level != UID:
        return
    found = readable_grader_files(sandbox)
    if found:
        path, what, top = found[0]
        raise ReadableGraderFilesError(MSG_READABLE_GRADER.format(path=path, what=what, top=top))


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
