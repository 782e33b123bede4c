"""Every LMS layout, wherever its root is: each person once, under their own id.

The downloads are built from the LMS's own naming (``lib/content_zipper.rb`` of
Canvas, ``mod/assign/classes/downloader.php`` of Moodle, Gradescope's
``submission_metadata.yml``; see :mod:`grader.engine.intake.layouts`), then placed
as a teacher meets them: loose in SUBMISSIONS, as the class zip, unzipped into its
own folder, and one folder deeper.  Then the attacks of an upload that speaks
for the LMS, each beside its honest control.
"""

from __future__ import annotations

import io
import zipfile

import pytest
from conftest import done_bytes as done
from conftest import stub_bytes as stub
from conftest import write_files as write

from grader.engine import intake
from grader.engine.intake import collect, layouts, people

GS_YML = """\
submission_9001:
  :submitters:
  - :name: Zoë Brontë
    :sid: '1001'
    :email: zoe@example.edu
  :created_at: 2026-12-01 10:00:00.000000000 -08:00
  :score: 0.0
  :history:
  - :id: 8001
    :created_at: 2026-11-20 09:00:00.000000000 -08:00
submission_9002:
  :submitters:
  - :name: Ann Lee
    :sid: '1002'
  - :name: Partner Person
    :sid: '1003'
  :created_at: 2026-12-01 11:00:00.000000000 -08:00
"""
DOWNLOADS = {
    "canvas": {
        "smithjohn_LATE_12345_67891_01_bandits-1.ipynb": done(),
        "smithjohn_12345_67890_01_bandits.ipynb": stub(),
        "smithjohn_22222_67892_01_bandits.ipynb": done(),
        "garcíanúñezjosé_33333_text.html": b"<p>my answers</p>",  # online text only
        "anon_48213_55555_01_bandits.ipynb": done(),  # an all-digit anonymous id
    },
    "moodle": {
        "José García-Núñez_345678_assignsubmission_file/01_bandits.ipynb": done(),
        "José García-Núñez_345678_assignsubmission_onlinetext/onlinetext.html": b"x",
        "Ann Lee_111111_assignsubmission_file/01_bandits.ipynb": stub(),
        "Participant_222222_assignsubmission_file/01_bandits.ipynb": done(),
    },
    "moodle-flat": {
        "José García-Núñez_345678_assignsubmission_file_01_bandits.ipynb": done(),
        "Ann Lee_111111_assignsubmission_file_01_bandits.ipynb": stub(),
    },
    "gradescope": {
        "submission_metadata.yml": GS_YML.encode(),
        "submission_9001/01_bandits.ipynb": done(),
        "submission_9002/01_bandits.ipynb": stub(),
    },
}
PEOPLE = {
    "canvas": {
        "smithjohn_12345": "12345",
        "smithjohn_22222": "22222",
        "garcíanúñezjosé_33333": "33333",
        "anon_48213": "",  # no user id: an anonymous id is not one
    },
    "moodle": {
        "José_García-Núñez_345678": "345678",
        "Ann_Lee_111111": "111111",
        "Participant_222222": "222222",
    },
    "moodle-flat": {"José_García-Núñez_345678": "345678", "Ann_Lee_111111": "111111"},
    "gradescope": {
        "Zoë_Brontë_1001": "1001",
        "Ann_Lee_1002": "1002",
        "Partner_Person_1003": "1003",
    },
}


def zip_bytes(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def place(root, files: dict[str, bytes], how: str):
    """A download as a teacher meets it."""
    root.mkdir()
    if how == "loose":
        write(root, files)
    elif how == "zip":
        (root / "submissions.zip").write_bytes(zip_bytes(files))
    elif how == "zip-of-folder":  # the unzipped folder zipped again
        (root / "all.zip").write_bytes(zip_bytes({f"export/{k}": v for k, v in files.items()}))
    elif how == "unzipped":  # double-clicking submissions.zip
        write(root / "submissions", files)
    elif how == "nested":
        write(root / "Downloads" / "assignment_77_export", files)
    return root


@pytest.mark.parametrize("how", ["loose", "zip", "zip-of-folder", "unzipped", "nested"])
@pytest.mark.parametrize("lms", sorted(DOWNLOADS))
def test_every_person_once_under_their_own_id_wherever_the_root_is(tmp_path, lms, how):
    found = intake.discover_class(place(tmp_path / "subs", DOWNLOADS[lms], how))
    got = {s.student: s.lms_id for s in found.submissions}
    assert got == PEOPLE[lms]
    assert not found.problems


def test_the_control_a_plain_class_is_a_folder_per_student(tmp_path):
    """A folder of one student's notebooks (no LMS names) is that one student."""
    found = intake.discover_class(write(tmp_path / "s", {"alice/01_bandits.ipynb": done()}))
    assert [s.student for s in found.submissions] == ["alice"]


def test_nobody_is_lost_online_text_and_pdf_are_people_with_a_note(tmp_path):
    files = {
        **DOWNLOADS["canvas"],
        "doejane_55555_67895_report.pdf": b"%PDF-1.4",
    }
    subs = {
        s.student: s for s in intake.discover_class(place(tmp_path / "s", files, "zip")).submissions
    }
    jose = subs["garcíanúñezjosé_33333"]
    assert jose.files == []
    assert people.NOTE_ONLINE_TEXT.format(file="garcíanúñezjosé_33333_text.html") in jose.notes
    pdf = subs["doejane_55555"]
    assert any(n.startswith("nothing handed in was a notebook") for n in pdf.notes)


def test_lateness_comes_from_the_lms_only(tmp_path):
    gs = {
        s.lms_id: s
        for s in intake.discover_class(
            place(tmp_path / "g", DOWNLOADS["gradescope"], "zip")
        ).submissions
    }
    # the submission's own :created_at: (10:00 -08:00), not its :history:'s attempt
    assert gs["1001"].submitted_at == layouts.parse_time("2026-12-01 18:00:00 +00:00")
    assert gs["1001"].submitted_from == "lms"
    canvas = {
        s.lms_id: s
        for s in intake.discover_class(
            place(tmp_path / "c", DOWNLOADS["canvas"], "zip")
        ).submissions
    }
    # LATE says late, never how late; the zip's member dates (its making) never count
    assert canvas["12345"].late is True and canvas["12345"].submitted_at is None
    assert canvas["22222"].late is False and canvas["22222"].submitted_at is None


# ----------------------------------------------------------------------- forgeries
def test_a_students_zip_of_canvas_named_files_is_that_students_own(tmp_path):
    """Mallory's Canvas upload is a zip holding a file named like Jane's: Jane is
    graded on her own notebook, Mallory on the file she uploaded."""
    forged = zip_bytes({"doejane_99999_11111_01_bandits-9.ipynb": stub()})
    files = {
        "doejane_99999_70001_01_bandits.ipynb": done(),
        "mallory_88888_70002_homework.zip": forged,
    }
    subs = {
        s.lms_id: s for s in intake.discover_class(place(tmp_path / "s", files, "zip")).submissions
    }
    assert sorted(subs) == ["88888", "99999"]
    assert [f.data for f in subs["99999"].files] == [done()]  # Jane's own, nothing added
    assert [f.name for f in subs["88888"].files] == [
        "homework.zip/doejane_99999_11111_01_bandits-9.ipynb"
    ]


def test_a_per_student_zip_with_its_own_metadata_is_that_students_own(tmp_path):
    """Bob's zip carries a submission_metadata.yml naming a classmate, dated 2001:
    in a folder-per-student class it is Bob's files, under Bob's id, with no time."""
    yml = (
        "submission_1:\n  :submitters:\n  - :name: bob\n    :sid: '42'\n"
        "  :created_at: 2001-01-01 00:00:00 +00:00\n"
    )
    bob = zip_bytes(
        {"submission_metadata.yml": yml.encode(), "submission_1/01_bandits.ipynb": stub()}
    )
    root = write(tmp_path / "s", {"bob/01_bandits.ipynb": done(), "alice/01_bandits.ipynb": done()})
    (root / "carol.zip").write_bytes(bob)
    found = intake.discover_class(root)
    subs = {s.student: s for s in found.submissions}
    assert sorted(subs) == ["alice", "bob", "carol"]
    assert subs["carol"].lms_id == "" and subs["carol"].submitted_at is None
    assert subs["bob"].files[0].data == done()


def test_a_folder_of_many_lms_people_beside_students_is_never_one_student(tmp_path):
    root = write(tmp_path / "s", {"alice/01_bandits.ipynb": done()})
    write(root / "section2", DOWNLOADS["canvas"])
    found = intake.discover_class(root)
    assert [s.student for s in found.submissions] == ["alice"]
    assert found.problems == [
        collect.MSG_DOWNLOAD_BESIDE.format(file="section2", n=4, layout="canvas")
    ]
    # the control: two section downloads side by side are both read
    both = write(tmp_path / "two", {})
    write(both / "section1", DOWNLOADS["canvas"])
    write(
        both / "section2",
        {"leeann_44444_67894_01_bandits.ipynb": done(), "bo_45454_1_01_bandits.ipynb": stub()},
    )
    found = intake.discover_class(both)
    assert {s.lms_id for s in found.submissions} == {
        "12345",
        "22222",
        "33333",
        "",
        "44444",
        "45454",
    }


# ----------------------------------------------------------------------- bounds
def test_numbers_and_dates_from_a_submission_are_bounded(tmp_path):
    nines = "9" * 5000
    assert layouts.attempt_number(f"01_bandits-{nines}.ipynb") == 0
    assert layouts.attempt_number("01_bandits-12.ipynb") == 12
    assert layouts.parse_time("9999-12-31 23:59:00 -23:59") is None
    assert layouts.parse_time("2026-12-31 23:59:00 -23:59") is not None
    assert layouts.canvas_file(f"x_{nines}_1_01_bandits.ipynb") is None
    root = tmp_path / "s"  # only a zip's member can carry such a name
    root.mkdir()
    (root / "al.zip").write_bytes(zip_bytes({f"01_bandits-{nines}.ipynb": done()}))
    (sub,) = intake.discover(root)
    assert intake.match_topics(sub)["bandits"].nb is not None


def test_per_person_limits_apply_after_grouping(tmp_path):
    """45 loose files under one Canvas user id are one person's: the limit of
    notebooks per person holds; another person's files are untouched."""
    files = {f"mallory_88888_{700 + i}_copy{i:02d}.ipynb": b"{}" for i in range(45)}
    files["doejane_99999_70001_01_bandits.ipynb"] = done()
    subs = {s.lms_id: s for s in intake.discover_class(write(tmp_path / "s", files)).submissions}
    readable = [f for f in subs["88888"].files if f.data is not None]
    assert len(readable) == intake.MAX_NOTEBOOKS
    assert any("were not read" in n for n in subs["88888"].notes)
    assert len(subs["99999"].files) == 1


def test_a_damaged_latest_upload_is_said_so_and_the_graded_file_named(tmp_path):
    files = {
        "doejane_99999_70001_01_bandits.ipynb": done(),
        "doejane_99999_70002_01_bandits-1.ipynb": b'{"cells": [',  # the last upload, cut off
    }
    (sub,) = intake.discover(write(tmp_path / "s", files))
    t = intake.match_topics(sub)["bandits"]
    assert t.file == "01_bandits.ipynb" and t.nb is not None
    # on the submission as a whole: the feedback shows it even at full marks
    (note,) = [n for n in sub.notes if n.startswith("your latest upload")]
    assert "01_bandits-1.ipynb" in note and "graded 01_bandits.ipynb, an earlier upload" in note
    # the control: a readable latest upload is graded, with no such note
    files["doejane_99999_70002_01_bandits-1.ipynb"] = done()
    (sub,) = intake.discover(write(tmp_path / "t", files))
    t = intake.match_topics(sub)["bandits"]
    assert t.file == "01_bandits-1.ipynb"
    assert not [n for n in sub.notes + t.notes if n.startswith("your latest upload")]


def test_late_without_a_recorded_time_invents_no_penalty(tmp_path):
    from grader.engine import late
    from grader.engine.results import QuestionGrade, StudentGrade

    policy = late.LatePolicy(late.parse_deadline("2026-12-01T23:59+01:00"), 10.0)
    qid = "bandits.greedy_probability"
    q = {qid: QuestionGrade(qid, 8.0, 10.0, "partial", "")}
    marked = StudentGrade("a", "k", dict(q), late=True)  # Canvas LATE, no time
    assert late.penalty_of(marked, policy) == (0.0, late.NOTE_LATE_UNKNOWN)
    # the teacher's time: one day and a bit late, in the deadline's own zone
    (tmp_path / late.TIMES_FILE).write_text("student,submitted_at\na,2026-12-02T23:59:30+00:00\n")
    late.save_policy(tmp_path, "2026-12-01T23:59+01:00", 10.0, "day")
    (g,) = late.apply_and_write(tmp_path, [StudentGrade("a", "k", dict(q), late=True)])
    assert g.penalty == 2.0 and "2026-12-03T00:59+01:00" in g.notes[-1]
    # a forged year 9999 is no time at all, never a crash; nor a penalty invented
    forged = StudentGrade("b", "k", dict(q), submitted_at=253402300799.0 + 86340)
    assert late.penalty_of(forged, policy) == (0.0, late.NOTE_TIME_UNKNOWN)
    on_time = StudentGrade("c", "k", dict(q), late=False)  # Canvas: not marked late
    assert late.penalty_of(on_time, policy) == (0.0, "")


def test_summary_and_table_say_incomplete_late_and_final(tmp_path):
    """summary.txt opens with INCOMPLETE after a stop and lists per student what was
    missing, damaged, late (time unknown) or timed out; the table shows the final
    total after the penalty.  The control: a plain on-time student is not listed."""
    from grader.engine.late import NOTE_LATE_UNKNOWN
    from grader.engine.report import attention
    from grader.engine.report.gradebook import print_gradebook, summary_text
    from grader.engine.results import Gradebook, QuestionGrade, StudentGrade

    qid, other = "bandits.greedy_probability", "bandits.epsilon_greedy"

    def grade(student, status, message="", penalty=0.0, notes=()):
        qs = {q: QuestionGrade(q, 1.0, 1.0, status, message) for q in (qid, other)}
        g = StudentGrade(student, "k", qs, notes=list(notes))
        g.penalty = penalty
        return g

    ok = grade("ontime_1", "passed")
    late = grade("smithjohn_LATE_12345678901234567890_12345", "passed", penalty=0.5)
    unknown = grade("jane_99999", "passed", notes=[NOTE_LATE_UNKNOWN])
    missing = grade("bo_1", "not_gradable", "no notebook for this topic was found (expected x)")
    slow = grade("al_2", "passed")
    slow.questions[other] = QuestionGrade(other, 0.0, 1.0, "timeout", "timed out")
    book = Gradebook([qid, other], [ok, late, unknown, missing, slow], "namespace", tmp_path)
    book.incomplete = True
    text = summary_text(book)
    assert text.startswith(attention.MSG_INCOMPLETE.format(n=5))
    assert "  jane_99999: " + attention.ITEM_LATE_UNKNOWN in text
    assert "  bo_1: " + attention.ITEM_MISSING.format(files="01_bandits.ipynb") in text
    assert "  al_2: " + attention.ITEM_TIMEOUT.format(qids=other) in text
    assert "ontime_1" not in text.split(attention.MSG_LOOK_HEAD.format(n=4))[1]
    book.incomplete = False
    assert not summary_text(book).startswith("INCOMPLETE")
    buf = io.StringIO()
    print_gradebook(book, buf)
    row = next(line for line in buf.getvalue().splitlines() if line.startswith("smithjohn"))
    assert row.split()[0].endswith("_12345")  # the LMS id is never cut off
    assert row.split()[-2:] == ["-0.5", "1.5"]  # the penalty, then the final total


def test_a_long_name_is_cut_never_the_lms_id(tmp_path):
    files = {  # a file name holds at most 255 bytes
        "a" * 220 + "_12345_67890_01_bandits.ipynb": done(),
        "b" * 200 + "_22222_67891_01_bandits.ipynb": done(),
    }
    subs = intake.discover(write(tmp_path / "s", files))
    ids = sorted(s.student for s in subs)
    assert [i.rsplit("_", 1)[1] for i in ids] == ["12345", "22222"]
    assert all(len(i) <= intake.read.MAX_ID for i in ids)


def test_a_gradescope_submission_without_its_folder_is_still_a_person(tmp_path):
    files = {k: v for k, v in DOWNLOADS["gradescope"].items() if "9002" not in k}
    found = intake.discover_class(place(tmp_path / "s", files, "zip"))
    assert sorted(s.student for s in found.submissions) == sorted(PEOPLE["gradescope"])
    assert [s.files for s in found.submissions if s.lms_id == "1003"] == [[]]


def test_a_late_upload_that_is_a_zip_keeps_the_lms_late_marker(tmp_path):
    """The unpacking of a person's zip keeps what the LMS said of it (LATE), and gives
    it no time of its own (its members dated 2001 count for nothing)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(zipfile.ZipInfo("01_bandits.ipynb", date_time=(2001, 1, 1, 0, 0, 0)), done())
    files = {
        "doejane_LATE_99999_70001_hw.zip": buf.getvalue(),
        "smithjohn_12345_70002_hw.zip": buf.getvalue(),  # the control: not marked late
    }
    subs = {s.lms_id: s for s in intake.discover(place(tmp_path / "s", files, "zip"))}
    assert (subs["99999"].late, subs["99999"].submitted_at) == (True, None)
    assert (subs["12345"].late, subs["12345"].submitted_at) == (False, None)
    assert intake.match_topics(subs["99999"])["bandits"].nb is not None
