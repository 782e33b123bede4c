"""Grades back into the LMS: each export parsed back with the LMS's own column rules.

Canvas (Grades > Import) matches a row on ``ID`` (the Canvas user id; then SIS
User ID, SIS Login ID), requires the five columns ``Student, ID, SIS User ID,
SIS Login ID, Section`` and reads every further column as an assignment.  Moodle
(the offline grading worksheet) matches on ``Identifier`` = ``Participant <id>``
and reads ``Grade`` and ``Feedback comments``.  Sources in
:mod:`grader.engine.report.export`.
"""

from __future__ import annotations

import csv
import io
import json
import re

import pytest
from conftest import done_bytes as done
from conftest import stub_bytes as stub
from conftest import write_files as write

from grader.commands import main as cli_main
from grader.engine.report import export

ONLY = ["--only", "bandits.greedy_probability"]


def canvas_import(text: str) -> tuple[list[str], dict[str, dict[str, str]]]:
    """Canvas's rules, plain file: the five identity columns, then assignments; rows keyed on ID."""
    rows = list(csv.DictReader(io.StringIO(text)))
    header = list(rows[0]) if rows else []
    assert header[:5] == export.CANVAS_COLUMNS
    return header[5:], {r["ID"]: r for r in rows}


def moodle_import(text: str) -> dict[str, dict[str, str]]:
    """Moodle's rules: ``Identifier`` is ``Participant <id>``; Grade and Feedback comments."""
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(rows[0]) == export.MOODLE_COLUMNS
    out = {}
    for r in rows:
        assert r["Identifier"].startswith(export.MOODLE_PARTICIPANT)
        out[r["Identifier"][len(export.MOODLE_PARTICIPANT) :]] = r
    return out


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """A Canvas class and a Moodle class, graded once (one question) for every test here."""
    root = tmp_path_factory.mktemp("export")
    canvas = write(
        root / "canvas",
        {
            "smithjohn_12345_67890_01_bandits.ipynb": done(),
            "garcíanúñezjosé_33333_67893_01_bandits.ipynb": stub(),
        },
    )
    assert cli_main(["grade", str(canvas), "--out", str(root / "c-out"), "--quiet", *ONLY]) == 0
    moodle = write(
        root / "moodle",
        {
            "José García-Núñez_345678_assignsubmission_file/01_bandits.ipynb": done(),
            "José García-Núñez_345678_assignsubmission_onlinetext/onlinetext.html": b"x",
            "Ann Lee_111111_assignsubmission_file/01_bandits.ipynb": stub(),
        },
    )
    assert cli_main(["grade", str(moodle), "--out", str(root / "m-out"), "--quiet", *ONLY]) == 0
    return root


def _run(out, lms, roster, *extra) -> tuple[int, str]:
    target = roster.with_name(roster.stem + ".import.csv")
    argv = ["export", str(out), "--to", lms, "--roster", str(roster), "--out", str(target), *extra]
    status = cli_main(argv)
    return status, target.read_bytes().decode("utf-8") if target.exists() else ""


def _final(out, student) -> float:
    return json.loads((out / "gradebook.json").read_text())["students"][student]["final"]


CANVAS_ROSTERS = {  # what Canvas's gradebook_exporter.rb writes, option by option
    "plain": (
        "Student,ID,SIS User ID,SIS Login ID,Section,Old quiz (11),RL kit (777),Current Score\n"
        "    Points Possible,,,,,10,1,(read only)\n"
        '"Smith, John",12345,S1,jsmith,Sec A,-,,50\n'
        '"García Núñez, José",33333,S3,jgarcia,Sec A,4,,40\n'
        '"Nobody, Ann",44444,S4,anobody,Sec B,5,,0\n'
    ),
    "semicolon-bom-comma": (
        "\ufeffStudent;ID;SIS User ID;SIS Login ID;Section;Old quiz (11);RL kit (777)\r\n"
        "    Points Possible;;;;;10,00;1,00\r\n"
        "Smith, John;12345;S1;jsmith;Sec A;-;\r\n"
        "García Núñez, José;33333;S3;jgarcia;Sec A;4,50;\r\n"
        "Nobody, Ann;44444;S4;anobody;Sec B;5,00;\r\n"
    ),
    "last-first": (
        "LastName,FirstName,ID,SIS Login ID,Section,Old quiz (11),RL kit (777)\n"
        ",,,,,Manual Posting,\n"
        "    Points Possible,,,,,10,1\n"
        "Smith,John,12345,jsmith,Sec A,EX,\n"
        "García Núñez,José,33333,jgarcia,Sec A,4,\n"
        "Nobody,Ann,44444,anobody,Sec B,5,\n"
    ),
}


def canvas_importer(text: str) -> tuple[dict[str, str], dict[str, dict[str, float | None]]]:
    """Canvas's gradebook_importer.rb, the rules that decide what an import does: a BOM
    dropped, ``;`` detected, the identity columns skipped, each other column matched by
    the id in ``Title (id)`` (else it is a NEW assignment), rows matched on ID, the
    Points Possible row skipped, decimal commas converted, blank = no change."""
    text = text.removeprefix("\ufeff")
    delimiter = (
        ";" if text.split("\n", 1)[0].count(";") > text.split("\n", 1)[0].count(",") else ","
    )
    rows = list(csv.reader(io.StringIO(text), delimiter=delimiter))
    header = rows[0]
    assert "ID" in header and ("Student" in header or "LastName" in header)
    fixed = export.CANVAS_FIXED
    columns = {
        h: (re.search(r"\((\d+)\)$", h).group(1) if re.search(r"\((\d+)\)$", h) else "NEW")
        for h in header
        if h not in fixed and not export.CANVAS_TOTALS.search(h)
    }
    grades: dict[str, dict[str, float | None]] = {}
    for row in rows[1:]:
        cells = dict(zip(header, row, strict=False))
        if not cells.get("ID") or row[0].strip() == "Points Possible":
            continue
        for h in columns:
            v = cells.get(h, "").strip()
            grades.setdefault(h, {})[cells["ID"]] = (
                None
                if v in ("", "-") or not re.fullmatch(r"[\d.,]+", v)
                else float(v.replace(",", "."))
            )
    return columns, grades


@pytest.mark.parametrize("variant", sorted(CANVAS_ROSTERS))
def test_canvas_export_fills_the_rosters_own_column_and_keeps_every_other_byte(
    graded, tmp_path, variant, capsys
):
    out = graded / "c-out"
    roster = tmp_path / "roster.csv"
    original = CANVAS_ROSTERS[variant].encode("utf-8")
    roster.write_bytes(original)
    status, text = _run(out, "canvas", roster, "--assignment", "RL kit")
    assert status == 0, capsys.readouterr().err
    columns, grades = canvas_importer(text)
    assert columns["RL kit (777)"] == "777"  # the existing assignment, never a NEW one
    assert "NEW" not in columns.values()
    john = _final(out, "smithjohn_12345")
    assert john > 0 and grades["RL kit (777)"]["12345"] == round(john, 2)
    assert grades["RL kit (777)"]["33333"] == 0  # a stub
    assert grades["RL kit (777)"]["44444"] == 0  # handed in nothing, the class fully graded
    # every byte of every other cell as the roster had it (a '-' stays '-', BOM, CRLF)
    column = roster_cells(original.decode("utf-8"), variant).index("RL kit (777)")
    before, after = original.decode("utf-8").splitlines(True), text.splitlines(True)
    assert len(before) == len(after)
    delimiter = ";" if "semicolon" in variant else ","
    for b, a in zip(before, after, strict=True):
        bf, af = _split(b, delimiter), _split(a, delimiter)
        assert bf[:column] + bf[column + 1 :] == af[:column] + af[column + 1 :]
    assert text.startswith("\ufeff") == original.startswith(b"\xef\xbb\xbf")


def test_a_roster_cell_a_spreadsheet_would_run_gets_its_apostrophe_a_dash_does_not(
    graded, tmp_path
):
    roster = tmp_path / "roster.csv"
    roster.write_text(
        CANVAS_ROSTERS["plain"].replace('"Nobody, Ann"', '"=HYPERLINK(x)"').replace("Sec B", "@x")
    )
    status, text = _run(graded / "c-out", "canvas", roster, "--assignment", "RL kit")
    assert status == 0
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[4][:6] == ["'=HYPERLINK(x)", "44444", "S4", "anobody", "'@x", "5"]
    assert rows[2][5] == "-"  # the LMS's own "no grade" stays as it is


def roster_cells(text: str, variant: str) -> list[str]:
    return _split(
        text.removeprefix("\ufeff").splitlines()[0], ";" if "semicolon" in variant else ","
    )


def _split(line: str, delimiter: str) -> list[str]:
    """A line's raw fields (the rosters above quote nothing that holds a line break)."""
    return next(csv.reader([line.rstrip("\r\n")], delimiter=delimiter))


def test_canvas_points_possible_is_read_and_scaled_or_refused(graded, tmp_path, capsys):
    out = graded / "c-out"
    roster = tmp_path / "roster.csv"
    roster.write_text(CANVAS_ROSTERS["plain"].replace(",10,1,(read", ",10,100,(read"))
    status, _ = _run(out, "canvas", roster, "--assignment", "777")
    assert status == 2
    assert (
        export.MSG_MAX_DIFFERS.format(column="RL kit (777)", lms_max="100", ours="1")
        in capsys.readouterr().err
    )
    status, text = _run(out, "canvas", roster, "--assignment", "777", "--scale")
    assert status == 0
    _, grades = canvas_importer(text)
    assert grades["RL kit (777)"]["12345"] == round(_final(out, "smithjohn_12345") * 100, 2)
    # without --assignment, a roster of several assignments is refused with the list
    status, _ = _run(out, "canvas", roster)
    assert status == 2 and "Old quiz (11); RL kit (777)" in capsys.readouterr().err


MOODLE_WORKSHEET = (
    "Identifier,Full name,Email address,Status,Grade,Maximum grade,Grade can be changed,"
    "Last modified (submission),Last modified (grade),Feedback comments\n"
    "Participant 345678,José García-Núñez,jose@example.edu,Submitted,,{max},Yes,-,-,\n"
    "Participant 111111,Ann Lee,ann@example.edu,Submitted,,{max},Yes,-,-,\n"
    "Participant 999999,Bo Chen,bo@example.edu,No submission,,{max},Yes,-,-,\n"
)


def moodle_importer(text: str) -> dict[str, float]:
    """Moodle's offline grading import: Identifier, Grade and Last modified (grade)
    required; the id after ``Participant``; a grade above the maximum skipped."""
    rows = list(csv.DictReader(io.StringIO(text.removeprefix("\ufeff"))))
    assert {"Identifier", "Grade", "Last modified (grade)"} <= set(rows[0])
    got = {}
    for r in rows:
        pid = re.search(r"(\d+)$", r["Identifier"]).group(1)
        if not r["Grade"].strip():
            continue
        grade = float(r["Grade"].replace(",", "."))
        if grade <= float(r["Maximum grade"].replace(",", ".")):  # else: out of range, skipped
            got[pid] = grade
    return got


def test_moodle_worksheet_scaled_to_its_maximum_grade(graded, tmp_path, capsys):
    out = graded / "m-out"
    roster = tmp_path / "worksheet.csv"
    roster.write_text(MOODLE_WORKSHEET.format(max="100.00"))
    status, _ = _run(out, "moodle", roster)
    assert status == 2 and "add --scale" in capsys.readouterr().err  # raw 1/100 refused
    status, text = _run(out, "moodle", roster, "--scale")
    assert status == 0
    got = moodle_importer(text)
    jose = _final(out, "José_García-Núñez_345678")
    assert got == {"345678": round(jose * 100, 2), "111111": 0.0, "999999": 0.0}
    assert got["345678"] == 100.0  # in range: Moodle keeps it
    # the control: a worksheet whose maximum is the grader's imports raw points
    roster.write_text(MOODLE_WORKSHEET.format(max="1,00"))
    status, text = _run(out, "moodle", roster)
    assert status == 0 and moodle_importer(text)["345678"] == jose


def test_an_incomplete_or_partial_out_exports_nobody_as_an_invented_zero(graded, tmp_path, capsys):
    subs = graded / "canvas"
    partial = tmp_path / "partial"
    args = ["grade", str(subs), "--out", str(partial), "--quiet", *ONLY]
    assert cli_main([*args, "--student", "smithjohn_12345"]) == 1  # the others not selected
    roster = tmp_path / "roster.csv"
    roster.write_text(CANVAS_ROSTERS["plain"])
    status, text = _run(partial, "canvas", roster, "--assignment", "RL kit")
    assert status == 1
    _, grades = canvas_importer(text)
    assert grades["RL kit (777)"]["12345"] == round(_final(partial, "smithjohn_12345"), 2)
    assert grades["RL kit (777)"]["33333"] is None and grades["RL kit (777)"]["44444"] is None
    err = capsys.readouterr().err
    assert "García Núñez, José: not in OUT's gradebook" in err
    # an interrupted run: the gradebook says incomplete
    book = json.loads((graded / "c-out" / "gradebook.json").read_text())
    book["grader"]["incomplete"] = True
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    (stopped / "gradebook.json").write_text(json.dumps(book))
    status, text = _run(stopped, "canvas", roster, "--assignment", "RL kit")
    assert status == 1
    _, grades = canvas_importer(text)
    assert grades["RL kit (777)"]["44444"] is None
    assert export.WHY_INCOMPLETE in capsys.readouterr().err


def test_one_lms_id_is_never_two_rows(graded):
    book = json.loads((graded / "c-out" / "gradebook.json").read_text())
    first = next(iter(book["students"].values()))
    book["students"]["impostor"] = {**first, "name": "impostor"}
    with pytest.raises(export.ExportError, match="one LMS id for several students"):
        export.canvas_csv(book, "RL kit")


def test_moodle_plain_export_and_missing_ids_fail(graded, tmp_path, capsys):
    out = graded / "m-out"
    target = tmp_path / "moodle.csv"
    assert cli_main(["export", str(out), "--to", "moodle", "--out", str(target)]) == 0
    rows = moodle_import(target.read_text(encoding="utf-8"))
    assert set(rows) == {"345678", "111111"}  # one row per person, both plugins merged
    assert rows["345678"]["Full name"] == "José García-Núñez"
    assert float(rows["345678"]["Grade"]) == float(rows["345678"]["Maximum grade"]) > 0
    assert rows["111111"]["Grade"] == "0"
    # a plain folder has no LMS id: exported with a warning and exit status 1
    plain = write(tmp_path / "plain", {"alice/01_bandits.ipynb": stub()})
    assert cli_main(["grade", str(plain), "--out", str(tmp_path / "o2"), "--quiet", *ONLY]) == 0
    capsys.readouterr()
    assert cli_main(["export", str(tmp_path / "o2"), "--to", "canvas"]) == 1
    err = capsys.readouterr().err
    assert export.NOTE_NO_LMS_ID.format(student="alice", lms="Canvas") in err


def test_export_refuses_a_folder_without_gradebook(tmp_path, capsys):
    assert cli_main(["export", str(tmp_path), "--to", "moodle"]) == 2
    assert export.MSG_NO_GRADEBOOK.format(out=tmp_path) in capsys.readouterr().err


def test_questions_lists_every_question(capsys):
    from assignments.questions import QUESTIONS

    assert cli_main(["questions"]) == 0
    text = capsys.readouterr().out
    assert all(q.id in text for q in QUESTIONS)
    assert text.strip().endswith(f"{len(QUESTIONS)} questions, 56 points")


def test_a_student_the_grader_failed_on_is_left_blank_never_imported_as_zero(tmp_path):
    """A grader_error (a worker that could not start, our failure) must not become a
    0 in the LMS: the gradebook CSV leaves it blank, both exports leave the grade
    blank (the LMS keeps what it had) and warn."""
    from pathlib import Path

    from grader.engine.report.gradebook import gradebook_csv, gradebook_dict
    from grader.engine.results import Gradebook, QuestionGrade, StudentGrade

    qid = "bandits.greedy_probability"
    ok = StudentGrade("ann_1", "k", {qid: QuestionGrade(qid, 1.0, 1.0, "passed", "ok")})
    ok.lms_id = "1"
    failed = StudentGrade(
        "bo_2", "k", {qid: QuestionGrade(qid, 0.0, 1.0, "grader_error", "not graded")}
    )
    failed.lms_id = "2"
    book = Gradebook([qid], [ok, failed], "namespace", Path(tmp_path))
    rows = {r["student"]: r for r in csv.DictReader(io.StringIO(gradebook_csv(book)))}
    assert rows["ann_1"]["total"] == "1" and rows["ann_1"][qid] == "1"
    assert rows["bo_2"]["total"] == "" and rows["bo_2"]["final"] == "" and rows["bo_2"][qid] == ""
    data = json.loads(json.dumps(gradebook_dict(book)))
    canvas = export.canvas_csv(data, "RL kit")
    _, by_id = canvas_import(canvas.text)
    assert by_id["1"]["RL kit"] == "1" and by_id["2"]["RL kit"] == ""
    assert any(w.startswith("bo_2") and "not graded" in w for w in canvas.warnings)
    moodle = export.moodle_csv(data)
    assert moodle_import(moodle.text)["2"]["Grade"] == ""
    assert moodle_import(moodle.text)["1"]["Grade"] == "1"


def test_each_lms_download_graded_and_exported_lands_on_the_right_person(tmp_path, capsys):
    """Canvas unzipped into its folder (an online text only, an anonymous id) and a
    flat Moodle download zipped in a wrapping folder, graded end to end: everyone
    once, under their own id, and the import file read back by each LMS's rules."""
    import zipfile

    canvas = write(
        tmp_path / "c" / "submissions",
        {
            "smithjohn_LATE_12345_67890_01_bandits.ipynb": done(),
            "leeann_44444_text.html": b"<p>answers in text</p>",
            "anon_48213_55555_01_bandits.ipynb": done(),
        },
    )
    out = tmp_path / "c-out"
    assert cli_main(["grade", str(canvas.parent), "--out", str(out), "--quiet", *ONLY]) == 0
    book = json.loads((out / "gradebook.json").read_text())
    assert {s["lms_id"] for s in book["students"].values()} == {"12345", "44444", ""}
    ann = book["students"]["leeann_44444"]
    assert ann["final"] == 0 and any("online text entry" in n for n in ann["notes"])
    roster = tmp_path / "roster.csv"
    roster.write_text(
        "Student,ID,SIS User ID,SIS Login ID,Section,RL kit (9)\n    Points Possible,,,,,1\n"
        '"Smith, John",12345,,,A,\n"Lee, Ann",44444,,,A,\n"Hidden, Person",77777,,,A,\n'
    )
    status, text = _run(out, "canvas", roster)
    assert status == 1  # the anonymous student cannot be placed: said so
    assert "anon_48213" in capsys.readouterr().err
    _, grades = canvas_importer(text)
    assert grades["RL kit (9)"] == {
        "12345": _final(out, "smithjohn_12345"),
        "44444": 0.0,
        "77777": None,
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(
            "RL-Bandits-77/José García-Núñez_345678_assignsubmission_file_01_bandits.ipynb", done()
        )
        zf.writestr("RL-Bandits-77/Ann Lee_111111_assignsubmission_file_01_bandits.ipynb", stub())
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "RL-Bandits-77.zip").write_bytes(buf.getvalue())
    mout = tmp_path / "m-out"
    assert cli_main(["grade", str(tmp_path / "m"), "--out", str(mout), "--quiet", *ONLY]) == 0
    sheet = tmp_path / "sheet.csv"
    sheet.write_text(MOODLE_WORKSHEET.format(max="1.00"))
    status, text = _run(mout, "moodle", sheet)
    assert status == 0
    assert moodle_importer(text) == {
        "345678": _final(mout, "José_García-Núñez_345678"),
        "111111": 0.0,
        "999999": 0.0,
    }
