"""Helpers of the grader's tests: fixture notebooks and classes, written to tmp folders."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path

import nbformat
import pytest
from fixtures.classes import notebook, write_class  # noqa: F401 (re-exported)

from assignments.questions import TOPICS
from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.time_limits import TIME_SCALE_ENV

#: the time scale of the classes full of code that never ends (infinite loops, spinning
#: and disk-walking attacks): each of them would spend its question's whole limit of
#: CPU, ten seconds and more, in each of its workers; the honest students beside them
#: need a small part of even the shortened limits (grader.engine.time_limits)
SHORT_LIMITS = 0.3


@contextlib.contextmanager
def short_time_limits(scale: float = SHORT_LIMITS) -> Iterator[float]:
    """Every question's time limit times ``scale`` inside the block (the pool processes
    of a grading run started in it inherit it)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(TIME_SCALE_ENV, str(scale))
        yield scale


def grade_cli(subs: Path, out: Path, *args: str) -> dict:
    """Grade through the command line (in this process); the gradebook JSON."""
    status = cli_main(["grade", str(subs), "--out", str(out), "--quiet", *args])
    assert status == 0
    return json.loads((out / "gradebook.json").read_text())


def points(book: dict, student: str) -> dict[str, float]:
    return {qid: q["points"] for qid, q in book["students"][student]["questions"].items()}


@pytest.fixture(scope="session")
def reference_class(tmp_path_factory) -> tuple[Path, Path, dict]:
    """A graded class: the reference, the stubs, and the GOOD variants.  Graded once per
    test run, in whichever pytest process asks first (:func:`fixtures.shared.made_once`):
    ``test_grading_classes.py`` and ``test_feedback_browser.py`` read the same folders,
    and must not write into them."""
    from fixtures.shared import made_once

    def make(root: Path) -> None:
        from fixtures.variants import GOOD

        students = {
            "reference": {t: samples.filled(t) for t in TOPICS},
            "stubs": {t: samples.stub_notebook(t) for t in TOPICS},
            "different": {t: notebook(t, GOOD[t], standalone=False) for t in TOPICS},
        }
        write_class(root / "subs", students)
        grade_cli(root / "subs", root / "out", "--jobs", "2")

    root = made_once(tmp_path_factory, "reference-class", make)
    return root / "subs", root / "out", json.loads((root / "out" / "gradebook.json").read_text())


def write_files(root: Path, files: dict[str, bytes]) -> Path:
    """``root/<name>`` for ``{name: bytes}`` (names may hold folders): a download as is."""
    for name, data in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return root


def stub_bytes(topic: str = "bandits") -> bytes:
    """The topic's notebook as handed out, as the bytes of its file."""
    return nbformat.writes(samples.stub_notebook(topic)).encode()


def done_bytes(topic: str = "bandits") -> bytes:
    """The topic's notebook filled with the reference, as the bytes of its file."""
    return nbformat.writes(samples.filled(topic)).encode()
