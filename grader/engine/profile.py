"""Where a grading run's CPU goes, per stage and per question (``bench --profile``).

Off by default: every hook is then one test of a module global.  When on
(:func:`enable`), each stage adds the CPU seconds it observed:

* the grader's own work (intake, extraction, judging, the trusted replay, reports,
  figures) is the calling thread's CPU time (``time.thread_time``); a stage nested in
  another (the trusted replay inside judging) is counted once, in the inner stage;
* a worker's, the CPU time of its cgroup (the whole tree: the jail's set-up, the
  interpreter and its imports, the student's code), read at each frame: up to its
  "started" frame it is the worker's start, up to "ready" the notebook's definitions,
  then each question's calls, and what it spends after the last one (its exit) is
  counted with its start.  Without a cgroup a worker's CPU is not seen per stage
  (:data:`NOTE_NO_GROUP`).
"""

from __future__ import annotations

import contextlib
import functools
import threading
import time
from collections import defaultdict
from collections.abc import Iterator

#: the stages, in pipeline order (how :func:`report_lines` lists them)
STAGES = (
    "intake",
    "reference (once per course)",
    "extraction",
    "worker start",
    "definitions",
    "student calls",
    "judging",
    "trusted replay",
    "reports",
    "figures",
)
#: the stages that are CPU of the workers (the others are the grader's own process)
WORKER_STAGES = ("worker start", "definitions", "student calls")
NOTE_NO_GROUP = "workers without a cgroup: their CPU is not split by stage"


class Profile:
    """CPU seconds per stage, per question, and how many times each stage ran."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)
        #: qid -> stage -> seconds
        self.questions: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
        self.notes: set[str] = set()
        self._lock = threading.Lock()
        self._local = threading.local()

    def add(self, stage: str, seconds: float, qid: str | None = None, count: int = 1) -> None:
        with self._lock:
            self.stages[stage] += seconds
            self.counts[stage] += count
            if qid is not None:
                self.questions[qid][stage] += seconds

    @contextlib.contextmanager
    def stage(self, name: str, qid: str | None = None) -> Iterator[None]:
        stack = self._local.__dict__.setdefault("stack", [])
        if qid is None and stack:
            qid = stack[-1][1]  # a nested stage belongs to the question of the outer one
        frame = [name, qid, time.thread_time(), 0.0]
        stack.append(frame)
        try:
            yield
        finally:
            stack.pop()
            spent = time.thread_time() - frame[2]
            self.add(name, spent - frame[3], qid)
            if stack:
                stack[-1][3] += spent

    def total(self) -> float:
        return sum(self.stages.values())

    def to_plain(self) -> dict:
        """Plain data (a pool process sends it back with the student it graded)."""
        with self._lock:
            return {
                "stages": dict(self.stages),
                "counts": dict(self.counts),
                "questions": {q: dict(row) for q, row in self.questions.items()},
                "notes": sorted(self.notes),
            }

    def merge(self, plain: dict) -> None:
        """Add what :meth:`to_plain` of another process's profile holds."""
        with self._lock:
            for name, sec in plain.get("stages", {}).items():
                self.stages[name] += float(sec)
            for name, n in plain.get("counts", {}).items():
                self.counts[name] += int(n)
            for qid, row in plain.get("questions", {}).items():
                for name, sec in row.items():
                    self.questions[qid][name] += float(sec)
            self.notes.update(plain.get("notes", []))


_PROFILE: Profile | None = None


def enable() -> Profile:
    """Start profiling this process (a fresh :class:`Profile`)."""
    global _PROFILE
    _PROFILE = Profile()
    return _PROFILE


def disable() -> None:
    global _PROFILE
    _PROFILE = None


def active() -> bool:
    return _PROFILE is not None


def restart() -> None:
    """In a forked pool process: count from zero (what the grader had counted before the
    fork is its own), if the profile is on."""
    if _PROFILE is not None:
        enable()


def take() -> dict | None:
    """This process's profile as plain data, counted from zero again (None when off): a
    pool process's share of the run, for the grader to :func:`merge`."""
    if _PROFILE is None:
        return None
    plain = _PROFILE.to_plain()
    enable()
    return plain


def merge(plain: dict | None) -> None:
    """Add a pool process's :func:`take` to this process's profile (if both are on)."""
    if _PROFILE is not None and isinstance(plain, dict):
        _PROFILE.merge(plain)


@contextlib.contextmanager
def stage(name: str, qid: str | None = None) -> Iterator[None]:
    """The grader's own CPU time inside the block, counted under ``name``."""
    if _PROFILE is None:
        yield
        return
    with _PROFILE.stage(name, qid):
        yield


def staged(name: str):
    """A decorator: every call of the function is CPU of stage ``name``."""

    def wrap(fn):
        @functools.wraps(fn)
        def staged_call(*args, **kwargs):
            with stage(name):
                return fn(*args, **kwargs)

        return staged_call

    return wrap


def worker_cpu(proc: object, stage_name: str, qid: str | None = None) -> None:
    """The CPU the worker ``proc``'s cgroup used since the last call, under ``stage_name``."""
    if _PROFILE is None:
        return
    group = getattr(proc, "cgroup", None)
    if group is None:
        _PROFILE.notes.add(NOTE_NO_GROUP)
        return
    now = group.cpu_seconds()
    seen = getattr(proc, "profile_seen", 0.0)
    proc.profile_seen = now  # type: ignore[attr-defined]
    _PROFILE.add(stage_name, max(0.0, now - seen), qid, count=int(stage_name == "worker start"))


def worker_rest(proc: object) -> None:
    """What the worker spent after its last frame (its exit), counted with its start."""
    if _PROFILE is not None and getattr(proc, "cgroup", None) is not None:
        group = proc.cgroup  # type: ignore[attr-defined]
        seen = getattr(proc, "profile_seen", 0.0)
        _PROFILE.add("worker start", max(0.0, group.cpu_seconds() - seen), count=0)
        proc.profile_seen = group.cpu_seconds()  # type: ignore[attr-defined]


def report_lines(p: Profile, students: int) -> list[str]:
    """The profile as a table: each stage's CPU, its share, per student; then each question."""
    total = p.total() or 1.0
    lines = [f"CPU per stage ({students} students; grader = this process, worker = its cgroup)"]
    lines.append(f"  {'stage':30s} {'where':7s} {'CPU s':>8s} {'share':>7s} {'per student':>12s}")
    for name in STAGES:
        sec = p.stages.get(name, 0.0)
        where = "worker" if name in WORKER_STAGES else "grader"
        lines.append(
            f"  {name:30s} {where:7s} {sec:8.2f} {sec / total:7.1%} {sec / max(students, 1):12.3f}"
        )
    lines.append(f"  {'all':30s} {'':7s} {p.total():8.2f}")
    starts = p.counts.get("worker start", 0)
    if starts:
        per = p.stages.get("worker start", 0.0) / starts
        lines.append(f"  workers started: {starts} ({per * 1000:.0f} ms of CPU each)")
    lines.append("CPU per question (s, all students)")
    cols = ("student calls", "judging", "trusted replay")
    lines.append(f"  {'question':42s} " + " ".join(f"{c:>15s}" for c in cols))
    for qid in sorted(p.questions, key=lambda q: -sum(p.questions[q].values())):
        row = p.questions[qid]
        lines.append(f"  {qid:42s} " + " ".join(f"{row.get(c, 0.0):15.3f}" for c in cols))
    lines += [f"  note: {n}" for n in sorted(p.notes)]
    return lines
