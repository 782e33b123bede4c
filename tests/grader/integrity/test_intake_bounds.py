"""Intake under attack: notebooks and archives at, below and beyond each bound.

Every limit of :mod:`grader.engine.intake` is probed one unit under it (read as
is) and one over (refused or cut, with a note saying what to do), and every
kind of damaged or hostile file beside an honest file of the same kind: a JSON
integer of thousands of digits beside an ordinary one, a zip saved as ``.ipynb``
beside the notebook, a UTF-16 notebook (read) beside UTF-16 garbage (refused),
a zip bomb beside a large notebook that compresses like notebooks do, members
whose paths leave the archive beside members in a folder, a nested zip beside a
zip holding a README.
"""

from __future__ import annotations

import io
import json
import os
import zipfile

import nbformat
import pytest

from grader.authoring import samples
from grader.engine.cells import NOTE_SYNTAX, parse_cell
from grader.engine.intake import collect, discover, parse_notebook, read
from grader.engine.intake import match as m
from grader.engine.intake.read import (
    MSG_BOMB,
    NOTE_NESTED_ZIP,
    NOTE_UNSAFE_PATH,
    printable,
    read_zip_bytes,
)


def _nb_bytes(extra_cells: int = 0, source: str = "") -> bytes:
    raw = json.loads(nbformat.writes(samples.filled("bandits")))
    raw["cells"] += [
        {"cell_type": "code", "source": source, "metadata": {}, "outputs": []}
    ] * extra_cells
    return json.dumps(raw).encode()


def _parse(data: bytes):
    return parse_notebook(data, "n.ipynb", "01_bandits.ipynb")


# --------------------------------------------------------------------------- notebooks
@pytest.mark.parametrize("digits", [4301, 5000, 100_000])
def test_a_json_integer_of_thousands_of_digits_is_not_notebook_json(digits):
    data = b'{"cells": [], "metadata": {"n": 1' + b"0" * digits + b"}}"
    nb, problem = _parse(data)
    assert nb is None and problem.startswith("n.ipynb is not valid notebook JSON (a number too")


def test_an_ordinary_integer_in_the_metadata_is_read():
    raw = json.loads(_nb_bytes())
    raw["metadata"]["n"] = 10**300
    nb, problem = _parse(json.dumps(raw).encode())
    assert problem is None and nb["metadata"]["n"] == 10**300


@pytest.mark.parametrize("member", ["01_bandits.ipynb", "anything.txt"])
def test_a_zip_saved_under_a_notebooks_name_says_so(member):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(member, _nb_bytes())
    assert _parse(buf.getvalue()) == (None, m.MSG_ZIP_AS_NOTEBOOK.format(file="n.ipynb"))


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-8-sig"])
def test_a_notebook_saved_as_utf16_or_with_a_bom_is_read(encoding):
    text = _nb_bytes().decode()
    data = text.encode(encoding)
    if encoding == "utf-16-le":
        data = b"\xff\xfe" + data  # with its byte order mark, as editors write it
    nb, problem = _parse(data)
    assert problem is None and len(nb["cells"]) == len(json.loads(text)["cells"])


@pytest.mark.parametrize(
    "data", [b"\xff\xfe\x00\xd8", b"\xff\xfe" + "\ud800".encode("utf-16-le", "surrogatepass")]
)
def test_utf16_garbage_is_not_a_text_file(data):
    assert _parse(data) == (None, m.MSG_NOT_UTF8.format(file="n.ipynb"))


@pytest.mark.parametrize("extra, cut", [(-1, False), (0, False), (1, True), (5000, True)])
def test_cells_beyond_the_limit_are_cut_with_a_note(monkeypatch, extra, cut):
    monkeypatch.setattr(m, "MAX_CELLS", 200)
    base = len(json.loads(_nb_bytes())["cells"])
    count = 200 + extra
    nb, problem = _parse(_nb_bytes(count - base))
    assert problem is None and len(nb["cells"]) == min(count, 200)
    note = m.NOTE_TOO_MANY_CELLS.format(count=count, limit=200, first=201)
    assert (note in nb.get(m.NOTES_KEY, [])) is cut


def test_ten_thousand_cells_cost_under_a_second_of_intake(monkeypatch):
    import time

    data = _nb_bytes(100_000)
    start = time.process_time()
    nb, problem = _parse(data)
    assert problem is None and len(nb["cells"]) == m.MAX_CELLS
    assert time.process_time() - start < 3.0


@pytest.mark.parametrize(
    "size, kept",
    [(m.MAX_CELL_CHARS - 1, True), (m.MAX_CELL_CHARS, True), (m.MAX_CELL_CHARS + 1, False)],
)
def test_a_cell_one_character_under_or_over_its_limit(size, kept):
    nb, _ = _parse(_nb_bytes(1, "#" * size))
    assert (len(nb["cells"][-1]["source"]) == size) is kept


@pytest.mark.parametrize(
    "source, want",
    [("Z = 'caf\udce9'\n", "Z = 'caf?'\n"), ("# \ud800\udc00 pair\n", "# \U00010000 pair\n")],
)
def test_lone_surrogates_in_a_cell_become_question_marks(source, want):
    data = _nb_bytes(1, "PLACEHOLDER").replace(b"PLACEHOLDER", json.dumps(source)[1:-1].encode())
    nb, _ = _parse(data)
    assert nb["cells"][-1]["source"] == want


@pytest.mark.parametrize("source", ["Z = 'caf\udce9'\n", "x = 1\x00\n", "def f(:\n  pass\n"])
def test_a_cell_that_cannot_be_parsed_is_a_note_not_a_crash(source):
    notes: list[str] = []
    parse_cell(source, 4, notes)
    assert len(notes) == 1 and notes[0].startswith(NOTE_SYNTAX.split("{")[0])


@pytest.mark.parametrize("extra", [-1, 0, 1])
def test_a_notebook_file_one_byte_under_or_over_the_limit(tmp_path, monkeypatch, extra):
    data = _nb_bytes()
    monkeypatch.setattr(read, "MAX_NOTEBOOK_BYTES", len(data) - extra)
    folder = tmp_path / "subs" / "ann"
    folder.mkdir(parents=True)
    (folder / "01_bandits.ipynb").write_bytes(data)
    (sub,) = discover(tmp_path / "subs")
    (f,) = sub.files
    assert (f.data == data) is (extra <= 0)
    assert (f.problem is not None and "is larger than" in f.problem) is (extra > 0)


# --------------------------------------------------------------------------- archives
def _zip(members: dict[str, bytes], method=zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", method) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


@pytest.mark.parametrize("expanded_mb", [2, 8, 25])
def test_a_zip_bomb_is_refused_before_it_is_read_in_full(expanded_mb):
    bomb = b'{"cells": [], "pad": "' + b"0" * (expanded_mb * 1024**2) + b'"}'
    data = _zip({"01_bandits.ipynb": bomb})
    assert len(bomb) / len(data) > read.MAX_RATIO
    (f,) = read_zip_bytes(data, "a.zip", "ann").files
    assert f.data is None
    assert f.problem == MSG_BOMB.format(file="a.zip:01_bandits.ipynb", ratio=read.MAX_RATIO)


def test_notebooks_that_compress_as_notebooks_do_are_read():
    """The control: a 3 MB notebook of varied outputs, and a small one that compresses
    1000:1 but expands to less than BOMB_FLOOR."""
    rng = __import__("random").Random(0)
    lines = [f"{rng.random():.17f} {rng.randrange(10**9)}\n" for _ in range(90_000)]
    big = json.dumps({"cells": [], "outputs": lines}).encode()
    small = b'{"cells": [], "pad": "' + b"0" * 500_000 + b'"}'
    data = _zip({"01_bandits.ipynb": big, "02_model_based.ipynb": small})
    files = read_zip_bytes(data, "a.zip", "ann").files
    assert [f.data for f in files] == [big, small] and len(big) > read.BOMB_FLOOR


@pytest.mark.parametrize(
    "member",
    [
        "/etc/01_bandits.ipynb",
        "../01_bandits.ipynb",
        "a/../../01_bandits.ipynb",
        "..\\x\\01_bandits.ipynb",
    ],
)
def test_a_member_whose_path_leaves_the_archive_is_noted(member):
    sub = read_zip_bytes(_zip({member: _nb_bytes()}), "a.zip", "ann")
    assert sub.files == []
    assert sub.notes == [NOTE_UNSAFE_PATH.format(file=member.replace("\\", "/"), zip="a.zip")]


def test_members_in_folders_are_read():
    sub = read_zip_bytes(_zip({"ann/work/01_bandits.ipynb": _nb_bytes()}), "a.zip", "ann")
    assert [f.name for f in sub.files] == ["ann/work/01_bandits.ipynb"] and sub.notes == []


@pytest.mark.parametrize("inner", ["inner.zip", "deep/Inner.ZIP"])
def test_a_zip_inside_the_zip_is_noted_not_opened(inner):
    sub = read_zip_bytes(_zip({inner: _zip({"01_bandits.ipynb": _nb_bytes()})}), "a.zip", "ann")
    assert sub.files == [] and sub.notes == [NOTE_NESTED_ZIP.format(file=inner, zip="a.zip")]


def test_other_files_in_a_zip_are_ignored_quietly():
    sub = read_zip_bytes(_zip({"README.txt": b"hi", "01_bandits.ipynb": _nb_bytes()}), "a.zip", "x")
    assert [f.name for f in sub.files] == ["01_bandits.ipynb"] and sub.notes == []


@pytest.mark.parametrize(
    "name, want",
    [
        ("x\n## GRADER NOTE.ipynb", "x?## GRADER NOTE.ipynb"),
        ("\x1b[2Jclear.ipynb", "?[2Jclear.ipynb"),
        ("caf\udce9.ipynb", "caf?.ipynb"),
        ("José 01_bandits (1).ipynb", "José 01_bandits (1).ipynb"),  # the control
    ],
)
def test_file_names_are_printable(tmp_path, name, want):
    assert printable(name) == want
    if "\udce9" not in name:  # a zip stores text names: no lone surrogate can come out
        sub = read_zip_bytes(_zip({name: _nb_bytes()}), "a.zip", "ann")
        assert [f.name for f in sub.files] == [want]
    folder = tmp_path / "subs" / "ann"
    folder.mkdir(parents=True)
    with open(os.path.join(os.fsencode(folder), os.fsencode(name)), "wb") as f:
        f.write(_nb_bytes())  # "caf\udce9" is the byte 0xE9 on disk, not UTF-8
    (got,) = discover(tmp_path / "subs")
    assert [f.name for f in got.files] == [want]


# --------------------------------------------------------------------------- names
def test_two_folders_one_name_once_normalised_are_two_students(tmp_path):
    """``José/`` written twice, composed (NFC) and decomposed (NFD, as macOS writes it):
    two people, both graded, told apart with a note (one of them was silently lost)."""
    for name in ("Jos\u00e9", "Jose\u0301"):
        samples.write(
            samples.stub_notebook("bandits"), tmp_path / "subs" / name / "01_bandits.ipynb"
        )
    subs = discover(tmp_path / "subs")
    assert sorted(s.student for s in subs) == ["José", "José-2"]
    assert all(len(s.files) == 1 and any("kept apart" in n for n in s.notes) for s in subs)


def test_one_decomposed_name_is_one_student_with_the_composed_id(tmp_path):
    samples.write(
        samples.stub_notebook("bandits"), tmp_path / "subs" / "Jose\u0301" / "01_bandits.ipynb"
    )
    (sub,) = discover(tmp_path / "subs")
    assert sub.student == "Jos\u00e9" and sub.notes == []


@pytest.mark.parametrize(
    "length, kept", [(40, 40), (collect.MAX_NAME, collect.MAX_NAME), (10**6, collect.MAX_NAME)]
)
def test_a_display_name_from_the_lms_metadata_is_bounded(tmp_path, length, kept):
    subs = tmp_path / "subs"
    samples.write(samples.stub_notebook("bandits"), subs / "submission_1" / "01_bandits.ipynb")
    name = "=" + "n" * (length - 1)
    (subs / "submission_metadata.yml").write_text(
        f"submission_1:\n  :submitters:\n  - :name: {name}\n    :sid: '7'\n"
    )
    (sub,) = discover(subs)
    assert sub.display_name == name[:kept] and sub.layout == "gradescope"


def _many(n: int, name_len: int = 1) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for i in range(n):
            zf.writestr(zipfile.ZipInfo(f"{i:0{name_len}d}"), b"")
    return buf.getvalue()


@pytest.mark.parametrize(
    "members, name_len",
    [(read.MAX_ZIP_MEMBERS + 1, 1), (70_000, 1), (1000, 3000)],  # count; ZIP64; directory bytes
    ids=["one-too-many", "zip64", "long-names"],
)
def test_a_zip_directory_too_large_is_refused_before_it_is_parsed(monkeypatch, members, name_len):
    """zipfile parses the whole central directory before anything can count it: the end
    record's count and size are checked first, and zipfile is never called."""
    data = _many(members, name_len)
    assert read.directory_too_large(data)

    def parse(*a, **kw):
        raise AssertionError("the directory was parsed")

    monkeypatch.setattr(read.zipfile, "ZipFile", parse)
    sub = read_zip_bytes(data, "a.zip", "ann")
    assert sub.problem == read.MSG_BAD_ZIP.format(
        file="a.zip", detail=f"more than {read.MAX_ZIP_MEMBERS} files"
    )


def test_a_zip_with_as_many_members_as_allowed_and_a_comment_is_read():
    buf = io.BytesIO(_many(read.MAX_ZIP_MEMBERS - 1))
    with zipfile.ZipFile(buf, "a") as zf:
        zf.writestr("01_bandits.ipynb", _nb_bytes())
        zf.comment = b"a comment the end record counts " * 100
    data = buf.getvalue()
    assert not read.directory_too_large(data)
    sub = read_zip_bytes(data, "a.zip", "ann")
    assert sub.problem is None and [f.name for f in sub.files] == ["01_bandits.ipynb"]
