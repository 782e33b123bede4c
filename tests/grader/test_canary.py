"""Failures of the grader's own are never a student's: the canary, retries, grader_error."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from conftest import notebook, write_class

from grader.commands import main as cli_main
from grader.commands.grade import MAX_JOBS, MSG_GRADER_ERRORS, MSG_JOBS
from grader.engine import canary, outdir
from grader.engine.canary import MSG_CANARY, MSG_FALLBACK, canary_failure, run_canary
from grader.engine.pipeline import grade_class
from grader.engine.results import GRADER_ERROR, GRADER_VERSION, MSG_GRADER_ERROR
from grader.engine.sandbox import PROCESS, Sandbox, WorkerStartError
from grader.errors import CanaryError, IsolationFallbackError

ONLY = ["td_learning.ema"]


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pair")
    nb = notebook("td_learning")
    return write_class(root / "subs", {"ann": {"td_learning": nb}, "bob": {"td_learning": nb}})


def test_the_canary_passes_on_a_working_sandbox_and_fails_on_a_broken_one(monkeypatch):
    with Sandbox(level=PROCESS) as sb:
        assert canary_failure(sb) is None
        run_canary(sb)  # accepts
        monkeypatch.setattr(sys, "executable", "/nonexistent/python3")
        why = canary_failure(sb)
        assert why is not None and "the worker did not start" in why
        with pytest.raises(CanaryError) as exc:
            run_canary(sb)
    prefix = MSG_CANARY.split("{why}")[0].format(level=PROCESS)
    assert str(exc.value).startswith(prefix)
    assert "--isolation 'namespace' or 'uid'" in str(exc.value)


def test_a_broken_sandbox_stops_the_run_before_anyone_is_graded(
    pair, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(sys, "executable", "/nonexistent/python3")
    out = tmp_path / "out"
    args = ["grade", str(pair), "--out", str(out), "--only", *ONLY, "--isolation", PROCESS]
    assert cli_main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: " + MSG_CANARY.split("{why}")[0].format(level=PROCESS))
    assert "Traceback" not in err
    assert not (out / "gradebook.json").exists()
    assert not outdir.saved_grades(out)
    assert not (out / "ann").exists()


def _break_starts(monkeypatch, failures: int) -> list[int]:
    """After the canary, the next ``failures`` worker starts fail as an exec failure would."""
    calls = [0]
    real = Sandbox._start

    def start(self, level, request):
        if request.get("questions") and request["questions"][0]["qid"] != "canary.canary":
            calls[0] += 1
            if calls[0] <= failures:
                raise WorkerStartError("setpriv: cannot execute python3: Permission denied")
        return real(self, level, request)

    monkeypatch.setattr(Sandbox, "_start", start)
    return calls


def test_a_worker_that_cannot_start_is_retried_once(pair, tmp_path, monkeypatch):
    calls = _break_starts(monkeypatch, failures=1)
    book = grade_class(pair, tmp_path / "out", only=ONLY, progress=False, isolation=PROCESS)
    assert calls[0] == 5  # ann: failed, retried (P, then H); bob: once (P, H)
    assert {s.student: s.total for s in book.students} == {"ann": 1.0, "bob": 1.0}
    assert book.grader_errors == []
    assert {s.isolation for s in book.students} == {PROCESS}


def test_a_grader_failure_is_never_charged_and_the_next_run_grades_them(
    pair, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"
    _break_starts(monkeypatch, failures=2)  # ann fails twice: grader_error
    # one grading process: the broken starts are counted in this one (a pool's processes
    # would each count their own)
    args = ["grade", str(pair), "--out", str(out), "--only", *ONLY, "--isolation", PROCESS]
    assert cli_main([*args, "--jobs", "1", "--quiet"]) == 3
    err = capsys.readouterr().err
    assert MSG_GRADER_ERRORS.format(n=1, names="ann") in err
    book = json.loads((out / "gradebook.json").read_text())
    ann = book["students"]["ann"]["questions"]["td_learning.ema"]
    assert ann["status"] == GRADER_ERROR
    why = "setpriv: cannot execute python3: Permission denied"
    assert ann["message"] == MSG_GRADER_ERROR.format(detail=why)
    assert book["students"]["bob"]["questions"]["td_learning.ema"]["status"] == "passed"
    assert not outdir.grade_state(out, "ann").exists()  # nothing cached: graded next time
    monkeypatch.undo()
    again = grade_class(pair, out, only=ONLY, progress=False, isolation=PROCESS)
    assert again.regraded == 1 and again.grader_errors == []


def test_falling_back_to_process_needs_to_be_asked_for(pair, tmp_path, monkeypatch):
    monkeypatch.delenv("RLGRADER_ISOLATION", raising=False)
    monkeypatch.setattr(Sandbox, "detect_isolation", lambda self: PROCESS)
    monkeypatch.setattr(canary, "level_report", lambda sb: {"namespace": "x", "uid": "y"})
    with pytest.raises(IsolationFallbackError) as exc:
        grade_class(pair, tmp_path / "a", only=ONLY, progress=False)
    assert str(exc.value) == MSG_FALLBACK.format(why="namespace: x; uid: y")
    book = grade_class(pair, tmp_path / "b", only=ONLY, progress=False, isolation=PROCESS)
    assert book.isolation == PROCESS


def test_the_level_is_in_the_resume_key_and_a_cached_rerun_knows_it(pair, tmp_path):
    out = tmp_path / "out"
    first = grade_class(pair, out, only=ONLY, progress=False)
    (out / "gradebook.json").unlink()  # every student cached, no gradebook
    again = grade_class(pair, out, only=ONLY, progress=False)
    assert again.regraded == 0 and again.isolation == first.isolation != "unknown"
    book = json.loads((out / "gradebook.json").read_text())
    assert book["grader"]["isolation"] == first.isolation
    assert book["students"]["ann"]["isolation"] == first.isolation
    if first.isolation != PROCESS:
        other = grade_class(pair, out, only=ONLY, progress=False, isolation=PROCESS)
        assert other.regraded == 2  # another level: graded again


@pytest.mark.parametrize("value", ["0", "-1", str(MAX_JOBS + 1), "1000", "two"])
def test_jobs_out_of_range_is_refused(pair, tmp_path, capsys, value):
    with pytest.raises(SystemExit) as exc:
        cli_main(["grade", str(pair), "--out", str(tmp_path / "o"), f"--jobs={value}"])
    assert exc.value.code == 2
    assert MSG_JOBS.format(max=MAX_JOBS, value=value) in capsys.readouterr().err


def test_jobs_is_capped_at_the_class_size(pair, tmp_path):
    args = ["grade", str(pair), "--out", str(tmp_path / "o"), "--quiet", "--only", *ONLY]
    assert cli_main([*args, "--jobs", str(MAX_JOBS)]) == 0  # two students: two processes


def test_version_and_doctor(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"python -m grader {GRADER_VERSION}"
    assert cli_main(["doctor"]) == 0
    out = capsys.readouterr().out
    assert "isolation process  : available (canary passed)" in out
    assert f"interpreter: {sys.executable}" in out
    assert "grade would use: " in out
