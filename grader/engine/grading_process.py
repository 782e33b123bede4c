"""What one grading process does: its sandbox, and one student graded, written, marked.

With ``--jobs 1`` that process is the grader itself; otherwise each process of
the pool (forked, so the module's globals are its own) keeps one
:class:`~grader.engine.sandbox.Sandbox` for every student it grades.  While it
grades a student, ``OUT/.grader-state/running/<student>`` holds its pid, so that
when a pool process dies the pipeline knows whom it was grading.  Everything in
:func:`grade_and_write` is under :mod:`grader.engine.guard`: a failure of ours
is that student's ``grader_error`` and a line in ``OUT/grader-errors.log``.
"""

from __future__ import annotations

import contextlib
import os
import signal
from pathlib import Path
from typing import Any

from grader.engine import canary, guard, kept, outdir, profile, report
from grader.engine.intake import Submission
from grader.engine.sandbox import Sandbox, WorkerStartError, set_slot
from grader.engine.student import grade_submission

PR_SET_PDEATHSIG = 1
MSG_PROCESS_DIED = (
    "the grader's process died while grading this submission ({how}); the same "
    "submission, graded once more on its own, took it down again"
)


# ----------------------------------------------------------------------- this process
_SANDBOX: Sandbox | None = None
_CONFIG: dict[str, Any] = {}


def init_process(counter, lock, config: dict[str, Any]) -> None:
    global _CONFIG
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides, and tells us by SIGTERM
    signal.signal(signal.SIGTERM, _stop_this_process)
    die_with_parent(config.get("parent"))
    with lock:
        counter.value += 1
        set_slot(counter.value)
    _CONFIG = config
    profile.restart()  # this process's share only: it goes back with each student


#: the key of a pool process's result holding its profile (``bench --profile``)
PROFILE_KEY = "_profile"


def grade_in_pool(sub: Submission, qids: list[str], key: str, out: str) -> dict[str, Any]:
    """:func:`grade_and_write` in a pool process: with the profile it counted meanwhile
    (under :data:`PROFILE_KEY`, when on), which the grader adds to its own."""
    got = grade_and_write(sub, qids, key, out)
    shipped = profile.take()
    if shipped is not None:
        got[PROFILE_KEY] = shipped
    return got


def die_with_parent(parent: int | None, signum: int = signal.SIGTERM) -> None:
    """Be sent ``signum`` when the grader dies, even by SIGKILL (``PR_SET_PDEATHSIG``):
    a pool process then stops its workers and removes its run folder as after an
    interrupt (:func:`_stop_this_process`), instead of living on with parent 1.  If
    the grader is already gone (``parent`` is no longer our parent), at once."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return
    if parent is not None and os.getppid() != parent:
        os.kill(os.getpid(), signum)


def _stop_this_process(signum: int, frame: object) -> None:
    """A pool process told to stop: kill its workers, remove its run folder, exit."""
    if _SANDBOX is not None:
        _SANDBOX.abort()
    os._exit(128 + signum)


def _sandbox() -> Sandbox:
    global _SANDBOX
    if _SANDBOX is None:
        _SANDBOX = Sandbox(hidden=_CONFIG["hidden"], level=_CONFIG["level"])
        from multiprocessing import util

        util.Finalize(None, _SANDBOX.close, exitpriority=10)
    return _SANDBOX


def close_sandbox() -> None:
    global _SANDBOX
    if _SANDBOX is not None:
        _SANDBOX.close()
    _SANDBOX = None


def grade_and_write(sub: Submission, qids: list[str], key: str, out: str) -> dict[str, Any]:
    """One student, graded and written; whatever fails in here is ours and this
    student's ``grader_error`` only (logged), never the class's run.  A marker names
    the process grading them while it does (see :meth:`_Run._grade_parallel`)."""
    marker = outdir.running_marker(out, sub.student)
    with contextlib.suppress(OSError):
        marker.write_text(str(os.getpid()))
    try:
        return _grade_guarded(sub, qids, key, out)
    finally:
        with contextlib.suppress(OSError):
            marker.unlink()


def _grade_guarded(sub: Submission, qids: list[str], key: str, out: str) -> dict[str, Any]:
    why = ""
    try:
        for _attempt in range(2):  # a worker that cannot start: once more, in a fresh sandbox
            try:
                grade = grade_submission(sub, qids, _sandbox(), key, out)
                break
            except WorkerStartError as exc:
                why = str(exc)
                close_sandbox()
        else:
            grade = canary.grader_error_grade(sub, qids, key, why)
            grade.isolation = _CONFIG["level"]
            return grade.to_dict()  # no feedback, no state: the next run grades them again
        grade.isolation = _CONFIG["level"]
        with guard.cpu_budget(), profile.stage("reports"):
            report.write_feedback(Path(out), grade)
        kept.write_kept(out, sub)  # for the similarity report; costs no grade
    except guard.GUARDED as exc:  # ours, whatever it is: this student only
        close_sandbox()  # whatever state it was left in: the next student gets a fresh one
        guard.log_failure(out, sub.student, sub.source, "the submission", exc)
        grade = canary.grader_error_grade(sub, qids, key, guard.describe(exc, "the submission"))
        grade.isolation = _CONFIG.get("level", "")
        return grade.to_dict()
    if not grade.grader_error:  # a notebook we failed on is graded again next run
        try:
            outdir.write_state(outdir.grade_state(out, grade.student), grade.to_dict())
        except OSError as exc:  # graded all the same; only not skipped by the next run
            guard.log_failure(out, sub.student, sub.source, "its saved state", exc)
    return grade.to_dict()


# ----------------------------------------------------------------------- after a death
def died_running(markers: Path, exits: dict[int, int | None]) -> dict[str, str]:
    """Students whose pool process died on its own, by their running markers; the
    processes the pool then stopped itself (exit 143, SIGTERM) are not blamed."""
    stopped = {128 + signal.SIGTERM, -signal.SIGTERM, None}
    dead = {pid: code for pid, code in exits.items() if code not in stopped}
    found = {}
    for m in markers.iterdir() if markers.is_dir() else ():
        with contextlib.suppress(OSError, ValueError):
            text = m.read_text()[:20] if m.is_file() and not m.is_symlink() else ""
            pid = int(text)
            if pid in dead or not dead:  # no process identified: everyone it was running
                code = dead.get(pid)
                how = (
                    "cause unknown"
                    if code is None
                    else f"killed by signal {-code}"
                    if code < 0
                    else f"exit status {code}"
                )
                found[m.name] = how
    return found


def init_config(config: dict[str, Any], sandbox: Sandbox) -> None:
    global _CONFIG, _SANDBOX
    _CONFIG, _SANDBOX = config, sandbox


def reset_config() -> None:
    global _CONFIG, _SANDBOX
    _CONFIG, _SANDBOX = {}, None
