"""Progress on stderr: a bar on a terminal, a line per student elsewhere, --quiet/--verbose."""

from __future__ import annotations

import io

from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.progress import MSG_CACHED, NORMAL, QUIET, VERBOSE, Progress
from grader.engine.results import QuestionGrade, StudentGrade


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _grade(name: str, points: float, notes=()) -> StudentGrade:
    q = QuestionGrade("bandits.greedy_probability", points, 1.0, "passed", "ok")
    return StudentGrade(name, "key", {q.qid: q}, notes=list(notes), seconds=1.25)


def test_a_line_per_student_when_not_a_terminal():
    stream = io.StringIO()
    with Progress(2, NORMAL, stream) as p:
        p.step(_grade("ada", 1.0))
        p.step(_grade("ben", 0.5, ["01_bandits.ipynb: a note"]), cached=True)
    assert stream.getvalue() == (f"[1/2] ada: 1/1 (1.2 s)\n[2/2] ben: 0.5/1 ({MSG_CACHED})\n"), (
        "one line each, notes only when verbose"
    )


def test_verbose_adds_the_notes_and_quiet_says_nothing():
    loud, silent = io.StringIO(), io.StringIO()
    with Progress(1, VERBOSE, loud) as p:
        p.step(_grade("ben", 0.5, ["01_bandits.ipynb: a note"]))
    with Progress(1, QUIET, silent) as p:
        p.step(_grade("ben", 0.5, ["01_bandits.ipynb: a note"]))
    assert loud.getvalue().splitlines()[1] == "    01_bandits.ipynb: a note"
    assert silent.getvalue() == ""


def test_a_bar_with_count_rate_and_eta_on_a_terminal():
    stream = Terminal()
    with Progress(3, NORMAL, stream) as p:
        p.step(_grade("ada", 1.0))
        p.step(_grade("ben", 1.0))
    text = stream.getvalue()
    assert "2/3" in text and "student/s" in text and "<" in text  # count, rate, time left
    assert "ben: 1/1" in text  # the postfix names the last student
    assert "[1/3] ada" not in text  # no per-student lines under the bar


def test_cli_quiet_prints_nothing_and_verbose_prints_each_student(tmp_path, capsys):
    subs = tmp_path / "subs"
    for name in ("s1", "s2"):
        samples.write(samples.stub_notebook("bandits"), subs / name / "01_bandits.ipynb")
    assert cli_main(["grade", str(subs), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    quiet = capsys.readouterr()
    assert (quiet.out, quiet.err) == ("", "")
    assert cli_main(["grade", str(subs), "--out", str(tmp_path / "v"), "--verbose"]) == 0
    verbose = capsys.readouterr()
    assert verbose.err.count("\n[") + verbose.err.startswith("[") == 2, verbose.err
    assert "s1" in verbose.out and "total" in verbose.out  # the table is printed


def test_the_line_gives_the_total_after_the_teachers_override(tmp_path, capsys):
    # the override is in OUT before the run: the line of s1 must show it, s2 (control) not
    subs, out = tmp_path / "subs", tmp_path / "out"
    for name in ("s1", "s2"):
        samples.write(samples.stub_notebook("bandits"), subs / name / "01_bandits.ipynb")
    out.mkdir()
    (out / "overrides.csv").write_text(
        "student,question,points,reason\ns1,bandits.greedy_probability,1,checked by hand\n"
    )
    assert cli_main(["grade", str(subs), "--out", str(out), "--verbose", "--jobs", "1"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("[")]
    assert any(" s1: 1/" in line for line in lines), lines
    assert any(" s2: 0/" in line for line in lines), lines
