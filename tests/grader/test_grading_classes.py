"""Fixture classes graded end to end through the command line.

The reference earns full marks, the stubs zero, correct solutions written
differently full marks, a second run grades the reference and the stubs byte for byte
the same, and every typical mistake loses points on its own question and nowhere else.
"""

from __future__ import annotations

import csv
import io
import shutil

import pytest
from conftest import grade_cli, notebook, points, write_class
from fixtures.variants import MISTAKES

from assignments.questions import QUESTIONS, TOPICS, get_question, questions_for
from grader.engine.report.model import MSG_ALL_PASSED


def test_reference_earns_full_marks(reference_class):
    _, _, book = reference_class
    for q in QUESTIONS:
        got = book["students"]["reference"]["questions"][q.id]
        assert (got["status"], got["points"]) == ("passed", q.points), (q.id, got["message"])


def test_stubs_earn_zero_not_attempted(reference_class):
    _, _, book = reference_class
    for q in QUESTIONS:
        got = book["students"]["stubs"]["questions"][q.id]
        assert (got["status"], got["points"]) == ("not_attempted", 0.0), q.id
        assert got["message"].startswith("not attempted")


def test_differently_written_solutions_earn_full_marks(reference_class):
    _, _, book = reference_class
    lost = {
        qid: q["message"]
        for qid, q in book["students"]["different"]["questions"].items()
        if q["points"] != get_question(qid).points
    }
    assert not lost


def test_gradebook_files(reference_class):
    _, out, book = reference_class
    header = (out / "gradebook.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["student", "name", "lms_id", "total", "max_total"]
    assert header[-len(QUESTIONS) :] == [q.id for q in QUESTIONS]
    assert book["questions"]["bandits.epsilon_greedy"] == {"max_points": 2.0}
    assert book["grader"]["isolation"] in ("namespace", "uid", "process")
    for student in ("reference", "stubs", "different"):
        assert (out / "students" / student / "feedback.md").is_file()
        html = (out / "students" / student / "feedback.html").read_text()
        assert html.startswith("<!DOCTYPE html>") and "</html>" in html
    assert (out / "summary.png").read_bytes()[:4] == b"\x89PNG"
    assert "bandits.epsilon_greedy" in (out / "summary.txt").read_text()
    # figures only where points were lost: the correct students get none, and a
    # correct student's feedback has no notes and nothing to fix
    for student in ("reference", "different"):
        assert not (out / "students" / student / "plots").exists()
        assert "data:image/png" not in (out / "students" / student / "feedback.html").read_text()
        md = (out / "students" / student / "feedback.md").read_text()
        assert "note:" not in md and MSG_ALL_PASSED in md
    assert not (out / "students" / "stubs" / "plots").exists()  # nothing came back to draw
    stubs = (out / "students" / "stubs" / "feedback.md").read_text()
    assert "## What to fix first\n\n1. `" in stubs
    # the class picture: the stubs lost every question, "not attempted", once each
    summary = (out / "summary.txt").read_text()
    reasons = summary.split("MOST COMMON REASONS")[1]
    for q in QUESTIONS:
        assert f"  {q.id}: 1 student\n      1  not attempted\n" in reasons
    html = (out / "summary.html").read_text()
    assert html.count("<td style=") == 3 * len(QUESTIONS)  # the grid: every student, every question
    case = book["students"]["reference"]["questions"]["bandits.epsilon_greedy"]["cases"][0]
    assert set(case) >= {"label", "public", "score", "passed", "message"}


def test_a_second_run_grades_the_reference_and_the_stubs_the_same(reference_class, tmp_path):
    """Two runs agree on every question (what ``python -m grader validate`` checks with
    two runs of its own; ``test_cli_pipeline.py`` runs the command on one notebook): the
    reference and the stubs, graded again from nothing, get byte for byte the gradebook
    entries, gradebook rows and feedback files they got in the session's class."""
    subs, out, book = reference_class
    students = ("reference", "stubs")
    for student in students:  # the files' times kept: a submission's time is in its entry
        shutil.copytree(subs / student, tmp_path / "subs" / student)
    again = grade_cli(tmp_path / "subs", tmp_path / "out", "--jobs", "2")

    def rows(folder):
        text = (folder / "gradebook.csv").read_text()
        return {r["student"]: r for r in csv.DictReader(io.StringIO(text))}

    first_rows, again_rows = rows(out), rows(tmp_path / "out")
    assert list(again["questions"]) == list(book["questions"])
    for student in students:
        assert again["students"][student] == book["students"][student], student
        assert again_rows[student] == first_rows[student], student
        for name in ("feedback.md", "feedback.html"):
            first = (out / "students" / student / name).read_bytes()
            assert (tmp_path / "out" / "students" / student / name).read_bytes() == first


@pytest.mark.parametrize("topic", TOPICS)
def test_each_mistake_loses_points_on_its_question_only(topic, tmp_path):
    mistakes = [m for m in MISTAKES if m.topic == topic]
    students = {"base": {topic: notebook(topic)}}
    students |= {m.name: {topic: notebook(topic, m.sources, m.answers)} for m in mistakes}
    write_class(tmp_path / "subs", students)
    book = grade_cli(tmp_path / "subs", tmp_path / "out", "--jobs", "2", "--only", topic)
    full = {q.id: q.points for q in questions_for(topic)}
    assert points(book, "base") == full
    for m in mistakes:
        got = points(book, m.name)
        assert got[m.qid] < full[m.qid], f"{m.name} earned full marks on {m.qid}"
        others = {q: p for q, p in got.items() if q != m.qid and p != full[q]}
        assert not others, f"{m.name} also lost points on {others}"
        status = book["students"][m.name]["questions"][m.qid]["status"]
        assert status in ("partial", "failed", "error")


def test_mistake_library_covers_every_function_question():
    covered = {m.qid for m in MISTAKES}
    missing = [q.id for q in QUESTIONS if q.id not in covered and q.kind == "function"]
    assert not missing
