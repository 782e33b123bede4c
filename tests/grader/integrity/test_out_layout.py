"""No student id can meet a file of the grader's, and no state file can crash a run.

A student id is a submission's folder or file name, so it can be any name the
grader writes itself (``overridden``, ``canvas-import.csv``, ``grades``...).
Students live in ``OUT/students/`` apart from every file the grader writes
(:mod:`grader.engine.outdir`): a class of such ids is graded, graded again with an
override, and exported to both LMSs, and every grade is the honest control's.
Then the saved state is damaged in every way it can be (a folder, a fifo, a list,
another shape, another student's): each damaged student is graded again, the
intact ones are reused, and the run never stops.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest
from conftest import done_bytes, points, stub_bytes, write_files

from grader.commands import main as cli_main
from grader.engine import outdir
from grader.engine.overrides import OVERRIDES

QID = "bandits.greedy_probability"
#: ids that are (or were) names of the grader's own files and folders
GRADER_NAMES = [
    "overridden",
    "overridden.json",
    "canvas-import.csv",
    "moodle-import.csv",
    "summary.png",
    "students",
    "grades",
    "running",
    "late-policy.json",
]


def _grade(subs, out, *args: str) -> dict:
    assert cli_main(["grade", str(subs), "--out", str(out), "--quiet", "--only", QID, *args]) == 0
    return json.loads((out / "gradebook.json").read_text())


@pytest.fixture(scope="module")
def named_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("out-layout")
    files = {f"{name}/01_bandits.ipynb": done_bytes() for name in GRADER_NAMES}
    files["ann/01_bandits.ipynb"] = done_bytes()  # the control
    files["bob/01_bandits.ipynb"] = stub_bytes()  # the override's student
    subs, out = write_files(root / "subs", files), root / "out"
    _grade(subs, out)
    (out / OVERRIDES).write_text(f"student,question,points,reason\nbob,{QID},1,by hand\n")
    book = _grade(subs, out)  # the state of every student is read back here
    again = _grade(subs, out)  # and the overrides' record here
    return subs, out, book, again


def _id(book: dict, source: str) -> str:
    """The id intake gave the folder ``source`` (one it reserves gets a prefix)."""
    (sid,) = [s for s, e in book["students"].items() if e["source"] == source]
    return sid


def test_ids_named_like_the_graders_files_are_graded_as_the_control(named_class):
    _subs, out, book, again = named_class
    assert again == book
    control = points(book, "ann")
    assert control == {QID: 1.0}
    for name in GRADER_NAMES:
        sid = _id(book, name)
        assert points(book, sid) == control, name
        assert (outdir.student_folder(out, sid) / "feedback.md").is_file()
    assert points(book, "bob") == {QID: 1.0}  # the override, kept by the regrade


def test_the_graders_files_stay_files_and_exports_are_written(named_class):
    _subs, out, book, _again = named_class
    for name in ("gradebook.csv", "gradebook.json", "summary.txt", "summary.png"):
        assert (out / name).is_file(), name
    assert json.loads(outdir.overridden_record(out).read_text()) == ["bob"]
    for lms in ("canvas", "moodle"):
        assert cli_main(["export", str(out), "--to", lms]) in (0, 1)  # 1: no LMS ids
        target = out / f"{lms}-import.csv"
        assert target.is_file()
        assert "canvas-import.csv" in target.read_text(encoding="utf-8-sig")
    assert sorted(p.name for p in (out / outdir.STUDENTS).iterdir()) == sorted(book["students"])


# --------------------------------------------------------------------------- damaged state
def _damage(out, student: str, how: str) -> None:
    path = outdir.grade_state(out, student)
    good = json.loads(path.read_text())
    path.unlink()
    if how == "folder":
        path.mkdir()
        (path / "x").write_text("{}")
    elif how == "fifo":
        os.mkfifo(path)  # reading it would block for ever
    elif how == "list":
        path.write_text(json.dumps([good]))
    elif how == "shape":
        path.write_text(json.dumps({**good, "questions": {QID: {"points": "all"}}}))
    elif how == "other_student":
        path.write_text(json.dumps({**good, "student": "someone_else"}))
    elif how == "truncated":
        path.write_text(json.dumps(good)[:100])
    elif how == "link":
        os.symlink(outdir.grade_state(out, "ann"), path)


DAMAGE = ["folder", "fifo", "list", "shape", "other_student", "truncated", "link"]


def test_a_state_file_not_as_the_grader_wrote_it_is_graded_again(tmp_path):
    names = [f"s_{how}" for how in DAMAGE]
    files = {f"{n}/01_bandits.ipynb": done_bytes() for n in [*names, "ann"]}
    subs, out = write_files(tmp_path / "subs", files), tmp_path / "out"
    before = _grade(subs, out)
    kept = outdir.grade_state(out, "ann").stat().st_mtime_ns
    for name, how in zip(names, DAMAGE, strict=True):
        _damage(out, name, how)
    outdir.overridden_record(out).write_text(json.dumps({"not": "a list"}))
    shutil.rmtree(outdir.running_folder(out))
    outdir.running_folder(out).write_text("a file where a folder belongs")
    after = _grade(subs, out)
    assert after["students"] == before["students"]
    assert outdir.grade_state(out, "ann").stat().st_mtime_ns == kept  # intact: reused
    for name in names:
        state = outdir.grade_state(out, name)
        if state.is_file() and not state.is_symlink():  # rewritten by the regrade
            assert json.loads(state.read_text())["student"] == name
    assert outdir.running_folder(out).is_dir()


@pytest.mark.parametrize(
    "value",
    ['{"student": "ann", "key": 1, "questions": {}}', "[]", "null", '"ann"', "{", "\ud800"],
)
def test_read_back_refuses_every_other_shape(tmp_path, value):
    (tmp_path / ".grader-state" / "grades").mkdir(parents=True)
    outdir.grade_state(tmp_path, "ann").write_text(value, errors="surrogatepass")
    assert outdir.load_grade(tmp_path, "ann") is None


def test_read_back_takes_what_the_grader_wrote(tmp_path):
    from grader.engine.results import QuestionGrade, StudentGrade

    g = StudentGrade("ann", "k", {QID: QuestionGrade(QID, 1.0, 1.0, "passed", "ok")})
    (tmp_path / ".grader-state" / "grades").mkdir(parents=True)
    outdir.grade_state(tmp_path, "ann").write_text(json.dumps(g.to_dict()))
    assert outdir.load_grade(tmp_path, "ann", "k").to_dict() == g.to_dict()
    assert outdir.load_grade(tmp_path, "ann", "other key") is None


@pytest.mark.parametrize(
    "policy",
    [
        {"deadline": 5, "percent": 10},
        {"deadline": "2026-12-01T23:59+01:00", "percent": 10, "unit": "week"},
        {"deadline": "2026-12-01T23:59+01:00", "percent": "nan"},
        {"deadline": "not a date", "percent": 10},
        [{"deadline": "2026-12-01T23:59+01:00", "percent": 10}],
        "folder",
    ],
)
def test_a_late_policy_not_as_the_grader_writes_it_is_no_policy(tmp_path, policy):
    from grader.engine import late

    path = tmp_path / late.POLICY_FILE
    if policy == "folder":
        path.mkdir()
    else:
        path.write_text(json.dumps(policy))
    assert late.load_policy(tmp_path) is None
    path.unlink() if path.is_file() else path.rmdir()
    late.save_policy(tmp_path, "2026-12-01T23:59+01:00", 10, "day")  # the control
    assert late.load_policy(tmp_path).percent == 10.0
