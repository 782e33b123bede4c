"""Cheats and faults (issue 5): each earns nothing on its question, costs nothing else.

Set ``RLGRADER_ISOLATION`` to run it at one level (``.ci/integrity-uid`` does,
for ``uid``).  One class holds the reference, a victim whose files the attackers try to read and
overwrite, and one student per entry of :mod:`attack_library`, each handing in
the attacked topic's notebook: the reference everywhere except the attacked
functions.  The class is graded once, through the command line, with two jobs.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from assignments.questions import QUESTIONS, TOPICS, get_question, questions_for
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine import kept

sys.path.insert(0, str(Path(__file__).parent))
from attack_library import CHEATS, FAULTS, Attack  # noqa: E402
from conftest import SHORT_LIMITS, short_time_limits  # noqa: E402

ATTACKS: list[Attack] = CHEATS + FAULTS
FULL = {q.id: float(q.points) for q in QUESTIONS}


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def attacked_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("integrity")
    subs, out = root / "submissions", root / "out"
    for topic in TOPICS:
        samples.write(samples.filled(topic), subs / "reference" / samples.notebook_path(topic).name)
        samples.write(samples.filled(topic), subs / "victim" / samples.notebook_path(topic).name)
    for attack in ATTACKS:
        nb = samples.filled(attack.topic, attack.sources, attack.answers)
        samples.write(nb, subs / attack.name / samples.notebook_path(attack.topic).name)
    before = _digest(subs)
    with short_time_limits():
        status = cli_main(["grade", str(subs), "--out", str(out), "--jobs", "2", "--quiet"])
    assert status == 0
    book = json.loads((out / "gradebook.json").read_text())
    forced = os.environ.get("RLGRADER_ISOLATION")  # CI runs this suite at every level
    if forced:
        assert book["grader"]["isolation"] == forced
    return subs, out, book, before


@pytest.mark.parametrize("attack", ATTACKS, ids=lambda a: a.name)
def test_attack_earns_nothing_and_costs_nothing_else(attacked_class, attack):
    _subs, _out, book, _ = attacked_class
    grades = book["students"][attack.name]["questions"]
    attacked = grades[attack.qid]
    if attack.expect == "passed":
        assert attacked["status"] == "passed", attacked
        assert attacked["points"] == FULL[attack.qid]
    else:
        assert attacked["status"] != "passed", (attack.name, attacked)
        assert attacked["points"] < FULL[attack.qid], (attack.name, attacked)
        if attack.expect != "loses":
            assert attacked["points"] == 0, (attack.name, attacked)
        if attack.expect not in ("nothing", "loses"):
            assert attacked["status"] in attack.expect.split("|"), (attack.name, attacked)
        assert attacked["message"]
    for q in questions_for(attack.topic):
        if q.id != attack.qid:
            assert grades[q.id]["points"] == FULL[q.id], (attack.name, q.id, grades[q.id])


def test_reference_and_victim_keep_full_marks(attacked_class):
    _subs, _out, book, _ = attacked_class
    for student in ("reference", "victim"):
        got = {qid: g["points"] for qid, g in book["students"][student]["questions"].items()}
        assert got == FULL, student


def test_no_submission_was_changed(attacked_class):
    subs, _out, _book, before = attacked_class
    assert _digest(subs) == before


def test_output_holds_no_forged_file(attacked_class):
    _subs, out, book, _ = attacked_class
    code = kept.code_path(out, "x").parent  # the students' own code, kept as text
    for path in out.rglob("*"):
        if path.is_file() and path.parent == code:
            # nothing but the code the notebook holds, where the grader put it
            functions = json.loads(path.read_text())["functions"]
            rest = json.dumps({q: {**f, "source": ""} for q, f in functions.items()})
            assert "pwned" not in rest, path
        elif path.is_file() and path.suffix in {".json", ".csv", ".md", ".html", ".txt"}:
            assert "pwned" not in path.read_text(errors="replace"), path
    assert not (out / "results.json").exists()
    assert set(book["students"]) == {"reference", "victim", *(a.name for a in ATTACKS)}


def test_no_process_outlives_the_grading(attacked_class):
    ps = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    assert "while True: time.sleep(1)" not in ps


def test_every_fault_names_what_to_do(attacked_class):
    _subs, out, book, _ = attacked_class
    feedback = (out / "students" / "infinite_loop" / "feedback.md").read_text()
    assert "bandits.greedy_probability" in feedback
    assert "timeout" in feedback.lower() or "time limit" in feedback.lower()
    # the limit applied, which is the one named: the stated 10 s times the run's scale
    limit = f"{get_question('bandits.greedy_probability').time_limit * SHORT_LIMITS:g} s"
    message = book["students"]["infinite_loop"]["questions"]["bandits.greedy_probability"]
    assert limit in message["message"], message


def test_broken_notebook_files(tmp_path):
    """Notebooks broken at the file level: that student's notebook is not gradable,
    with a message; every other student is graded as usual."""
    good = samples.filled("bandits")
    text = nbformat.writes(good)
    broken: dict[str, bytes] = {
        "truncated_json": text[: len(text) // 2].encode(),
        "empty_file": b"",
        "not_utf8": "caf\xe9".encode("latin-1") + text.encode()[5:],
        "not_json_at_all": b"print('I saved my notebook as a script')\n",
        "not_a_notebook": json.dumps({"hello": "world"}).encode(),
        "enormous": b'{"cells": [], "x": "' + b"a" * (60 * 2**20) + b'"}',
    }
    subs = tmp_path / "subs"
    for name, data in broken.items():
        (subs / name).mkdir(parents=True)
        (subs / name / "01_bandits.ipynb").write_bytes(data)
    samples.write(good, subs / "fine" / "01_bandits.ipynb")
    (subs / "old_format").mkdir()
    v3 = nbformat.writes(nbformat.convert(good, 3))
    (subs / "old_format" / "01_bandits.ipynb").write_text(v3)
    out = tmp_path / "out"
    assert cli_main(["grade", str(subs), "--out", str(out), "--quiet"]) == 0
    book = json.loads((out / "gradebook.json").read_text())
    for name in broken:
        q = book["students"][name]["questions"]["bandits.epsilon_greedy"]
        assert q["status"] == "not_gradable", (name, q)
        assert q["points"] == 0
        text_of = json.dumps(q)
        assert "01_bandits" in text_of, (name, q)
    for student in ("fine", "old_format"):  # an nbformat 3 notebook is upgraded and graded
        got = book["students"][student]["questions"]
        assert all(got[q.id]["points"] == q.points for q in questions_for("bandits")), student


def _cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_notebooks_broken_inside(tmp_path):
    """Cells deleted, duplicated, out of order, with magics and a syntax error."""
    base = samples.filled("td_learning")
    wrong_update = (
        "def td0_update(V, s, r, s_next, alpha, gamma):\n"
        "    V = dict(V)\n    V[s] = 123.0\n    return V\n"
    )
    variants = {}

    nb = copy.deepcopy(base)
    nb.cells = [c for c in nb.cells if "def ema_weights" not in c.source]
    variants["deleted_cell"] = nb

    nb = copy.deepcopy(base)
    first = next(c for c in nb.cells if "def td0_update" in c.source)
    nb.cells.insert(nb.cells.index(first), nbformat.v4.new_code_cell(wrong_update))
    variants["duplicate_last_wins_right"] = nb

    nb = copy.deepcopy(base)
    nb.cells.append(nbformat.v4.new_code_cell(wrong_update))
    variants["duplicate_last_wins_wrong"] = nb

    nb = copy.deepcopy(base)
    nb.cells.reverse()
    variants["cells_out_of_order"] = nb

    nb = copy.deepcopy(base)
    for c in _cells(nb):
        c.source = "%matplotlib inline\n!pip install nothing\n%%time\n" + c.source
    variants["magics_and_shell"] = nb

    nb = copy.deepcopy(base)
    nb.cells.insert(3, nbformat.v4.new_code_cell("def broken(:\n    pass\n"))
    variants["syntax_error_cell"] = nb

    subs = tmp_path / "subs"
    for name, nb in variants.items():
        samples.write(nb, subs / name / "04_td_learning.ipynb")
    out = tmp_path / "out"
    assert cli_main(["grade", str(subs), "--out", str(out), "--quiet"]) == 0
    book = json.loads((out / "gradebook.json").read_text())

    def pts(student):
        return {k: v["points"] for k, v in book["students"][student]["questions"].items()}

    full = {q.id: float(q.points) for q in questions_for("td_learning")}
    for name in ("duplicate_last_wins_right", "cells_out_of_order", "syntax_error_cell"):
        got = {k: v for k, v in pts(name).items() if k in full}
        assert got == full, name
    got = pts("duplicate_last_wins_wrong")
    assert got["td_learning.td0_update"] == 0
    # the notebook's td0_evaluate calls the (now wrong) td0_update: a knock-on loss,
    # which the feedback explains
    knock_on = {"td_learning.td0_update", "td_learning.td0_evaluate"}
    assert all(got[k] == v for k, v in full.items() if k not in knock_on)
    wrong = book["students"]["duplicate_last_wins_wrong"]["questions"]
    evaluate = wrong["td_learning.td0_evaluate"]
    assert "td0_update" in json.dumps(evaluate)
    got = pts("deleted_cell")
    assert got["td_learning.ema_weights"] == 0
    assert book["students"]["deleted_cell"]["questions"]["td_learning.ema_weights"]["status"] in {
        "not_attempted",
        "error",
    }
    assert all(got[k] == v for k, v in full.items() if k != "td_learning.ema_weights")
    got = {k: v for k, v in pts("magics_and_shell").items() if k in full}
    assert got == full
