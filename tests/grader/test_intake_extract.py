"""Intake (folders, zips, renamed and broken notebooks) and extraction (code from cells)."""

from __future__ import annotations

import io
import json
import zipfile

import nbformat
import pytest
from conftest import grade_cli, notebook, write_class

from grader.authoring import samples
from grader.engine import intake, report
from grader.engine.extract import NOTE_SYNTAX, extract, strip_ipython
from grader.errors import SubmissionsNotFoundError


def nb_bytes(nb) -> bytes:
    return nbformat.writes(nb).encode()


def zip_bytes(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


# ------------------------------------------------------------------------ intake
def test_zip_members_are_read_safely(tmp_path):
    good = nb_bytes(samples.filled("bandits"))
    data = zip_bytes(
        {
            "hw/01_bandits.ipynb": good,
            "../../evil.ipynb": good,
            "/abs/02_model_based.ipynb": good,
            "__MACOSX/hw/._01_bandits.ipynb": b"x",
            "hw/.ipynb_checkpoints/01_bandits-checkpoint.ipynb": good,
            "hw/notes.txt": b"hello",
        }
    )
    sub = intake.read_zip_bytes(data, "alice.zip", "alice")
    assert [f.name for f in sub.files] == ["hw/01_bandits.ipynb"]
    assert sub.problem is None


def test_zip_limits(monkeypatch):
    monkeypatch.setattr(intake.read, "MAX_ZIP_MEMBERS", 3)
    data = zip_bytes({f"n{i}.ipynb": b"{}" for i in range(5)})
    assert "more than 3 files" in intake.read_zip_bytes(data, "x.zip", "x").problem
    monkeypatch.setattr(intake.read, "MAX_NOTEBOOK_BYTES", 100)
    big = zip_bytes({"01_bandits.ipynb": b" " * 10_000})  # compresses to almost nothing
    sub = intake.read_zip_bytes(big, "x.zip", "x")
    assert "larger than" in sub.files[0].problem
    bad = intake.read_zip_bytes(b"PK\x03\x04 not really", "y.zip", "y")
    assert bad.problem.startswith("y.zip is not a readable zip file")


@pytest.mark.parametrize(
    ("data", "start"),
    [
        (b"", "x.ipynb is empty"),
        (b"\xff\xfe\x00binary", "x.ipynb is not a text file"),
        (b'{"cells": [', "x.ipynb is not valid notebook JSON (Expecting value at line 1"),
        (b"[1, 2, 3]", "x.ipynb is JSON but not a Jupyter notebook (a JSON list)"),
        (b'{"hello": 1}', "x.ipynb is JSON but not a Jupyter notebook (it has no 'cells')"),
    ],
)
def test_broken_notebooks_say_what_is_wrong(data, start):
    nb, problem = intake.parse_notebook(data, "x.ipynb", "01_bandits.ipynb")
    assert nb is None and problem.startswith(start)


def test_renamed_notebooks_are_found():
    by_meta = samples.filled("td_learning")
    by_content = samples.filled("exploration")
    by_content.metadata.pop("rlcourse", None)
    sub = intake.Submission("s", "")
    sub.files = [
        intake.NotebookFile("01_bandits (1).ipynb", nb_bytes(samples.filled("bandits"))),
        intake.NotebookFile("homework/my td.ipynb", nb_bytes(by_meta)),
        intake.NotebookFile("final.ipynb", nb_bytes(by_content)),
        intake.NotebookFile("Q-learning FINAL.ipynb", b'{"cells": [ broken'),
        intake.NotebookFile("random.ipynb", nb_bytes(nbformat.v4.new_notebook())),
    ]
    topics = intake.match_topics(sub)
    assert topics["bandits"].file == "01_bandits (1).ipynb"
    assert topics["td_learning"].file == "homework/my td.ipynb"
    assert topics["exploration"].file == "final.ipynb"
    assert "the functions it defines" in topics["exploration"].notes[0]
    assert topics["q_learning"].nb is None
    assert topics["q_learning"].problem.startswith("Q-learning FINAL.ipynb is not valid")
    assert topics["model_based"].problem == intake.MSG_MISSING.format(
        filename="02_model_based.ipynb"
    )
    assert any("random.ipynb does not look like" in n for n in sub.notes)


def test_readable_copy_wins_over_broken_original():
    sub = intake.Submission("s", "")
    sub.files = [
        intake.NotebookFile("01_bandits.ipynb", b"{oops"),
        intake.NotebookFile("01_bandits (1).ipynb", nb_bytes(samples.filled("bandits"))),
    ]
    t = intake.match_topics(sub)["bandits"]
    assert t.file == "01_bandits (1).ipynb" and t.nb is not None
    assert any("also found 01_bandits.ipynb" in n for n in t.notes)


def test_discover_folders_zips_and_errors(tmp_path):
    with pytest.raises(SubmissionsNotFoundError, match="is not a folder"):
        intake.discover(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SubmissionsNotFoundError, match="holds no submissions"):
        intake.discover(tmp_path / "empty")
    root = tmp_path / "subs"
    (root / "alice").mkdir(parents=True)
    (root / "alice" / "01_bandits.ipynb").write_bytes(nb_bytes(samples.filled("bandits")))
    (root / "alice.zip").write_bytes(zip_bytes({"01_bandits.ipynb": b"{}"}))
    (root / "bob.zip").write_bytes(
        zip_bytes({"x/01_bandits.ipynb": nb_bytes(samples.filled("bandits"))})
    )
    (root / "we ird!name").mkdir()
    (root / "we ird!name" / "link.ipynb").symlink_to("/etc/passwd")
    subs = intake.discover(root)
    assert [s.student for s in subs] == ["alice", "bob", "we_ird_name"]
    assert any("alice.zip was ignored" in n for n in subs[0].notes)
    assert subs[2].files[0].problem == intake.MSG_SYMLINK.format(file="link.ipynb")
    assert subs[0].digest != subs[1].digest


def test_broken_student_does_not_disturb_the_class(tmp_path):
    students = {
        "good": {"bandits": notebook("bandits")},
        "broken": {"bandits": b'{"cells": [ truncated'},
        "zipped": {},
    }
    write_class(tmp_path / "subs", students)
    (tmp_path / "subs" / "zipped.zip").write_bytes(
        zip_bytes({"submission/Bandits-final.ipynb": nb_bytes(notebook("bandits"))})
    )
    book = grade_cli(tmp_path / "subs", tmp_path / "out", "--only", "bandits")
    assert book["students"]["good"]["total"] == 8.0
    assert book["students"]["zipped"]["total"] == 8.0
    broken = book["students"]["broken"]["questions"]
    assert {q["status"] for q in broken.values()} == {"not_gradable"}
    assert broken["bandits.epsilon_greedy"]["message"].startswith(
        "01_bandits.ipynb is not valid notebook JSON"
    )
    feedback = (tmp_path / "out" / "students" / "broken" / "feedback.md").read_text()
    assert feedback.count("is not valid notebook JSON") == 1  # once, in the notes
    assert report.MSG_SEE_NOTES in feedback
    html = (tmp_path / "out" / "students" / "broken" / "feedback.html").read_text()
    assert "src='http" not in html and "href='http" not in html  # readable offline


# ------------------------------------------------------------------------ extract
def cells(*sources: str) -> dict:
    return {"cells": [{"cell_type": "code", "source": s, "metadata": {}} for s in sources]}


def test_extract_keeps_definitions_and_drops_the_rest():
    ext = extract(
        cells(
            "%matplotlib inline\n!pip install foo\nimport numpy as np; x = run_slow_experiment()\n",
            "GAMMA = 0.9\nANSWER_X = 0.5 + 1 / 4\nresult = q_learning(env, 10**9)\n"
            "plt.plot(result)\n",
            "def f(a):\n    %timeit a\n    return a + 1\n",
            "class Helper:\n    pass\n",
            "%%bash\necho not python\n",
            "try:\n    import seaborn\nexcept ImportError:\n    pass\n",
        )
    )
    sources = [st["source"] for st in ext.statements]
    assert sources[:3] == ["import numpy as np", "GAMMA = 0.9", "ANSWER_X = 0.5 + 1 / 4"]
    assert "def f(a):" in sources[3] and "class Helper" in sources[4]
    assert sources[5].startswith("try:")
    assert len(sources) == 6
    assert ext.answers["ANSWER_X"].static and ext.answers["ANSWER_X"].value == 0.75
    assert not ext.functions["f"].is_stub
    assert any("%%bash" in n for n in ext.notes)


def test_syntax_error_in_one_cell_keeps_the_others():
    ext = extract(
        cells(
            "def good(x):\n    return x\n",
            "def broken(x):\n    return x +\n\ndef also_good(y):\n    return y\n",
        )
    )
    assert set(ext.functions) == {"good", "also_good"}
    assert ext.notes == [
        NOTE_SYNTAX.format(
            cell=2, line=2, error="invalid syntax", kept="its other blocks were kept"
        )
    ]


def test_stub_detection():
    ext = extract(
        cells(
            'def a():\n    """doc"""\n    raise NotImplementedError("q: implement a")\n',
            "def b():\n    pass\n",
            "def c():\n    ...\n",
            "def d():\n    raise NotImplementedError\n",
            "def e():\n    return None\n",
            "def f(x):\n    if x:\n        raise NotImplementedError\n    return 1\n",
        )
    )
    stubs = {name for name, info in ext.functions.items() if info.is_stub}
    assert stubs == {"a", "b", "c", "d"}


def test_last_definition_wins_and_answers_need_running():
    ext = extract(
        cells(
            "def f():\n    return 1\n",
            "def f():\n    raise NotImplementedError\n",
            "ANSWER_Y = f()\n",
            "ANSWER_Z = None\n",
        )
    )
    assert ext.functions["f"].is_stub and ext.functions["f"].cell == 2
    assert not ext.answers["ANSWER_Y"].static
    assert ext.answers["ANSWER_Z"].static and ext.answers["ANSWER_Z"].value is None


def test_strip_ipython_keeps_line_numbers():
    text, skipped = strip_ipython("%time x = 1\nnp.argmax?\ny = 2")
    # read as IPython reads it: %time runs its statement, obj? asks for help
    assert skipped is None and text.split("\n")[:3] == [
        "x = 1",
        "get_ipython().run_line_magic('pinfo', 'np.argmax')",
        "y = 2",
    ]
    assert json.dumps(strip_ipython("%%writefile a.py\nprint(1)")) == '["", "writefile"]'
