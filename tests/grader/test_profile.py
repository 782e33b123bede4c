"""The profile (``bench --profile``) counts each CPU second once, in the innermost stage,
and a worker's cgroup CPU in the stage its frames say it is in."""

from __future__ import annotations

import time

from grader.engine import profile


def _spin(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_nested_stages_count_each_second_once():
    prof = profile.enable()
    try:
        with profile.stage("judging", "t.q"):
            _spin(0.03)
            with profile.stage("trusted replay"):
                _spin(0.05)
    finally:
        profile.disable()
    replay, judging = prof.stages["trusted replay"], prof.stages["judging"]
    assert replay >= 0.05 and judging >= 0.03
    # the inner stage is not counted again in the outer one (which spent about 0.03 s)
    assert judging < 0.03 + 0.5 * replay
    # and belongs to the outer stage's question
    assert prof.questions["t.q"]["trusted replay"] == replay


class _Group:
    def __init__(self) -> None:
        self.seconds = 0.0

    def cpu_seconds(self) -> float:
        return self.seconds


class _Proc:
    def __init__(self) -> None:
        self.cgroup = _Group()


def test_worker_cpu_is_split_by_frame():
    proc = _Proc()
    prof = profile.enable()
    try:
        proc.cgroup.seconds = 0.25
        profile.worker_cpu(proc, "worker start")
        proc.cgroup.seconds = 0.40
        profile.worker_cpu(proc, "definitions")
        proc.cgroup.seconds = 1.40
        profile.worker_cpu(proc, "student calls", "t.q")
        proc.cgroup.seconds = 1.45
        profile.worker_rest(proc)
        profile.worker_cpu(object(), "worker start")  # no cgroup: not counted, said
    finally:
        profile.disable()
    assert round(prof.stages["worker start"], 6) == 0.30  # its start and its exit
    assert round(prof.stages["definitions"], 6) == 0.15
    assert round(prof.questions["t.q"]["student calls"], 6) == 1.00
    assert prof.counts["worker start"] == 1
    assert profile.NOTE_NO_GROUP in prof.notes
    assert any("t.q" in line for line in profile.report_lines(prof, 1))


def test_off_by_default_costs_nothing():
    assert not profile.active()
    with profile.stage("judging"):
        pass
    profile.worker_cpu(_Proc(), "worker start")  # no error, nothing kept


def test_a_pool_processs_profile_is_added_once_to_the_graders():
    """With --jobs 2 the grading happens in pool processes, forked after the grader has
    counted its own stages: each counts from zero (its share only), sends that back with
    the student it graded, counts from zero again, and the grader adds each share once."""
    from grader.engine import grading_process
    from grader.engine.pipeline import _from_pool
    from grader.engine.results import StudentGrade

    profile.enable()  # the "pool process" (in this test: the same process, forked in spirit)
    try:
        with profile.stage("intake"):
            _spin(0.01)  # the grader's, before the fork
        profile.restart()  # init_process
        with profile.stage("judging", "t.q"):
            _spin(0.02)
        share = profile.take()
        assert "intake" not in share["stages"]  # the grader's own stage is not sent back
        assert share["stages"]["judging"] >= 0.02
        assert profile.take()["stages"] == {}  # each second is sent once
    finally:
        profile.disable()
    grader = profile.enable()
    try:
        got = StudentGrade("s", "k", {}).to_dict()
        got[grading_process.PROFILE_KEY] = share
        assert _from_pool(got).student == "s"
        assert grading_process.PROFILE_KEY not in got
        assert grader.stages["judging"] == share["stages"]["judging"]
        assert grader.questions["t.q"]["judging"] == share["questions"]["t.q"]["judging"]
        _from_pool(got)  # the same result read twice (a broken pool): not added again
        assert grader.stages["judging"] == share["stages"]["judging"]
    finally:
        profile.disable()
