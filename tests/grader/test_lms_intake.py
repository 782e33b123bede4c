"""LMS downloads in: every person graded once, under the right id, with the right file.

The fixtures follow the documented formats (see :mod:`grader.engine.intake.layouts`
for the sources):

* Canvas "Download Submissions": flat files
  ``<name>[_late]_<user_id>_<submission_id>_<original>[-<n>].<ext>``, loose or as
  the class's ``submissions.zip``;
* Moodle "Download all submissions": ``<Full Name>_<participant id>_assignsubmission_
  <plugin>_/`` folders, ``file`` and ``onlinetext`` of one person, loose or zipped;
* Gradescope "Export Submissions": ``submission_metadata.yml`` beside
  ``submission_<id>/`` folders, in ``assignment_<id>_export/``.
"""

from __future__ import annotations

import io
import json
import os
import zipfile

import pytest
from conftest import done_bytes as done
from conftest import stub_bytes as stub
from conftest import write_files as write

from grader.commands import main as cli_main
from grader.engine import intake
from grader.engine.intake.layouts import (
    attempt_number,
    canvas_file,
    gradescope_metadata,
    moodle_folder,
)
from grader.errors import OutputFolderError, SubmissionsNotFoundError


def zip_bytes(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


CANVAS = {
    "smithjohn_12345_67890_01_bandits.ipynb": stub(),
    "smithjohn_late_12345_67891_01_bandits-1.ipynb": done(),
    # the same sortable name, another person (another user id)
    "smithjohn_22222_67892_01_bandits.ipynb": done(),
    "garcíanúñezjosé_33333_67893_01_bandits.ipynb": stub(),
}
MOODLE = {
    "José García-Núñez_345678_assignsubmission_file_/01_bandits.ipynb": done(),
    "José García-Núñez_345678_assignsubmission_onlinetext_/onlinetext.html": b"<p>hi</p>",
    "Ann Lee_111111_assignsubmission_file_/01_bandits.ipynb": stub(),
    "Ann Lee_222222_assignsubmission_file_/01_bandits.ipynb": done(),
}
GRADESCOPE_YML = """\
submission_9001:
  :submitters:
  - :name: Zoë Brontë
    :sid: '1001'
    :email: zoe@example.edu
  :created_at: 2026-12-01 10:00:00.000000000 -08:00
  :score: 0.0
submission_9002:
  :submitters:
  - :name: Ann Lee
    :sid: '1002'
    :email: ann@example.edu
  - :name: Partner Person
    :sid: '1003'
    :email: partner@example.edu
  :created_at: 2026-12-01 11:00:00.000000000 -08:00
"""


def by_id(found: intake.ClassIntake) -> dict[str, intake.Submission]:
    return {s.student: s for s in found.submissions}


# ----------------------------------------------------------------------- the names
def test_layout_names_parse_and_reject():
    c = canvas_file("smithjohn_late_12345_67891_01_bandits-1.ipynb")
    assert (c.name, c.late, c.user_id, c.submission_id) == ("smithjohn", True, "12345", "67891")
    assert c.original == "01_bandits-1.ipynb" and attempt_number(c.original) == 1
    assert canvas_file("01_bandits.ipynb") is None
    assert canvas_file("my_notebook_final.ipynb") is None
    m = moodle_folder("José García-Núñez_345678_assignsubmission_onlinetext_")
    assert (m.name, m.participant, m.plugin) == ("José García-Núñez", "345678", "onlinetext")
    assert moodle_folder("José García-Núñez") is None
    assert attempt_number("01_bandits (2).ipynb") == 2 and attempt_number("01_bandits.ipynb") == 0
    meta = gradescope_metadata(GRADESCOPE_YML)
    assert [m["name"] for m in meta["submission_9001"].submitters] == ["Zoë Brontë"]
    # a group: every submitter, each with their own id
    assert [m["sid"] for m in meta["submission_9002"].submitters] == ["1002", "1003"]
    assert meta["submission_9002"].created_at == "2026-12-01 11:00:00.000000000 -08:00"


# ----------------------------------------------------------------------- canvas
@pytest.mark.parametrize("zipped", [False, True])
def test_canvas_flat_files_loose_or_as_the_class_zip(tmp_path, zipped):
    root = tmp_path / "subs"
    if zipped:
        root.mkdir()
        (root / "submissions.zip").write_bytes(zip_bytes(CANVAS))
    else:
        write(root, CANVAS)
    found = intake.discover_class(root)
    subs = by_id(found)
    assert sorted(subs) == ["garcíanúñezjosé_33333", "smithjohn_12345", "smithjohn_22222"]
    john = subs["smithjohn_12345"]
    assert (john.lms_id, john.late, john.layout) == ("12345", True, "canvas")
    assert sorted(f.name for f in john.files) == ["01_bandits-1.ipynb", "01_bandits.ipynb"]
    t = intake.match_topics(john)["bandits"]
    assert t.file == "01_bandits-1.ipynb"  # the later attempt, not the stub
    assert t.notes == [
        intake.NOTE_DUPLICATE.format(
            other="01_bandits.ipynb", topic="01_bandits.ipynb", chosen="01_bandits-1.ipynb"
        )
    ]
    assert subs["garcíanúñezjosé_33333"].display_name == "garcíanúñezjosé"
    assert not found.problems
    if zipped:
        assert found.notes == [
            intake.collect.NOTE_CLASS_ARCHIVE.format(file="submissions.zip", layout="canvas")
        ]


# ----------------------------------------------------------------------- moodle
@pytest.mark.parametrize("zipped", [False, True])
def test_moodle_folders_one_person_per_participant(tmp_path, zipped):
    root = tmp_path / "subs"
    if zipped:
        root.mkdir()
        (root / "assignment-1.zip").write_bytes(zip_bytes(MOODLE))
    else:
        write(root, MOODLE)
    subs = by_id(intake.discover_class(root))
    # two Ann Lees are two people; both plugins of José are one
    assert sorted(subs) == ["Ann_Lee_111111", "Ann_Lee_222222", "José_García-Núñez_345678"]
    jose = subs["José_García-Núñez_345678"]
    assert (jose.display_name, jose.lms_id) == ("José García-Núñez", "345678")
    assert [f.name for f in jose.files] == ["01_bandits.ipynb"]


# ----------------------------------------------------------------------- gradescope
def test_gradescope_export(tmp_path):
    root = tmp_path / "subs"
    root.mkdir()
    files = {
        "assignment_77_export/submission_metadata.yml": GRADESCOPE_YML.encode(),
        "assignment_77_export/submission_9001/01_bandits.ipynb": done(),
        "assignment_77_export/submission_9002/01_bandits.ipynb": stub(),
    }
    (root / "assignment_77_export.zip").write_bytes(zip_bytes(files))
    subs = by_id(intake.discover_class(root))
    # the group of two: each member under their own id, with the group's files
    assert sorted(subs) == ["Ann_Lee_1002", "Partner_Person_1003", "Zoë_Brontë_1001"]
    assert subs["Zoë_Brontë_1001"].display_name == "Zoë Brontë"
    assert subs["Partner_Person_1003"].files[0].data == subs["Ann_Lee_1002"].files[0].data
    # unzipped: the same people
    write(tmp_path / "loose", {k.split("/", 1)[1]: v for k, v in files.items()})
    assert sorted(by_id(intake.discover_class(tmp_path / "loose"))) == sorted(subs)


# ----------------------------------------------------------------------- identity
def test_two_folders_with_one_id_stay_two_people(tmp_path):
    root = write(
        tmp_path / "subs",
        {"Ann Lee/01_bandits.ipynb": done(), "Ann_Lee/01_bandits.ipynb": stub()},
    )
    found = intake.discover_class(root)
    assert [s.student for s in found.submissions] == ["Ann_Lee", "Ann_Lee-2"]
    note = intake.NOTE_COLLISION.format(
        source="Ann Lee", other="Ann_Lee", base="Ann_Lee", ids="Ann_Lee, Ann_Lee-2"
    )
    assert found.notes == [note] and note in found.submissions[0].notes
    # distinct names give no note
    write(tmp_path / "other", {"Ann/01_bandits.ipynb": stub(), "Bob/01_bandits.ipynb": stub()})
    assert intake.discover_class(tmp_path / "other").notes == []


def test_loose_notebooks_are_reported_and_out_inside_is_refused(tmp_path):
    root = write(tmp_path / "subs", {"alice/01_bandits.ipynb": stub(), "stray.ipynb": stub()})
    found = intake.discover_class(root)
    assert found.problems == [intake.MSG_LOOSE.format(file="stray.ipynb")]
    only_loose = write(tmp_path / "loose", {"a.ipynb": stub(), "b.ipynb": stub()})
    with pytest.raises(SubmissionsNotFoundError, match="but 2 notebooks that fit no layout"):
        intake.discover_class(only_loose)
    with pytest.raises(OutputFolderError) as err:
        intake.discover_class(root, root / "out")
    assert str(err.value) == intake.MSG_OUT_INSIDE.format(out=root / "out", submissions=root)
    assert not (root / "out").exists()
    with pytest.raises(OutputFolderError):
        intake.discover_class(root, tmp_path)
    intake.discover_class(root, tmp_path / "out")  # beside it: accepted


def test_too_deep_is_reported_as_too_deep(tmp_path):
    deep = "a/b/c/d/e/01_bandits.ipynb"
    root = write(tmp_path / "subs", {f"alice/{deep}": stub(), "bob/x/01_bandits.ipynb": stub()})
    subs = by_id(intake.discover_class(root))
    assert intake.MSG_TOO_DEEP.format(file=deep, limit=intake.MAX_DEPTH) in subs["alice"].notes
    assert [f.name for f in subs["bob"].files] == ["x/01_bandits.ipynb"]


def test_latest_attempt_by_time_when_there_is_no_number(tmp_path):
    root = write(
        tmp_path / "subs", {"al/01_bandits.ipynb": done(), "al/old/01_bandits.ipynb": stub()}
    )
    os.utime(root / "al/old/01_bandits.ipynb", (1_000_000, 1_000_000))
    sub = intake.discover_class(root).submissions[0]
    assert intake.match_topics(sub)["bandits"].file == "01_bandits.ipynb"
    os.utime(root / "al/01_bandits.ipynb", (999_999, 999_999))
    sub = intake.discover_class(root).submissions[0]
    assert intake.match_topics(sub)["bandits"].file == "old/01_bandits.ipynb"


# ----------------------------------------------------------------------- end to end
def test_grade_a_canvas_download_end_to_end(tmp_path, capsys):
    root = write(tmp_path / "subs", {**CANVAS, "stray.ipynb": stub()})
    out = tmp_path / "out"
    status = cli_main(
        ["grade", str(root), "--out", str(out), "--quiet", "--only", "bandits.greedy_probability"]
    )
    assert status == 1  # stray.ipynb was not graded
    assert intake.MSG_LOOSE.format(file="stray.ipynb") in capsys.readouterr().err
    book = json.loads((out / "gradebook.json").read_text())
    assert sorted(book["students"]) == [
        "garcíanúñezjosé_33333",
        "smithjohn_12345",
        "smithjohn_22222",
    ]
    john = book["students"]["smithjohn_12345"]
    assert (john["name"], john["lms_id"], john["late"]) == ("smithjohn", "12345", True)
    assert john["notebooks"]["bandits"] == "01_bandits-1.ipynb"
    assert john["total"] == john["max_total"] > 0  # the finished attempt was graded
    assert book["students"]["garcíanúñezjosé_33333"]["total"] == 0
    assert book["intake"]["not_graded"] == [intake.MSG_LOOSE.format(file="stray.ipynb")]
    from grader.engine.report.model import MSG_NOT_GRADED_HEAD

    assert MSG_NOT_GRADED_HEAD.format(n=1) in (out / "summary.txt").read_text()
    feedback = (out / "students" / "smithjohn_12345" / "feedback.md").read_text()
    assert "| 01_bandits-1.ipynb |" in feedback  # the file graded, named in the feedback
    assert any(
        "graded 01_bandits-1.ipynb" in n and "01_bandits.ipynb was ignored" in n
        for n in john["notes"]
    )


# ----------------------------------------------------------------------- late policy
def test_late_policy_from_the_lms_and_from_file_times(tmp_path, capsys):
    from grader.engine import late

    root = tmp_path / "subs"
    root.mkdir()
    files = {
        "submission_metadata.yml": GRADESCOPE_YML.encode(),  # 9001 at 10:00 -08:00 = 18:00Z
        "submission_9001/01_bandits.ipynb": done(),
        "submission_9002/01_bandits.ipynb": done(),  # 11:00 -08:00 = 19:00Z
    }
    write(root, files)
    out = tmp_path / "out"
    args = [
        "grade",
        str(root),
        "--out",
        str(out),
        "--quiet",
        "--only",
        "bandits.greedy_probability",
    ]
    assert cli_main([*args, "--deadline", "2026-12-01T18:30+00:00", "--late-unit", "hour"]) == 0
    book = json.loads((out / "gradebook.json").read_text())
    zoe, ann = book["students"]["Zoë_Brontë_1001"], book["students"]["Ann_Lee_1002"]
    assert (zoe["penalty"], zoe["final"]) == (0, zoe["total"])  # on time
    assert ann["penalty"] == round(ann["max_total"] * 0.10, 4)  # 30 min late: one hour
    assert ann["final"] == round(ann["total"] - ann["penalty"], 4)
    note = [n for n in ann["notes"] if "after the deadline" in n]
    assert note and "(the LMS)" in note[0]
    assert "after the deadline" in (out / "students" / "Ann_Lee_1002" / "feedback.md").read_text()
    # the policy is kept: a run without the flags applies it again
    assert cli_main(args) == 0
    assert json.loads((out / "gradebook.json").read_text())["students"]["Ann_Lee_1002"] == ann
    with pytest.raises(late.LatePolicyError):
        late.parse_deadline("next friday")
    assert cli_main([*args, "--deadline", "next friday"]) == 2
    assert "is not a date and time" in capsys.readouterr().err


# ----------------------------------------------------------------------- nobody disappears
def test_zips_and_other_files_inside_a_class_archive_are_never_dropped(tmp_path):
    """A student who uploaded a zip to Canvas, one who uploaded only a PDF, a Moodle
    folder holding only a zip, and one holding only text: each is a person of the
    class, graded on the notebooks inside or told that nothing was a notebook."""
    inner = zip_bytes({"hw/01_bandits.ipynb": done()})
    canvas = {
        "smithjohn_12345_67890_01_bandits.ipynb": done(),
        "leeann_44444_67894_homework.zip": inner,
        "doejane_55555_67895_report.pdf": b"%PDF-1.4",
    }
    root = tmp_path / "canvas"
    root.mkdir()
    (root / "submissions.zip").write_bytes(zip_bytes(canvas))
    subs = by_id(intake.discover_class(root))
    assert sorted(subs) == ["doejane_55555", "leeann_44444", "smithjohn_12345"]
    assert intake.match_topics(subs["leeann_44444"])["bandits"].nb is not None
    pdf = subs["doejane_55555"]
    assert [f.problem for f in pdf.files] == [
        intake.collect.MSG_NOT_A_NOTEBOOK.format(file="doejane_55555_67895_report.pdf")
    ]
    moodle = {
        "Ann Lee_111111_assignsubmission_file_/hw.zip": inner,
        "Bo Chen_333333_assignsubmission_onlinetext_/onlinetext.html": b"<p>sorry</p>",
    }
    root = tmp_path / "moodle"
    root.mkdir()
    (root / "all.zip").write_bytes(zip_bytes(moodle))
    subs = by_id(intake.discover_class(root))
    assert sorted(subs) == ["Ann_Lee_111111", "Bo_Chen_333333"]
    assert intake.match_topics(subs["Ann_Lee_111111"])["bandits"].nb is not None
    assert subs["Bo_Chen_333333"].files == []  # there, with nothing to grade


def test_a_loose_canvas_upload_that_is_no_notebook_is_a_person_with_a_reason(tmp_path):
    root = write(
        tmp_path / "subs",
        {"doejane_55555_67895_report.pdf": b"%PDF-1.4", **dict(list(CANVAS.items())[:1])},
    )
    subs = by_id(intake.discover_class(root))
    assert "doejane_55555" in subs
    assert subs["doejane_55555"].files[0].problem.startswith("doejane_55555_67895_report.pdf")
