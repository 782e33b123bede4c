"""A regrade of part of a class (``--only``, ``--student``, ``--force``) merged into OUT.

Everyone else's gradebook row, gradebook entry and feedback files stay byte for
byte as they were; the regraded student's other questions are kept.
"""

from __future__ import annotations

import csv
import io
import json
import shutil

import pytest
from conftest import done_bytes as done
from conftest import stub_bytes as stub
from conftest import write_files as write

from grader.commands import main as cli_main
from grader.engine import merge, outdir

BANDITS = ["--only", "bandits"]


def grade(subs, out, *args) -> int:
    return cli_main(["grade", str(subs), "--out", str(out), "--quiet", *args])


def snapshot(out) -> dict:
    book = json.loads((out / "gradebook.json").read_text())
    rows = {
        r["student"]: r for r in csv.DictReader(io.StringIO((out / "gradebook.csv").read_text()))
    }
    folder = out / outdir.STUDENTS
    files = {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.glob("*/feedback.*")}
    return {"book": book, "rows": rows, "files": files}


@pytest.fixture(scope="module")
def graded_once(tmp_path_factory):
    """Two stubs and the reference, graded once on 01 (the module's one first run)."""
    root = tmp_path_factory.mktemp("regrade")
    subs = write(
        root / "subs",
        {
            "ann/01_bandits.ipynb": stub(),
            "bob/01_bandits.ipynb": stub(),
            "cy/01_bandits.ipynb": done(),
        },
    )
    out = root / "out"
    assert grade(subs, out, *BANDITS) == 0
    return subs, out


@pytest.fixture
def graded(graded_once, tmp_path):
    """A copy of the graded class and its OUT (the files' times kept) for one test to
    change and regrade, and the snapshot of that OUT before it does."""
    subs, out = tmp_path / "subs", tmp_path / "out"
    shutil.copytree(graded_once[0], subs)
    shutil.copytree(graded_once[1], out)
    return subs, out, snapshot(out)


def test_student_regrade_leaves_everyone_else_byte_identical(graded):
    subs, out, before = graded
    (subs / "bob" / "01_bandits.ipynb").write_bytes(done())  # bob hands in again
    assert grade(subs, out, *BANDITS, "--student", "bob") == 0
    after = snapshot(out)
    for other in ("ann", "cy"):
        assert after["rows"][other] == before["rows"][other]
        assert after["book"]["students"][other] == before["book"]["students"][other]
        for name in ("feedback.md", "feedback.html"):
            key = f"{other}/{name}"
            assert after["files"][key] == before["files"][key]
    assert set(after["book"]["students"]) == {"ann", "bob", "cy"}
    assert after["book"]["students"]["bob"]["total"] == after["book"]["students"]["cy"]["total"]
    assert before["book"]["students"]["bob"]["total"] == 0


def test_only_one_question_keeps_every_other_question(graded):
    subs, out, before = graded
    qid = "bandits.greedy_probability"
    assert grade(subs, out, "--only", qid) == 0
    after = snapshot(out)
    assert list(after["book"]["questions"]) == list(before["book"]["questions"])
    for s, entry in before["book"]["students"].items():
        assert after["book"]["students"][s]["questions"] == entry["questions"]
        assert after["rows"][s] == before["rows"][s]


def test_force_regrades_and_unknown_student_is_refused(graded, capsys):
    subs, out, before = graded
    state = outdir.grade_state(out, "ann")
    mtime = state.stat().st_mtime_ns
    assert grade(subs, out, *BANDITS, "--student", "ann") == 0
    assert state.stat().st_mtime_ns == mtime  # nothing changed: the saved state is reused
    assert grade(subs, out, *BANDITS, "--student", "ann", "--force") == 0
    assert state.stat().st_mtime_ns != mtime
    assert snapshot(out)["book"] == before["book"]
    assert grade(subs, out, "--student", "anne") == 2
    assert "no student 'anne' in SUBMISSIONS. Did you mean 'ann'?" in capsys.readouterr().err


def test_student_into_a_fresh_out_reports_everyone_not_graded(tmp_path, capsys):
    subs = write(
        tmp_path / "subs", {"ann/01_bandits.ipynb": stub(), "bob/01_bandits.ipynb": stub()}
    )
    assert grade(subs, tmp_path / "out", *BANDITS, "--student", "ann") == 1
    err = capsys.readouterr().err
    assert merge.MSG_NOT_SELECTED.format(student="bob", source="bob") in err


def test_overrides_are_applied_shown_and_kept_by_a_regrade(graded, capsys):
    from grader.engine import overrides

    subs, out, before = graded
    (out / overrides.OVERRIDES).write_text(
        "student,question,points,reason\n"
        "ann,bandits.greedy_probability,1,answer written in a markdown cell\n"
        "nobody,bandits.greedy_probability,1,typo\n"
        "ann,bandits.greedy_probability,99,too many\n",
        encoding="utf-8",
    )
    assert grade(subs, out, *BANDITS) == 1  # two rows refused
    err = capsys.readouterr().err
    assert (
        overrides.MSG_BAD_ROW.format(file="overrides.csv", line=3, why="no student 'nobody'") in err
    )
    after = snapshot(out)
    ann = after["book"]["students"]["ann"]
    assert ann["questions"]["bandits.greedy_probability"]["points"] == 1
    assert ann["total"] == before["book"]["students"]["ann"]["total"] + 1
    message = overrides.MSG_OVERRIDDEN.format(
        points="1", max="1", was="0", reason="answer written in a markdown cell"
    )
    assert ann["questions"]["bandits.greedy_probability"]["message"] == message
    assert message.encode() in after["files"]["ann/feedback.md"]
    assert after["files"]["bob/feedback.md"] == before["files"]["bob/feedback.md"]
    # a regrade of ann keeps the override; removing the row takes it out of the feedback
    assert grade(subs, out, *BANDITS, "--student", "ann", "--force") == 1
    assert snapshot(out)["book"]["students"]["ann"] == ann
    (out / overrides.OVERRIDES).write_text("student,question,points,reason\n", encoding="utf-8")
    assert grade(subs, out, *BANDITS) == 0
    assert snapshot(out)["files"]["ann/feedback.md"] == before["files"]["ann/feedback.md"]
