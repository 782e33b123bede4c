"""Workers forked from a zygote (sandbox/zygote.py): each starts from a state no
student's code has touched, and the zygote never holds what a worker was sent."""

from __future__ import annotations

import re
import secrets
import textwrap

import pytest

from grader.engine.sandbox import Sandbox, zygote

#: what a student's code could leave behind in its interpreter for the next worker
PLANT = """
def f():
    import builtins, sys
    import numpy, assignments
    import assignments.selfcheck
    numpy.PLANTED = "from another worker"
    assignments.PLANTED = 1
    assignments.selfcheck.PLANTED = 1  # a module the zygote preloads (PRELOADED)
    builtins.PLANTED = 1
    sys.modules["rl_planted"] = sys
    numpy.random.seed(1234)
    return see()
"""
SEE = """
def see():
    import builtins, sys
    import numpy, assignments
    import assignments.selfcheck
    return [
        hasattr(numpy, "PLANTED"),
        hasattr(assignments, "PLANTED"),
        hasattr(assignments.selfcheck, "PLANTED"),
        hasattr(builtins, "PLANTED"),
        "rl_planted" in sys.modules,
    ]
"""


def _call(sb: Sandbox, source: str, name: str, args=()):
    statements = [{"cell": 1, "lineno": 1, "source": textwrap.dedent(source)}]
    plans = [
        {
            "qid": "t.f",
            "kind": "function",
            "name": name,
            "cases": [{"kind": "call", "args": list(args), "kwargs": {}}],
        }
    ]
    run = sb.run(statements, plans, {"t.f": 20.0}).questions["t.f"]
    frame = run.cases.get(0)
    assert frame is not None and frame.get("ok"), run
    return frame["value"]


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as sb:
        assert sb.zygote, "the zygote is on by default"
        yield sb


def test_each_worker_starts_from_a_state_no_student_touched(sandbox):
    # the control: in the worker that planted them, they are there
    assert _call(sandbox, SEE + PLANT, "f") == [True] * 5
    # the next worker, forked from the same zygote, finds none of them
    assert _call(sandbox, SEE, "see") == [False] * 5
    assert len(sandbox._zygotes) == 1  # noqa: SLF001 -- both came from one zygote


def _memory(pid: int) -> bytes:
    """Every readable private mapping of process ``pid`` (read as root)."""
    chunks = []
    with open(f"/proc/{pid}/maps") as maps, open(f"/proc/{pid}/mem", "rb", 0) as mem:
        for line in maps:
            m = re.match(r"([0-9a-f]+)-([0-9a-f]+) (r)..p", line)
            if not m:
                continue
            start, end = int(m.group(1), 16), int(m.group(2), 16)
            try:
                mem.seek(start)
                chunks.append(mem.read(end - start))
            except (OSError, ValueError, OverflowError):
                continue
    return b"".join(chunks)


def test_the_zygote_never_holds_what_a_worker_was_sent(sandbox):
    marker = "hidden-input-" + secrets.token_hex(8)
    assert _call(sandbox, "def echo(x):\n    return x\n", "echo", [marker]) == marker
    (z,) = sandbox._zygotes.values()  # noqa: SLF001
    try:
        held = _memory(z.proc.pid)
    except PermissionError:
        pytest.skip("the zygote's memory cannot be read here (not root)")
    # the control: what the zygote was sent (the header) is found in its memory
    assert str(sandbox.run_dir).encode() in held
    # the case's input went to the worker alone, on its own stdin
    assert marker.encode() not in held


def test_without_the_zygote_a_worker_is_an_interpreter_of_its_own(monkeypatch):
    monkeypatch.setenv(zygote.ZYGOTE_ENV, "0")
    with Sandbox() as sb:
        assert not sb.zygote
        assert _call(sb, SEE, "see") == [False] * 5
        assert sb._zygotes == {}  # noqa: SLF001
