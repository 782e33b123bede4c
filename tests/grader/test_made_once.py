"""``fixtures.shared``: a folder made once per test run, whichever process asks first."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fixtures.shared import DONE, made_once_in, run_root

HERE = Path(__file__).resolve().parent

#: a process that asks for the folder ``racers`` under ROOT; ``make`` logs each call and
#: takes a while, so that the processes started together all ask while it is being made
RACER = """
import sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from fixtures.shared import made_once_in
root = Path(sys.argv[2])
def make(folder):
    with open(root / "calls.log", "a") as log:
        log.write("made\\n")
    time.sleep(0.5)
    (folder / "data.txt").write_text("whole")
folder = made_once_in(root / "shared", "racers", make)
print((folder / "data.txt").read_text())
"""


def test_made_once_per_run_in_this_process(tmp_path):
    calls = []

    def make(folder: Path) -> None:
        calls.append(folder)
        (folder / "data.txt").write_text("x")

    first = made_once_in(tmp_path, "thing", make)
    again = made_once_in(tmp_path, "thing", make)
    assert first == again == tmp_path / "thing" and len(calls) == 1
    assert (first / "data.txt").read_text() == "x" and (first / DONE).is_file()
    other = made_once_in(tmp_path, "other", make)  # another name: made on its own
    assert other == tmp_path / "other" and len(calls) == 2


def test_a_failed_make_leaves_nothing_and_the_next_caller_makes_it(tmp_path):
    def fails(folder: Path) -> None:
        (folder / "half.txt").write_text("half")
        raise RuntimeError("grading failed")

    with pytest.raises(RuntimeError, match="grading failed"):
        made_once_in(tmp_path, "thing", fails)
    assert not (tmp_path / "thing").exists()
    folder = made_once_in(tmp_path, "thing", lambda f: (f / "data.txt").write_text("y"))
    assert sorted(p.name for p in folder.iterdir()) == sorted([DONE, "data.txt"])


def test_processes_asking_together_make_it_once(tmp_path):
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", RACER, str(HERE), str(tmp_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], outs
    assert [out.strip() for out, _ in outs] == ["whole"] * 3  # each read it made whole
    assert (tmp_path / "calls.log").read_text() == "made\n"


def test_the_run_root_is_shared_by_xdist_processes_only(tmp_path_factory, monkeypatch):
    base = tmp_path_factory.getbasetemp()
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw1")
    assert run_root(tmp_path_factory) == base.parent
    monkeypatch.delenv("PYTEST_XDIST_WORKER")
    assert run_root(tmp_path_factory) == base
