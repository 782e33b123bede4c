"""The grades as data: what the judge produces and the report renders.

One case (:class:`CaseGrade`), one question (:class:`QuestionGrade`), one notebook
(:class:`NotebookGrade`), one student (:class:`StudentGrade`) and the class
(:class:`Gradebook`).  Plain dataclasses with ``to_dict``/``from_dict``, so a
grade crosses process boundaries and the resume state as JSON, never as a pickle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

GRADER_VERSION = "1.0"
STATUSES = (
    "passed",
    "partial",
    "failed",
    "not_attempted",
    "error",
    "timeout",
    "not_gradable",
    "grader_error",
)
#: a failure of the grader's own (a worker that could not start): never the student's
GRADER_ERROR = "grader_error"
MSG_GRADER_ERROR = (
    "not graded: the grader failed ({detail}); this is not your mistake and costs "
    "you nothing: the teacher will grade this again"
)


@dataclass
class CaseGrade:
    label: str
    public: bool
    weight: float
    score: float
    message: str  #: full detail for public cases, the one-line reason for hidden ones
    detail: str = ""  #: the full message, for the teacher only (hidden cases)
    hint: str = ""
    expected: str = ""
    got: str = ""
    parts: list[dict] = field(default_factory=list)
    plot: dict | None = None
    raised: bool = False
    gate: bool = False
    input: str = ""  #: the call of a public case, as the feedback shows it

    @property
    def passed(self) -> bool:
        return self.score >= 1.0 - 1e-12


@dataclass
class QuestionGrade:
    qid: str
    points: float
    max_points: float
    status: str
    message: str
    cases: list[CaseGrade] = field(default_factory=list)
    output: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> QuestionGrade:
        cases = [CaseGrade(**c) for c in d.get("cases", [])]
        return cls(**{**d, "cases": cases})


@dataclass
class NotebookGrade:
    topic: str
    file: str | None
    questions: dict[str, QuestionGrade]
    notes: list[str] = field(default_factory=list)


@dataclass
class StudentGrade:
    student: str
    key: str
    questions: dict[str, QuestionGrade]
    notebooks: dict[str, str | None] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    display_name: str = ""  #: the name as the LMS (or the folder) wrote it
    lms_id: str = ""  #: the LMS's user id, where the download carries one
    late: bool | None = None  #: the LMS's late marker, where it has one
    source: str = ""  #: what in SUBMISSIONS this student's files came from
    submitted_at: float | None = None  #: when it was handed in (epoch seconds)
    submitted_from: str = ""  #: lms | files
    penalty: float = 0.0  #: the late policy's deduction (applied after grading, not saved)
    isolation: str = ""  #: the sandbox level this student's code ran at

    @property
    def grader_error(self) -> bool:
        """True if the grader failed on this student (nothing in it counts against them)."""
        return any(q.status == GRADER_ERROR for q in self.questions.values())

    @property
    def final(self) -> float:
        """The total after the late penalty."""
        return round(max(0.0, self.total - self.penalty), 4)

    @property
    def total(self) -> float:
        return round(sum(q.points for q in self.questions.values()), 4)

    @property
    def max_total(self) -> float:
        return round(sum(q.max_points for q in self.questions.values()), 4)

    def to_dict(self) -> dict[str, Any]:
        return {
            "student": self.student,
            "key": self.key,
            "notebooks": self.notebooks,
            "notes": self.notes,
            "seconds": self.seconds,
            "isolation": self.isolation,
            "display_name": self.display_name,
            "lms_id": self.lms_id,
            "late": self.late,
            "source": self.source,
            "submitted_at": self.submitted_at,
            "submitted_from": self.submitted_from,
            "questions": {k: v.to_dict() for k, v in self.questions.items()},
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StudentGrade:
        return cls(
            d["student"],
            d["key"],
            {k: QuestionGrade.from_dict(v) for k, v in d["questions"].items()},
            d.get("notebooks", {}),
            d.get("notes", []),
            d.get("seconds", 0.0),
            d.get("display_name", ""),
            d.get("lms_id", ""),
            d.get("late"),
            d.get("source", ""),
            d.get("submitted_at"),
            d.get("submitted_from", ""),
            isolation=d.get("isolation", ""),
        )


@dataclass
class Gradebook:
    qids: list[str]
    students: list[StudentGrade]
    isolation: str
    out: Path
    seconds: float = 0.0
    regraded: int = 0
    notes: list[str] = field(default_factory=list)  #: the class's intake notes (collisions)
    problems: list[str] = field(default_factory=list)  #: files not graded: exit non-zero
    incomplete: bool = False  #: stopped by a signal: only the students graded so far
    #: what the jail could and could not do on this machine (cgroups, the uid level's /proc)
    isolation_notes: list[str] = field(default_factory=list)

    @property
    def grader_errors(self) -> list[str]:
        """Students the grader failed on (graded again by the next run)."""
        return [s.student for s in self.students if s.grader_error]
