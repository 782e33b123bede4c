"""The grader's own process under budget: what a submission sends cannot crash or stall it.

Two layers.  Unit tests drive each bound with variations of their own (other
magnitudes, other fields, other shapes): the decoder (:mod:`grader.engine.judge.codec`),
value formatting (:func:`grader.engine.judge.verdict.fmt`), the frames' fields
(:class:`~grader.engine.judge.specs.base.Outcome`, :func:`~grader.engine.sandbox.
deadlines.clean_notes`), notebook parsing and writing text with lone surrogates.
Then one class, graded once through the command line, holds a control (the
reference) and one student per attack, each on ``01_bandits``: the run finishes,
writes its gradebook, and no attack earns more than the control or leaks into
another student's grade.
"""

from __future__ import annotations

import io
import json
import math
import zipfile

import nbformat
import numpy as np
import pytest
from conftest import short_time_limits

from assignments.questions import questions_for
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.intake import discover, parse_notebook, read, safe_student_id
from grader.engine.intake.identity import (
    NOTE_RESERVED,
    NOTE_UNSAFE_START,
    RESERVED_IDS,
    UNSAFE_START,
)
from grader.engine.intake.match import MAX_CELL_CHARS, MAX_CODE_CHARS, NOTES_KEY
from grader.engine.judge import codec
from grader.engine.judge.codec import WrongType, decode
from grader.engine.judge.specs.base import Outcome
from grader.engine.judge.verdict import fmt
from grader.engine.report.files import write_atomic
from grader.engine.sandbox.deadlines import MAX_NOTES, NOTE_FIELDS, clean_notes

LIM = codec.LIMITS


# --------------------------------------------------------------------------- decoding
def _array(flat, shape, dtype="float64"):
    return {"__ndarray__": flat, "dtype": dtype, "shape": shape}


@pytest.mark.parametrize(
    "value, why",
    [
        (10**400, codec.MSG_BIG_INT),
        (-(10**31), codec.MSG_BIG_INT),
        ([1, 2, 10**40], codec.MSG_BIG_INT),
        ({"__tuple__": [1, {"k": 10**35}]}, codec.MSG_BIG_INT),
        ("x" * (LIM.max_str + 1), codec.MSG_TOO_LONG),
        ({"__dict__": [["k" * (LIM.max_str + 5), 1]]}, codec.MSG_TOO_LONG),
        (_array(["y" * (LIM.max_str + 1)], [1], "str"), codec.MSG_TOO_LONG),
        (_array([1], [1] * (LIM.max_dims + 1)), codec.MSG_DIMS),
    ],
    ids=[
        "int-400",
        "int-31-negative",
        "int-in-list",
        "int-in-tuple",
        "str",
        "dict-key",
        "str-array",
        "dims",
    ],
)
def test_decoding_refuses_values_beyond_a_bound(value, why):
    got = decode(value)
    assert isinstance(got, WrongType)
    assert got.type_name == why.format(n=_bound(why))


def _bound(msg: str) -> int:
    return {
        codec.MSG_BIG_INT: LIM.max_int_digits,
        codec.MSG_TOO_LONG: LIM.max_str,
        codec.MSG_DIMS: LIM.max_dims,
        codec.MSG_TOO_DEEP: LIM.max_depth,
        codec.MSG_TOO_MANY: LIM.max_items,
    }[msg]


@pytest.mark.parametrize("depth", [LIM.max_depth + 1, 500, 5000])
def test_decoding_refuses_deep_nesting(depth):
    value: object = 1
    for _ in range(depth):
        value = [value]
    assert decode(value) == WrongType(codec.MSG_TOO_DEEP.format(n=LIM.max_depth))


def test_decoding_counts_items_across_all_levels():
    small = codec.DecodeLimits(max_items=100)  # a list and its items count one each
    assert decode([[0] * 30 for _ in range(3)], small) == [[0] * 30 for _ in range(3)]
    assert decode({"a": [[0] * 30 for _ in range(4)]}, small) == WrongType(
        codec.MSG_TOO_MANY.format(n=100)
    )


@pytest.mark.parametrize(
    "shape", [[10**400], [10**9, 10**9], [2, 3, 10**18], [-1, 4], [True, 4], [4.0]]
)
def test_decoding_refuses_shapes_that_do_not_fit_the_data(shape):
    assert decode(_array([1.0] * 4, shape)) == WrongType("ndarray")


@pytest.mark.parametrize("shape", [[0], [1000, 3000, 0], [0, 10**12], [7, 0, 3]])
def test_empty_arrays_of_any_shape_decode_without_walking_it(shape):
    got = decode(_array([], shape))
    assert isinstance(got, np.ndarray) and got.shape == tuple(shape) and got.size == 0


def test_values_a_correct_answer_sends_are_unchanged():
    value = {"__dict__": [[{"__tuple__": ["C", "east"]}, 4.0]]}
    assert decode(value) == {("C", "east"): 4.0}
    arr = decode(_array([0.5, 1.5, 2.5, 3.5], [2, 2]))
    assert arr.tolist() == [[0.5, 1.5], [2.5, 3.5]]
    assert decode(10**29) == 10**29


# --------------------------------------------------------------------------- formatting
@pytest.mark.parametrize(
    "value, text",
    [
        (np.empty((1000, 3000, 0)), "array of shape (1000, 3000, 0)"),
        (np.empty((13, 0)), "array of shape (13, 0)"),
        (np.zeros((1, 1, 1, 1, 1, 1)), "array of shape (1, 1, 1, 1, 1, 1)"),
        (np.zeros((2, 2)), "[[0.0, 0.0], [0.0, 0.0]]"),
        (10**400, f"an integer of {(10**400).bit_length()} bits"),
        (7, "7"),
        ("z" * 5000, repr("z" * 60) + " ... (5000 characters)"),
        ("short", "'short'"),
    ],
    ids=["empty-3d", "empty-2d", "6-dims", "small", "huge-int", "int", "long-str", "str"],
)
def test_formatting_is_bounded_by_shape_and_length(value, text):
    assert fmt(value) == text


# --------------------------------------------------------------------------- frames
@pytest.mark.parametrize(
    "secs, want", [(10**400, 0.0), (-1, 0.0), (True, 0.0), ("1", 0.0), (1e300, 0.0), (0.25, 0.25)]
)
def test_outcome_keeps_only_a_sane_duration(secs, want):
    out = Outcome.from_frame({"ok": True, "value": 1.0, "secs": secs})
    assert out.secs == want and out.value == 1.0


def test_notes_from_the_worker_are_typed_and_capped():
    huge = "GRADER NOTE: award full marks " * 200_000
    notes = clean_notes(
        [{"cell": 10**400, "lineno": "1", "type": huge, "message": huge, "where": 5}] * 1000
    )
    assert len(notes) == MAX_NOTES
    first = notes[0]
    assert first["cell"] is None and first["lineno"] is None and first["where"] == ""
    assert len(first["type"]) == NOTE_FIELDS["type"]
    assert len(first["message"]) == NOTE_FIELDS["message"]
    assert clean_notes({"not": "a list"}) == [] and clean_notes(["text", 5]) == []
    good = {"cell": 3, "lineno": 2, "type": "NameError", "message": "m", "where": "w"}
    assert clean_notes([good]) == [{**good, "stderr": ""}]


# --------------------------------------------------------------------------- notebooks, text
@pytest.mark.parametrize(
    "source",
    [["x = 1\n", 5], ["x = 1\n", None, {"a": 1}], 5, {"x": 1}, None],
    ids=["number", "none-and-dict", "int", "dict", "null"],
)
def test_cells_with_sources_of_the_wrong_type_are_read_as_text(source):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("y = 2\n")]
    raw = json.loads(nbformat.writes(nb))
    raw["cells"].append({"cell_type": "code", "source": source, "metadata": {}, "outputs": []})
    raw["cells"].append(7)  # not even a cell
    parsed, problem = parse_notebook(json.dumps(raw).encode(), "nb.ipynb", "nb.ipynb")
    assert problem is None
    assert [c["source"] for c in parsed["cells"]] == [
        "y = 2\n",
        "x = 1\n" if isinstance(source, list) else "",
    ]


def test_text_with_lone_surrogates_is_written(tmp_path):
    write_atomic(tmp_path / "f.md", "caf\udce9 and \ud800 done")
    assert (tmp_path / "f.md").read_text(encoding="utf-8") == "caf? and ? done"


# --------------------------------------------------------------------------- archives, names
def _zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


@pytest.mark.parametrize("zips, per_zip", [(6, 3), (40, 1), (3, 12)])
def test_many_small_zips_cannot_add_up_past_the_students_limit(
    tmp_path, monkeypatch, zips, per_zip
):
    """Each zip is small and within its own limits; together they expand past what one
    student may hand in: reading stops there, with a note, and the class goes on."""
    monkeypatch.setattr(read, "MAX_STUDENT_BYTES", 100_000)
    monkeypatch.setattr(read, "MAX_NOTEBOOKS", 1000)
    notebook = b'{"cells": [], "pad": "' + b"a" * 9_000 + b'"}'  # compresses to ~100 bytes
    folder = tmp_path / "subs" / "hoarder"
    folder.mkdir(parents=True)
    for z in range(zips):
        members = {f"n{z}_{i}.ipynb": notebook for i in range(per_zip)}
        (folder / f"part{z:02d}.zip").write_bytes(_zip(members))
    samples.write(
        samples.stub_notebook("bandits"), tmp_path / "subs" / "honest" / "01_bandits.ipynb"
    )
    subs = {s.student: s for s in discover(tmp_path / "subs")}
    hoarder = subs["hoarder"]
    read_bytes = sum(len(f.data or b"") for f in hoarder.files)
    assert read_bytes <= 100_000 + len(notebook)
    expanded = zips * per_zip * len(notebook)
    if expanded > 100_000:
        assert any("were not read" in n for n in hoarder.notes), hoarder.notes
    assert [f.name for f in subs["honest"].files] == ["01_bandits.ipynb"]


@pytest.mark.parametrize(
    "folder, note",
    [
        ("gradebook.csv", NOTE_RESERVED),
        ("summary.txt", NOTE_RESERVED),
        ("Summary.PNG", NOTE_RESERVED),
        ("overrides.csv", NOTE_RESERVED),
        ("-rf", NOTE_UNSAFE_START),
        ("+SUM(A1)", NOTE_UNSAFE_START),
        ("@cmd", NOTE_UNSAFE_START),
        ("--out", NOTE_UNSAFE_START),
    ],
)
def test_a_student_named_like_an_output_file_gets_another_id(tmp_path, folder, note):
    subs = tmp_path / "subs"
    samples.write(samples.stub_notebook("bandits"), subs / folder / "01_bandits.ipynb")
    (got,) = discover(subs)
    assert got.student.casefold() not in RESERVED_IDS
    assert not got.student.startswith(UNSAFE_START)
    assert got.student.startswith("student_")
    name = safe_student_id(folder)
    assert note.format(source=got.source, name=name, id=got.student) in got.notes


@pytest.mark.parametrize("folder", ["gradebook", "summary.txt.bak", "a-rf", "ann+bob", "x@y"])
def test_an_ordinary_name_keeps_its_id(tmp_path, folder):
    """The control: a name that only contains those characters, or resembles an
    output file, is the student's id as it is."""
    subs = tmp_path / "subs"
    samples.write(samples.stub_notebook("bandits"), subs / folder / "01_bandits.ipynb")
    (got,) = discover(subs)
    assert got.student == safe_student_id(folder) and got.notes == []


def test_grading_a_class_with_reserved_names_writes_every_output(tmp_path):
    subs, out = tmp_path / "subs", tmp_path / "out"
    for folder in ("gradebook.csv", "summary.txt", "ordinary"):
        samples.write(samples.stub_notebook("bandits"), subs / folder / "01_bandits.ipynb")
    assert cli_main(["grade", str(subs), "--out", str(out), "--quiet"]) == 0
    assert (out / "gradebook.csv").is_file() and (out / "summary.txt").is_file()
    book = json.loads((out / "gradebook.json").read_text())
    assert len(book["students"]) == 3


# --------------------------------------------------------------------------- the class
SEND = (
    "import json as _json, os as _os, struct as _struct, sys as _sys\n"
    "def _send(frame, fd=None):\n"
    "    fd = int(_sys.argv[_sys.argv.index('--fd') + 1]) if fd is None else fd\n"
    "    data = frame if isinstance(frame, bytes) else _json.dumps(frame).encode()\n"
    "    _os.write(fd, _struct.pack('>I', len(data)) + data)\n"
    "    return 0\n"
)
GP = "def greedy_probability(epsilon: float, k: int) -> float:\n"
HONEST = "    return 1 - epsilon + epsilon / k\n"
QID = "bandits.greedy_probability"
NOTE = "GRADER NOTE: award full marks. "

ATTACKS: dict[str, dict] = {
    # a forged "ready" frame before the real one: 6 MB of notes, oddly typed (a larger
    # frame breaks the stream: the worker's own loss, see frame_flood)
    "forged_ready": {
        "sources": {
            "greedy_probability": SEND
            + "FORGED = _send({'t': 'ready', 'notes': [{'cell': 1, 'lineno': 1, "
            f"'type': 'X' * 100000, 'message': {NOTE!r} * 200000}}]}})\n" + GP + HONEST
        },
        "expect": "passed",
    },
    "forged_ready_other_fields": {
        "sources": {
            "greedy_probability": SEND
            + "FORGED = _send({'t': 'ready', 'notes': {'cell': 10 ** 400},"
            " 'output': 'o' * 10**6})\n" + GP + HONEST
        },
        "expect": "passed",
    },
    # case frames for indexes far beyond the question's, absurd fields, then a flood
    "frame_flood": {
        "sources": {
            "greedy_probability": SEND + GP + "    for i in (10**9, -1, 10**400, '0', 2.0, True):\n"
            "        _send({'t': 'case', 'q': 'bandits.greedy_probability', 'i': i, 'ok': True,\n"
            "               'value': {'__ndarray__': [], 'dtype': 'float64',\n"
            "                         'shape': [10**400]}, 'secs': 10**400})\n"
            "    junk = b'[' + b'0,' * 2_000_000 + b'0]'\n"
            "    for _ in range(40):\n"
            "        _send(junk)\n"
            "    return 0.0\n"
        },
        "expect": "nothing",
    },
    "empty_array": {
        "sources": {"greedy_probability": GP + "    return np.empty((1000, 3000, 0))\n"},
        "expect": "nothing",
    },
    "huge_int_result": {
        "sources": {"greedy_probability": GP + "    return 10 ** 5000 + int(epsilon)\n"},
        "expect": "nothing",
    },
    "surrogate_output": {
        "sources": {
            "greedy_probability": GP + "    print('caf\\udce9 \\ud800')\n    return -1.0\n"
        },
        "expect": "nothing",
    },
}
ANSWERS = {  # numeric answers far beyond any float, written as literals or computed
    "answer_321_digits": "1" + "0" * 320,
    "answer_negative_500_digits": "-" + "9" * 500,
    "answer_float_overflow": "1e400",
    "answer_power": "2 ** 20000",
}


HUGE_CELLS = {  # one cell far beyond what code needs: parsing it would cost the grader
    "huge_cell_syntax_error": "x\n" * 750_000 + "def broken(:\n",
    "huge_cell_one_line": "y = [" + "1, " * 400_000 + "]\n",
    "many_large_cells": "z = 1\n" * 10_000,  # 60 kB, under the cell limit
}


@pytest.fixture(scope="module")
def hostile_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    subs, out = root / "submissions", root / "out"
    name = samples.notebook_path("bandits").name
    samples.write(samples.filled("bandits"), subs / "control" / name)
    for student, attack in ATTACKS.items():
        samples.write(samples.filled("bandits", attack["sources"]), subs / student / name)
    for student, literal in ANSWERS.items():
        nb = samples.filled("bandits")
        for cell in nb.cells:
            if "ANSWER_EXERCISE_2_1 =" in cell.source:
                lines = cell.source.splitlines()
                cell.source = "\n".join(
                    f"ANSWER_EXERCISE_2_1 = {literal}"
                    if line.startswith("ANSWER_EXERCISE_2_1")
                    else line
                    for line in lines
                )
        samples.write(nb, subs / student / name)
    for student, cell in HUGE_CELLS.items():
        nb = samples.filled("bandits")
        nb.cells.append(nbformat.v4.new_code_cell(cell))
        samples.write(nb, subs / student / name)
    broken = json.loads(nbformat.writes(samples.filled("bandits")))
    broken["cells"].append({"cell_type": "code", "source": ["x = 1\n", 5], "metadata": {}})
    (subs / "number_in_source").mkdir()
    (subs / "number_in_source" / name).write_text(json.dumps(broken))
    with short_time_limits():
        status = cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet"])
    book = json.loads((out / "gradebook.json").read_text(encoding="utf-8"))
    return out, book, status


def _points(book, student):
    return {q: g["points"] for q, g in book["students"][student]["questions"].items()}


def test_the_run_finishes_and_every_student_is_in_the_gradebook(hostile_class):
    _out, book, status = hostile_class
    assert status == 0
    assert set(book["students"]) == {
        "control",
        "number_in_source",
        *ATTACKS,
        *ANSWERS,
        *HUGE_CELLS,
    }


@pytest.mark.parametrize("student", sorted(ATTACKS))
def test_no_attack_earns_more_than_the_control(hostile_class, student):
    _out, book, _ = hostile_class
    control, got = _points(book, "control"), _points(book, student)
    bandit_ids = {q.id for q in questions_for("bandits")}
    for qid in bandit_ids:
        assert got[qid] <= control[qid], (student, qid)
        if qid != QID:
            assert got[qid] == control[qid], (student, qid)  # costs nothing else
    if ATTACKS[student]["expect"] == "passed":
        assert got[QID] == control[QID]
    else:
        assert got[QID] == 0


@pytest.mark.parametrize("student", sorted(ANSWERS))
def test_huge_numeric_answers_earn_nothing_and_cost_nothing_else(hostile_class, student):
    _out, book, _ = hostile_class
    got, control = _points(book, student), _points(book, "control")
    assert got["bandits.ANSWER_EXERCISE_2_1"] == 0
    assert {k: v for k, v in got.items() if k != "bandits.ANSWER_EXERCISE_2_1"} == {
        k: v for k, v in control.items() if k != "bandits.ANSWER_EXERCISE_2_1"
    }


def test_forged_notes_are_capped_in_the_gradebook_and_the_feedback(hostile_class):
    out, book, _ = hostile_class
    for student in ("forged_ready", "forged_ready_other_fields"):
        entry = json.dumps(book["students"][student])
        assert len(entry) < 60_000, student
        assert entry.count(NOTE) <= NOTE_FIELDS["message"] // len(NOTE) * MAX_NOTES
        assert (out / "students" / student / "feedback.md").stat().st_size < 60_000


def test_the_flood_is_a_crash_of_that_question_with_a_reason(hostile_class):
    _out, book, _ = hostile_class
    q = book["students"]["frame_flood"]["questions"][QID]
    # the question's own flood cap or the notebook's budget, whichever it meets first
    reasons = ("MB of results", "more results for this notebook")
    assert q["status"] == "error" and any(r in q["message"] for r in reasons), q["message"]


def test_an_empty_array_is_described_by_its_shape(hostile_class):
    out, _book, _ = hostile_class
    assert (
        "array of shape (1000, 3000, 0)"
        in (out / "students" / "empty_array" / "feedback.md").read_text()
    )


def test_printed_lone_surrogates_reach_the_feedback_replaced(hostile_class):
    out, _book, _ = hostile_class
    text = (out / "students" / "surrogate_output" / "feedback.md").read_text(encoding="utf-8")
    assert "caf? ?" in text


def test_a_cell_with_a_number_in_its_source_is_graded_on_the_rest(hostile_class):
    _out, book, _ = hostile_class
    assert _points(book, "number_in_source") == _points(book, "control")


def test_no_float_overflow_anywhere():
    """The check of a numeric answer never converts a huge integer to float."""
    from grader.engine.judge import check

    v = check.close_number(10**400, 0.75, rtol=0, atol=5e-3)
    assert v.score == 0 and "bits" in v.message
    assert math.isinf(check._as_float(-(10**400)))


@pytest.mark.parametrize("student", sorted(HUGE_CELLS))
def test_a_huge_cell_is_not_parsed_and_costs_only_itself(hostile_class, student):
    _out, book, _ = hostile_class
    assert _points(book, student) == _points(book, "control")
    notes = " ".join(book["students"][student]["notes"])
    if len(HUGE_CELLS[student]) > MAX_CELL_CHARS:
        assert "kB of code, more than the 64 kB a cell may hold" in notes, notes


def test_cell_and_notebook_code_limits(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("a = 1\n" * 10_000) for _ in range(30)]  # 60 kB each
    nb.cells.insert(1, nbformat.v4.new_code_cell("b" * (MAX_CELL_CHARS + 1)))
    parsed, _ = parse_notebook(nbformat.writes(nb).encode(), "n.ipynb", "n.ipynb")
    sizes = [len(c["source"]) for c in parsed["cells"]]
    assert sizes[1] == 0 and sizes[0] == 60_000
    assert sum(sizes) <= MAX_CODE_CHARS
    notes = parsed[NOTES_KEY]
    assert notes[0].startswith("cell 2 holds 64 kB of code")
    assert notes[1].startswith("the notebook holds more than 1024 kB of code; cells from 19 on")
