"""A failure of ours on one student's data costs nobody anything (grader/engine/guard.py).

Each test plants a bug of the grader's own, armed by one student's notebook (a
cell that names ``GRADER_BUG_TRIGGER``), in one stage: extraction, judging, the
report, the grader's CPU time, the death of a pool process.  That student's
affected questions must be ``grader_error`` (never a 0 charged to them), naming
the stage; the failure logged with a traceback and the command that reproduces
it; every other notebook of theirs and every other student graded in full; the
command line's exit status 3 ("ours").  The control: the same class without the
bug, where the armed student earns full marks like everyone else.
"""

from __future__ import annotations

import ast
import json
import os
import signal
import stat

import nbformat
import pytest

from assignments.questions import NOTEBOOKS, TOPICS, questions_for
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine import guard, outdir
from grader.engine import notebook as notebook_stage
from grader.engine.extract import extract as real_extract
from grader.engine.judge import score as score_stage
from grader.engine.report import feedback as feedback_stage
from grader.engine.sandbox.processes import descendants

QIDS = ["bandits.greedy_probability", "model_based.transition_probs"]
TRIGGER = "GRADER_BUG_TRIGGER = 1\n"


def _class(tmp_path):
    """ann and cem: the reference; bob: the reference with the trigger in notebook 01."""
    root = tmp_path / "subs"
    for student in ("ann", "bob", "cem"):
        for topic in ("bandits", "model_based"):
            nb = samples.filled(topic)
            if student == "bob" and topic == "bandits":
                nb.cells.append(nbformat.v4.new_code_cell(TRIGGER))
            samples.write(nb, root / student / NOTEBOOKS[topic])
    return root


def _grade(subs, out, *args) -> tuple[int, dict]:
    only = ["--only", *QIDS]
    status = cli_main(["grade", str(subs), "--out", str(out), "--quiet", *only, *args])
    return status, json.loads((out / "gradebook.json").read_text())


def _q(book, student, qid) -> dict:
    return book["students"][student]["questions"][qid]


@pytest.fixture
def armed(monkeypatch):
    """``armed[topic]``: the last notebook of that topic planned holds the trigger (the
    pipeline plans the next notebook before it judges this one)."""
    state: dict[str, bool] = {}

    def spy(nb, graded=None):
        topic = next(t for t in TOPICS if set(graded) == {q.name for q in questions_for(t)})
        state[topic] = "GRADER_BUG_TRIGGER" in json.dumps(nb)
        return real_extract(nb, graded)

    monkeypatch.setattr(notebook_stage, "extract", spy)
    return state


def _armed(state: dict, q) -> bool:
    return state.get(q.id.split(".")[0], False)


def _assert_only_bob_hit(book, status, out, stage: str, qids=("bandits.greedy_probability",)):
    assert status == 3  # ours: the command line says so
    for qid in QIDS:
        for s in ("ann", "cem"):
            assert _q(book, s, qid)["status"] == "passed", (s, qid)
        q = _q(book, "bob", qid)
        if qid in qids:
            assert q["status"] == "grader_error" and q["points"] == 0, q
            assert f"the grader's {stage} stage failed" in q["message"] or stage == "budget"
            assert "not your mistake" in q["message"]
        else:
            assert q["status"] == "passed", (qid, q)
    log = out / guard.LOG_NAME
    text = log.read_text()
    assert "student bob" in text and "Traceback" in text and "--student bob" in text
    assert "student ann" not in text and "student cem" not in text
    assert stat.S_IMODE(log.stat().st_mode) == 0o600
    assert not outdir.grade_state(out, "bob").exists()  # graded again next run
    assert outdir.grade_state(out, "ann").exists()


def test_control_the_armed_student_earns_full_marks_without_the_bug(tmp_path, armed):
    status, book = _grade(_class(tmp_path), tmp_path / "out")
    assert status == 0
    for s in ("ann", "bob", "cem"):
        assert all(_q(book, s, q)["status"] == "passed" for q in QIDS), s
    assert not (tmp_path / "out" / guard.LOG_NAME).exists()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_bug_in_the_judge_is_that_notebooks_grader_error(tmp_path, monkeypatch, armed, jobs):
    real_finish = score_stage.finish

    def buggy(q, grades, run):
        if _armed(armed, q):
            raise KeyError("a bug of ours")
        return real_finish(q, grades, run)

    monkeypatch.setattr(score_stage, "finish", buggy)
    out = tmp_path / "out"
    status, book = _grade(_class(tmp_path), out, "--jobs", jobs)
    _assert_only_bob_hit(book, status, out, "judge")
    assert "KeyError" in _q(book, "bob", "bandits.greedy_probability")["message"]


def test_a_bug_in_extraction_names_the_extract_stage(tmp_path, monkeypatch):
    from grader.engine import extract as extract_stage
    from grader.engine import made_once

    real_names_of = extract_stage.names_of

    def buggy(node, *a, **k):
        if "GRADER_BUG_TRIGGER" in ast.dump(node):
            raise RecursionError("maximum recursion depth exceeded (a bug of ours)")
        return real_names_of(node, *a, **k)

    monkeypatch.setattr(extract_stage, "names_of", buggy)
    monkeypatch.setattr(made_once, "_MADE", type(made_once._MADE)())  # none made yet
    out = tmp_path / "out"
    status, book = _grade(_class(tmp_path), out)
    _assert_only_bob_hit(book, status, out, "extract")


def test_a_bug_in_the_report_is_that_students_grader_error(tmp_path, monkeypatch):
    real_html = feedback_stage.feedback_html

    def buggy(fb, images):
        if "bob" in repr(fb):
            raise UnicodeEncodeError("utf-8", "caf\udce9", 3, 4, "surrogates not allowed")
        return real_html(fb, images)

    monkeypatch.setattr(feedback_stage, "feedback_html", buggy)
    out = tmp_path / "out"
    status, book = _grade(_class(tmp_path), out)
    _assert_only_bob_hit(book, status, out, "report", qids=QIDS)  # the report is the student's


def test_more_than_the_cpu_budget_is_that_notebooks_grader_error(tmp_path, monkeypatch, armed):
    real_finish = score_stage.finish

    def spinning(q, grades, run):
        while _armed(armed, q):
            pass
        return real_finish(q, grades, run)

    monkeypatch.setattr(guard, "CPU_SECONDS", 3.0)
    monkeypatch.setattr(score_stage, "finish", spinning)
    out = tmp_path / "out"
    status, book = _grade(_class(tmp_path), out)
    _assert_only_bob_hit(book, status, out, "budget")
    assert "more than 3 s of CPU time" in _q(book, "bob", "bandits.greedy_probability")["message"]


def test_a_pool_process_that_dies_costs_only_the_student_it_was_grading(
    tmp_path, monkeypatch, armed
):
    """bob's data kills the grading process outright (as the kernel's OOM killer
    would): the pool is rebuilt, ann and cem are graded, bob once more alone, then
    ``grader_error``; nothing of the run outlives it."""
    real_finish = score_stage.finish

    def killing(q, grades, run):
        if _armed(armed, q):
            os.kill(os.getpid(), signal.SIGKILL)
        return real_finish(q, grades, run)

    monkeypatch.setattr(score_stage, "finish", killing)
    out = tmp_path / "out"
    status, book = _grade(_class(tmp_path), out, "--jobs", "2")
    assert status == 3
    for s in ("ann", "cem"):
        assert all(_q(book, s, q)["status"] == "passed" for q in QIDS), s
    for qid in QIDS:
        q = _q(book, "bob", qid)
        assert q["status"] == "grader_error" and q["points"] == 0, q
        assert "killed by signal 9" in q["message"]
    assert "student bob" in (out / guard.LOG_NAME).read_text()
    assert descendants(os.getpid()) == []
    assert not list(outdir.running_folder(out).iterdir())


def test_stage_of_names_the_innermost_engine_module():
    def raise_in(module: str):
        code = compile("def f():\n    raise ValueError('x')\n", module, "exec")
        ns = {"__name__": module}
        exec(code, ns)  # noqa: S102 -- a function whose frames claim that module
        try:
            ns["f"]()
        except ValueError as exc:
            return exc

    assert guard.stage_of(raise_in("grader.engine.judge.specs.bandits")) == "judge"
    assert guard.stage_of(raise_in("grader.engine.cells")) == "extract"
    assert guard.stage_of(raise_in("grader.engine.report.render")) == "report"
    assert guard.stage_of(raise_in("numpy.core")) == "pipeline"  # no engine frame at all


def test_describe_bounds_whatever_the_message_holds():
    class Nasty(Exception):
        def __str__(self):
            return "caf\udce9 " + "x" * 10_000

    text = guard.describe(Nasty(), "the submission")
    assert len(text) < 500 and "\udce9" not in text
    text.encode("utf-8")  # printable and writable
