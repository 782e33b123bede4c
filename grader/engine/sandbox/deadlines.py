"""One worker session under its deadlines: the grader's side of a running worker.

Guards the class's time: the definitions get ``setup_seconds``, then each question
its own time limit counted from the end of the previous one (CPU time of the
worker's cgroup where it has one, else wall clock: :class:`Phase`); a
worker that overruns, crashes or breaks the frame stream is stopped
(its whole process tree is killed) and the cases that came back before
still count.  Frames are accepted only in protocol order (``ready``, then per
question its ``case`` frames and ``qdone``); anything else is ignored.
"""

from __future__ import annotations

import contextlib
import os
import select
import subprocess
import time
from collections.abc import Callable
from typing import Any

from grader.engine import profile
from grader.engine.sandbox.cgroups import WALL_FACTOR, WorkerGroup
from grader.engine.sandbox.frames import FrameError, split_frames
from grader.engine.sandbox.processes import exit_detail
from grader.engine.sandbox.records import Limits, QuestionRun, SessionResult, WorkerStartError

#: how long a worker may take to start (before any student code runs)
START_SECONDS = 30.0
MSG_NO_START = (
    "the worker did not start ({detail}); this is the grader's failure, not the student's"
)

MSG_FLOOD = (
    "the worker sent more than {mb} MB of results for one question: the code wrote into "
    "a file descriptor it did not open, or returned something enormous"
)
#: the fields of a note on running the definitions, and how many characters each keeps
NOTE_FIELDS = {"type": 60, "message": 300, "where": 600, "stderr": 2000}
MAX_NOTES = 50


def clean_notes(notes: Any) -> list[dict]:
    """The notes of a "ready" frame, typed and capped (the worker's text is the
    student's own and could be anything): at most :data:`MAX_NOTES` dicts, each with
    an int or None ``cell`` and ``lineno`` and the string fields of :data:`NOTE_FIELDS`."""
    out: list[dict] = []
    for note in notes[:MAX_NOTES] if isinstance(notes, list) else []:
        if not isinstance(note, dict):
            continue
        clean: dict[str, Any] = {}
        for key in ("cell", "lineno"):
            value = note.get(key)
            clean[key] = value if type(value) is int and 0 <= value < 10**6 else None
        for key, cap in NOTE_FIELDS.items():
            value = note.get(key)
            clean[key] = value[:cap] if isinstance(value, str) else ""
        out.append(clean)
    return out


class Phase:
    """The deadline of the current phase (the definitions, then each question).

    With the worker in its own cgroup the limit is the tree's CPU time (a neighbour's
    load cannot use it up) under a wall-clock ceiling of ``WALL_FACTOR`` times the
    limit (a worker that sleeps or blocks still ends); without one, the wall clock.
    """

    def __init__(self, group: WorkerGroup | None):
        self.group = group
        self.limit, self.wall0, self.cpu0 = 0.0, 0.0, 0.0

    def begin(self, limit: float) -> None:
        self.limit, self.wall0 = limit, time.monotonic()
        self.cpu0 = self.group.cpu_seconds() if self.group is not None else 0.0

    def expired(self) -> bool:
        wall = time.monotonic() - self.wall0
        if self.group is None:
            return wall >= self.limit
        if wall >= self.limit * WALL_FACTOR:
            return True
        return self.group.cpu_seconds() - self.cpu0 >= self.limit

    def wait(self) -> float:
        """How long ``select`` may wait before the deadline is looked at again."""
        left = self.limit - (time.monotonic() - self.wall0)
        return max(0.0, min(left, 1.0)) if self.group is None else 0.1


def run_session(
    start: Callable[[dict[str, Any]], tuple[subprocess.Popen, int, str]],
    stop: Callable[[subprocess.Popen, int, str], None],
    limits: Limits,
    statements: list[dict],
    questions: list[dict],
    time_limits: dict[str, float],
    seed: int,
    result: SessionResult,
) -> str:
    """One worker for ``questions``: deadlines per phase, frames into ``result``.

    ``start(request)`` launches the worker (its process, the read end of its result
    pipe, its working directory); ``stop(proc, fd, cwd)`` kills its whole tree.

    Returns how it ended: ``done``, ``timeout``, ``crash``, ``setup_timeout`` or
    ``setup_crash``; the question that was running when it did not end well is
    recorded with what came back before.
    """
    budget = limits.setup_seconds + sum(time_limits[q["qid"]] for q in questions)
    lim = limits
    rlimits = {
        "cpu": int(budget) + 5,
        "memory": lim.memory_bytes,
        "nproc": lim.nproc,
        "fsize": lim.fsize_bytes,
        "nofile": lim.nofile,
        "core": 0,
    }
    request = {
        "statements": statements,
        "questions": questions,
        "seed": seed,
        "rlimits": rlimits,
    }
    proc, read_fd, cwd = start(request)
    phase = Phase(getattr(proc, "cgroup", None))
    # the worker's own start-up (interpreter, numpy) is not the student's time:
    # the definitions' setup_seconds count from its "started" frame
    phase.begin(START_SECONDS)
    buf = bytearray()
    current: QuestionRun | None = None
    charged = result.budget.mark()  #: the budget when the current question began
    order = [q["qid"] for q in questions]
    n_cases = {q["qid"]: len(q["cases"]) for q in questions}
    received = 0  #: bytes of the current phase
    phase_start = time.monotonic()
    ready = started = False
    outcome = "done"
    try:
        while True:
            if phase.expired():
                outcome = "timeout" if ready else "setup_timeout"
                break
            r, _, _ = select.select([read_fd], [], [], phase.wait())
            if not r:
                continue
            chunk = os.read(read_fd, 1 << 20)
            if not chunk:
                outcome = "crash" if ready else "setup_crash"
                break
            buf += chunk
            received += len(chunk)
            broken: FrameError | None = None
            if received > lim.max_question_bytes:
                broken = FrameError(MSG_FLOOD.format(mb=lim.max_question_bytes // 2**20), [])
            try:
                frames = [] if broken else split_frames(buf, lim.max_frame_bytes, result.budget)
            except FrameError as exc:
                frames, broken = exc.frames, exc
            finished = False
            for frame in frames:
                kind = frame.get("t") if isinstance(frame, dict) else None
                now = time.monotonic()
                if kind == "started" and not started:
                    started = True
                    profile.worker_cpu(proc, "worker start")
                    phase.begin(lim.setup_seconds)
                elif kind == "ready" and not ready:
                    ready = True
                    profile.worker_cpu(proc, "definitions")
                    result.notes = clean_notes(frame.get("notes"))
                    phase_start = now
                    phase.begin(time_limits[order[0]])
                    received = 0
                    current = QuestionRun(order[0])
                    charged = result.budget.mark()
                elif kind == "case" and current is not None and frame.get("q") == current.qid:
                    i = frame.get("i")
                    if type(i) is int and 0 <= i < n_cases[current.qid] and i not in current.cases:
                        current.cases[i] = frame
                elif kind == "qdone" and current is not None and frame.get("q") == current.qid:
                    out = frame.get("output")
                    current.output = out[:4000] if isinstance(out, str) else ""
                    current.seconds = round(now - phase_start, 3)
                    profile.worker_cpu(proc, "student calls", current.qid)
                    result.questions[current.qid] = current
                    remaining = [q for q in order if q not in result.questions]
                    if not remaining:
                        finished = True
                        break
                    current = QuestionRun(remaining[0])
                    charged = result.budget.mark()
                    phase_start = now
                    phase.begin(time_limits[remaining[0]])
                    received = 0
            if broken is not None and not finished:
                outcome = "crash" if ready else "setup_crash"
                if current is not None:
                    current.detail = str(broken)
                    if result.budget.exceeded:  # this question ran the budget out
                        current.cases.clear()
                        result.budget.refund(charged)
                break
            if finished:
                break
    finally:
        if current is not None and outcome in ("timeout", "crash"):
            profile.worker_cpu(proc, "student calls", current.qid)
        if outcome in ("crash", "setup_crash"):
            # let it finish dying so that its exit status says why
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=2)
        stop(proc, read_fd, cwd)
    if outcome in ("timeout", "crash") and current is not None:
        current.ended = outcome
        current.seconds = round(time.monotonic() - phase_start, 3)
        if outcome == "timeout":
            current.detail = f"did not finish within {time_limits[current.qid]:g} s"
        elif not current.detail:
            current.detail = exit_detail(proc.returncode, proc.drains[1].text())  # type: ignore[attr-defined]
        result.questions[current.qid] = current
    elif outcome in ("setup_timeout", "setup_crash") and not started:
        stderr = proc.drains[1].text()  # type: ignore[attr-defined]
        detail = exit_detail(proc.returncode, stderr) if outcome == "setup_crash" else "no frame"
        tail = stderr.strip().splitlines()[-1:]
        raise WorkerStartError(MSG_NO_START.format(detail=": ".join([detail, *tail])))
    elif outcome in ("setup_timeout", "setup_crash"):
        stderr = proc.drains[1].text()  # type: ignore[attr-defined]
        message = (
            f"running the notebook's definitions took longer than {lim.setup_seconds:g} s"
            if outcome == "setup_timeout"
            else exit_detail(proc.returncode, stderr)
        )
        result.notes = [
            *result.notes,
            {
                "cell": None,
                "type": outcome,
                "message": message,
                "where": "",
                "stderr": stderr[-2000:],
            },
        ]
    return outcome
