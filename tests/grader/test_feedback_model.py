"""The feedback model, the LMS comment, the class picture and the figures, as data.

Each check beside its control: notes that explain nothing are dropped where one
that explains a lost point is kept; our own failure is never "to fix"; a hostile
comment stays short where an ordinary one says everything; a figure of 1.7e308
draws and a figure that fails is left out with a note, never a lost point.
"""

from __future__ import annotations

import numpy as np
from fixtures.every_status import NOTEBOOKS, question

from assignments.questions import QUESTIONS
from grader.engine.judge import figures as judge_figures
from grader.engine.judge.specs import get_spec
from grader.engine.judge.specs.base import Outcome
from grader.engine.report import plots
from grader.engine.report.classview import class_picture
from grader.engine.report.comment import short_comment
from grader.engine.report.feedback import figures, write_feedback
from grader.engine.report.gradebook import gradebook_dict
from grader.engine.report.model import MSG_ALL_PASSED, MSG_FIGURE_FAILED, feedback
from grader.engine.report.render import COMMENT_CHARS, feedback_markdown
from grader.engine.results import Gradebook, StudentGrade

QIDS = [q.id for q in QUESTIONS]
SYNTAX = "03_direct_evaluation.ipynb: cell 9, line 1: syntax error (invalid syntax)"
NAMED = "03_direct_evaluation.ipynb: `mc_evaluate` was taken from cell 12"


def student(overrides: dict[str, str] | None = None, notes=(), name="ann") -> StudentGrade:
    grades = {q: question(q, (overrides or {}).get(q, "passed")) for q in QIDS}
    return StudentGrade(name, "k", grades, dict(NOTEBOOKS), list(notes))


def _all_notes(fb) -> list[str]:
    return [*fb.notes, *(n for nb in fb.notebooks for n in nb.notes),
            *(n for q in fb.questions for n in q.notes)]  # fmt: skip


def test_a_correct_student_has_no_notes_and_nothing_to_fix():
    fb = feedback(student(notes=[SYNTAX, NAMED]))
    assert _all_notes(fb) == [] and fb.fix_first == []
    assert all(not nb.failing for nb in fb.notebooks)
    assert MSG_ALL_PASSED in feedback_markdown(fb, {})


def test_notes_appear_where_they_explain_a_lost_point():
    # control of the test above: the same notes, mc_evaluate now losing points
    fb = feedback(student({"direct_evaluation.mc_evaluate": "failed"}, [SYNTAX, NAMED]))
    section = next(nb for nb in fb.notebooks if nb.topic == "direct_evaluation")
    mc = next(q for q in fb.questions if q.qid == "direct_evaluation.mc_evaluate")
    assert mc.notes == [NAMED.split(": ", 1)[1]]  # it names the function: under it
    assert section.notes == [SYNTAX.split(": ", 1)[1]]  # the notebook's own
    assert not any("not needed by any graded function" in n for n in _all_notes(fb))
    others = [nb for nb in fb.notebooks if nb.topic != "direct_evaluation"]
    assert all(not nb.notes for nb in others)


def test_which_file_was_graded_is_said_even_when_nothing_is_wrong():
    from grader.engine.intake.match import NOTE_RENAMED

    renamed = "hw1.ipynb: " + NOTE_RENAMED.format(file="hw1.ipynb", topic="bandits", how="x")
    fb = feedback(student(notes=[renamed, SYNTAX]))
    assert fb.notes == [renamed] and fb.fix_first == []


def test_a_notebook_that_could_not_be_read_is_one_fix_said_once():
    g = student({q: "not_gradable" for q in QIDS if q.startswith("model_based.")})
    for q in g.questions.values():
        if q.status == "not_gradable":
            q.message = "02_model_based.ipynb is not valid notebook JSON"
    fb = feedback(g)
    assert [(f.qid, f.gain) for f in fb.fix_first] == [("02_model_based.ipynb", "11")]
    md = feedback_markdown(fb, {})
    assert md.count("is not valid notebook JSON") == 1  # in its section, once


def test_sections_put_the_lost_points_first_with_subtotals():
    fb = feedback(student({"td_learning.ema": "partial", "td_learning.td0_online": "failed"}))
    td = next(nb for nb in fb.notebooks if nb.topic == "td_learning")
    assert [q.qid for q in td.failing] == ["td_learning.td0_online", "td_learning.ema"]
    assert len(td.passing) == 6 and td.points == "7.5" and td.max_points == "10"
    assert [f.qid for f in fb.fix_first] == ["td_learning.td0_online", "td_learning.ema"]
    assert fb.fix_first[0].gain == "2" and fb.fix_first[0].reason


def test_our_own_failure_is_never_the_students_to_fix():
    fb = feedback(student({"q_learning.q_learning": "grader_error"}))
    assert fb.fix_first == []
    control = feedback(student({"q_learning.q_learning": "failed"}))
    assert [f.qid for f in control.fix_first] == ["q_learning.q_learning"]


def _entry(g: StudentGrade, tmp_path) -> dict:
    book = Gradebook(QIDS, [g], "namespace", tmp_path)
    return gradebook_dict(book)["students"][g.student]


def test_the_lms_comment_is_short_for_everyone(tmp_path):
    statuses = {q: "failed" for q in QIDS}
    g = student(statuses, name="x" * 400)
    g.notebooks = {t: ("n" * 500) + ".ipynb" for t in NOTEBOOKS}
    for q in g.questions.values():
        q.message = "m" * 3000
        for c in q.cases:
            c.message, c.label = "v" * 3000, "l" * 800
    text = short_comment(_entry(g, tmp_path), g.student)
    assert len(text) <= COMMENT_CHARS and text.splitlines()[-1].startswith("Full feedback: ")
    # control: an ordinary student's comment holds the total, subtotals, fixes and the file
    ok = student({"td_learning.ema": "partial"})
    text = short_comment(_entry(ok, tmp_path), ok.student)
    assert text.startswith("Total: 55.5 / 56") and "04_td_learning.ipynb 9.5/10" in text
    assert "1. td_learning.ema (+0.5): a public case:" in text
    assert text.endswith("Full feedback: students/ann/feedback.html") and len(text) < 600


def test_the_class_picture_counts_reasons_and_never_our_failures(tmp_path):
    students = [
        student({"td_learning.ema": "failed"}, name="a"),
        student({"td_learning.ema": "failed"}, name="b"),
        student({"td_learning.ema": "grader_error"}, name="c"),
        student(name="d"),
    ]
    pic = class_picture(Gradebook(QIDS, students, "namespace", tmp_path))
    (ema,) = pic.reasons
    assert ema.qid == "td_learning.ema" and ema.lost_by == 2
    assert [(r.text, r.students) for r in ema.reasons] == [
        ("a public case: copy V first", 2),
        ("hidden: another input: wrong value", 2),
    ]
    assert [c.status for c in pic.rows[2].cells].count("grader_error") == 1
    assert sum(b.count for b in pic.bins) == 4 and pic.similarity is None
    (tmp_path / "similarity.html").write_text("<p>x</p>")
    assert class_picture(Gradebook(QIDS, students, "namespace", tmp_path)).similarity


def _learning(qid: str, value) -> dict | None:
    spec = get_spec(qid)
    for case, expected in zip(spec.cases(0), spec.expected(0), strict=True):
        if case.public and not case.gate and "4x3" in case.label:
            return judge_figures.figure_data(qid, case, Outcome(True, value), expected)
    raise AssertionError(qid)


def test_figure_data_is_recognised_by_content():
    expected = get_spec("q_learning.q_value_iteration").expected(0)[0]
    data = _learning("q_learning.q_value_iteration", expected * 0.5)
    assert data["kind"] == "qvalues" and np.allclose(data["yours"], expected * 0.5)
    # attack: a 12-state, 4-action model that is not the 4x3 world draws no 4x3 grid
    case = next(c for c in get_spec("q_learning.q_value_iteration").cases(0) if c.public)
    other = dict(case.plan)
    args = judge_figures.decode(other["args"])
    from grader.engine.judge.codec import encode_arg

    other["args"] = encode_arg([args[0][::-1].copy(), *args[1:]])
    fake = type(case)(case.label, other, case.judge, public=True)
    assert judge_figures.figure_data(case_id := "q_learning.q_value_iteration", fake,
                                     Outcome(True, expected), expected) is None  # fmt: skip
    assert case_id in judge_figures.FIGURES


def test_a_huge_or_missing_value_draws_clipped():
    expected = get_spec("q_learning.q_value_iteration").expected(0)[0]
    value = expected.copy()
    value[0, :] = [1.7e308, -1.7e308, float("nan"), float("inf")]
    data = _learning("q_learning.q_value_iteration", value)
    assert data["clipped"] is True and max(map(abs, np.ravel(data["yours"]))) <= 1e6
    png, view = plots.draw("q_learning.q_value_iteration", [data])
    assert png[:4] == b"\x89PNG" and "clipped" in view.alt and view.alt
    control = _learning("q_learning.q_value_iteration", expected * 0.5)
    assert control["clipped"] is False and "clipped" not in plots.draw("x", [control])[1].alt


def test_a_figure_that_fails_is_left_out_with_a_note(tmp_path, monkeypatch):
    g = student({"td_learning.td0_online": "failed"})
    g.questions["td_learning.td0_online"].cases[0].plot = {"kind": "values", "reference": []}
    monkeypatch.setitem(plots._TABLES, "values", lambda data: 1 / 0)
    drawn, failed = figures(g)
    assert drawn == {} and failed == {"td_learning.td0_online": "ZeroDivisionError"}
    write_feedback(tmp_path, g)
    md = (tmp_path / "students" / "ann" / "feedback.md").read_text()
    assert MSG_FIGURE_FAILED.format(error="ZeroDivisionError") in md
    assert g.questions["td_learning.td0_online"].points == 0.0  # the grade is untouched
    monkeypatch.undo()  # control: the same data draws when drawing works
    data = _learning("td_learning.td0_evaluate", {(1, 1): 0.5})
    g.questions["td_learning.td0_online"].cases[0].plot = data
    assert set(figures(g)[0]) == {"td_learning.td0_online"}


def test_the_class_summary_escapes_student_text(tmp_path):
    from grader.engine.report.classplot import summary_png
    from grader.engine.report.model import class_summary
    from grader.engine.report.render import summary_html

    hostile = '<script>alert(1)</script>"x'
    students = [student({"td_learning.ema": "failed"}, name=hostile), student(name="plain")]
    students[0].questions["td_learning.ema"].cases[0].label = "<img src=x onerror=alert(1)>"
    book = Gradebook(QIDS, students, "namespace", tmp_path)
    picture = class_picture(book)
    page = summary_html(picture, class_summary(book), summary_png(picture))
    assert "<script" not in page and "<img src=x" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;&#34;x" in page  # shown, as text
    assert "&lt;img src=x onerror=alert(1)&gt;" in page and ">plain<" in page


def test_what_to_fix_first_says_1_point_and_2_points():
    from grader.engine.report.render import feedback_html, gradescope_overview

    lost = {"bandits.greedy_probability": "failed", "bandits.epsilon_greedy": "failed"}
    fb = feedback(student(lost))
    for text in (feedback_markdown(fb, {}), feedback_html(fb, {}), gradescope_overview(fb)):
        assert "(up to 1 point):" in text and "(up to 2 points):" in text
        assert "(up to 1 points)" not in text
