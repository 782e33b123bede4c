"""The grader, composed: intake -> extract -> sandbox -> check -> report.

:func:`grade_class` is the one entry point behind ``python -m grader grade``:

1. :mod:`grader.engine.intake` finds every student's notebooks;
2. the expected values of the selected questions are computed once, here, from
   the reference (:meth:`~grader.engine.judge.specs.base.Spec.expected`);
3. every student is graded (:func:`grade_submission`: per notebook
   :func:`grader.engine.notebook.grade_notebook`, which extracts, runs the sandbox and
   judges), by ``jobs`` processes in parallel, each with its own sandbox;
4. each student's feedback is written as soon as they are graded, then a state
   file keyed on the submission's content and the grader's own code, so an
   interrupted run, started again, skips everyone already done;
5. the gradebook and the class summary are written last.

The sandbox must pass its canary first (:mod:`grader.engine.canary`); a worker
that cannot start is retried once, then the student is ``grader_error`` (never
charged, never cached).  SIGINT/SIGTERM stop the run at once, tidied up, with a
gradebook marked incomplete (:mod:`grader.engine.interrupts`).

Every file is written atomically (a temporary file, then ``os.replace``).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import hashlib
import json
import multiprocessing
import os
import signal
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from grader.engine import (
    canary,
    grading_process,
    guard,
    interrupts,
    late,
    merge,
    outdir,
    overrides,
    profile,
    report,
)
from grader.engine.canary import refuse_readable_submissions, refuse_silent_fallback, run_canary
from grader.engine.intake import ClassIntake, Submission, discover_class
from grader.engine.judge.specs.base import cache_dir
from grader.engine.progress import NORMAL, QUIET, Progress
from grader.engine.results import Gradebook, StudentGrade
from grader.engine.sandbox import (
    Sandbox,
    processes,
    remove_own_run_dirs,
    remove_stale_run_dirs,
)
from grader.engine.sandbox.jail import proc_note
from grader.engine.selection import fingerprint, prepare, select_questions
from grader.errors import OutputFolderError


def _from_pool(got: dict[str, Any]) -> StudentGrade:
    """A pool process's result: its profile (if any) added to ours, the grade read."""
    profile.merge(got.pop(grading_process.PROFILE_KEY, None))
    return StudentGrade.from_dict(got)


def _exit_codes(pool) -> dict[int, int | None]:
    """The exit codes of a broken pool's processes; a process seen dead by its pipe
    may not be reapable yet, so wait a moment (up to 3 s) for each code."""
    procs = dict(pool._processes or {})  # noqa: SLF001
    deadline = time.monotonic() + 3
    while any(p.exitcode is None for p in procs.values()) and time.monotonic() < deadline:
        time.sleep(0.02)
    return {pid: p.exitcode for pid, p in procs.items()}


def _load_state(out: Path, student: str, key: str) -> StudentGrade | None:
    """The saved grade for this key, if its feedback is there too (else: graded again)."""
    if not (outdir.student_folder(out, student) / "feedback.md").is_file():
        return None
    return outdir.load_grade(out, student, key)


def _previous_isolation_notes(out: Path) -> list[str]:
    try:
        notes = json.loads((out / "gradebook.json").read_text())["grader"]["isolation_notes"]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [n for n in notes if isinstance(n, str)] if isinstance(notes, list) else []


def grade_class(
    submissions: str | os.PathLike,
    out: str | os.PathLike,
    *,
    jobs: int = 1,
    only: list[str] | None = None,
    progress: bool = True,
    verbosity: int | None = None,
    isolation: str | None = None,
    students: list[str] | None = None,
    force: bool = False,
    late_policy: tuple[str, float, str] | None = None,
) -> Gradebook:
    """Grade every submission under ``submissions``; write everything into ``out``.

    With ``only`` or ``students`` into an OUT that holds a gradebook, the regrade is
    merged into it (:mod:`grader.engine.merge`): everyone else stays as they were.
    ``force`` regrades even where the saved state says nothing changed.
    ``late_policy`` (deadline, percent, unit) is saved in OUT (:mod:`grader.engine.late`).

    ``verbosity`` is one of :mod:`grader.engine.progress`'s levels (default: NORMAL,
    or QUIET when ``progress`` is false).  SIGINT/SIGTERM raise
    :class:`~grader.engine.interrupts.RunStopped` once everything is tidied up.
    """
    with interrupts.handling_signals():
        start = time.monotonic()
        remove_stale_run_dirs()
        qids = select_questions(only)
        if late_policy is not None:
            late.parse_deadline(late_policy[0])  # refused before anything is written
        with profile.stage("intake"):
            intake = discover_class(submissions, out)  # refuses an OUT inside SUBMISSIONS
        prior = merge.Prior.load(out) if (only or students) else None
        subs = merge.select_students(intake.submissions, students)
        if force:
            merge.forget(Path(out), subs)
        out = Path(out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            outdir.make_state_folders(out)  # the saved grades hold hidden cases' details
        except OSError as exc:
            raise OutputFolderError(f"cannot create the output folder {out}: {exc}") from None
        report.remove_stale_temporaries(out)
        if late_policy is not None:
            late.save_policy(out, *late_policy)
        if verbosity is None:
            verbosity = NORMAL if progress else QUIET
        done: dict[str, StudentGrade] = {}
        run = _Run(submissions, out, subs, qids, jobs, isolation, start, done)
        run.intake, run.prior = intake, prior
        try:
            with Progress(len(subs), verbosity) as bar:
                return run.grade_all(bar)
        except (interrupts.Interrupted, BrokenProcessPool) as exc:
            interrupts.ignore_signals()
            signum = exc.signum if isinstance(exc, interrupts.Interrupted) else signal.SIGTERM
            run.tidy_up()
            run.collect_finished()
            if done:
                interrupts.write_partial_gradebook(run.book(incomplete=True))
            raise interrupts.RunStopped(signum, len(done), len(subs)) from None


class _Run:
    """One grading run's state, so that an interrupt can tidy up what it started."""

    def __init__(self, submissions, out, subs, qids, jobs, isolation, start, done):
        self.submissions, self.out, self.subs, self.qids = submissions, out, subs, qids
        self.jobs, self.isolation, self.start, self.done = jobs, isolation, start, done
        self.level = isolation or "unknown"
        self.probe: Sandbox | None = None
        self.pool: concurrent.futures.ProcessPoolExecutor | None = None
        self.todo: list[Submission] = []
        self.intake: ClassIntake | None = None
        self.prior: merge.Prior | None = None
        self.keys: dict[str, str] = {}
        self.isolation_notes: list[str] = []

    def book(self, incomplete: bool = False) -> Gradebook:
        return Gradebook(
            self.qids,
            [self.done[s.student] for s in self.subs if s.student in self.done],
            self.level,
            self.out,
            round(time.monotonic() - self.start, 3),
            len(self.todo),
            incomplete=incomplete,
            isolation_notes=self.isolation_notes,
        )

    def grade_all(self, bar: Progress) -> Gradebook:
        """The level (the canary first), the cached students, then everyone else."""
        out, qids = self.out, self.qids
        root = Path(__file__).resolve().parents[2]
        hidden = [
            str(Path(self.submissions).resolve()),
            str(out.resolve()),
            str(cache_dir()),
            str(root / "tests"),
            str(root / "notebooks"),
        ]
        self.probe = Sandbox(hidden=hidden, level=self.isolation)
        self.level = self.probe.level
        refuse_silent_fallback(self.probe, self.isolation)
        refuse_readable_submissions(self.probe, self.submissions)
        fp = fingerprint(qids) + self.level
        keys = {s.student: hashlib.sha256((fp + s.digest).encode()).hexdigest() for s in self.subs}
        self.keys = keys
        for s in self.subs:
            cached = _load_state(out, s.student, keys[s.student])
            if cached is not None:
                self.done[s.student] = cached
                bar.step(self._as_final(cached), cached=True)
        self.todo = [s for s in self.subs if s.student not in self.done]
        config = {"hidden": hidden, "level": self.level, "parent": os.getpid()}
        if self.todo:
            run_canary(self.probe)
            with profile.stage("reference (once per course)"):
                prepare(qids)
            self.isolation_notes.append(self.probe.limits_note)  # known once a worker ran
        self.isolation_notes += [n for n in [proc_note(self.level)] if n]
        if not self.todo:  # nothing ran: what the jail could do is what the last run said
            self.isolation_notes = _previous_isolation_notes(out) or self.isolation_notes
        if len(self.todo) <= 1 or self.jobs <= 1:
            grading_process.init_config(config, self.probe)
            try:
                for s in self.todo:
                    got = grading_process.grade_and_write(s, qids, keys[s.student], str(out))
                    self._record(StudentGrade.from_dict(got), bar)
            finally:
                grading_process.close_sandbox()
                self.probe.close()
                grading_process.reset_config()
        else:
            self.probe.close()
            from grader.engine.report import render

            render.warm()  # the feedback's templates compiled once, here, for every pool process
            self._grade_parallel(config, keys, bar)
        book = self.final_book()
        report.write_gradebook(book)
        return book

    def final_book(self) -> Gradebook:
        """Merged into OUT's earlier grades (a partial run), then overrides and late policy."""
        out, qids, subs, done = self.out, self.qids, self.subs, self.done
        graded, notes, problems = [done[s.student] for s in subs], [], []
        everyone = self.intake.submissions if self.intake is not None else subs
        if self.prior is not None or len(everyone) != len(subs):
            qids, graded, notes, problems = (self.prior or merge.Prior([])).combine(
                out, everyone, done, qids
            )
        graded, refused = overrides.apply_and_write(out, graded, qids)
        graded = late.apply_and_write(out, graded)
        book = Gradebook(
            qids, graded, self.level, out, round(time.monotonic() - self.start, 3), len(self.todo)
        )
        book.notes = (self.intake.notes if self.intake else []) + notes
        book.isolation_notes = self.isolation_notes
        book.problems = (self.intake.problems if self.intake else []) + problems + refused
        return book

    def _grade_parallel(self, config: dict[str, Any], keys: dict[str, str], bar: Progress) -> None:
        """Everyone in a pool of processes.  A pool process that dies (the kernel's OOM
        killer, a crash in a library) breaks the pool: the students it was not running
        are graded again in a fresh pool, and the one it was running once more alone;
        dying twice makes that student ``grader_error`` (ours), never the class's end."""
        pending, rounds = list(self.todo), 0
        while pending:
            dead = self._pool_round(config, keys, bar, pending, self.jobs)
            pending = [s for s in pending if s.student not in self.done]
            if not dead:
                break
            rounds += 1
            for s in [s for s in pending if s.student in dead]:
                again = self._pool_round(config, keys, bar, [s], 1)
                if again and s.student not in self.done:
                    self._died(s, keys[s.student], again[s.student], bar)
            pending = [s for s in pending if s.student not in self.done]
            if rounds > len(self.todo):  # crashes nobody can be blamed for: stop trying
                for s in pending:
                    self._died(s, keys[s.student], "the pool broke again and again", bar)
                pending = []

    def _pool_round(self, config, keys, bar, subs: list[Submission], jobs: int) -> dict[str, str]:
        """One pool over ``subs``; {} when it finished, else {student: how its process
        died} for the students whose process died (found by their running markers)."""
        ctx = multiprocessing.get_context("fork")
        counter, lock = ctx.Value("i", 0), ctx.Lock()
        markers = outdir.running_folder(self.out)
        for m in markers.iterdir():
            with contextlib.suppress(OSError):  # a folder there is none of ours: left alone
                m.unlink()
        self.pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=min(jobs, len(subs)),
            mp_context=ctx,
            initializer=grading_process.init_process,
            initargs=(counter, lock, config),
        )
        futures = [
            self.pool.submit(
                grading_process.grade_in_pool, s, self.qids, keys[s.student], str(self.out)
            )
            for s in subs
        ]
        try:
            for fut in concurrent.futures.as_completed(futures):
                self._record(_from_pool(fut.result()), bar)
        except BrokenProcessPool:
            exits = _exit_codes(self.pool)
            time.sleep(0.2)  # a signal to the whole group reaches us too: it wins
            for fut in futures:  # graded before the break, not yet collected
                if fut.done() and fut.exception() is None:
                    self._record(_from_pool(fut.result()), bar)
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
            processes.kill_descendants()  # the dead process's workers, orphaned to us
            remove_stale_run_dirs()
            return grading_process.died_running(markers, exits)
        self.pool.shutdown(wait=True)
        self.pool = None
        return {}

    def _record(self, g: StudentGrade, bar: Progress) -> None:
        if g.student not in self.done:
            self.done[g.student] = g
            bar.step(self._as_final(g))

    def _as_final(self, g: StudentGrade) -> StudentGrade:
        """The student as the gradebook will show them (overrides and late policy applied,
        nothing written), so the progress line gives the total the LMS gets."""
        shown, _ = overrides.apply_overrides(self.out, [g], self.qids)
        return late.apply(self.out, shown)[0]

    def _died(self, sub: Submission, key: str, how: str, bar: Progress) -> None:
        why = grading_process.MSG_PROCESS_DIED.format(how=how)
        guard.log_failure(self.out, sub.student, sub.source, "the submission", RuntimeError(why))
        g = canary.grader_error_grade(sub, self.qids, key, why)
        g.isolation = self.level
        self._record(g, bar)

    def collect_finished(self) -> None:
        """Students whose state a pool process wrote before the interrupt reached us:
        the next run skips them, so they count as graded."""
        for s in self.todo:
            if s.student not in self.done and s.student in self.keys:
                cached = _load_state(self.out, s.student, self.keys[s.student])
                if cached is not None:
                    self.done[s.student] = cached

    def tidy_up(self) -> None:
        """After a signal: cancel what is pending, stop every process, remove the folders."""
        if self.pool is not None:
            interrupts.stop_pool(self.pool)
            processes.kill_descendants()
        grading_process.close_sandbox()
        if self.probe is not None:
            self.probe.close()
        grading_process.reset_config()
        remove_own_run_dirs()
        remove_stale_run_dirs()
