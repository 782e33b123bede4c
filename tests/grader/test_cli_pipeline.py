"""The command line around the engine: determinism, resuming, errors, Gradescope, validate.

``gradescope build`` and ``run_autograder`` end to end are in ``test_gradescope_contract.py``,
which runs them once for all its checks."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import notebook, write_class

from assignments.questions import questions_for
from grader.commands import gradescope
from grader.commands import main as cli_main
from grader.engine import outdir, report
from grader.engine.pipeline import grade_class

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def small_class(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("small-class")
    bad = "def ema(xs, alpha, x0=0.0):\n    return np.zeros(len(xs))\n"
    students = {
        f"s{i}": {"td_learning": notebook("td_learning", {"ema": bad} if i % 2 else {})}
        for i in range(4)
    }
    return write_class(root / "subs", students)


@pytest.fixture(scope="module")
def graded_small(small_class, tmp_path_factory) -> Path:
    """OUT of the small class graded once from nothing (the API, ``--jobs 2``, on
    td_learning): the fresh run that the tests below compare with, or resume from in a
    copy of their own (they never write into this one)."""
    out = tmp_path_factory.mktemp("small-graded") / "out"
    assert grade_class(small_class, out, only=["td_learning"], jobs=2, progress=False).regraded == 4
    return out


def test_two_runs_write_identical_gradebooks(small_class, graded_small, tmp_path):
    """A second run, through the command line, writes what the fresh run wrote."""
    out = tmp_path / "b"
    args = ["grade", str(small_class), "--out", str(out), "--quiet", "--only", "td_learning"]
    assert cli_main([*args, "--jobs", "2"]) == 0
    for name in ("gradebook.csv", "gradebook.json", "summary.txt"):
        assert (graded_small / name).read_bytes() == (out / name).read_bytes(), name
    book = json.loads((out / "gradebook.json").read_text())
    assert book["students"]["s1"]["questions"]["td_learning.ema"]["points"] < 1
    assert book["students"]["s0"]["total"] == 10


def test_resume_skips_students_already_graded(small_class, graded_small, tmp_path):
    # copies of the class and of its fresh OUT (graded once, all 4: the fixture asserts
    # it), the files' times kept: a touched file here leaves the others' class as it was
    subs, out = tmp_path / "subs", tmp_path / "out"
    shutil.copytree(small_class, subs)
    shutil.copytree(graded_small, out)
    again = grade_class(subs, out, only=["td_learning"], progress=False)
    assert again.regraded == 0
    (subs / "s2" / "04_td_learning.ipynb").touch()  # same content: still skipped
    assert grade_class(subs, out, only=["td_learning"], progress=False).regraded == 0
    outdir.grade_state(out, "s3").unlink()  # as if interrupted before s3 finished
    (out / "students" / "s3" / f"{report.TMP_PREFIX}feedback.md.123").write_text("half a file")
    third = grade_class(subs, out, only=["td_learning"], progress=False)
    assert third.regraded == 1
    assert not list(out.rglob(report.TMP_PREFIX + "*"))
    assert grade_class(subs, out, only=["td_learning.ema"], progress=False).regraded == 4


def test_interrupted_run_finishes_when_started_again(small_class, graded_small, tmp_path):
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "grader",
        "grade",
        str(small_class),
        "--out",
        str(out),
        "--only",
        "td_learning",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not outdir.saved_grades(out):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(outdir.saved_grades(out))
    assert 1 <= done < 4
    for path in out.rglob("*.json"):
        json.loads(path.read_text())  # nothing half-written
    book = grade_class(small_class, out, only=["td_learning"], progress=False)
    assert book.regraded == 4 - done
    # what a run from nothing writes (the fixture's fresh run)
    assert (out / "gradebook.json").read_bytes() == (graded_small / "gradebook.json").read_bytes()


def test_teacher_errors_are_messages_with_suggestions(tmp_path, capsys, small_class):
    assert (
        cli_main(
            [
                "grade",
                str(small_class),
                "--out",
                str(tmp_path / "o"),
                "--only",
                "bandits.epsilon_greedyy",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert (
        "unknown question id 'bandits.epsilon_greedyy'. Did you mean "
        "'bandits.epsilon_greedy'" in err
    )
    assert cli_main(["grade", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert "the submissions folder" in capsys.readouterr().err  # test_paths.py: the wording


def test_python_dash_m_grader_grade(small_class, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "grader",
            "grade",
            str(small_class),
            "--out",
            str(out),
            "--only",
            "td_learning.ema",
            "--jobs",
            "2",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "[4/4]" in proc.stderr  # the progress display
    assert "s1" in proc.stdout and "graded 4 students" in proc.stdout
    rows = (out / "gradebook.csv").read_text().splitlines()
    assert (
        rows[0] == "student,name,lms_id,total,max_total,penalty,final,td_learning,td_learning.ema"
    )
    f = rows[2].split(",")
    assert f[:3] == ["s1", "s1", ""] and (f[3:5] == ["0", "1"] or f[3].startswith("0."))


def test_gradescope_run_needs_its_layout(tmp_path):
    from grader.errors import GradescopeLayoutError

    with pytest.raises(GradescopeLayoutError, match="ROOT/submission"):
        gradescope.run(tmp_path)


def test_validate_command(monkeypatch, capsys):
    """``validate`` end to end on one notebook (02, the quickest to grade): it builds the
    reference and the stubs, grades them twice and compares.  What it checks on every
    question, test_grading_classes.py checks on the session's reference class (full
    marks, zero, and a second run byte for byte the same), which is graded anyway."""
    from grader.commands import validate

    monkeypatch.setattr(validate, "TOPICS", ("model_based",))
    monkeypatch.setattr(validate, "QUESTIONS", questions_for("model_based"))
    assert cli_main(["validate"]) == 0
    n = len(questions_for("model_based"))
    assert f"validated {n} questions in 1 notebooks" in capsys.readouterr().out
