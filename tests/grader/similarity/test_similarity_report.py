"""The report's files: what they say first, escaped, linked; the grade untouched.

The end-to-end test grades a small class through the command line with
``--similarity`` (one question, three students: an original, a disguised copy of
it, and a renamed copy of the reference) and reads what it wrote.
"""

from __future__ import annotations

import json

import pytest
from fixtures.classes import notebook, write_class
from fixtures.copies import COPIES, ORIGINAL, REFERENCE_COPY

from grader.commands import main as cli_main
from grader.engine.kept import code_path
from grader.similarity import report
from grader.similarity.compare import compare_codes
from grader.similarity.corpus import Code, reference_code

HOSTILE = '=HYPERLINK("x")<script>alert(1)</script>'


def _code(owner: str, qid: str, source: str) -> Code:
    return Code(owner, "", qid, qid.split(".")[1], source)


def test_the_html_says_first_what_it_is_not_and_escapes_every_student_text():
    qid = "bandits.run_testbed"
    src = "import assignments\nimport numpy as np\n\n" + ORIGINAL["run_testbed"]
    hostile_src = src.replace("# ", "# </pre><script>x()</script> ")
    copy_src = "import assignments\nimport numpy as np\n\n" + COPIES["renamed"]["run_testbed"]
    ref = reference_code()[qid]
    cmp = compare_codes(
        [
            _code(HOSTILE, qid, hostile_src + "\n# </pre><img src=x onerror=y>\n"),
            _code("copier", qid, copy_src),
            _code("leak", qid, ref.source),
        ]
    )
    html = report.render_html(cmp)
    assert html.index(report.MSG_VERDICT) < html.index("Matches the reference solution")
    assert html.index("Matches the reference solution") < html.index("Per function")
    assert "<script>" not in html and "<img" not in html
    assert "&lt;script&gt;" in html
    assert 'class="hit"' in html  # the shared lines are highlighted
    csv_text = report.render_csv(cmp)
    rows = [line.split(",") for line in csv_text.splitlines()]
    assert rows[0] == report.CSV_HEADER
    assert any(r[1] == "reference" and r[2] == "leak" for r in rows)
    assert "=HYPERLINK" not in csv_text.replace("'=HYPERLINK", "")  # made inert


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("similarity-class")
    students = {
        "olga": {"bandits": notebook("bandits", ORIGINAL)},
        "pete": {"bandits": notebook("bandits", COPIES["all_at_once"])},
        "quin": {"bandits": notebook("bandits", REFERENCE_COPY)},
    }
    write_class(root / "subs", students)
    out = root / "out"
    status = cli_main(
        ["grade", str(root / "subs"), "--out", str(out), "--quiet", "--jobs", "2",
         "--only", "bandits.epsilon_greedy", "--similarity"]
    )  # fmt: skip
    assert status == 0
    return out


def test_grade_with_similarity_writes_the_report_and_changes_no_grade(graded):
    out = graded
    book = (out / "gradebook.json").read_bytes()
    rows = (out / "similarity.csv").read_text().splitlines()
    assert "bandits.epsilon_greedy,pair,olga,pete" in "\n".join(rows)
    assert "bandits.epsilon_greedy,reference,quin,reference solution" in "\n".join(rows)
    assert not [r for r in rows if "quin" in r and ",pair," in r]
    assert "similarity.html" in (out / "summary.txt").read_text()
    assert 'href="similarity.html"' in (out / "summary.html").read_text()
    # the kept code is the teacher's, plain data
    kept = json.loads(code_path(out, "olga").read_text())
    assert "def epsilon_greedy" in kept["functions"]["bandits.epsilon_greedy"]["source"]
    assert code_path(out, "olga").stat().st_mode & 0o077 == 0
    # the command alone, again: the same report, the gradebook byte for byte as it was
    html = (out / "similarity.html").read_text()
    assert cli_main(["similarity", str(out)]) == 0
    assert (out / "gradebook.json").read_bytes() == book
    assert (out / "similarity.html").read_text() == html
    assert (out / "summary.txt").read_text().count("similarity.html") == 1
    assert (out / "summary.html").read_text().count('href="similarity.html"') == 1


def test_an_earlier_class_is_added_with_against(graded, tmp_path):
    earlier = tmp_path / "OUT_2025"
    earlier.mkdir()
    (earlier / "gradebook.json").write_text(json.dumps({"students": {"olga": {}}}))
    code_path(earlier, "olga").parent.mkdir(parents=True)
    code_path(earlier, "olga").write_text(code_path(graded, "olga").read_text())
    assert cli_main(["similarity", str(graded), "--against", str(earlier)]) == 0
    rows = (graded / "similarity.csv").read_text()
    assert "OUT_2025/olga" in rows  # last year's olga against this year's copies


def test_a_folder_without_a_graded_class_is_refused(tmp_path, capsys):
    assert cli_main(["similarity", str(tmp_path)]) == 2
    assert "grade the class first" in capsys.readouterr().err
