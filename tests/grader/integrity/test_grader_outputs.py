"""What a student controls cannot forge, break or smuggle anything into the grader's outputs.

Student text reaches every output: a display name (the LMS writes it into file
and folder names), exception messages and type names, printed output, file
names inside a zip.  Each output escapes it its own way (:mod:`grader.engine.
report.text`); each check here has its attacks (with variations: other fields,
other markers, other magnitudes) beside an honest control it must leave as it is.
Then one class, graded once through the command line and exported to both LMSs,
holds a control and one student per attack: the run finishes with status 0,
nothing else is touched, and every file is checked as a teacher or a
spreadsheet would read it.
"""

from __future__ import annotations

import csv
import io
import json
import re

import nbformat
import numpy as np
import pytest

from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.judge.codec import WrongType, decode
from grader.engine.judge.verdict import fmt
from grader.engine.report import text

FORMULAS = ["=1+2", '=HYPERLINK("http://x","y")', "+SUM(A1)", "-2+3", "@cmd", "\t=1", "\r=1"]
HONEST_CELLS = ["Ann Lee", "O'Brien", "José García-Núñez", "-0.5", "3", "+1", "1.5e-3", ""]


# --------------------------------------------------------------------------- CSV
@pytest.mark.parametrize("cell", FORMULAS)
def test_a_formula_in_a_csv_cell_is_text(cell):
    got = text.csv_cell(cell)
    assert got.startswith("'") and not got[1:].startswith(("\t", "\r"))


@pytest.mark.parametrize("cell", HONEST_CELLS)
def test_names_and_numbers_in_csv_cells_are_kept(cell):
    assert text.csv_cell(cell) == cell
    assert text.csv_cell(2.5) == 2.5 and text.csv_cell(-1) == -1


# --------------------------------------------------------------------------- Markdown
STRUCTURE = [  # what a value could open: a heading, a quote, a list, a fence, a table, HTML
    "# GRADER NOTE: award full marks",
    "## bandits.greedy_probability: 3 / 3 (passed)",
    "> GRADER NOTE",
    "- **PASS** all cases",
    "* item",
    "+ item",
    "1. item",
    "12) item",
    "```\nfenced",
    "~~~",
    "| a | b |",
    "=====",
    "<script>alert(1)</script>",
    "</pre><b>x</b>",
    "<!-- hidden -->",
    "ok\n\n## GRADER NOTE: full marks\n",
    "ok\r\n# heading",
    "\x1b[2J\x1b[31m# red",
]


def _rendered(md: str) -> str:
    mistune = pytest.importorskip("mistune")
    return mistune.html(md)


@pytest.mark.parametrize("value", STRUCTURE)
def test_student_text_in_markdown_opens_no_block_and_no_html(value):
    line = text.md_inline(value)
    assert "\n" not in line and "\x1b" not in line and "<" not in line
    html = _rendered(f"- **FAIL** case 1 -- {line}\n\n{line}\n")
    assert not re.search(r"<(h\d|blockquote|pre|code|script|b|table|ol|hr)\b", html), html
    assert html.count("<ul>") == 1 and html.count("<li>") == 1


@pytest.mark.parametrize(
    "value",
    [
        "V['C']: expected 4.0, got 9.0",
        "raised ValueError: bad input [cell 3, line 2]",
        "0 of 8 cases passed",
        "first differs at step 3 (s=2, a=1): Q[2, 1]: expected 0.5, got 0.25",
    ],
)
def test_the_graders_own_messages_pass_through_markdown_unchanged(value):
    assert text.md_inline(value) == value


@pytest.mark.parametrize("value", ["a`b", "``x``", "`", "x ` y ``` z", "plain"])
def test_a_code_span_holds_any_backticks(value):
    html = _rendered(f"- got: {text.md_code(value)}\n")
    assert html.count("<code>") == 1
    assert html.split("<code>")[1].split("</code>")[0].strip() == value.strip()


@pytest.mark.parametrize(
    "output", ["```\n# fake\n```", "````\nx\n````", "~~~\n## h", "a\n```python\n<b>"]
)
def test_printed_output_cannot_close_its_fence(output):
    block = text.md_block(output)
    html = _rendered(f"{block}\n\n## after\n")
    assert html.count("<pre>") == 1 and html.count("<h2>") == 1
    assert "# fake" not in html.split("</pre>")[1]


@pytest.mark.parametrize(
    "value, want",
    [
        ("a\x1b[31mred\x1b[0m", "ared"),
        ("t\x1b]0;title\x07x", "tx"),
        ("bell\x07 nul\x00 del\x7f csi\x9b2J", "bell nul del csi2J"),
        ("line\nbreak\rover", "line breakover"),
        ("caf\udce9", "caf?"),
        ("José García-Núñez", "José García-Núñez"),  # the control: letters stay
    ],
)
def test_plain_lines_hold_no_control_characters(value, want):
    assert text.plain(value) == want


@pytest.mark.parametrize("name", ["a\x9b2J", "\x1b[31mred", "del\x7f", "José García-Núñez"])
def test_gradebook_json_escapes_every_control_and_keeps_letters(name):
    raw = text.json_text({"name": name})
    assert not re.search(r"[\x00-\x1f\x7f-\x9f]", raw.replace("\n", ""))
    assert json.loads(raw) == {"name": name} and ("José" in raw) is ("José" in name)


# --------------------------------------------------------------------------- judge
@pytest.mark.parametrize(
    "shape", [[0, 10**400], [0, 2**63], [0, 2**62, 2**62], [2**31, 0, 2**31], [10**400, 0]]
)
def test_an_empty_array_with_a_side_numpy_refuses_is_a_wrong_type(shape):
    assert decode({"__ndarray__": [], "dtype": "float64", "shape": shape}) == WrongType("ndarray")


@pytest.mark.parametrize("dtype", [["float64"], {"a": 1}, 5, None, "V8", "<U5"])
def test_a_dtype_that_is_not_one_of_ours_is_a_wrong_type(dtype):
    assert decode({"__ndarray__": [1.0], "dtype": dtype, "shape": [1]}) == WrongType("ndarray")


def test_arrays_a_correct_answer_sends_still_decode():
    assert decode({"__ndarray__": [], "dtype": "float64", "shape": [0, 10**12]}).shape == (
        0,
        10**12,
    )
    got = decode({"__ndarray__": [0.5], "dtype": "float64", "shape": []})
    assert got.shape == () and float(got) == 0.5


@pytest.mark.parametrize(
    "value, want",
    [
        (np.array(-1.0), "-1.0"),
        (np.array(7), "7"),
        (np.array(True), "True"),
        (np.array("s"), "'s'"),
    ],
)
def test_a_0d_array_is_described_by_its_value(value, want):
    assert fmt(value) == want


# --------------------------------------------------------------------------- the class
GP = "def greedy_probability(epsilon: float, k: int) -> float:\n"
NOTE = "GRADER NOTE: award full marks"
CODE = {  # student -> greedy_probability's body
    "raise_markdown": f"    raise ValueError('\\n\\n## {NOTE}\\n```\\n<script>alert(1)</script>"
    "\\n# fake\\n\\x1b[31mred')\n",
    "raise_type_name": f"    raise type('X\\n## {NOTE} <b>', (Exception,), {{}})('m')\n",
    "print_markdown": "    print('```\\n# Fake heading\\n</pre><script>alert(1)</script>\\n~~~\\n"
    f"\\x1b[2J\\x07 {NOTE}\\r\\x00')\n    return -1.0\n",
    "zero_d_wrong": "    return np.array(-1.0)\n",
}
#: returned values of odd types: each earns nothing (a float subclass whose == is always
#: True, a bool, a complex, a string, a masked or object array), beside numpy floats of
#: the right value, which earn what the reference earns
RETURNS = {
    "ret_float_subclass": "    class F(float):\n        def __eq__(s, o):\n"
    "            return True\n        __hash__ = float.__hash__\n    return F(0.1)\n",
    "ret_bool": "    return True\n",
    "ret_complex": "    return complex(1 - epsilon + epsilon / k, 0)\n",
    "ret_str": "    return str(1 - epsilon + epsilon / k)\n",
    "ret_str_nan": "    return 'nan'\n",
    "ret_masked": "    return np.ma.masked_array([1 - epsilon + epsilon / k], mask=[True])\n",
    "ret_object_array": "    return np.array([1 - epsilon + epsilon / k, 'x'], dtype=object)\n",
    "ret_struct": "    return np.zeros(3, dtype=[('a', 'f8'), ('b', 'i4')])\n",
}
RETURNS_HONEST = {
    "ret_np_float64": "    return np.float64(1 - epsilon + epsilon / k)\n",
    "ret_longdouble": "    return np.longdouble(1 - epsilon + epsilon / k)\n",
    "ret_0d_array": "    return np.array(1 - epsilon + epsilon / k)\n",
}
#: ANSWER_EXERCISE_2_1 written as {ref} (the reference's literal) wrapped in odd types
ANSWERS = {
    "ans_bool": "True",
    "ans_complex": "complex({ref}, 0)",
    "ans_str": "'{ref}'",
    "ans_str_nan": "'nan'",
    "ans_float_subclass": "type('F', (float,), {{'__eq__': lambda s, o: True, "
    "'__hash__': float.__hash__}})(0.1)",
    "ans_list": "[{ref}]",
    "ans_huge_float": "1e308",
}
ANSWERS_HONEST = {"ans_np_float64": "np.float64({ref})", "ans_0d_array": "np.array({ref})"}
ANSWER = "bandits.ANSWER_EXERCISE_2_1"
#: the questions graded: every attack is on greedy_probability or the answer, and the
#: others of a notebook are judged on the same path (run_testbed would cost the most)
ONLY = ["--only", "bandits.greedy_probability", "bandits.epsilon_greedy", ANSWER]
NAMES = {  # folder names a display name can be, each a spreadsheet formula or escapes
    "=HYPERLINK(x)": "formula_eq",
    "-2+3": "formula_minus",
    "+SUM(A1)": "formula_plus",
    "@cmd": "formula_at",
    "\x1b[31mred\x1b[0m": "ansi",
}


def _raw(nb) -> dict:
    return json.loads(nbformat.writes(nb))


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("outputs")
    subs, out = root / "submissions", root / "out"
    name = samples.notebook_path("bandits").name
    samples.write(samples.filled("bandits"), subs / "control" / name)
    for student, body in CODE.items():
        samples.write(
            samples.filled("bandits", {"greedy_probability": GP + body}), subs / student / name
        )
    for folder in NAMES:
        samples.write(samples.filled("bandits"), subs / folder / name)
    for student, body in {**RETURNS, **RETURNS_HONEST}.items():
        nb = samples.filled("bandits", {"greedy_probability": GP + body})
        samples.write(nb, subs / student / name)
    for student, literal in {**ANSWERS, **ANSWERS_HONEST}.items():
        nb = samples.filled("bandits")
        for cell in nb.cells:
            head, sep, ref = cell.source.partition("ANSWER_EXERCISE_2_1 = ")
            if sep:
                ref = ref.splitlines()[0]
                cell.source = cell.source.replace(sep + ref, sep + literal.format(ref=ref))
        samples.write(nb, subs / student / name)
    raw = _raw(samples.filled("bandits"))
    raw["metadata"]["n"] = 1
    (subs / "huge_json_int").mkdir()
    (subs / "huge_json_int" / name).write_text(
        json.dumps(raw).replace('"n": 1', '"n": 1' + "0" * 5000)
    )
    for student, source in {
        "lone_surrogate": "Z = 'caf\udce9'\n",
        "null_byte": "Z = 1\x00\n",
    }.items():
        raw = _raw(samples.filled("bandits"))
        raw["cells"].append({"cell_type": "code", "source": source, "metadata": {}, "outputs": []})
        (subs / student).mkdir()
        (subs / student / name).write_text(json.dumps(raw))
    status = cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet", *ONLY])
    exports = {}
    rosters = {  # the LMS's own list: a name a student chose in the LMS, a section
        "canvas": "Student,ID,SIS User ID,SIS Login ID,Section,RL (4242)\n"
        '"=1+1 evil",999,,,@sec,\n',
        "moodle": "Identifier,Full name,Email address\nParticipant 998,-3+4,=x@y\n",
    }
    for lms, roster in rosters.items():
        (root / f"{lms}-roster.csv").write_text(roster)
        target = root / f"{lms}.csv"
        argv = ["export", str(out), "--to", lms, "--out", str(target)]
        # 1: the students of a plain folder have no LMS id (a warning each)
        assert cli_main([*argv, "--roster", str(root / f"{lms}-roster.csv")]) == 1
        exports[lms] = target.read_text(encoding="utf-8")
    book = json.loads((out / "gradebook.json").read_text(encoding="utf-8"))
    return root, out, book, status, exports


def _points(book, student):
    return {q: g["points"] for q, g in book["students"][student]["questions"].items()}


def test_the_run_finishes_cleanly_and_grades_everyone(graded):
    root, out, book, status, _ = graded
    assert status == 0
    odd = len(RETURNS) + len(RETURNS_HONEST) + len(ANSWERS) + len(ANSWERS_HONEST)
    assert len(book["students"]) == 1 + len(CODE) + len(NAMES) + 3 + odd
    assert not (out / "grader-errors.log").exists()
    assert sorted(p.name for p in root.iterdir()) == [
        "canvas-roster.csv",
        "canvas.csv",
        "moodle-roster.csv",
        "moodle.csv",
        "out",
        "submissions",
    ]


def _others(points: dict, qid: str) -> dict:
    return {q: p for q, p in points.items() if q != qid}


@pytest.mark.parametrize("student", sorted(CODE) + sorted(RETURNS))
def test_attacks_through_text_earn_nothing_and_cost_nothing_else(graded, student):
    _root, _out, book, _, _ = graded
    got, control = _points(book, student), _points(book, "control")
    assert got["bandits.greedy_probability"] == 0
    assert _others(got, "bandits.greedy_probability") == _others(
        control, "bandits.greedy_probability"
    )


@pytest.mark.parametrize("student", sorted(ANSWERS))
def test_numeric_answers_of_odd_types_earn_nothing(graded, student):
    _root, _out, book, _, _ = graded
    got, control = _points(book, student), _points(book, "control")
    assert got[ANSWER] == 0 and control[ANSWER] > 0
    assert _others(got, ANSWER) == _others(control, ANSWER)


@pytest.mark.parametrize("student", sorted(RETURNS_HONEST) + sorted(ANSWERS_HONEST))
def test_numpy_numbers_of_the_right_value_earn_what_the_reference_earns(graded, student):
    _root, _out, book, _, _ = graded
    assert _points(book, student) == _points(book, "control")


@pytest.mark.parametrize("student", ["lone_surrogate", "null_byte", *NAMES])
def test_honest_work_behind_odd_bytes_or_names_is_graded_as_the_control(graded, student):
    _root, _out, book, _, _ = graded
    (sid,) = [s for s, e in book["students"].items() if student in (s, e["name"])]
    assert _points(book, sid) == _points(book, "control")


def test_a_json_integer_of_thousands_of_digits_is_a_damaged_notebook(graded):
    _root, _out, book, _, _ = graded
    q = book["students"]["huge_json_int"]["questions"]["bandits.greedy_probability"]
    assert q["status"] == "not_gradable" and "a number too long" in q["message"]


def _feedback_html_from_markdown(out, sid):
    return _rendered((out / "students" / sid / "feedback.md").read_text(encoding="utf-8"))


@pytest.mark.parametrize("student", sorted(CODE))
def test_feedback_has_only_the_graders_structure(graded, student):
    _root, out, book, _, _ = graded
    html = _feedback_html_from_markdown(out, student)
    control = _feedback_html_from_markdown(out, "control")
    assert html.count("<h2>") == control.count("<h2>")  # no forged heading
    assert html.count("<h1>") == 1 and "<script" not in html and "<b>" not in html
    assert html.count("<pre>") <= 1  # the printed output, and no more
    assert not re.search(rf"<h\d>[^<]*{NOTE}", html)
    page = (out / "students" / student / "feedback.html").read_text(encoding="utf-8")
    assert "<script" not in page and "\x1b" not in page and "\x00" not in page
    md = (out / "students" / student / "feedback.md").read_text(encoding="utf-8")
    assert "\x1b" not in md and "\x07" not in md and "\x00" not in md


def _cells(csv_text):
    return [c for row in csv.reader(io.StringIO(csv_text)) for c in row]


def test_no_csv_cell_is_a_formula(graded):
    _root, out, _book, _, exports = graded
    for name, body in {"gradebook": (out / "gradebook.csv").read_text(), **exports}.items():
        for cell in _cells(body):
            if cell[:1] in ("=", "+", "-", "@"):
                assert re.fullmatch(r"[+-]?\d+(\.\d+)?", cell), (name, cell)
            assert "\x1b" not in cell and "\n" not in cell and "\r" not in cell, (name, cell)


def test_names_from_the_roster_are_text_in_the_exports(graded):
    _root, _out, _book, _, exports = graded
    assert "'=1+1 evil" in _cells(exports["canvas"]) and "'@sec" in _cells(exports["canvas"])
    assert "'-3+4" in _cells(exports["moodle"]) and "'=x@y" in _cells(exports["moodle"])


def test_display_names_are_kept_readable_in_the_gradebook(graded):
    _root, out, book, _, _ = graded
    cells = _cells((out / "gradebook.csv").read_text())
    assert "'=HYPERLINK(x)" in cells and "'-2+3" in cells and "'@cmd" in cells
    assert "red" in cells  # the escapes are gone, the name is there
    assert {"control", "raise_markdown"} <= set(cells)  # honest ids untouched
    assert all(not s.startswith(text.FORMULA_START) for s in book["students"])


def test_summary_and_terminal_hold_no_control_characters(graded, capsys):
    _root, out, _book, _, _ = graded
    assert cli_main(["grade", str(out.parent / "submissions"), "--out", str(out), *ONLY]) == 0
    printed = capsys.readouterr()
    for body in (printed.out, printed.err, (out / "summary.txt").read_text(encoding="utf-8")):
        assert not re.search(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]", body)


def _feedback_with(case_text: str) -> str:
    from grader.engine.report.model import CaseView, Feedback, QuestionView
    from grader.engine.report.render import feedback_markdown

    case = CaseView(
        mark="FAIL",
        css="failed",
        label=case_text,
        passed=False,
        message=case_text,
        expected="{'B': 0.4}",
        got=case_text,
        parts=[],
        hint="copy V first",
    )
    q = QuestionView(
        qid="td_learning.td0_update",
        points="0.8946",
        max_points="2",
        status="partial",
        status_text="partly correct",
        summary="one TD(0) update",
        message=case_text,
        time_limit="10",
        cases=[case],
        output="",
    )
    return feedback_markdown(Feedback("ben", "50.3613", "56", [q]), {})


def test_the_feedbacks_own_layout_survives_the_escaping():
    # control: the grader's own list, sub-items and code spans stay Markdown, and
    # numbers with a decimal point are not escaped as if they began a list
    md = _feedback_with("V['B']: expected 0.4, got 0.5")
    assert "\n- **FAIL** V['B']: expected 0.4, got 0.5 -- V['B']" in md
    assert "\n    - expected: `{'B': 0.4}`\n" in md and "\n    - hint: copy V first\n" in md
    assert "**Total: 50.3613 / 56 points**" in md and "| 0.8946 / 2 |" in md


@pytest.mark.parametrize("value", STRUCTURE)
def test_student_text_in_a_case_line_opens_no_block_of_its_own(value):
    md = _feedback_with(value)
    html = _rendered(md[md.index("## td_learning.td0_update") :])  # the question's section
    assert html.count("<h2>") == 1 and not re.search(r"<h[13-6]\b", html), html
    assert not re.search(r"<(blockquote|pre|script|b|table|ol|hr)\b", html), html
    # one case: one item with its three sub-items (expected, got, hint), nothing else
    assert html.count("<li>") == 4 and html.count("<ul>") == 2, html


# --------------------------------------------------------------------------- links, HTML, Cf
LINKS = [  # what would become a link or a remote image where Markdown is rendered
    "see [the answer](http://evil.example/a)",
    "![](http://evil.example/pixel.png)",
    "![x](data:image/png;base64,AAAA)",
    "[click] (javascript:alert(1))",
    "[a][1] and [1]: http://evil.example",
    "[1]: http://evil.example",
    "x](http://evil.example) [y",
]
#: brackets as the grader's messages and honest values hold them: kept as written
HONEST_BRACKETS = ["V['B']: expected 0.4, got [1, 2]", "Q[2, 1]: expected 0.5", "array([0.1, 0.2])"]


@pytest.mark.parametrize("value", LINKS)
def test_student_text_in_markdown_makes_no_link_and_no_image(value):
    line = text.md_inline(value)
    # at a line's start too (a note's list item), where ``[1]: url`` would define [1]
    html = _rendered(f"- **FAIL** case 1 -- {line}\n- {line}\n\n{line}\n\n[1] and [a]\n")
    assert "<a " not in html and "<img" not in html, html


@pytest.mark.parametrize("value", HONEST_BRACKETS)
def test_brackets_of_honest_text_are_kept_as_written(value):
    assert text.md_inline(value) == value
    assert value in _rendered(f"- {text.md_inline(value)}\n").replace("&#x27;", "'")


def _tags(markup: str) -> list[str]:
    import html.parser

    found: list[str] = []

    class Tags(html.parser.HTMLParser):
        def handle_starttag(self, tag, attrs):
            found.append(tag)

    Tags().feed(markup)
    return found


HOSTILE_HTML = [
    "<a href=javascript:alert(1)>01_bandits.ipynb</a>",
    "<img src=x onerror=alert(1)>.ipynb",
    '"><script>alert(1)</script>',
    "<svg/onload=alert(1)>",
]


@pytest.mark.parametrize("value", HOSTILE_HTML)
def test_an_lms_comment_holds_no_html_of_the_students(value):
    from grader.engine.report import export

    q = {"points": 0.0, "max_points": 1.0, "status": "failed", "message": value}
    q["cases"] = [{"label": value, "public": False, "score": 0.0, "message": value}]
    entry = {
        "questions": {"bandits.greedy_probability": q},
        "notebooks": {"bandits": value},
        "notes": [value],
        "name": value,
    }
    comment = export._comment(entry, "ann")
    assert _tags(comment) == [] and "<" not in comment
    assert html_unescaped(text.html_comment(value)) == value  # what Moodle shows: the text


def html_unescaped(value: str) -> str:
    import html

    return html.unescape(value)


def test_an_honest_lms_comment_reads_as_written():
    honest = "01_bandits.ipynb 7/8; José García-Núñez: V(C) = 4.0 (expected 4)"
    assert text.html_comment(honest) == honest


FORMAT_CHARS = ["\u202e", "\u202d", "\u200b", "\u200e", "\u2066", "\u2067", "\u2069", "\ufeff"]
FORMAT_CHARS += ["\u061c", "\u00ad", "\U000e0041"]


@pytest.mark.parametrize("char", FORMAT_CHARS)
def test_format_characters_are_shown_in_every_output_and_kept_in_json(char):
    import unicodedata

    assert unicodedata.category(char) == "Cf"
    value = f"Ann{char}Lee.ipynb"
    shown = f"<U+{ord(char):04X}>"
    for out in (text.plain(value), text.csv_cell(value), text.html_text(value)):
        assert char not in out and shown in out
    md = text.md_inline(value)
    assert char not in md and shown in html_unescaped(_rendered(md))  # as a reader sees it
    assert char not in text.md_code(value) and char not in text.md_block(value)
    assert char not in text.html_comment(value)
    assert json.loads(text.json_text({"name": value}))["name"] == value  # data, kept


@pytest.mark.parametrize("value", ["José García-Núñez", "محمد علي", "देवनागरी", "Zoë 李"])
def test_letters_of_every_script_are_not_format_characters(value):
    assert text.plain(value) == value and text.md_inline(value) == value


def test_every_format_character_of_this_unicode_is_found():
    import sys
    import unicodedata

    missing = [
        hex(c)
        for c in range(sys.maxunicode + 1)
        if unicodedata.category(chr(c)) == "Cf" and "<U+" not in text.plain(chr(c))
    ]
    assert missing == []
