"""The plain data crossing the sandbox's boundary: the limits going in, the results coming out."""

from __future__ import annotations

from dataclasses import dataclass, field

from grader.engine.sandbox.frames import FrameBudget


@dataclass(frozen=True)
class Limits:
    """Resource limits of one worker process."""

    memory_bytes: int = 2 * 1024**3
    nproc: int = 64
    fsize_bytes: int = 16 * 1024**2
    nofile: int = 256
    setup_seconds: float = 20.0  #: wall clock for imports and the student's definitions
    #: one frame (the largest a correct notebook sends is a 100,000-step trace, ~4 MB)
    max_frame_bytes: int = 8 * 1024**2
    #: all frames of one question together
    max_question_bytes: int = 48 * 1024**2
    max_output_bytes: int = 64 * 1024  #: of raw stdout/stderr kept (the rest is drained)
    tmpfs_bytes: int = 64 * 1024**2


@dataclass
class QuestionRun:
    """What came back for one question: the cases' outcomes and how the run ended."""

    qid: str
    cases: dict[int, dict] = field(default_factory=dict)
    ended: str = "done"  #: "done" | "timeout" | "crash" | "setup_timeout" | "setup_crash"
    detail: str = ""
    output: str = ""
    seconds: float = 0.0


@dataclass
class SessionResult:
    """All questions of one notebook, plus the notes of running its definitions."""

    questions: dict[str, QuestionRun]
    notes: list[dict] = field(default_factory=list)
    workers: int = 0
    #: what all its workers sent, against the share's budget (``frames.FrameBudget``)
    budget: FrameBudget = field(default_factory=FrameBudget)


class WorkerStartError(Exception):
    """A worker could not start (exec failure, missing interpreter, lost lock): a
    failure of the grader's, never of the student whose notebook it was to run."""
